"""Compiled (Numba) kernels of one control period, bit for bit the reference arithmetic.

The reference implementation of a control period is the readable one:
:class:`~arm_clac.controller.CompositeLearningController`, the estimators in
:mod:`arm_clac.estimators` and :class:`~arm_clac.adaptive_law.CompositeAdaptiveLaw`. Each of
its ~100 NumPy calls on 2–50 element arrays costs 0.3–1 µs of interpreter overhead, several
times the arithmetic. The kernels below do the same work in three compiled calls per period
(:mod:`arm_clac.compiled_loop` drives them):

* :func:`errors` — e, ė, e_f, v, v̇ (controller);
* :func:`command` — τ = −k_q e_f + Y θ̂ and the recorded row of sample k;
* :func:`learn` — the composite law, the regression filters, the LRE step (forgetting or
  attenuation of the ``none`` / ``uniform`` / ``spectral`` / ``periodic`` variants, the
  single ``eigh``, rank) and the divergence checks.

**Bit-identity.** Every operation is the reference's, in the reference's order: element-wise
arithmetic is IEEE (no ``fastmath``, no contraction into FMA), and every product that NumPy
hands to BLAS/LAPACK (``@``, ``eigh``, ``eigvalsh``) is handed by Numba to the same routines
(SciPy's OpenBLAS build; ``tests/test_compiled_loop.py`` checks the results are identical,
and so does the bit-identity test of ``metrics.json``). Where Python or NumPy round or
treat NaN in their own way — ``math.hypot``, ``min``/``max`` against
``minimum``/``maximum``, ``A @ A.T`` by ``dsyrk`` — :mod:`arm_clac.kernel_numerics`
mirrors them.

The state lives in one float64 vector ``vec`` sliced by the offsets in ``lay`` (one
argument instead of thirty: a Numba call costs ~0.1 µs per argument).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from arm_clac.kernel_numerics import (
    gram_max_eigenvalue,
    np_maximum,
    np_minimum,
    py_max,
    syrk,
)

# -- layout of `lay` (int64): constants -----------------------------------------------------
L_N, L_P, L_VARIANT, L_SEMI, L_NOISE, L_NA = 0, 1, 2, 3, 4, 5
# offsets into vec
(
    O_Q,
    O_QD,
    O_QR,
    O_QDR,
    O_QDDR,
    O_E,
    O_ED,
    O_EF,
    O_V,
    O_VD,
    O_TAU,
    O_QDD,
    O_APPLIED,
    O_KQ,
    O_TAUF,
) = range(6, 21)
(
    O_TH,
    O_THT,
    O_Z,
    O_LAM,
    O_MASK,
    O_TRACK,
    O_BETA,
    O_TMPV,
    O_TMPV2,
    O_TMPV3,
    O_TMPV4,
    O_TMPV5,
) = range(21, 33)
O_W, O_V_EIG, O_TMPM, O_TMPM2, O_Y, O_PHIF, O_GROWTH = range(33, 40)
# record columns (into the trace block)
C_Q, C_QR, C_E, C_TAU, C_HH, C_H, C_TH, C_EIG, C_RANK, C_PERR = range(40, 50)
L_QIDX, L_VIDX, L_ANCHORS = 50, 51, 52  # starts of the index lists (n, n, na entries)
L_BAD = 53  # 3 MuJoCo warning codes that mean an unstable plant
# the `paper` regressor assembled in the kernels (Regressor.paper_terms)
O_W1, O_W2, O_ROWS, O_ROWSF, O_STACK, O_STACKF, O_YFULL = range(56, 63)
L_NI = 63  # inertial columns of one Pinocchio regressor (10 per body)
L_NCOLS, L_COLS = 64, 65  # standard/base regressor: kept columns (count, start in lay)
L_WEIGHTED = 66  # Remark 7's direction weights in the composite term (noise_floor > 0)
LAY_FIXED = 67
# -- `par` (float64) --------------------------------------------------------------------------
(
    P_DT,
    P_KF,
    P_TRACK_GAIN,
    P_COMPOSITE,
    P_MU,
    P_DECAY_REG,
    P_DECAY_TAU,
    P_SMIN,
    P_INV_BAND,
    P_KEEP,
    P_RANK_THRESHOLD,
    P_EST_BOUND2,
    P_VEL_BOUND2,
    P_SEMI_SCALE,
    P_ETA,
    P_PERIOD,
    P_NOISE_FLOOR,
) = range(17)
N_PAR = 17
# -- `ist` (int64, mutable) -----------------------------------------------------------------
I_RANK, I_STEPS, I_NEXT, I_ATTENUATIONS, I_ATTENUATED = 0, 1, 2, 3, 4  # periodic: 2-4
# variants
VARIANT_CODES = {"none": 0, "uniform": 1, "spectral": 2, "periodic": 3}
# learn() status
OK, THETA_BOUND, W_NOT_FINITE, VELOCITY_BOUND, PLANT_UNSTABLE = 0, 1, 2, 3, 4


@njit(cache=True)
def errors(
    vec: np.ndarray,
    par: np.ndarray,
    lay: np.ndarray,
    qpos: np.ndarray,
    qvel: np.ndarray,
    read: bool,
) -> None:
    """Read q, q̇ from the plant (if ``read``) and compute e, ė, e_f, v, v̇ in ``vec``.

    ``e = q − q_r``, ``ė = q̇ − q̇_r``, ``e_f = e k_f + ė``, ``v = −k_f e + q̇_r``,
    ``v̇ = −k_f ė + q̈_r`` (:meth:`arm_clac.controller.ErrorSignals.update`), and the
    ``paper`` regressor's ``w1 = (q̇ + v)/2``, ``w2 = w1 − v``.
    """
    n = lay[L_N]
    kf = par[P_KF]
    q, qd = vec[lay[O_Q] : lay[O_Q] + n], vec[lay[O_QD] : lay[O_QD] + n]
    if read:
        qi, vi = lay[L_QIDX], lay[L_VIDX]
        for i in range(n):
            q[i] = qpos[lay[qi + i]]
            qd[i] = qvel[lay[vi + i]]
    qr, qdr = vec[lay[O_QR] :], vec[lay[O_QDR] :]
    qddr = vec[lay[O_QDDR] :]
    e, ed, ef = vec[lay[O_E] :], vec[lay[O_ED] :], vec[lay[O_EF] :]
    v, vd = vec[lay[O_V] :], vec[lay[O_VD] :]
    w1, w2 = vec[lay[O_W1] :], vec[lay[O_W2] :]
    for i in range(n):
        e[i] = q[i] - qr[i]
        ed[i] = qd[i] - qdr[i]
        ef[i] = e[i] * kf + ed[i]
        v[i] = e[i] * -kf + qdr[i]
        vd[i] = ed[i] * -kf + qddr[i]
        # the paper regressor's polarised velocities (Regressor.__call__)
        w1[i] = (qd[i] + v[i]) * 0.5
        w2[i] = w1[i] - v[i]


@njit(cache=True)
def command(
    vec: np.ndarray,
    lay: np.ndarray,
    ist: np.ndarray,
    y: np.ndarray,
    k: int,
    block: np.ndarray,
    points: np.ndarray,
    xanchor: np.ndarray,
    tool: np.ndarray,
    tool_index: int,
    tau_bound2: float,
) -> bool:
    """τ = Y θ̂ − k_q e_f into ``vec``, sample k recorded into ``block``/``points``.

    Returns False when ``‖τ‖² ≤ tau_bound2`` fails (too large or not finite).
    """
    n, p = lay[L_N], lay[L_P]
    vec[lay[O_Y] : lay[O_Y] + n * p].reshape((n, p))[:, :] = y
    return _command(vec, lay, ist, k, block, points, xanchor, tool, tool_index, tau_bound2)


@njit(cache=True)
def command_paper(
    vec: np.ndarray,
    lay: np.ndarray,
    ist: np.ndarray,
    r1: np.ndarray,
    r0: np.ndarray,
    r2: np.ndarray,
    k: int,
    block: np.ndarray,
    points: np.ndarray,
    xanchor: np.ndarray,
    tool: np.ndarray,
    tool_index: int,
    tau_bound2: float,
) -> bool:
    """:func:`command` with the ``paper`` regressor assembled from its Pinocchio terms.

    ``Y = [R_0(q, w1, v̇) | R(q, 0, 0) | R_0(q, w2, 0) | diag(q̇)] @ stack``
    (:meth:`arm_clac.regressor.Regressor.paper_terms`); ``R(q, 0, 0)`` is kept for
    :func:`learn_paper` (same q).
    """
    n, p, ni = lay[L_N], lay[L_P], lay[L_NI]
    width = 3 * ni + n
    rows = vec[lay[O_ROWS] : lay[O_ROWS] + n * width].reshape((n, width))
    qd = vec[lay[O_QD] :]
    for i in range(n):
        for j in range(ni):
            rows[i, j] = r1[i, j]
            rows[i, ni + j] = r0[i, j]
            rows[i, 2 * ni + j] = r2[i, j]
        rows[i, 3 * ni + i] = qd[i]
    stack = vec[lay[O_STACK] : lay[O_STACK] + width * p].reshape((width, p))
    np.dot(rows, stack, vec[lay[O_Y] : lay[O_Y] + n * p].reshape((n, p)))
    return _command(vec, lay, ist, k, block, points, xanchor, tool, tool_index, tau_bound2)


@njit(cache=True)
def command_columns(
    vec: np.ndarray,
    lay: np.ndarray,
    ist: np.ndarray,
    r1: np.ndarray,
    r2: np.ndarray,
    k: int,
    block: np.ndarray,
    points: np.ndarray,
    xanchor: np.ndarray,
    tool: np.ndarray,
    tool_index: int,
    tau_bound2: float,
) -> bool:
    """:func:`command` with a ``standard``/``base`` regressor from its Pinocchio terms.

    ``Y = [(r1 − r2)[:, c] | diag(q̇)]`` with ``r1 = R_2g(q, w1, v̇)``, ``r2 = R(q, w2, 0)``
    (:meth:`arm_clac.regressor.Regressor.column_terms`).
    """
    n, p = lay[L_N], lay[L_P]
    y = vec[lay[O_Y] : lay[O_Y] + n * p].reshape((n, p))
    _columns_into(y, r1, r2, True, vec[lay[O_QD] :], lay)
    return _command(vec, lay, ist, k, block, points, xanchor, tool, tool_index, tau_bound2)


@njit(cache=True)
def _columns_into(
    y: np.ndarray, r1: np.ndarray, r2: np.ndarray, subtract: bool, qd: np.ndarray, lay: np.ndarray
) -> None:
    """``y = [(r1 − r2)[:, c] | diag(q̇)]`` (or ``r1[:, c]`` without ``subtract``)."""
    n, p = y.shape
    start, count = lay[L_COLS], lay[L_NCOLS]
    for i in range(n):
        for j in range(count):
            c = lay[start + j]
            y[i, j] = r1[i, c] - r2[i, c] if subtract else r1[i, c]
        for j in range(count, p):
            y[i, j] = 0.0
        y[i, count + i] = qd[i]


@njit(cache=True)
def _command(
    vec: np.ndarray,
    lay: np.ndarray,
    ist: np.ndarray,
    k: int,
    block: np.ndarray,
    points: np.ndarray,
    xanchor: np.ndarray,
    tool: np.ndarray,
    tool_index: int,
    tau_bound2: float,
) -> bool:
    """The command and the record of sample k, with Y in its slot of ``vec``."""
    n, p = lay[L_N], lay[L_P]
    th = vec[lay[O_TH] : lay[O_TH] + p]
    tht = vec[lay[O_THT] : lay[O_THT] + p]
    tau = vec[lay[O_TAU] : lay[O_TAU] + n]
    ef, kq = vec[lay[O_EF] :], vec[lay[O_KQ] :]
    y = vec[lay[O_Y] : lay[O_Y] + n * p].reshape((n, p))
    np.dot(y, th, tau)
    for i in range(n):
        tau[i] -= kq[i] * ef[i]
    # -- record -------------------------------------------------------------------------
    row = block[k]
    q, qr, e = vec[lay[O_Q] :], vec[lay[O_QR] :], vec[lay[O_E] :]
    cq, cqr, ce, ctau = lay[C_Q], lay[C_QR], lay[C_E], lay[C_TAU]
    chh, ch, cth = lay[C_HH], lay[C_H], lay[C_TH]
    h = y @ tht
    for i in range(n):
        row[cqr + i] = qr[i]
        if lay[L_NOISE] == 0:
            row[cq + i] = q[i]
            row[ce + i] = e[i]
        else:
            row[ce + i] = row[cq + i] - qr[i]
        row[ctau + i] = tau[i]
        hh = ef[i] * kq[i]
        hh += tau[i]
        row[chh + i] = hh
        row[ch + i] = h[i]
    lam, mask = vec[lay[O_LAM] :], vec[lay[O_MASK] :]
    cth, ceig = lay[C_TH], lay[C_EIG]
    err = vec[lay[O_TMPV] : lay[O_TMPV] + p]
    for i in range(p):
        row[cth + i] = th[i]
        row[ceig + i] = lam[i]
        err[i] = tht[i] - th[i]
    rank = ist[I_RANK]
    row[lay[C_RANK]] = rank
    total = np.dot(err, err)
    cp = lay[C_PERR]
    if rank == p:
        row[cp], row[cp + 1] = math.sqrt(total), 0.0
    else:
        v = vec[lay[O_V_EIG] : lay[O_V_EIG] + p * p].reshape((p, p))
        proj = vec[lay[O_TMPV2] : lay[O_TMPV2] + p]
        proj[:] = v.T @ err
        for i in range(p):
            proj[i] = mask[i] * proj[i]
        unexcited = v @ proj
        u2 = np.dot(unexcited, unexcited)
        row[cp], row[cp + 1] = math.sqrt(py_max(total - u2, 0.0)), math.sqrt(u2)
    na = lay[L_NA]
    for j in range(na):
        a = lay[lay[L_ANCHORS] + j]
        for c in range(3):
            points[k, j, c] = xanchor[a, c]
    for c in range(3):
        points[k, na, c] = tool[tool_index, c]
    return np.dot(tau, tau) <= tau_bound2


@njit(cache=True)
def _symmetrise(w: np.ndarray, tmp: np.ndarray) -> None:
    """``w ← (w + wᵀ)·0.5`` through ``tmp``, exactly symmetric (``(a+b)/2 = (b+a)/2``)."""
    p = w.shape[0]
    for i in range(p):
        for j in range(p):
            tmp[i, j] = w[i, j] + w[j, i]
    for i in range(p):
        for j in range(p):
            w[i, j] = tmp[i, j] * 0.5


@njit(cache=True)
def _update_rank(lam: np.ndarray, mask: np.ndarray, ist: np.ndarray, threshold: float) -> None:
    """Rank and unexcited mask from ascending ``lam`` (``LinearRegressionEquation``)."""
    p = lam.shape[0]
    n_unexcited = np.searchsorted(lam, threshold)
    if n_unexcited != p - ist[I_RANK]:  # the mask changes with the rank only
        for i in range(p):
            mask[i] = 1.0 if i < n_unexcited else 0.0
    ist[I_RANK] = p - n_unexcited


@njit(cache=True)
def _attenuate(vec: np.ndarray, par: np.ndarray, lay: np.ndarray, ist: np.ndarray) -> None:
    """``periodic`` (Remark 3): cap the eigenvalues at η if this step ended at an instant.

    :meth:`arm_clac.estimators.periodic.PeriodicAttenuation._after_decomposition`:
    ``Z ← V diag(min(λ, η)/λ) Vᵀ Z``, ``W ← V diag(min(λ, η)) Vᵀ`` (symmetrised), on the
    step's eigendecomposition.
    """
    p = lay[L_P]
    dt, period, eta = par[P_DT], par[P_PERIOD], par[P_ETA]
    t_end = ist[I_STEPS] * dt + 1e-9 * dt
    attenuated = t_end >= ist[I_NEXT] * period
    ist[I_ATTENUATED] = 1 if attenuated else 0
    if not attenuated:
        return
    ist[I_ATTENUATIONS] += 1
    ist[I_NEXT] = math.floor(t_end / period) + 1
    lam = vec[lay[O_LAM] : lay[O_LAM] + p]
    over = False
    for i in range(p):
        if lam[i] > eta:
            over = True
    if not over:
        return
    z = vec[lay[O_Z] : lay[O_Z] + p]
    w = vec[lay[O_W] : lay[O_W] + p * p].reshape((p, p))
    veig = vec[lay[O_V_EIG] : lay[O_V_EIG] + p * p].reshape((p, p))
    t2 = vec[lay[O_TMPV2] : lay[O_TMPV2] + p]
    capped = vec[lay[O_TMPV4] : lay[O_TMPV4] + p]
    tmpm = vec[lay[O_TMPM] : lay[O_TMPM] + p * p].reshape((p, p))
    tmpm2 = vec[lay[O_TMPM2] : lay[O_TMPM2] + p * p].reshape((p, p))
    np.dot(veig.T, z, t2)
    for i in range(p):
        ratio = eta / lam[i] if lam[i] > eta else 1.0
        t2[i] = ratio * t2[i]
        capped[i] = np_minimum(lam[i], eta)
    np.dot(veig, t2, z)
    for i in range(p):
        for j in range(p):
            tmpm2[i, j] = veig[i, j] * capped[j]
    np.dot(tmpm2, veig.T, w)
    _symmetrise(w, tmpm)
    lam[:] = capped
    _update_rank(lam, vec[lay[O_MASK] : lay[O_MASK] + p], ist, par[P_RANK_THRESHOLD])


@njit(cache=True)
def _weigh(
    out: np.ndarray,
    v: np.ndarray,
    lam: np.ndarray,
    floor: float,
    x: np.ndarray,
    tmp: np.ndarray,
) -> None:
    """``out = v @ (s * (v.T @ x))``, Remark 7's ``s_k = [λ_k ≥ floor]`` (adaptive_law)."""
    np.dot(v.T, x, tmp)
    for i in range(tmp.shape[0]):
        tmp[i] = (1.0 if lam[i] >= floor else 0.0) * tmp[i]
    np.dot(v, tmp, out)


