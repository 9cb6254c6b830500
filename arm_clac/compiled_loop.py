"""The closed loop with the controller's arithmetic in compiled kernels (same results).

:func:`arm_clac.simulation.run_closed_loop` runs this loop when
``SimulationConfig.loop = "compiled"`` (the default) and the run is one it covers:
every registered variant (``none``, ``uniform``, ``spectral``, ``periodic``), either
discretisation of the law, with or without Remark 7's weights (``noise_floor``). Anything
else — a variant class of one's own, ``loop = "reference"``, or a build
whose BLAS rounds unlike NumPy's (:func:`unsupported_reason`) — runs the reference loop,
whose arithmetic this one reproduces bit for bit (:mod:`arm_clac.kernels`;
``tests/test_compiled_loop.py`` and ``tests/test_golden.py`` check it).

What stays in Python per period: the reference q_r(t), the Pinocchio regressor calls,
``mj_step`` and the scenario hooks, i.e. the same calls in the same order as the reference
loop. The controller, law, filters, estimator and recording state live in one vector
(:class:`Layout`); the Python objects (θ̂, Z, W, eigendecomposition, filters) are given
the final state when the run ends, as if the reference loop had run.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

import mujoco
import numpy as np
import pinocchio as pin

from arm_clac import kernel_numerics
from arm_clac import kernels as K
from arm_clac.estimators.none import NoForgetting
from arm_clac.estimators.periodic import PeriodicAttenuation
from arm_clac.estimators.spectral import SpectralForgetting
from arm_clac.estimators.uniform import UniformForgetting

if TYPE_CHECKING:
    from arm_clac.controller import CompositeLearningController
    from arm_clac.estimators.base import LinearRegressionEquation
    from arm_clac.regressor import ColumnTerms, PaperTerms
    from arm_clac.scenarios import ScenarioHooks
    from arm_clac.simulation import ClosedLoopResult, DivergenceConfig, SimulationConfig
    from arm_clac.trace import SignalSpec, TraceBuffer

REFERENCE_CHUNK = 1000
"""Periods of the reference evaluated at once when it has ``evaluate_many``."""

_VARIANTS = {
    NoForgetting: "none",
    UniformForgetting: "uniform",
    SpectralForgetting: "spectral",
    PeriodicAttenuation: "periodic",
}


@functools.cache
def _hypot_matches_python() -> bool:
    """The kernels' hypot is this Python's ``math.hypot`` (checked once per process)."""
    return kernel_numerics.hypot_matches_python()


@functools.cache
def _linear_algebra_matches_numpy() -> bool:
    """The kernels' BLAS/LAPACK round like NumPy's (checked once per process)."""
    return kernel_numerics.linear_algebra_matches_numpy()


def unsupported_reason(controller: CompositeLearningController) -> str | None:
    """Why the compiled loop cannot run this controller (None: it can)."""
    if type(controller.estimator) not in _VARIANTS:
        return f"variant {controller.estimator.name!r} has no compiled kernel"
    if not _hypot_matches_python():
        return "the compiled hypot differs from this Python's math.hypot"
    if not _linear_algebra_matches_numpy():
        return "SciPy's BLAS/LAPACK (used by the kernels) rounds differently from NumPy's"
    return None


class Layout:
    """Offsets of the controller state in one float64 vector, and views of it.

    ``lay`` (int64) holds the sizes, flags, offsets into ``vec``, record columns and
    index lists the kernels read (:mod:`arm_clac.kernels` names its entries).
    """

    def __init__(self, n: int, p: int, extra_ints: int, n_inertial: int = 0) -> None:
        self.n, self.p = n, p
        ni = n_inertial
        self.lay = np.zeros(K.LAY_FIXED + extra_ints, dtype=np.int64)
        sizes = {
            **{o: n for o in range(K.O_Q, K.O_TAUF + 1)},
            **{o: p for o in range(K.O_TH, K.O_TMPV5 + 1)},
            K.O_W: p * p,
            K.O_V_EIG: p * p,
            K.O_TMPM: p * p,
            K.O_TMPM2: p * p,
            K.O_Y: n * p,
            K.O_PHIF: p * n,
            K.O_GROWTH: 1,
            K.O_W1: n,
            K.O_W2: n,
            K.O_ROWS: n * (3 * ni + n) if ni else 0,
            K.O_ROWSF: n * (2 * ni + n) if ni else 0,
            K.O_STACK: (3 * ni + n) * p if ni else 0,
            K.O_STACKF: (2 * ni + n) * p if ni else 0,
            K.O_YFULL: n * p,
        }
        offset = 0
        for slot, size in sizes.items():
            self.lay[slot] = offset
            offset += size
        self.vec = np.zeros(offset)
        self.lay[K.L_N], self.lay[K.L_P], self.lay[K.L_NI] = n, p, ni

    def view(self, slot: int, shape: int | tuple[int, ...]) -> np.ndarray:
        """The part of ``vec`` at ``slot``, as an array of ``shape`` (shares memory)."""
        size = int(np.prod(shape))
        start = int(self.lay[slot])
        return self.vec[start : start + size].reshape(shape)


def run_compiled(
    model: mujoco.MjModel,
    qpos_index: np.ndarray,
    qvel_index: np.ndarray,
    joint_ids: np.ndarray,
    controller: CompositeLearningController,
    theta_true: np.ndarray,
    q0: np.ndarray,
    qd0: np.ndarray,
    sim: SimulationConfig,
    bounds: DivergenceConfig,
    specs: list[SignalSpec],
    progress: Callable[[float], None] | None = None,
    events: dict[str, float] | None = None,
    scenario: ScenarioHooks | None = None,
) -> ClosedLoopResult:
    """:func:`arm_clac.simulation.run_closed_loop` with compiled kernels (same arguments)."""
    from arm_clac.simulation import (
        ClosedLoopResult,
        Divergence,
        allocate_records,
        start_plant,
        switched_plant,
    )

    m, d = start_plant(model, qpos_index, qvel_index, q0, qd0, sim)
    forward_first = sim.substeps > 1 or sim.integrator == "RK4"
    n_steps = sim.n_steps
    buf, points = allocate_records(sim, specs, len(joint_ids))
    anchors, site, tool_body = joint_ids, m.nsite - 1, m.nbody - 1
    n, p = len(q0), len(theta_true)
    paper = controller.regressor.paper_terms()
    columns = controller.regressor.column_terms() if paper is None else None
    switch = scenario.plant_switch if scenario is not None else None
    noise = scenario.sensor_noise if scenario is not None else None
    disturbance = scenario.disturbance if scenario is not None else None
    lay_obj = _layout(
        controller, paper, columns, theta_true, buf, qpos_index, qvel_index, anchors, noise
    )
    vec, lay, view = lay_obj.vec, lay_obj.lay, lay_obj.view
    q, qd, qdd = view(K.O_Q, n), view(K.O_QD, n), view(K.O_QDD, n)
    q_r, qd_r, qdd_r = view(K.O_QR, n), view(K.O_QDR, n), view(K.O_QDDR, n)
    v, vd, tau = view(K.O_V, n), view(K.O_VD, n), view(K.O_TAU, n)
    w1, w2, tht = view(K.O_W1, n), view(K.O_W2, n), view(K.O_THT, p)
    ist = _integer_state(controller.estimator)
    par = _parameters(controller, sim, bounds)
    tau_bound2 = bounds.torque_bound**2
    switch_step = switch.step if switch is not None else -1
    rec_q = buf["q"]
    rec_theta = buf["theta_true"] if switch is not None else None
    rec_qm = buf["q_measured"] if noise is not None else rec_q
    rec_dist = buf["disturbance"] if disturbance is not None else None
    theta_now = np.array(theta_true, dtype=float)
    warnings = d.warning.number
    messages = {
        K.THETA_BOUND: f"‖θ̂‖ beyond {bounds.estimate_bound:g} or not finite",
        K.W_NOT_FINITE: "excitation matrix not finite",
        K.VELOCITY_BOUND: f"‖q̇‖ beyond {bounds.velocity_bound:g}",
        K.PLANT_UNSTABLE: "MuJoCo instability warning (bad qacc/qpos/qvel)",
    }
    divergence: Divergence | None = None
    report_every = max(1, n_steps // 100)
    xanchor = d.xanchor
    tool, tool_index = (d.site_xpos, site) if site >= 0 else (d.xpos, tool_body)
    qpos, qvel, qacc, qfrc_actuator, ctrl = d.qpos, d.qvel, d.qacc, d.qfrc_actuator, d.ctrl
    block = buf.block
    reference = controller.reference.evaluate
    # A reference that evaluates many times at once is evaluated REFERENCE_CHUNK periods
    # ahead (same values; constant memory).
    many = getattr(controller.reference, "evaluate_many", None)
    chunk_start, chunk = 0, (np.zeros((0, n)),) * 3
    errors, step = K.errors, mujoco.mj_step
    pin_regressor = pin.computeJointTorqueRegressor
    zeros = np.zeros(n)
    read = noise is None  # else q, q̇ are read (and made noisy) here, before errors()

    # One command and one learning step per period, chosen once for the regressor's kind:
    # `paper` and `standard`/`base` are assembled from Pinocchio's terms in the kernels,
    # anything else (continuous joints) is the Regressor's own. The plant's arrays
    # (xanchor, tool, qvel, warnings) are read from this scope: a plant switch replaces them.
    Command = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int], bool]
    Learn = Callable[[np.ndarray, np.ndarray, np.ndarray], int]
    command: Command
    learn: Learn
    if paper is not None:
        m0, d0, m1, d1 = paper.model0, paper.data0, paper.model, paper.data

        def command(v_: np.ndarray, i_: np.ndarray, b_: np.ndarray, p_: np.ndarray, k: int) -> bool:
            r1 = pin_regressor(m0, d0, q, w1, vd)
            r0 = pin_regressor(m1, d1, q, zeros, zeros)
            r2 = pin_regressor(m0, d0, q, w2, zeros)
            pose = (xanchor, tool, tool_index, tau_bound2)
            return K.command_paper(v_, lay, i_, r1, r0, r2, k, b_, p_, *pose)

        def learn(v_: np.ndarray, i_: np.ndarray, applied: np.ndarray) -> int:
            r = pin_regressor(m0, d0, q, qd, qdd)
            return K.learn_paper(v_, par, lay, i_, r, applied, qvel, warnings)

    elif columns is not None:
        m2, d2, m1, d1 = columns.model_2g, columns.data_2g, columns.model, columns.data

        def command(v_: np.ndarray, i_: np.ndarray, b_: np.ndarray, p_: np.ndarray, k: int) -> bool:
            r1, r2 = pin_regressor(m2, d2, q, w1, vd), pin_regressor(m1, d1, q, w2, zeros)
            pose = (xanchor, tool, tool_index, tau_bound2)
            return K.command_columns(v_, lay, i_, r1, r2, k, b_, p_, *pose)

        def learn(v_: np.ndarray, i_: np.ndarray, applied: np.ndarray) -> int:
            r = pin_regressor(m1, d1, q, qd, qdd)
            return K.learn_columns(v_, par, lay, i_, r, applied, qvel, warnings)

    else:

        def command(v_: np.ndarray, i_: np.ndarray, b_: np.ndarray, p_: np.ndarray, k: int) -> bool:
            y = controller.regressor(q, qd, v, vd)
            return K.command(v_, lay, i_, y, k, b_, p_, xanchor, tool, tool_index, tau_bound2)

        def learn(v_: np.ndarray, i_: np.ndarray, applied: np.ndarray) -> int:
            yfull = controller.regressor.full(q, qd, qdd)
            return K.learn(v_, par, lay, i_, yfull, applied, qvel, warnings)

    # Load the kernels (from Numba's cache, or compile them) before the clock starts: one
    # step on copies of the state, so the run itself is untouched.
    dry_vec, dry_ist = vec.copy(), ist.copy()
    errors(dry_vec, par, lay, qpos, qvel, True)
    command(dry_vec, dry_ist, block[:1].copy(), points[:1].copy(), 0)
    learn(dry_vec, dry_ist, qfrc_actuator)
    t_next = 0.0
    start = time.perf_counter()
    k = 0
    for k in range(n_steps + 1):
        if k == switch_step and switch is not None:
            m, d, site, tool_body = switched_plant(m, d, switch, sim, site, tool_body)
            warnings, xanchor = d.warning.number, d.xanchor
            tool, tool_index = (d.site_xpos, site) if site >= 0 else (d.xpos, tool_body)
            qpos, qvel, qacc, qfrc_actuator, ctrl = (
                d.qpos,
                d.qvel,
                d.qacc,
                d.qfrc_actuator,
                d.ctrl,
            )
            theta_now = np.array(switch.theta_true, dtype=float)
            tht[:] = theta_now
        t = t_next
        if noise is not None:
            q[:] = qpos[qpos_index]
            qd[:] = qvel[qvel_index]
            rec_q[k] = q
            noise.measure(k, q, qd)
            rec_qm[k] = q
        if many is None:
            reference(t, q_r, qd_r, qdd_r)
        else:
            j = k - chunk_start
            if j >= len(chunk[0]):
                chunk_start, j = k, 0
                last = min(k + REFERENCE_CHUNK, n_steps + 1)
                chunk = many([round(i * sim.dt, 12) for i in range(k, last)])
            q_r[:], qd_r[:], qdd_r[:] = chunk[0][j], chunk[1][j], chunk[2][j]
        errors(vec, par, lay, qpos, qvel, read)
        if rec_theta is not None:
            rec_theta[k] = theta_now
        if rec_dist is not None and disturbance is not None:
            rec_dist[k] = disturbance.at(k)
        tau_ok = command(vec, ist, block, points, k)
        if k == n_steps:
            break
        if not tau_ok:
            divergence = Divergence(t, f"‖τ‖ beyond {bounds.torque_bound:g} or not finite")
            break
        ctrl[:] = tau
        if rec_dist is not None:
            d.qfrc_applied[qvel_index] = rec_dist[k]
        if forward_first:
            mujoco.mj_forward(m, d)
            qdd[:] = qacc[qvel_index]
            applied = d.qfrc_actuator.copy()  # read before the substeps move on
            for _ in range(sim.substeps):
                step(m, d)
        else:
            step(m, d)
            qdd[:] = qacc[qvel_index]
            applied = qfrc_actuator
        if noise is not None:
            noise.measure_acceleration(k, qdd)
        t_next = round((k + 1) * sim.dt, 12)
        status = learn(vec, ist, applied)
        if status:
            divergence = Divergence(t_next, messages[status])
            break
        if progress is not None and k % report_every == 0:
            progress(k / n_steps)
    wall = time.perf_counter() - start
    if progress is not None:
        progress(1.0)
    _write_back(controller, lay_obj, ist)
    n_samples = k + 1
    reached = (n_samples - 1) * sim.dt
    trace = buf.finish(n_samples, {k: v for k, v in (events or {}).items() if v <= reached})
    return ClosedLoopResult(trace, points[:n_samples].copy(), divergence, wall, "compiled")


def _layout(
    controller: CompositeLearningController,
    paper: PaperTerms | None,
    columns: ColumnTerms | None,
    theta_true: np.ndarray,
    buf: TraceBuffer,
    qpos_index: np.ndarray,
    qvel_index: np.ndarray,
    anchors: np.ndarray,
    noise: object | None,
) -> Layout:
    """The kernels' layout (flags, offsets, record columns, index lists) and initial state.

    The state is the Python objects' current one: θ̂, Z, W and its eigendecomposition,
    the filters, the regressor's maps.
    """
    lre, law, cfg = controller.estimator, controller.law, controller.config
    n, p = len(qpos_index), len(theta_true)
    ni = paper.n_inertial if paper is not None else 0
    n_cols = len(columns.columns) if columns is not None else 0
    out = Layout(n, p, 2 * n + len(anchors) + n_cols, ni)
    lay, view = out.lay, out.view
    lay[K.L_VARIANT] = K.VARIANT_CODES[_VARIANTS[type(lre)]]
    lay[K.L_SEMI] = int(law.config.discretisation == "semi-implicit")
    lay[K.L_WEIGHTED] = int(law.noise_floor > 0)
    lay[K.L_NOISE] = int(noise is not None)
    lay[K.L_NA] = len(anchors)
    lay[K.L_BAD : K.L_BAD + 3] = (
        int(mujoco.mjtWarning.mjWARN_BADQPOS),
        int(mujoco.mjtWarning.mjWARN_BADQVEL),
        int(mujoco.mjtWarning.mjWARN_BADQACC),
    )
    base = K.LAY_FIXED
    lay[K.L_QIDX], lay[K.L_VIDX], lay[K.L_ANCHORS] = base, base + n, base + 2 * n
    lay[base : base + n] = qpos_index
    lay[base + n : base + 2 * n] = qvel_index
    lay[base + 2 * n : base + 2 * n + len(anchors)] = anchors
    lay[K.L_COLS], lay[K.L_NCOLS] = base + 2 * n + len(anchors), n_cols
    if columns is not None:
        lay[base + 2 * n + len(anchors) :] = columns.columns
    for slot, name in (
        (K.C_Q, "q"),
        (K.C_QR, "q_ref"),
        (K.C_E, "error"),
        (K.C_TAU, "tau"),
        (K.C_HH, "H_hat"),
        (K.C_H, "H"),
        (K.C_TH, "theta_hat"),
        (K.C_EIG, "eigenvalues"),
        (K.C_RANK, "rank"),
        (K.C_PERR, "param_error"),
    ):
        lay[slot] = buf.columns[name]
    view(K.O_KQ, n)[:] = cfg.k_q
    view(K.O_TH, p)[:] = law.theta_hat
    view(K.O_THT, p)[:] = theta_true
    view(K.O_Z, p)[:] = lre.Z
    view(K.O_W, (p, p))[:] = lre.W
    view(K.O_LAM, p)[:] = lre.eigenvalues
    view(K.O_V_EIG, (p, p))[:] = lre.eigenvectors
    view(K.O_MASK, p)[:] = lre.unexcited_mask
    view(K.O_PHIF, (p, n))[:] = controller.regressor_filter.value
    view(K.O_TAUF, n)[:] = controller.torque_filter.value
    view(K.O_GROWTH, 1)[0] = controller.max_step_growth
    if paper is not None:
        view(K.O_STACK, paper.stack_call.shape)[:] = paper.stack_call
        view(K.O_STACKF, paper.stack_full.shape)[:] = paper.stack_full
    return out


def _integer_state(lre: LinearRegressionEquation) -> np.ndarray:
    """``ist``: rank, steps and the periodic variant's schedule."""
    periodic = lre if isinstance(lre, PeriodicAttenuation) else None
    schedule = (
        [periodic.next_instant, periodic.attenuations, int(periodic.attenuated)]
        if periodic is not None
        else [1, 0, 0]
    )
    return np.array([lre.rank, lre.steps, *schedule], dtype=np.int64)


