"""One control period of an arm, composed from its components' kernels.

The simulation loop makes three calls per period, after reading the plant:

1. :func:`arm_clac.controller.errors` — e, ė, e_f, v, v̇ (and the polarised velocities);
2. the regressor's Pinocchio calls (Python), then :func:`command` — the regressor's
   ``assemble`` (slot), ``τ = −k_q e_f + Y θ̂`` and the record of the sample;
3. after ``mj_step`` and the regression's Pinocchio call, :func:`learn` — the plant check,
   the regressor's ``assemble_full`` (slot), the law's step (slot) with ``∓γ Yᵀ e_f``, the
   regression filters, the memory's step (slot) and the divergence checks.

:class:`Period` binds the slots of one controller with :func:`arm_clac.jit.compose`: the
compiled path when every component has a kernel that covers it, else the same templates as
Python calling the components' methods (:attr:`Period.reason` says why; the loop warns).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from arm_clac.controller import (
    CompositeLearningController,
    controller_views,
    filter_momentum,
    filter_regression,
    torque,
    tracking,
)
from arm_clac.jit import compose, inlined, is_compiled, python_overrides
from arm_clac.linalg import dot, matvec
from arm_clac.memory import lre_views, project_unexcited

# learn() status codes
OK, THETA_BOUND, W_NOT_FINITE, VELOCITY_BOUND, PLANT_UNSTABLE = 0, 1, 2, 3, 4


@inlined
def record_sample(
    row: np.ndarray,
    q: np.ndarray,
    q_r: np.ndarray,
    e: np.ndarray,
    ef: np.ndarray,
    tau: np.ndarray,
    y: np.ndarray,
    k_q: np.ndarray,
    theta: np.ndarray,
    theta_true: np.ndarray,
    lam: np.ndarray,
    v: np.ndarray,
    mask: np.ndarray,
    rank: float,
    noisy: bool,
) -> None:
    """Write sample k of the arm signals into its trace row (see ``arm_signal_specs``).

    Columns, in order: q, q_r, e, τ, Ĥ = τ + k_q e_f, H = Y θ, θ̂, λ(W), rank,
    ``(‖θ̃_e‖, ‖θ̃_u‖)`` (θ̃ = θ − θ̂ split on R[W] and N[W]). With sensor noise the
    plant's q is already in its columns (the controller's q is the measured one) and e is
    computed from it.
    """
    n, p = q.shape[0], theta.shape[0]
    h = matvec(y, theta_true)
    for i in range(n):
        if not noisy:
            row[i] = q[i]
            row[2 * n + i] = e[i]
        else:
            row[2 * n + i] = row[i] - q_r[i]
        row[n + i] = q_r[i]
        row[3 * n + i] = tau[i]
        row[4 * n + i] = ef[i] * k_q[i] + tau[i]
        row[5 * n + i] = h[i]
    total = 0.0
    for i in range(p):
        row[6 * n + i] = theta[i]
        row[6 * n + p + i] = lam[i]
        total += (theta_true[i] - theta[i]) ** 2
    row[6 * n + 2 * p] = rank
    if rank == p:
        row[6 * n + 2 * p + 1], row[6 * n + 2 * p + 2] = math.sqrt(total), 0.0
    else:
        unexcited = project_unexcited(v, mask, theta_true - theta)
        u2 = dot(unexcited, unexcited)
        row[6 * n + 2 * p + 1] = math.sqrt(max(total - u2, 0.0))
        row[6 * n + 2 * p + 2] = math.sqrt(u2)


@inlined
def record_pose(
    points: np.ndarray, xanchor: np.ndarray, anchors: np.ndarray, tool: np.ndarray, tool_row: int
) -> None:
    """The drawn points of sample k: the controlled joints' anchors, then the tool point."""
    for j in range(anchors.shape[0]):
        for c in range(3):
            points[j, c] = xanchor[anchors[j], c]
    for c in range(3):
        points[anchors.shape[0], c] = tool[tool_row, c]


