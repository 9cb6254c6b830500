"""The composite learning adaptive controller for robot arms (paper Table IV, stable sign).

Every control period ``dt``, with measured ``q, q̇`` and reference ``q_r, q̇_r, q̈_r``::

    e = q − q_r,   ė = q̇ − q̇_r,   e_f = ė + k_f e
    v = q̇_r − k_f e,   v̇ = q̈_r − k_f ė
    τ = −k_q e_f + Y(q, q̇, v, v̇) θ̂                                  (certainty equivalence)

and, once the plant has moved under that torque and the acceleration ``q̈`` of the period
is measured, the regression and the parameter update::

    Φ_f = a/(s+a) Y(q, q̇, q̇, q̈)^T,   τ_f = a/(s+a) τ                 (paper eq. LPFs)
    memory step:  Z, W  ←  (Φ_f, τ_f)
    law step:     θ̂' = −γ Y(q,q̇,v,v̇)^T e_f + γ k_θ (Z − W θ̂) − μ W⊥ θ̂

**Sign.** Table IV of the paper prints ``+γ Φ e_f``. With ``q̇ = e_f + v`` the plant
``M q̈ + C q̇ + D q̇ + g = τ`` becomes ``M ė_f + C e_f = τ − Y θ``, and with the control law
``M ė_f + C e_f = −k_q e_f − Y θ̃`` (``θ̃ = θ − θ̂``). For
``V = ½ e_fᵀ M e_f + ½ γ⁻¹ θ̃ᵀ θ̃``, skew-symmetry of ``Ṁ − 2C`` gives
``V̇ = −k_q ‖e_f‖² − θ̃ᵀ (Yᵀ e_f + γ⁻¹ θ̂')``, so the cross term cancels only with
``θ̂' = −γ Yᵀ e_f``. The printed sign makes the loop diverge within a fraction of a
second; ``tracking_sign = "printed"`` reproduces it.

**Regression forms.** ``regression = "acceleration"`` is the paper's Φ_f above (fed the
measured q̈); ``"momentum"`` needs no q̈: ``Φ_f = c (Y_p − LPF(Y_p)) + LPF(N)`` with
``p = M q̇ = Y_p θ``, ``N θ = g + D q̇ − Cᵀq̇`` and ``c = (1 − e^{−a dt})/dt``
(:mod:`arm_clac.regressor.momentum`; :func:`filter_momentum`).

The controller's arithmetic is in the kernels below (state and parameters: one vector
each, :func:`controller_views`); :mod:`arm_clac.period` composes them with the regressor's,
the law's and the memory's into the three compiled calls of a period.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np

from arm_clac.config import check_choice, check_positive
from arm_clac.errors import ConfigError
from arm_clac.filters import lowpass
from arm_clac.jit import inlined, kernel
from arm_clac.linalg import matvec

if TYPE_CHECKING:
    from arm_clac.laws import Law
    from arm_clac.memory import Memory
    from arm_clac.reference import Reference
    from arm_clac.regressor import Regressor


@dataclass(frozen=True)
class ControllerConfig:
    """Feedback and regression-filter gains of the arm controller (paper Case A defaults).

    The law's gains (γ, k_θ, μ, discretisation) live in
    :class:`~arm_clac.laws.AdaptiveLawConfig`, the memory's in its own table.

    Attributes:
        k_q: Feedback gain on the filtered error e_f [N·m·s/rad]: one number, or one per
            joint (the diagonal of K_q in ``τ = −K_q e_f + Y θ̂``; the Lyapunov argument
            holds for any positive diagonal K_q).
        k_f: Error filter gain in e_f = ė + k_f e [1/s].
        a: Bandwidth a of the regression low-pass filters a/(s+a) [rad/s].
        tracking_sign: ``"stable"`` (−γ Yᵀ e_f, from the Lyapunov derivation) or
            ``"printed"`` (+γ Yᵀ e_f as printed in the paper's Table IV; diverges).
        regression: ``"acceleration"`` (the paper's ``Φ_f = LPF(Y(q, q̇, q̇, q̈))``, from
            the measured q̈) or ``"momentum"`` (q̈-free: ``ṗ − Cᵀq̇ + g + D q̇ = τ``
            filtered, :mod:`arm_clac.regressor.momentum`).
    """

    k_q: float | tuple[float, ...] = 10.0
    k_f: float = 3.0
    a: float = 5.0
    tracking_sign: Literal["stable", "printed"] = "stable"
    regression: Literal["acceleration", "momentum"] = "acceleration"

    def __post_init__(self) -> None:
        if isinstance(self.k_q, tuple | list):
            if not self.k_q:
                raise ConfigError("controller.k_q must not be empty")
            for i, value in enumerate(self.k_q):
                check_positive(f"controller.k_q[{i}]", value)
            object.__setattr__(self, "k_q", tuple(float(v) for v in self.k_q))
        else:
            check_positive("controller.k_q", self.k_q)
        for name in ("k_f", "a"):
            check_positive(f"controller.{name}", getattr(self, name))
        check_choice("controller.tracking_sign", self.tracking_sign, ("printed", "stable"))
        check_choice("controller.regression", self.regression, REGRESSIONS)


REGRESSIONS = ("acceleration", "momentum")
"""The regression forms (``controller.regression``)."""


VECTORS = ("q", "qd", "q_r", "qd_r", "qdd_r", "e", "ed", "ef", "v", "vd", "w1", "w2", "tau")
"""The (n,) entries of the controller's state, in order (then Y, Y_full, Φ_f, τ_f, …)."""


@inlined
def controller_views(state: np.ndarray, params: np.ndarray) -> tuple[np.ndarray, ...]:
    """Views of the controller's state (shared memory).

    In the order of :data:`VECTORS`, then ``Y`` (n, p), ``Y_fullᵀ`` (p, n; transposed, as it
    is filtered into Φ_f; the momentum form's ``Nᵀ``), ``Φ_f`` (p, n), ``τ_f`` (n), applied
    τ (n), q̈ (n), the largest step growth ``dt‖Φ_f‖²`` (1), then the momentum form's
    ``Y_pᵀ``, ``LPF(Y_p)ᵀ``, ``LPF(N)ᵀ`` (p, n each) and its started flag (1).

    ``params = [n, p, k_f, dt, tracking gain ∓γ, filter decay e^{−a dt}, k_q (n)]``.
    """
    n, p = int(params[0]), int(params[1])
    nv = len(VECTORS) * n
    vec = state[:nv]
    y = state[nv : nv + n * p].reshape((n, p))
    yfull_t = state[nv + n * p : nv + 2 * n * p].reshape((p, n))
    phif = state[nv + 2 * n * p : nv + 3 * n * p].reshape((p, n))
    rest = state[nv + 3 * n * p :]
    mom = rest[3 * n + 1 :]
    return (
        vec[0:n], vec[n : 2 * n], vec[2 * n : 3 * n], vec[3 * n : 4 * n], vec[4 * n : 5 * n],
        vec[5 * n : 6 * n], vec[6 * n : 7 * n], vec[7 * n : 8 * n], vec[8 * n : 9 * n],
        vec[9 * n : 10 * n], vec[10 * n : 11 * n], vec[11 * n : 12 * n], vec[12 * n : 13 * n],
        y, yfull_t, phif, rest[:n], rest[n : 2 * n], rest[2 * n : 3 * n], rest[3 * n : 3 * n + 1],
        mom[: n * p].reshape((p, n)), mom[n * p : 2 * n * p].reshape((p, n)),
        mom[2 * n * p : 3 * n * p].reshape((p, n)), mom[3 * n * p : 3 * n * p + 1],
        mom[3 * n * p + 1 : 4 * n * p + 1].reshape((p, n)),
    )  # fmt: skip


@kernel
def errors(
    state: np.ndarray,
    params: np.ndarray,
    reference: tuple[np.ndarray, np.ndarray, np.ndarray],
    row: int,
    qpos: np.ndarray,
    qvel: np.ndarray,
    qpos_index: np.ndarray,
    qvel_index: np.ndarray,
    read: bool,
) -> None:
    """Take q_r, q̇_r, q̈_r from ``reference[·][row]`` and (if ``read``) q, q̇ from the plant.

    Then ``e = q − q_r``, ``ė = q̇ − q̇_r``, ``e_f = ė + k_f e``, ``v = q̇_r − k_f e``,
    ``v̇ = q̈_r − k_f ė``, and the polarised velocities ``w1 = (q̇ + v)/2``, ``w2 = w1 − v``
    every regressor uses.
    """
    q, qd, q_r, qd_r, qdd_r, e, ed, ef, v, vd, w1, w2 = controller_views(state, params)[:12]
    k_f = params[2]
    for i in range(q.shape[0]):
        q_r[i], qd_r[i], qdd_r[i] = reference[0][row, i], reference[1][row, i], reference[2][row, i]
        if read:
            q[i], qd[i] = qpos[qpos_index[i]], qvel[qvel_index[i]]
        e[i] = q[i] - q_r[i]
        ed[i] = qd[i] - qd_r[i]
        ef[i] = e[i] * k_f + ed[i]
        v[i] = e[i] * -k_f + qd_r[i]
        vd[i] = ed[i] * -k_f + qdd_r[i]
        w1[i] = (qd[i] + v[i]) * 0.5
        w2[i] = w1[i] - v[i]


@inlined
def torque(
    tau: np.ndarray, y: np.ndarray, theta: np.ndarray, k_q: np.ndarray, ef: np.ndarray
) -> None:
    """``τ = Y θ̂ − k_q e_f`` [N·m]."""
    y_theta = matvec(y, theta)
    for i in range(tau.shape[0]):
        tau[i] = y_theta[i] - k_q[i] * ef[i]


@inlined
def tracking(gain: float, ef: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The law's Lyapunov term ``∓γ Yᵀ e_f`` (``gain`` carries the sign of ``tracking_sign``)."""
    return gain * matvec(y.T, ef)


@inlined
def filter_regression(
    phif: np.ndarray,
    tauf: np.ndarray,
    yfull_t: np.ndarray,
    applied: np.ndarray,
    growth: np.ndarray,
    decay: float,
    dt: float,
) -> np.ndarray:
    """``Φ_f ← a/(s+a) Y_fullᵀ``, ``τ_f ← a/(s+a) τ_applied``; returns ``dt Φ_f τ_f``.

    Also keeps in ``growth[0]`` the largest ``dt‖Φ_f‖_F²``, an upper bound on one step's
    eigenvalue growth ``dt λ_max(Φ_f Φ_fᵀ)``.
    """
    lowpass(phif, yfull_t, decay)
    lowpass(tauf, applied, decay)
    step_growth = 0.0
    for i in range(phif.shape[0]):
        for j in range(phif.shape[1]):
            step_growth += phif[i, j] * phif[i, j]
    step_growth *= dt
    if step_growth > growth[0]:
        growth[0] = step_growth
    return dt * matvec(phif, tauf)


@inlined
def filter_momentum(
    phif: np.ndarray,
    tauf: np.ndarray,
    yp_t: np.ndarray,
    n_t: np.ndarray,
    sp_t: np.ndarray,
    fn_t: np.ndarray,
    started: np.ndarray,
    n_prev: np.ndarray,
    applied: np.ndarray,
    growth: np.ndarray,
    decay: float,
    dt: float,
) -> np.ndarray:
    """The momentum form's ``Φ_f,k = c (Y_p,k − S_k) + F_N,k`` and ``dt Φ_f,k τ_f,k``.

    ``c = (1 − e^{−a dt})/dt`` [1/s] (:mod:`arm_clac.regressor.momentum`). First
    ``F_N ← LPF((N_{k−1} + N_k)/2)`` (trapezoid input of period k − 1; ``n_prev`` keeps
    ``N_{k−1}``); then, after Φ_f,k, ``S ← LPF(Y_p,k)`` and ``τ_f ← LPF(τ_applied,k)``
    (exact ZOH, :func:`lowpass`). The first call sets ``S_0 = Y_p,0`` (``started``) and
    leaves ``F_N,0 = 0``, so that ``Φ_f,0 = 0 = τ_f,0``: the filter of ṗ starts at rest like
    the filter of τ. Keeps ``growth[0]`` as :func:`filter_regression`.
    """
    for i in range(sp_t.shape[0]):
        for j in range(sp_t.shape[1]):
            if started[0] == 0.0:
                sp_t[i, j] = yp_t[i, j]
            else:
                half = (n_prev[i, j] + n_t[i, j]) * 0.5
                fn_t[i, j] = (fn_t[i, j] - half) * decay + half
            n_prev[i, j] = n_t[i, j]
    started[0] = 1.0
    c = (1.0 - decay) / dt
    step_growth = 0.0
    for i in range(phif.shape[0]):
        for j in range(phif.shape[1]):
            phif[i, j] = (yp_t[i, j] - sp_t[i, j]) * c + fn_t[i, j]
            step_growth += phif[i, j] * phif[i, j]
    step_growth *= dt
    if step_growth > growth[0]:
        growth[0] = step_growth
    dz = dt * matvec(phif, tauf)
    lowpass(sp_t, yp_t, decay)
    lowpass(tauf, applied, decay)
    return dz


class CompositeLearningController:
    """Certainty-equivalence torque plus composite parameter learning for one arm.

    Holds the components of one run — the regressor, the reference, the memory (the LRE
    ``Z = W θ``) and the law (θ̂) — and the controller's own state and parameter vectors.
    The simulation loop drives it through :class:`arm_clac.period.Period`.

    Args:
        regressor: The Slotine–Li regressor (``Y θ = H``).
        reference: Joint reference q_r(t).
        memory: The memory, stepped once per period.
        law: The law holding θ̂.
        config: Feedback and filter gains.
        dt: Control period [s].
    """

    def __init__(
        self,
        regressor: Regressor,
        reference: Reference,
        memory: Memory,
        law: Law,
        config: ControllerConfig,
        dt: float,
    ) -> None:
        n, p = reference.n, memory.n_params
        self.regressor = regressor
        self.reference = reference
        self.memory = memory
        self.law = law
        self.config = config
        self.dt = float(dt)
        sign = -1.0 if config.tracking_sign == "stable" else 1.0
        k_q = np.broadcast_to(np.asarray(config.k_q, dtype=float), (n,))
        decay = float(np.exp(-config.a * self.dt))
        self.params = np.array([n, p, config.k_f, self.dt, sign * law.gamma, decay, *k_q])
        self.state = np.zeros(len(VECTORS) * n + 7 * n * p + 3 * n + 2)  # controller_views
        views = controller_views(self.state, self.params)
        self.q, self.qd, self.q_r, self.qd_r, self.qdd_r = views[:5]
        self.e, self.ed, self.ef, self.v, self.vd, self.w1, self.w2 = views[5:12]
        self.tau, self.Y, self.phi_f, self.tau_f = views[12], views[13], views[15], views[16]
        self.Y_full = views[14].T  # (n, p) view of the transposed storage
        self.tau_applied, self.qdd, self._growth = views[17], views[18], views[19]
        self.regression = config.regression

    @property
    def max_step_growth(self) -> float:
        """The largest ``dt‖Φ_f‖_F²`` so far (bounds one step's eigenvalue growth)."""
        return float(self._growth[0])
