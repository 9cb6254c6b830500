"""The simulation loop: it owns time, steps the MuJoCo plant and samples the controller.

Each control period ``dt`` (default 1 ms)::

    read q_k, q̇_k  →  τ_k = controller.command(t_k, q_k, q̇_k)  →  record sample k
    →  hold τ_k for ``substeps`` MuJoCo steps of ``dt / substeps``  →  q̈_k measured
    →  controller.learn(q_k, q̇_k, q̈_k, τ_applied)  →  divergence check  →  k + 1

The measured acceleration ``q̈_k`` is MuJoCo's forward-dynamics acceleration at
``(q_k, q̇_k, τ_k)`` — what the plant integrates from — and the regression is fed the
torque the actuators applied (``qfrc_actuator``: τ_k, or its clamped value where an effort
limit cut it), so ``τ_applied = Y(q_k, q̇_k, q̇_k, q̈_k) θ`` holds to the cross-engine
agreement (≈1e-13 N·m). With
one substep and the ``Euler``/``implicit``/``implicitfast`` integrators it is read after
``mj_step`` for free; with ``RK4`` or several substeps (where ``mj_step`` leaves a later
stage's acceleration in ``qacc``) one ``mj_forward`` per period computes it first.

Scenarios (:mod:`arm_clac.scenarios`, via ``scenario=``) hook into this loop and nowhere
else: a plant switch replaces MuJoCo's model and data at the start of step ``k_s`` (state,
controls and warm start copied; the true θ switches with it); sensor noise is added to
the ``q, q̇`` the controller sees and to the measured ``q̈`` (the recorded ``q`` and ``e``
stay the plant's, the measured ``q`` is recorded as ``q_measured``); a disturbance torque
``d_k`` is held over the period as ``qfrc_applied`` (``ctrl`` stays the controller's τ;
``d_k`` is recorded as ``disturbance``). Without a scenario the loop's arithmetic is the
plain loop's, bit for bit.

A divergence — a non-finite state, torque or estimate, a MuJoCo instability warning, or a
value beyond the bounds of :class:`DivergenceConfig` — stops the run cleanly: everything up
to the last good sample stays recorded, with the time and the reason. It is a result, not
an exception.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import mujoco
import numpy as np

from arm_clac.config import check_choice, check_int_range, check_positive, check_steps
from arm_clac.controller import CompositeLearningController
from arm_clac.errors import ConfigError
from arm_clac.scenarios import PlantSwitch, ScenarioHooks
from arm_clac.trace import SignalSpec, Trace, TraceBuffer

Integrator = Literal["Euler", "implicit", "implicitfast", "RK4"]
LoopKind = Literal["compiled", "reference"]
LOOPS: tuple[str, ...] = ("compiled", "reference")
INTEGRATORS: dict[str, int] = {
    "Euler": int(mujoco.mjtIntegrator.mjINT_EULER),
    "implicit": int(mujoco.mjtIntegrator.mjINT_IMPLICIT),
    "implicitfast": int(mujoco.mjtIntegrator.mjINT_IMPLICITFAST),
    "RK4": int(mujoco.mjtIntegrator.mjINT_RK4),
}


@dataclass(frozen=True)
class SimulationConfig:
    """Time settings of a closed-loop run.

    Attributes:
        duration: Simulated time [s].
        dt: Control (sampling) period [s]; τ is held over it (zero-order hold).
        substeps: MuJoCo steps per control period; the plant timestep is ``dt/substeps``.
        integrator: MuJoCo integrator of the plant: ``Euler`` (semi-implicit Euler with
            implicit joint damping), ``implicitfast`` (default; MuJoCo's recommendation),
            ``implicit`` or ``RK4``.
        loop: ``compiled`` (default): the controller's arithmetic in compiled kernels
            (:mod:`arm_clac.compiled_loop`) where they cover the run, else the reference
            loop; ``reference``: always the plain NumPy loop. Both give the same results
            bit for bit; the compiled one is several times faster.
    """

    duration: float = 20.0
    dt: float = 0.001
    substeps: int = 1
    integrator: Integrator = "implicitfast"
    loop: LoopKind = "compiled"

    def __post_init__(self) -> None:
        check_positive("simulation.duration", self.duration)
        check_positive("simulation.dt", self.dt)
        check_int_range("simulation.substeps", self.substeps, 1, 1000)
        check_choice("simulation.integrator", self.integrator, INTEGRATORS)
        check_choice("simulation.loop", self.loop, LOOPS)
        if self.duration < self.dt:
            raise ConfigError(
                f"simulation.duration must be at least one period dt={self.dt}, got {self.duration}"
            )
        check_steps(self.duration, self.dt)

    @property
    def n_steps(self) -> int:
        """Number of control periods, ``round(duration / dt)``."""
        return round(self.duration / self.dt)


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
        loop: The loop that ran: ``"compiled"`` or ``"reference"`` (same results).
    """

    trace: Trace
    arm_points: np.ndarray
    divergence: Divergence | None
    wall_time: float
    loop: str = "reference"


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


def copy_model(model: mujoco.MjModel, sim: SimulationConfig) -> mujoco.MjModel:
    """A copy of ``model`` with the run's plant timestep ``dt/substeps`` and integrator."""
    m = copy.copy(model)
    m.opt.timestep = sim.dt / sim.substeps
    m.opt.integrator = INTEGRATORS[sim.integrator]
    return m


def start_plant(
    model: mujoco.MjModel,
    qpos_index: np.ndarray,
    qvel_index: np.ndarray,
    q0: np.ndarray,
    qd0: np.ndarray,
    sim: SimulationConfig,
) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The run's plant (:func:`copy_model`) and its data at ``(q0, q̇0)``, forward computed."""
    m = copy_model(model, sim)
    d = mujoco.MjData(m)
    d.qpos[qpos_index] = q0
    d.qvel[qvel_index] = qd0
    mujoco.mj_forward(m, d)
    return m, d


def allocate_records(
    sim: SimulationConfig, specs: list[SignalSpec], n_anchors: int
) -> tuple[TraceBuffer, np.ndarray]:
    """The trace of every sample of the run and the (N, n_anchors + 1, 3) drawn points."""
    n_samples = sim.n_steps + 1
    return TraceBuffer(sim.dt, n_samples, specs), np.full((n_samples, n_anchors + 1, 3), np.nan)


def switched_plant(
    m: mujoco.MjModel,
    d: mujoco.MjData,
    switch: PlantSwitch,
    sim: SimulationConfig,
    site: int,
    body: int,
) -> tuple[mujoco.MjModel, mujoco.MjData, int, int]:
    """The composed plant's model and data in the state of ``d``, and its tool point ids.

    Same joints and qpos/qvel layout (the payload has no joint), so ``qpos``, ``qvel``,
    ``act``, ``ctrl`` and the warm start are copied entry for entry and ``mj_forward``
    recomputes everything derived. The tool point's site or body is found by name (ids
    of unnamed ones are kept).
    """
    m2 = copy.copy(switch.model)
    m2.opt.timestep = m.opt.timestep
    m2.opt.integrator = m.opt.integrator
    if (m2.nq, m2.nv, m2.nu, m2.na) != (m.nq, m.nv, m.nu, m.na):
        raise ConfigError("the switched plant must have the same joints and actuators")
    d2 = mujoco.MjData(m2)
    d2.time = d.time
    d2.qpos[:] = d.qpos
    d2.qvel[:] = d.qvel
    d2.act[:] = d.act
    d2.ctrl[:] = d.ctrl
    d2.qacc_warmstart[:] = d.qacc_warmstart
    mujoco.mj_forward(m2, d2)

    def same(kind: mujoco.mjtObj, i: int) -> int:
        name = mujoco.mj_id2name(m, kind, i)
        j = mujoco.mj_name2id(m2, kind, name) if name else -1
        return j if j >= 0 else i

    site2 = same(mujoco.mjtObj.mjOBJ_SITE, site) if site >= 0 else -1
    return m2, d2, site2, same(mujoco.mjtObj.mjOBJ_BODY, body)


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
) -> ClosedLoopResult:
    """Simulate one closed-loop run of an arm and record it.

    Args:
        model: The plant's MuJoCo model (copied: timestep and integrator are set on the copy).
        qpos_index: (n,) qpos addresses of the controlled joints.
        qvel_index: (n,) qvel addresses of the controlled joints.
        joint_ids: (n,) MuJoCo joint ids (for the drawn anchors).
        controller: The controller (fresh: its estimator and θ̂ at their initial values).
        theta_true: (p,) the plant's true θ in the controller's parameterisation.
        q0: (n,) initial joint positions [rad].
        qd0: (n,) initial joint velocities [rad/s].
        sim: Time settings.
        bounds: Divergence bounds.
        specs: The recorded signals (:func:`arm_signal_specs`).
        progress: Called now and then with the fraction of the run done.
        events: Named instants [s] to mark in the recording and figures.
        scenario: Payload switch, sensor noise and disturbance to apply (see the module
            docstring); ``specs`` must then include ``theta_true`` / ``q_measured`` /
            ``disturbance`` for the ones that are set.

    Returns:
        The trace, the arm points, the divergence (if any) and the wall time.
    """
    if sim.loop == "compiled":
        from arm_clac.compiled_loop import run_compiled, unsupported_reason

        if unsupported_reason(controller) is None:
            return run_compiled(
                model,
                qpos_index,
                qvel_index,
                joint_ids,
                controller,
                theta_true,
                q0,
                qd0,
                sim,
                bounds,
                specs,
                progress,
                events,
                scenario,
            )
    m, d = start_plant(model, qpos_index, qvel_index, q0, qd0, sim)
    forward_first = sim.substeps > 1 or sim.integrator == "RK4"
    n_steps = sim.n_steps
    buf, points = allocate_records(sim, specs, len(joint_ids))
    # Drawn points: the controlled joints' anchors, then the tool (last site, else last body).
    anchors, site, tool_body = joint_ids, m.nsite - 1, m.nbody - 1
    lre, theta_hat, err = controller.estimator, controller.theta_hat, controller.errors
    n, p = len(q0), len(theta_true)
    q, qd, qdd, applied = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    theta_err = np.zeros(p)
    k_q = controller.config.k_q
    # Row views of the preallocated trace (no dict look-ups in the loop).
    rec_q, rec_qr, rec_e, rec_tau = buf["q"], buf["q_ref"], buf["error"], buf["tau"]
    rec_hh, rec_h, rec_th = buf["H_hat"], buf["H"], buf["theta_hat"]
    rec_eig, rec_rank, rec_perr = buf["eigenvalues"], buf["rank"], buf["param_error"]
    switch = scenario.plant_switch if scenario is not None else None
    noise = scenario.sensor_noise if scenario is not None else None
    disturbance = scenario.disturbance if scenario is not None else None
    switch_step = switch.step if switch is not None else -1
    rec_theta = buf["theta_true"] if switch is not None else None
    rec_qm = buf["q_measured"] if noise is not None else rec_q
    rec_dist = buf["disturbance"] if disturbance is not None else None
    if rec_theta is not None:
        theta_true = np.array(theta_true, dtype=float)
    warnings = d.warning
    bad = (
        int(mujoco.mjtWarning.mjWARN_BADQPOS),
        int(mujoco.mjtWarning.mjWARN_BADQVEL),
        int(mujoco.mjtWarning.mjWARN_BADQACC),
    )
    # Bounds compared on squared 2-norms: a NaN fails every `<=` and is caught too.
    tau_bound2 = bounds.torque_bound**2
    est_bound2 = bounds.estimate_bound**2
    vel_bound2 = bounds.velocity_bound**2
    divergence: Divergence | None = None
    report_every = max(1, n_steps // 100)
    xanchor, site_xpos, xpos = d.xanchor, d.site_xpos, d.xpos
    t_next = 0.0  # [s]; each sample time is round(k·dt, 12), computed once per step
    start = time.perf_counter()
    k = 0
    for k in range(n_steps + 1):
        if k == switch_step and switch is not None:
            m, d, site, tool_body = switched_plant(m, d, switch, sim, site, tool_body)
            warnings, xanchor, site_xpos, xpos = d.warning, d.xanchor, d.site_xpos, d.xpos
            theta_true = np.array(switch.theta_true, dtype=float)
        t = t_next
        q[:] = d.qpos[qpos_index]
        qd[:] = d.qvel[qvel_index]
        if noise is not None:
            rec_q[k] = q
            noise.measure(k, q, qd)
            rec_qm[k] = q
        tau = controller.command(t, q, qd)
        # -- record sample k ---------------------------------------------------------------
        rec_qr[k] = controller.q_r
        if noise is None:
            rec_q[k] = q
            rec_e[k] = err.e
        else:
            np.subtract(rec_q[k], controller.q_r, out=rec_e[k])
        rec_tau[k] = tau
        if rec_theta is not None:
            rec_theta[k] = theta_true
        if rec_dist is not None and disturbance is not None:
            rec_dist[k] = disturbance.at(k)
        np.multiply(err.ef, k_q, out=rec_hh[k])
        rec_hh[k] += tau
        np.matmul(controller.Y, theta_true, out=rec_h[k])
        rec_th[k] = theta_hat
        rec_eig[k] = lre.eigenvalues
        rec_rank[k, 0] = lre.rank
        np.subtract(theta_true, theta_hat, out=theta_err)
        total = float(theta_err @ theta_err)
        if lre.rank == p:
            rec_perr[k, 0], rec_perr[k, 1] = math.sqrt(total), 0.0
        else:
            unexcited = lre.project_unexcited(theta_err)
            u2 = float(unexcited @ unexcited)
            rec_perr[k, 0], rec_perr[k, 1] = math.sqrt(max(total - u2, 0.0)), math.sqrt(u2)
        points[k, :-1] = xanchor[anchors]
        points[k, -1] = site_xpos[site] if site >= 0 else xpos[tool_body]
        if k == n_steps:
            break
        if not float(tau @ tau) <= tau_bound2:
            divergence = Divergence(t, f"‖τ‖ beyond {bounds.torque_bound:g} or not finite")
            break
        # -- plant: hold τ_k for one control period ------------------------------------------
        d.ctrl[:] = tau
        if rec_dist is not None:
            d.qfrc_applied[qvel_index] = rec_dist[k]
        if forward_first:
            mujoco.mj_forward(m, d)
            qdd[:] = d.qacc[qvel_index]
            applied[:] = d.qfrc_actuator[qvel_index]
            for _ in range(sim.substeps):
                mujoco.mj_step(m, d)
        else:
            mujoco.mj_step(m, d)
            qdd[:] = d.qacc[qvel_index]
            applied[:] = d.qfrc_actuator[qvel_index]
        if noise is not None:
            noise.measure_acceleration(k, qdd)
        t_next = round((k + 1) * sim.dt, 12)
        counts = warnings.number
        if counts[bad[0]] or counts[bad[1]] or counts[bad[2]] or not math.isfinite(qdd @ qdd):
            divergence = Divergence(t_next, "MuJoCo instability warning (bad qacc/qpos/qvel)")
            break
        controller.learn(q, qd, qdd, applied)
        # -- divergence checks (at t_{k+1}) --------------------------------------------------
        if not float(theta_hat @ theta_hat) <= est_bound2:
            divergence = Divergence(t_next, f"‖θ̂‖ beyond {bounds.estimate_bound:g} or not finite")
        elif not math.isfinite(lre.eigenvalues[-1]):
            divergence = Divergence(t_next, "excitation matrix not finite")
        elif not float(d.qvel @ d.qvel) <= vel_bound2:
            divergence = Divergence(t_next, f"‖q̇‖ beyond {bounds.velocity_bound:g}")
        if divergence is not None:
            break
        if progress is not None and k % report_every == 0:
            progress(k / n_steps)
    wall = time.perf_counter() - start
    if progress is not None:
        progress(1.0)
    n_samples = k + 1
    reached = (n_samples - 1) * sim.dt
    trace = buf.finish(n_samples, {k: v for k, v in (events or {}).items() if v <= reached})
    return ClosedLoopResult(trace, points[:n_samples].copy(), divergence, wall)