@njit(cache=True)
def _project_unexcited_into(
    out: np.ndarray, v: np.ndarray, mask: np.ndarray, x: np.ndarray, tmp: np.ndarray
) -> None:
    """``out = v @ (mask * (v.T @ x))`` (``LinearRegressionEquation.project_unexcited``)."""
    np.dot(v.T, x, tmp)
    for i in range(tmp.shape[0]):
        tmp[i] = mask[i] * tmp[i]
    np.dot(v, tmp, out)


@njit(cache=True)
def learn_columns(
    vec: np.ndarray,
    par: np.ndarray,
    lay: np.ndarray,
    ist: np.ndarray,
    r: np.ndarray,
    qfrc_actuator: np.ndarray,
    qvel: np.ndarray,
    warnings: np.ndarray,
) -> int:
    """:func:`learn` with ``Y(q, q̇, q̇, q̈) = [R(q, q̇, q̈)[:, c] | diag(q̇)]``."""
    n, p = lay[L_N], lay[L_P]
    yfull = vec[lay[O_YFULL] : lay[O_YFULL] + n * p].reshape((n, p))
    _columns_into(yfull, r, r, False, vec[lay[O_QD] :], lay)
    return learn(vec, par, lay, ist, yfull, qfrc_actuator, qvel, warnings)