@inlined
def divergence_status(
    theta: np.ndarray, lam: np.ndarray, qvel: np.ndarray, bounds: np.ndarray
) -> int:
    """The first failed check at t_{k+1}: ‖θ̂‖, a non-finite W, ‖q̇‖ (``bounds``: squares)."""
    if not dot(theta, theta) <= bounds[1]:  # a NaN fails every `<=`
        return THETA_BOUND
    if not math.isfinite(lam[-1]):
        return W_NOT_FINITE
    if not dot(qvel, qvel) <= bounds[2]:
        return VELOCITY_BOUND
    return OK


@inlined
def plant_ok(
    qdd: np.ndarray,
    applied: np.ndarray,
    qacc: np.ndarray,
    qfrc: np.ndarray,
    qvel_index: np.ndarray,
    read: bool,
    plant_warnings: np.ndarray,
    bad_warnings: np.ndarray,
) -> bool:
    """The plant check at t_{k+1}: no MuJoCo instability warning and a finite q̈.

    With ``read``, q̈ and the applied torque are first read from the plant (``qacc``,
    ``qfrc``; else the loop wrote them, e.g. a noisy q̈).
    """
    if read:
        for i in range(qdd.shape[0]):
            qdd[i], applied[i] = qacc[qvel_index[i]], qfrc[qvel_index[i]]
    for code in bad_warnings:
        if plant_warnings[code] != 0:
            return False
    return math.isfinite(dot(qdd, qdd))


# -- the slots of the templates (bound by arm_clac.jit.compose) ---------------------------


def assemble(consts: Any, terms: Any, qd: np.ndarray, out: np.ndarray) -> None:
    """Slot: the regressor's ``assemble`` — ``out = Y(q, q̇, v, v̇)`` from its terms."""
    raise NotImplementedError("a slot: bound by arm_clac.jit.compose")


def assemble_full(consts: Any, terms: Any, qd: np.ndarray, out: np.ndarray) -> None:
    """Slot: the regressor's ``assemble_full`` — ``out = Y(q, q̇, q̇, q̈)`` from its terms."""
    raise NotImplementedError("a slot: bound by arm_clac.jit.compose")


def assemble_momentum(
    consts: Any, terms: Any, q: np.ndarray, qd: np.ndarray, y_p: np.ndarray, out_n: np.ndarray
) -> None:
    """Slot: the regressor's ``assemble_momentum`` — ``Y_p(q, q̇)`` and ``N(q, q̇)``."""
    raise NotImplementedError("a slot: bound by arm_clac.jit.compose")


def law_step(
    theta: np.ndarray,
    params: np.ndarray,
    lre: np.ndarray,
    lre_params: np.ndarray,
    tracking: np.ndarray,
) -> None:
    """Slot: the law's step kernel (:mod:`arm_clac.laws.base`)."""
    raise NotImplementedError("a slot: bound by arm_clac.jit.compose")


def memory_step(lre: np.ndarray, lre_params: np.ndarray, phi: np.ndarray, dz: np.ndarray) -> None:
    """Slot: the memory's step kernel (:mod:`arm_clac.memory.base`)."""
    raise NotImplementedError("a slot: bound by arm_clac.jit.compose")


# -- the templates ----------------------------------------------------------------------------