def _parameters(
    controller: CompositeLearningController, sim: SimulationConfig, bounds: DivergenceConfig
) -> np.ndarray:
    """``par``: the gains and constants, computed by the same expressions as the objects'."""
    lre, law, cfg = controller.estimator, controller.law, controller.config
    est = lre.config
    par = np.zeros(K.N_PAR)
    par[K.P_DT], par[K.P_KF] = sim.dt, cfg.k_f
    par[K.P_TRACK_GAIN] = controller.tracking_gain
    par[K.P_COMPOSITE], par[K.P_MU] = law.composite_gain, law.config.mu
    par[K.P_SEMI_SCALE] = law.dt * law.composite_gain
    par[K.P_DECAY_REG] = controller.regressor_filter.decay
    par[K.P_DECAY_TAU] = controller.torque_filter.decay
    par[K.P_SMIN] = est.sigma_min
    par[K.P_INV_BAND] = 1.0 / (est.sigma_max - est.sigma_min)  # SpectralForgetting
    par[K.P_KEEP] = 1.0 - est.forgetting_rate * lre.dt  # UniformForgetting
    par[K.P_RANK_THRESHOLD] = est.rank_threshold
    par[K.P_ETA], par[K.P_PERIOD] = est.eta, est.attenuation_period  # PeriodicAttenuation
    par[K.P_NOISE_FLOOR] = law.noise_floor  # Remark 7
    par[K.P_EST_BOUND2] = bounds.estimate_bound**2
    par[K.P_VEL_BOUND2] = bounds.velocity_bound**2
    return par