@njit(cache=True)
def learn_paper(
    vec: np.ndarray,
    par: np.ndarray,
    lay: np.ndarray,
    ist: np.ndarray,
    r3: np.ndarray,
    qfrc_actuator: np.ndarray,
    qvel: np.ndarray,
    warnings: np.ndarray,
) -> int:
    """:func:`learn` with ``Y(q, q̇, q̇, q̈) = [R_0(q, q̇, q̈) | R(q, 0, 0) | diag(q̇)] @ stack``.

    ``r3 = R_0(q, q̇, q̈)``; ``R(q, 0, 0)`` is the one :func:`command_paper` stored.
    """
    n, p, ni = lay[L_N], lay[L_P], lay[L_NI]
    width, width_call = 2 * ni + n, 3 * ni + n
    rows = vec[lay[O_ROWSF] : lay[O_ROWSF] + n * width].reshape((n, width))
    rows_call = vec[lay[O_ROWS] : lay[O_ROWS] + n * width_call].reshape((n, width_call))
    qd = vec[lay[O_QD] :]
    for i in range(n):
        for j in range(ni):
            rows[i, j] = r3[i, j]
            rows[i, ni + j] = rows_call[i, ni + j]
        rows[i, 2 * ni + i] = qd[i]
    stack = vec[lay[O_STACKF] : lay[O_STACKF] + width * p].reshape((width, p))
    yfull = vec[lay[O_YFULL] : lay[O_YFULL] + n * p].reshape((n, p))
    np.dot(rows, stack, yfull)
    return learn(vec, par, lay, ist, yfull, qfrc_actuator, qvel, warnings)