def command(
    ctrl: np.ndarray,
    ctrl_params: np.ndarray,
    consts: Any,
    terms: Any,
    theta: np.ndarray,
    theta_true: np.ndarray,
    lre: np.ndarray,
    lre_params: np.ndarray,
    block: np.ndarray,
    k: int,
    noisy: bool,
    bounds: np.ndarray,
    points: np.ndarray,
    xanchor: np.ndarray,
    anchors: np.ndarray,
    tool: np.ndarray,
    tool_row: int,
) -> bool:
    """``Y(q, q̇, v, v̇)`` (slot ``assemble``), ``τ``, and the record of the sample and pose.

    Sample k goes into row k of the trace ``block`` and of the drawn ``points``. Returns
    False when ``‖τ‖² ≤ bounds[0]`` fails (too large or not finite).
    """
    c = controller_views(ctrl, ctrl_params)
    q, qd, q_r, e, ef, tau, y = c[0], c[1], c[2], c[5], c[7], c[12], c[13]
    k_q = ctrl_params[6 : 6 + q.shape[0]]
    assemble(consts, terms, qd, y)
    torque(tau, y, theta, k_q, ef)
    lam, v, mask, counters = lre_views(lre, lre_params)[2:]
    record_sample(
        block[k], q, q_r, e, ef, tau, y, k_q, theta, theta_true, lam, v, mask, counters[0], noisy
    )
    record_pose(points[k], xanchor, anchors, tool, tool_row)
    return bool(dot(tau, tau) <= bounds[0])


def learn(
    ctrl: np.ndarray,
    ctrl_params: np.ndarray,
    consts: Any,
    terms: Any,
    theta: np.ndarray,
    law_params: np.ndarray,
    lre: np.ndarray,
    lre_params: np.ndarray,
    qvel: np.ndarray,
    qacc: np.ndarray,
    qfrc: np.ndarray,
    qvel_index: np.ndarray,
    read: bool,
    plant_warnings: np.ndarray,
    bad_warnings: np.ndarray,
    bounds: np.ndarray,
) -> int:
    """One period of learning with the sample of t_k, then the checks at t_{k+1}.

    With ``read``, q̈ and the applied torque are read from the plant (``qacc``, ``qfrc``;
    else the loop wrote them, e.g. a noisy q̈). A MuJoCo instability warning or a non-finite
    q̈ stops first (nothing learnt). Then
    ``Y(q, q̇, q̇, q̈)`` (slot ``assemble_full``), the law's step with the memory of t_k
    (slot ``law_step``), the regression filters and the memory's step with ``(Φ_f, τ_f)``
    (slot ``memory_step``). Returns :data:`OK` or the failed check's code.
    """
    c = controller_views(ctrl, ctrl_params)
    qd, ef, y, yfull_t, phif, tauf, applied, qdd, growth = (
        c[1], c[7], c[13], c[14], c[15], c[16], c[17], c[18], c[19]
    )  # fmt: skip
    if not plant_ok(qdd, applied, qacc, qfrc, qvel_index, read, plant_warnings, bad_warnings):
        return PLANT_UNSTABLE
    assemble_full(consts, terms, qd, yfull_t.T)
    track = tracking(ctrl_params[4], ef, y)
    law_step(theta, law_params, lre, lre_params, track)
    dz = filter_regression(phif, tauf, yfull_t, applied, growth, ctrl_params[5], ctrl_params[3])
    memory_step(lre, lre_params, phif, dz)
    return divergence_status(theta, lre_views(lre, lre_params)[2], qvel, bounds)