def _write_back(controller: CompositeLearningController, lay: Layout, ist: np.ndarray) -> None:
    """Give the controller's objects the final state of the compiled run."""
    n, p = lay.n, lay.p
    lre, law = controller.estimator, controller.law
    law.theta_hat[:] = lay.view(K.O_TH, p)
    lre.set_state(
        lay.view(K.O_W, (p, p)),
        lay.view(K.O_Z, p),
        lay.view(K.O_LAM, p),
        lay.view(K.O_V_EIG, (p, p)),
        int(ist[K.I_STEPS]),
    )
    if isinstance(lre, SpectralForgetting):
        lre.forgetting_rates = lay.view(K.O_BETA, p).copy()
    if isinstance(lre, PeriodicAttenuation):
        lre.restore_schedule(
            int(ist[K.I_NEXT]), int(ist[K.I_ATTENUATIONS]), bool(ist[K.I_ATTENUATED])
        )
    controller.regressor_filter.value[:] = lay.view(K.O_PHIF, (p, n))
    controller.torque_filter.value[:] = lay.view(K.O_TAUF, n)
    controller.max_step_growth = float(lay.view(K.O_GROWTH, 1)[0])
    controller.Y = lay.view(K.O_Y, (n, p)).copy()
    controller.tau[:] = lay.view(K.O_TAU, n)
    err = controller.errors
    for array, slot in ((err.e, K.O_E), (err.ed, K.O_ED), (err.ef, K.O_EF), (err.v, K.O_V)):
        array[:] = lay.view(slot, n)
    err.vd[:] = lay.view(K.O_VD, n)
    controller.q_r[:] = lay.view(K.O_QR, n)
    controller.qd_r[:] = lay.view(K.O_QDR, n)
    controller.qdd_r[:] = lay.view(K.O_QDDR, n)