@njit(cache=True)
def learn(
    vec: np.ndarray,
    par: np.ndarray,
    lay: np.ndarray,
    ist: np.ndarray,
    yfull: np.ndarray,
    qfrc_actuator: np.ndarray,
    qvel: np.ndarray,
    warnings: np.ndarray,
) -> int:
    """One period of learning (:meth:`CompositeLearningController.learn`) and the checks.

    First the plant check of the loop (MuJoCo's bad-qpos/qvel/qacc warnings, a non-finite
    q̈: :data:`PLANT_UNSTABLE`, nothing learnt). Then the θ̂ step (explicit
    ``θ̂ += dt(tracking + γk_θ(Z − Wθ̂) − μW⊥θ̂)`` or semi-implicit), the filters ``Φ_f``,
    ``τ_f`` of ``yfull = Y(q, q̇, q̇, q̈)``, the LRE step of the variant with its ``eigh``,
    and the divergence checks at t_{k+1}. Returns :data:`OK` or the failed check's code.
    """
    n, p = lay[L_N], lay[L_P]
    qdd = vec[lay[O_QDD] : lay[O_QDD] + n]
    b = L_BAD
    if warnings[lay[b]] or warnings[lay[b + 1]] or warnings[lay[b + 2]]:
        return PLANT_UNSTABLE
    if not math.isfinite(np.dot(qdd, qdd)):
        return PLANT_UNSTABLE
    dt = par[P_DT]
    th = vec[lay[O_TH] : lay[O_TH] + p]
    z = vec[lay[O_Z] : lay[O_Z] + p]
    w = vec[lay[O_W] : lay[O_W] + p * p].reshape((p, p))
    lam = vec[lay[O_LAM] : lay[O_LAM] + p]
    veig = vec[lay[O_V_EIG] : lay[O_V_EIG] + p * p].reshape((p, p))
    mask = vec[lay[O_MASK] : lay[O_MASK] + p]
    track = vec[lay[O_TRACK] : lay[O_TRACK] + p]
    t1 = vec[lay[O_TMPV] : lay[O_TMPV] + p]
    t2 = vec[lay[O_TMPV2] : lay[O_TMPV2] + p]
    t3 = vec[lay[O_TMPV3] : lay[O_TMPV3] + p]
    t4 = vec[lay[O_TMPV4] : lay[O_TMPV4] + p]
    t5 = vec[lay[O_TMPV5] : lay[O_TMPV5] + p]
    tmpm = vec[lay[O_TMPM] : lay[O_TMPM] + p * p].reshape((p, p))
    tmpm2 = vec[lay[O_TMPM2] : lay[O_TMPM2] + p * p].reshape((p, p))
    y = vec[lay[O_Y] : lay[O_Y] + n * p].reshape((n, p))
    ef = vec[lay[O_EF] : lay[O_EF] + n]
    applied = vec[lay[O_APPLIED] : lay[O_APPLIED] + n]
    phif = vec[lay[O_PHIF] : lay[O_PHIF] + p * n].reshape((p, n))
    tauf = vec[lay[O_TAUF] : lay[O_TAUF] + n]
    vi = lay[L_VIDX]
    for i in range(n):
        applied[i] = qfrc_actuator[lay[vi + i]]
    rank = ist[I_RANK]
    # -- composite adaptive law (CompositeAdaptiveLaw.step) --------------------------------
    np.dot(ef, y, track)
    gain = par[P_TRACK_GAIN]
    for i in range(p):
        track[i] *= gain
    cg, mu = par[P_COMPOSITE], par[P_MU]
    # Remark 7: s_k = 1 where λ_k ≥ noise_floor, else 0 (CompositeAdaptiveLaw.direction_weights)
    weighted, floor = lay[L_WEIGHTED] == 1, par[P_NOISE_FLOOR]
    if lay[L_SEMI] == 0:
        np.dot(w, th, t2)  # r = Z − W θ̂ [weighted: V s Vᵀ r], ·γk_θ, + tracking, − μ W⊥ θ̂
        for i in range(p):
            t2[i] = z[i] - t2[i]
        if weighted:
            _weigh(t2, veig, lam, floor, t2.copy(), t3)
        for i in range(p):
            t2[i] *= cg
            t2[i] += track[i]
        if rank < p:
            _project_unexcited_into(t1, veig, mask, th, t3)
            for i in range(p):
                t2[i] -= mu * t1[i]
        for i in range(p):
            th[i] += dt * t2[i]
    else:
        # rhs = θ̂ + dt (γk_θ Z + tracking − μ W⊥ θ̂)   [weighted: V s Vᵀ Z for Z]
        if weighted:
            _weigh(t2, veig, lam, floor, z, t3)
            for i in range(p):
                t2[i] *= cg
        else:
            for i in range(p):
                t2[i] = cg * z[i]
        for i in range(p):
            t2[i] += track[i]
        if rank < p:
            _project_unexcited_into(t1, veig, mask, th, t3)
            for i in range(p):
                t2[i] -= mu * t1[i]
        for i in range(p):
            t2[i] *= dt
            t2[i] += th[i]
        np.dot(veig.T, t2, t3)  # θ̂ = V diag(1/(1 + dt γ k_θ [s] λ)) Vᵀ rhs
        scale = par[P_SEMI_SCALE]
        for i in range(p):
            if weighted:
                shift = (scale * (1.0 if lam[i] >= floor else 0.0)) * lam[i]
            else:
                shift = scale * lam[i]
            t3[i] = t3[i] / (1.0 + shift)
        np.dot(veig, t3, th)
    # -- regression filters (LowPassFilter.update, x ← (x − u)·decay + u) ----------------
    dr, dtau = par[P_DECAY_REG], par[P_DECAY_TAU]
    for i in range(p):
        for j in range(n):
            u = yfull[j, i]
            x = phif[i, j] - u
            x *= dr
            phif[i, j] = x + u
    for j in range(n):
        x = tauf[j] - applied[j]
        x *= dtau
        tauf[j] = x + applied[j]
    flat = vec[lay[O_PHIF] : lay[O_PHIF] + p * n]
    growth = dt * np.dot(flat, flat)
    if growth > vec[lay[O_GROWTH]]:
        vec[lay[O_GROWTH]] = growth
    # -- LRE step (LinearRegressionEquation._advance) ------------------------------------
    dz = t1
    np.dot(phif, tauf, dz)
    for i in range(p):
        dz[i] = dt * dz[i]
    variant = lay[L_VARIANT]
    beta = vec[lay[O_BETA] : lay[O_BETA] + p]
    if variant == 1:
        keep = par[P_KEEP]
        for i in range(p):
            z[i] *= keep
            for j in range(p):
                w[i, j] *= keep
    elif variant == 2:
        smin = par[P_SMIN]
        if lam[p - 1] <= smin:
            beta[:] = 0.0
        else:
            gram_max = gram_max_eigenvalue(phif)
            dec, ratio = t4, t5
            for i in range(p):
                excess = np_maximum(lam[i] - smin, 0.0)
                bi = np_minimum(excess * par[P_INV_BAND], 1.0)
                bi *= gram_max
                beta[i] = bi
                dec[i] = np_minimum(dt * bi, excess)
                ratio[i] = dec[i] / np_maximum(lam[i], smin)
            for i in range(p):  # W −= (V diag(d)) Vᵀ
                for j in range(p):
                    tmpm2[i, j] = veig[i, j] * dec[j]
            np.dot(tmpm2, veig.T, tmpm)
            w -= tmpm
            np.dot(veig.T, z, t2)  # Z −= V (d/λ · Vᵀ Z)
            for i in range(p):
                t2[i] = ratio[i] * t2[i]
            np.dot(veig, t2, t3)
            z -= t3
    syrk(phif, tmpm, False)
    for i in range(p):
        for j in range(p):
            tmpm[i, j] *= dt
    w += tmpm
    for i in range(p):
        z[i] += dz[i]
    _symmetrise(w, tmpm)
    ist[I_STEPS] += 1
    finite = True
    for i in range(p):
        for j in range(p):
            if not math.isfinite(w[i, j]):
                finite = False
    if finite:
        lam_new, v_new = np.linalg.eigh(w)
        lam[:] = lam_new
        veig[:, :] = v_new
    else:  # LAPACK is not called on a non-finite W; the run stops below
        lam[:] = math.nan
        veig[:, :] = math.nan
    _update_rank(lam, mask, ist, par[P_RANK_THRESHOLD])
    if variant == 3:
        _attenuate(vec, par, lay, ist)
    # -- divergence checks (at t_{k+1}) ----------------------------------------------------
    if not np.dot(th, th) <= par[P_EST_BOUND2]:
        return THETA_BOUND
    if not math.isfinite(lam[p - 1]):
        return W_NOT_FINITE
    if not np.dot(qvel, qvel) <= par[P_VEL_BOUND2]:
        return VELOCITY_BOUND
    return OK