def learn_momentum(
    ctrl: np.ndarray,
    ctrl_params: np.ndarray,
    consts: Any,
    terms: Any,
    theta: np.ndarray,
    law_params: np.ndarray,
    lre: np.ndarray,
    lre_params: np.ndarray,
    qvel: np.ndarray,
    qacc: np.ndarray,
    qfrc: np.ndarray,
    qvel_index: np.ndarray,
    read: bool,
    plant_warnings: np.ndarray,
    bad_warnings: np.ndarray,
    bounds: np.ndarray,
) -> int:
    """:func:`learn` in the momentum form: the same checks, law and memory; no q̈ used.

    ``Y_p``, ``N`` at the sample of t_k (slot ``assemble_momentum``), the law's step, then
    :func:`~arm_clac.controller.filter_momentum` gives ``(Φ_f,k, dt Φ_f,k τ_f,k)`` for the
    memory's step. q̈ is still read from the plant, only for the plant check.
    """
    c = controller_views(ctrl, ctrl_params)
    q, qd, ef, y, yn_t, phif, tauf, applied, qdd, growth = (
        c[0], c[1], c[7], c[13], c[14], c[15], c[16], c[17], c[18], c[19]
    )  # fmt: skip
    yp_t, sp_t, fn_t, started, n_prev = c[20], c[21], c[22], c[23], c[24]
    if not plant_ok(qdd, applied, qacc, qfrc, qvel_index, read, plant_warnings, bad_warnings):
        return PLANT_UNSTABLE
    assemble_momentum(consts, terms, q, qd, yp_t.T, yn_t.T)
    track = tracking(ctrl_params[4], ef, y)
    law_step(theta, law_params, lre, lre_params, track)
    dz = filter_momentum(
        phif, tauf, yp_t, yn_t, sp_t, fn_t, started, n_prev, applied, growth, ctrl_params[5],
        ctrl_params[3],
    )  # fmt: skip
    memory_step(lre, lre_params, phif, dz)
    return divergence_status(theta, lre_views(lre, lre_params)[2], qvel, bounds)


class Period:
    """The composed :func:`command` and :func:`learn` of one controller.

    Attributes:
        command: :func:`command` with the regressor's ``assemble``.
        learn: :func:`learn` with the regressor's ``assemble_full``, the law's and the
            memory's step.
        loop: ``"compiled"`` or ``"python"`` (a component without a covering kernel).
        reason: Why the Python path runs (None on the compiled path).
    """

    def __init__(self, controller: CompositeLearningController) -> None:
        reg, law, mem = controller.regressor, controller.law, controller.memory
        slots: dict[str, Callable[..., Any]] = {
            "assemble": type(reg).assemble,
            "assemble_full": type(reg).assemble_full,
            "assemble_momentum": type(reg).assemble_momentum,
            "law_step": type(law).step_kernel or _missing,
            "memory_step": type(mem).step_kernel or _missing,
        }
        why = python_overrides(reg, ("__call__", "full", "momentum"), "assemble")
        if why:  # the regressor's own Python Y, from the controller's state
            c = controller
            slots["assemble"] = lambda _c, _t, _qd, out: np.copyto(out, reg(c.q, c.qd, c.v, c.vd))
            slots["assemble_full"] = lambda _c, _t, _qd, out: np.copyto(
                out, reg.full(c.q, c.qd, c.qdd)
            )

            def momentum_slot(_c: Any, _t: Any, q: Any, qd: Any, y_p: Any, out_n: Any) -> None:
                y_p[...], out_n[...] = reg.momentum(q, qd)

            slots["assemble_momentum"] = momentum_slot
        law_why = python_overrides(law, ("step",), "step_kernel")
        if law_why:
            slots["law_step"] = lambda th, par, lre, lre_par, track: law.step(track, mem)
        mem_why = python_overrides(mem, ("step", "step_increment"), "step_kernel")
        if mem_why:
            slots["memory_step"] = lambda lre, par, phi, dz: mem.step_increment(phi, dz)
        overridden = why + law_why + mem_why
        self.reason = (
            f"{', '.join(overridden)} in Python: the period runs as Python" if overridden else None
        )
        if not is_compiled(torque):
            self.reason = "compilation is off (NUMBA_DISABLE_JIT=1): the period runs as Python"
        self.loop = "compiled" if self.reason is None else "python"
        self.command = compose(command, assemble=slots["assemble"])
        self.regression = controller.regression
        if self.regression == "momentum":
            self.learn = compose(
                learn_momentum,
                assemble_momentum=slots["assemble_momentum"],
                law_step=slots["law_step"],
                memory_step=slots["memory_step"],
            )
        else:
            self.learn = compose(
                learn,
                assemble_full=slots["assemble_full"],
                law_step=slots["law_step"],
                memory_step=slots["memory_step"],
            )


def _missing(*args: Any) -> None:  # pragma: no cover - replaced by the Python adapters
    raise NotImplementedError("component without a kernel")
