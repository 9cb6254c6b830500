"""The simulation loop: it owns time, steps the MuJoCo plant and samples the controller.

Each control period ``dt`` (default 1 ms), three compiled calls (:mod:`arm_clac.period`)::

    read q_k, q̇_k, q_r(t_k)  →  errors  →  Pinocchio terms  →  command: τ_k, record sample k
    →  hold τ_k for ``substeps`` MuJoCo steps of ``dt / substeps``  →  q̈_k measured
    →  Pinocchio term  →  learn: law, filters, memory with the sample of t_k, checks  →  k + 1

The measured acceleration ``q̈_k`` is MuJoCo's forward-dynamics acceleration at
``(q_k, q̇_k, τ_k)``, ``M⁻¹(τ − C q̇ − D q̇ − g)``, and the regression is fed the
torque the actuators applied (``qfrc_actuator``: τ_k, or its clamped value where an effort
limit cut it), so ``τ_applied = Y(q_k, q̇_k, q̇_k, q̈_k) θ`` holds to the cross-engine
agreement (≈1e-13 N·m). With one substep and the ``Euler``/``implicit``/``implicitfast``
integrators it is read after ``mj_step``; with ``RK4`` or several substeps (where
``mj_step`` leaves a later stage's acceleration in ``qacc``) one ``mj_forward`` per period
computes it first. With joint damping, ``Euler`` and ``implicitfast`` integrate from
``(M + dt D)⁻¹ M q̈_k`` instead (the damping taken implicitly), so q̈_k is the plant's
acceleration only while ``dt λ_max(M⁻¹D)`` is small (:mod:`arm_clac.tuning`,
``damping_step``: about 0.01 on the shipped arms; on TIAGo's arm as its file states it,
250, the two differ up to 500× on its wrist, which is why the loader adds armature past
``robot.max_damping_step``, :mod:`arm_clac.robot.damping`). The regression holds either
way (q̈_k satisfies the equation). The reference is evaluated :data:`REFERENCE_CHUNK`
periods at a time.

Scenarios (:mod:`arm_clac.scenarios`, via ``scenario=``) hook into this loop and nowhere
else: a plant switch replaces MuJoCo's model and data at the start of step ``k_s`` (state,
controls and warm start copied; the true θ switches with it); sensor noise is added to
the ``q, q̇`` the controller sees and, in the acceleration form only, to the measured ``q̈`` (the
momentum form uses no q̈; the recorded ``q`` and ``e`` stay the plant's, the measured
``q`` is recorded as ``q_measured``); a disturbance torque
``d_k`` is held over the period as ``qfrc_applied`` (``ctrl`` stays the controller's τ;
``d_k`` is recorded as ``disturbance``).

A divergence — a non-finite state, torque or estimate, a MuJoCo instability warning, or a
value beyond the bounds of :class:`DivergenceConfig` — stops the run cleanly: everything up
to the last good sample stays recorded, with the time and the reason. It is a result, not
an exception.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any

import mujoco
import numpy as np

from arm_clac import period as P
from arm_clac.config import check_positive
from arm_clac.controller import CompositeLearningController, errors
from arm_clac.jit import bind
from arm_clac.plant import BAD_WARNINGS, SimulationConfig, start_plant, switched_plant
from arm_clac.scenarios import ScenarioHooks
from arm_clac.trace import SignalSpec, Trace, TraceBuffer

REFERENCE_CHUNK = 1000
"""Periods of the reference evaluated at once (``evaluate_many``; constant memory)."""


@dataclass(frozen=True)
class DivergenceConfig:
    """Bounds beyond which a run counts as numerically diverged and is stopped.

    Attributes:
        estimate_bound: Largest allowed ``‖θ̂‖₂``.
        velocity_bound: Largest allowed ``‖q̇‖₂`` over all plant dofs [rad/s or m/s].
        torque_bound: Largest allowed ``‖τ‖₂`` [N·m or N].
    """

    estimate_bound: float = 1e6
    velocity_bound: float = 1e3
    torque_bound: float = 1e8

    def __post_init__(self) -> None:
        for name in ("estimate_bound", "velocity_bound", "torque_bound"):
            check_positive(f"divergence.{name}", getattr(self, name))


@dataclass(frozen=True)
class Divergence:
    """Why and when a run was stopped."""

    time: float
    reason: str


@dataclass(frozen=True)
class ClosedLoopResult:
    """What one closed-loop run produced.

    Attributes:
        trace: Recorded signals up to the last good sample.
        arm_points: (N, n_points, 3) world positions [m] of the joint anchors and the tool
            point at every recorded sample (for the 3-D view).
        divergence: Set when the run was stopped early.
        wall_time: Wall-clock seconds spent in the loop.
        loop: The period that ran: ``"compiled"`` or ``"python"`` (same arithmetic).
        loop_reason: Why the Python period ran (None when compiled).
    """

    trace: Trace
    arm_points: np.ndarray
    divergence: Divergence | None
    wall_time: float
    loop: str = "compiled"
    loop_reason: str | None = None


def arm_signal_specs(
    joint_names: tuple[str, ...], param_names: tuple[str, ...]
) -> list[SignalSpec]:
    """The signals recorded for every arm run (names are the recording's entity names)."""
    j, p = joint_names, param_names
    return [
        SignalSpec("q", j, "rad", "joint positions q"),
        SignalSpec("q_ref", j, "rad", "reference q_r"),
        SignalSpec("error", j, "rad", "tracking error e = q − q_r"),
        SignalSpec("tau", j, "N·m", "joint torques τ"),
        SignalSpec("H_hat", j, "N·m", "estimate Ĥ = Y(q,q̇,v,v̇) θ̂"),
        SignalSpec("H", j, "N·m", "true H = Y(q,q̇,v,v̇) θ"),
        SignalSpec("theta_hat", p, "", "parameter estimate θ̂"),
        SignalSpec(
            "eigenvalues",
            tuple(f"λ{i + 1}" for i in range(len(p))),
            "",
            "eigenvalues of W, ascending",
        ),
        SignalSpec("rank", ("rank",), "", "rank W (eigenvalues ≥ ε)"),
        SignalSpec(
            "param_error",
            ("excited", "unexcited"),
            "",
            "‖θ̃_e‖ and ‖θ̃_u‖: θ − θ̂ projected on R[W] and N[W]",
        ),
    ]


def allocate_records(
    sim: SimulationConfig, specs: list[SignalSpec], n_anchors: int
) -> tuple[TraceBuffer, np.ndarray]:
    """The trace of every sample of the run and the (N, n_anchors + 1, 3) drawn points."""
    n_samples = sim.n_steps + 1
    return TraceBuffer(sim.dt, n_samples, specs), np.full((n_samples, n_anchors + 1, 3), np.nan)


def sample_times(dt: float, first: int, stop: int, n_steps: int) -> np.ndarray:
    """Times [s] of samples ``first..min(stop, n_steps + 1) − 1``: each ``round(k·dt, 12)``."""
    return np.array([round(i * dt, 12) for i in range(first, min(stop, n_steps + 1))])


def hold_torque(
    m: mujoco.MjModel,
    d: mujoco.MjData,
    tau: np.ndarray,
    disturbance: np.ndarray | None,
    qvel_index: np.ndarray,
    qdd: np.ndarray,
    applied: np.ndarray,
    qacc: np.ndarray,
    qfrc: np.ndarray,
    forward_first: bool,
    substeps: int,
    read: bool,
) -> None:
    """The plant over one control period: τ_k held (``ctrl``) for ``substeps`` MuJoCo steps.

    ``disturbance``: d_k [N·m], held as ``qfrc_applied``. With ``forward_first`` (RK4 or
    several substeps) one ``mj_forward`` at ``(q_k, q̇_k, τ_k)`` first gives q̈_k and the
    applied torque (into ``qdd``, ``applied``); otherwise they are ``qacc``/``qfrc`` after
    ``mj_step``, copied only with ``read`` (else the learning step reads them itself).
    MuJoCo clamps ``ctrl`` to the actuators' ``ctrlrange`` (the effort limits).
    """
    d.ctrl[:] = tau
    if disturbance is not None:
        d.qfrc_applied[qvel_index] = disturbance
    if forward_first:  # q̈ and the applied τ at (q_k, q̇_k, τ_k), before the substeps
        mujoco.mj_forward(m, d)
        qdd[:] = qacc[qvel_index]
        applied[:] = qfrc[qvel_index]
        for _ in range(substeps):
            mujoco.mj_step(m, d)
    else:
        mujoco.mj_step(m, d)
        if read:
            qdd[:] = qacc[qvel_index]
            applied[:] = qfrc[qvel_index]


def run_closed_loop(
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
    learn_first: bool = False,
    live: Callable[[TraceBuffer, int], None] | None = None,
) -> ClosedLoopResult:
    """Simulate one closed-loop run of an arm and record it.

    Args:
        model: The plant's MuJoCo model (copied: timestep and integrator are set on the copy).
        qpos_index: (n,) qpos addresses of the controlled joints.
        qvel_index: (n,) qvel addresses of the controlled joints.
        joint_ids: (n,) MuJoCo joint ids (for the drawn anchors).
        controller: The controller (fresh: its memory and θ̂ at their initial values).
        theta_true: (p,) the plant's true θ in the controller's parameterisation.
        q0: (n,) initial joint positions [rad].
        qd0: (n,) initial joint velocities [rad/s].
        sim: Time settings.
        bounds: Divergence bounds.
        specs: The recorded signals, :func:`arm_signal_specs` first (in that order), and
            the memory's own (:meth:`~arm_clac.memory.Memory.signals`).
        progress: Called now and then with the fraction of the run done.
        events: Named instants [s] to mark in the recording and figures.
        scenario: Payload switch, sensor noise and disturbance to apply (see the module
            docstring); ``specs`` must then include ``theta_true`` / ``q_measured`` /
            ``disturbance`` for the ones that are set.
        learn_first: Compile (or load) ``learn`` before ``command``. Workers compiling in
            parallel for the first time alternate the order, so that each loads from the
            disk cache most of what the other has just compiled (same results).
        live: Called as ``live(trace_buffer, n)`` about every 1 % of the run and at its end,
            once the first ``n`` samples are recorded (e.g. a
            :class:`~arm_clac.recorder.live.LiveStream`).

    Returns:
        The trace, the arm points, the divergence (if any) and the wall time.
    """
    period = P.Period(controller)
    if period.reason is not None:
        warnings.warn(f"slow loop: {period.reason}", RuntimeWarning, stacklevel=2)
    m, d = start_plant(model, qpos_index, qvel_index, q0, qd0, sim)
    forward_first = sim.substeps > 1 or sim.integrator == "RK4"
    n_steps = sim.n_steps
    buf, points = allocate_records(sim, specs, len(joint_ids))
    # Drawn points: the controlled joints' anchors, then the tool (last site, else last body).
    anchors, site, tool_body = np.asarray(joint_ids, dtype=np.int64), m.nsite - 1, m.nbody - 1
    qidx = np.asarray(qpos_index, dtype=np.int64)
    vidx = np.asarray(qvel_index, dtype=np.int64)
    c, law, mem, reg = controller, controller.law, controller.memory, controller.regressor
    ctrl, ctrl_params, theta, law_params = c.state, c.params, law.theta_hat, law.params
    lre, lre_params, consts = mem.state, mem.params, reg.consts
    momentum = period.regression == "momentum"
    learn_consts = reg.momentum_consts if momentum else consts
    q, qd, qdd, applied, tau = c.q, c.qd, c.qdd, c.tau_applied, c.tau
    vd, w1, w2 = c.vd, c.w1, c.w2
    command_terms = reg.command_terms
    learn_terms = reg.momentum_terms if momentum else reg.learn_terms
    block = buf.block
    switches = {s.step: s for s in scenario.plant_switches} if scenario is not None else {}
    noise = scenario.sensor_noise if scenario is not None else None
    disturbance = scenario.disturbance if scenario is not None else None
    rec_q = buf["q"]
    rec_theta = buf["theta_true"] if switches else None
    rec_qm = buf["q_measured"] if noise is not None else rec_q
    rec_dist = buf["disturbance"] if disturbance is not None else None
    kept = [(buf[spec.name], view) for spec, view in mem.signals()]  # the memory's own
    theta_now = np.array(theta_true, dtype=float)
    # Bounds compared on squared 2-norms: a NaN fails every `<=` and is caught too.
    squares = np.array([bounds.torque_bound, bounds.estimate_bound, bounds.velocity_bound]) ** 2
    messages = {
        P.THETA_BOUND: f"‖θ̂‖ beyond {bounds.estimate_bound:g} or not finite",
        P.W_NOT_FINITE: "excitation matrix not finite",
        P.VELOCITY_BOUND: f"‖q̇‖ beyond {bounds.velocity_bound:g}",
        P.PLANT_UNSTABLE: "MuJoCo instability warning (bad qacc/qpos/qvel)",
    }
    divergence: Divergence | None = None
    report_every = max(1, n_steps // 100)
    reporting = progress is not None or live is not None  # one test per period
    read = noise is None  # else q, q̇ are read (and made noisy) here, before errors()
    read_learn = read and not forward_first  # else q̈ and the applied τ are read here
    reference = controller.reference.evaluate_many

    def times(first: int, stop: int) -> np.ndarray:
        return sample_times(sim.dt, first, stop, n_steps)

    chunk_start, chunk = 0, reference(times(0, REFERENCE_CHUNK))

    def plant_arrays(d: mujoco.MjData, site: int, tool_body: int) -> tuple[Any, ...]:
        tool, row = (d.site_xpos, site) if site >= 0 else (d.xpos, tool_body)
        return d.qpos, d.qvel, d.qacc, d.qfrc_actuator, d.warning.number, d.xanchor, tool, row

    qpos, qvel, qacc, qfrc, warn, xanchor, tool, tool_row = plant_arrays(d, site, tool_body)
    # Compile (or load) the kernels before the clock starts, and bind the loop's calls to
    # their entry points for these argument types (jit.bind; nothing is run).
    errors_call = bind(errors, ctrl, ctrl_params, chunk, 0, qpos, qvel, qidx, vidx, True)
    command, learn = period.command, period.learn
    if period.loop == "compiled":
        terms = command_terms(q, vd, w1, w2)
        bind_command = partial(
            bind, command, ctrl, ctrl_params, consts, terms, theta, theta_now, lre, lre_params,
            block, 0, not read, squares, points, xanchor, anchors, tool, tool_row,
        )  # fmt: skip
        bind_learn = partial(
            bind, learn, ctrl, ctrl_params, learn_consts, learn_terms(q, qd, qdd, terms), theta,
            law_params, lre, lre_params, qvel, qacc, qfrc, vidx, True, warn, BAD_WARNINGS, squares,
        )  # fmt: skip
        if learn_first:
            learn, command = bind_learn(), bind_command()
        else:
            command, learn = bind_command(), bind_learn()
    start = time.perf_counter()
    k = 0
    for k in range(n_steps + 1):
        switch = switches.get(k) if switches else None
        if switch is not None:
            m, d, site, tool_body = switched_plant(m, d, switch, sim, site, tool_body)
            qpos, qvel, qacc, qfrc, warn, xanchor, tool, tool_row = plant_arrays(d, site, tool_body)
            theta_now = np.array(switch.theta_true, dtype=float)
            if law.follows_plant:  # the oracle knows the new plant at once
                theta[:] = theta_now
        if k - chunk_start >= REFERENCE_CHUNK:
            chunk_start = k
            chunk = reference(times(k, k + REFERENCE_CHUNK))
        if noise is not None:
            q[:] = qpos[qidx]
            qd[:] = qvel[vidx]
            rec_q[k] = q
            noise.measure(k, q, qd)
            rec_qm[k] = q
        errors_call(ctrl, ctrl_params, chunk, k - chunk_start, qpos, qvel, qidx, vidx, read)
        if rec_theta is not None:
            rec_theta[k] = theta_now
        if rec_dist is not None and disturbance is not None:
            rec_dist[k] = disturbance.at(k)
        for rec, view in kept:
            rec[k] = view
        terms = command_terms(q, vd, w1, w2)
        tau_ok = command(
            ctrl, ctrl_params, consts, terms, theta, theta_now, lre, lre_params, block, k,
            not read, squares, points, xanchor, anchors, tool, tool_row,
        )  # fmt: skip
        if k == n_steps:
            break
        if not tau_ok:
            divergence = Divergence(
                round(k * sim.dt, 12), f"‖τ‖ beyond {bounds.torque_bound:g} or not finite"
            )
            break
        dist = rec_dist[k] if rec_dist is not None else None
        hold_torque(m, d, tau, dist, vidx, qdd, applied, qacc, qfrc, forward_first, sim.substeps,
                    noise is not None)  # fmt: skip
        if noise is not None and not momentum:
            noise.measure_acceleration(k, qdd)
        terms = learn_terms(q, qd, qdd if not read_learn else qacc[vidx], terms)
        status = learn(
            ctrl, ctrl_params, learn_consts, terms, theta, law_params, lre, lre_params, qvel, qacc,
            qfrc, vidx, read_learn, warn, BAD_WARNINGS, squares,
        )  # fmt: skip
        if status:
            divergence = Divergence(round((k + 1) * sim.dt, 12), messages[status])
            break
        if reporting and k % report_every == 0:
            if progress is not None:
                progress(k / n_steps)
            if live is not None:
                live(buf, k + 1)
    wall = time.perf_counter() - start
    if progress is not None:
        progress(1.0)
    n_samples = k + 1
    if live is not None:
        live(buf, n_samples)
    reached = (n_samples - 1) * sim.dt
    marks = {**(events or {}), **mem.events()}
    trace = buf.finish(n_samples, {k: v for k, v in marks.items() if v <= reached})
    return ClosedLoopResult(
        trace, points[:n_samples].copy(), divergence, wall, period.loop, period.reason
    )
