"""One arm task as a ``dm_env.Environment``: the plant, reference and scenario of a config.

Each step holds the action τ_k [N·m] for one control period ``dt`` through the loop's own
plant step (:func:`arm_clac.simulation.hold_torque`), then applies the scenario hooks of
step k + 1 (plant switch, sensor noise) as :func:`~arm_clac.simulation.run_closed_loop`
does, and observes (an ordered dict, every entry float64)::

    time (), q, qd, q_ref, qd_ref, qdd_ref (n,)   the plant's state and the reference
    qdd (n,)                                      q̈ of the last period as the loop
                                                  measures it (MuJoCo's forward dynamics at
                                                  (q_k, q̇_k, τ_k); zeros after reset)
    tau_applied (n,)                              the torque the actuators applied
    q_measured, qd_measured (n,)                  with a sensor-noise scenario only: the
                                                  noisy q, q̇ (then qdd is noisy too)

**Reward** ``r_{k+1} = −‖e_{k+1}‖² dt`` [rad²·s], ``e = q − q_r`` of the plant (not the
measured q): the sum over an episode is −∫‖e‖² dt by the rectangle rule. Discount 1.

**Episode**: ``simulation.duration / dt`` steps, the last one LAST (truncation, discount
1). A divergence ends it early with a LAST step of discount 0: a non-finite action or
state, a MuJoCo instability warning, ``‖q̇‖`` beyond ``divergence.velocity_bound`` or
``‖τ‖`` beyond ``divergence.torque_bound`` (the reason is in :meth:`ArmEnv.metrics`).

**Action**: a ``BoundedArray`` (n,) in ±effort limits. A τ outside them is accepted and
clamped by MuJoCo's ``ctrlrange``, as in the built-in loop; the steps where some |τ_i|
exceeded its limit are counted (``saturated_samples`` of the metrics). A τ of the wrong
shape raises ``ValueError``; a NaN or infinite τ ends the episode as a divergence.
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from typing import Any

import dm_env
import mujoco
import numpy as np
from dm_env import specs

from arm_clac.comparison.hooks import run_hooks
from arm_clac.comparison.setup import ArmSetup
from arm_clac.env.outcome import EnvRecord, PhysicsView
from arm_clac.metrics import RunMetrics
from arm_clac.plant import BAD_WARNINGS, start_plant, switched_plant
from arm_clac.simulation import REFERENCE_CHUNK, hold_torque, sample_times

VECTORS = ("q", "qd", "q_ref", "qd_ref", "qdd_ref", "qdd", "tau_applied")
"""The (n,) entries of every observation, after ``time``."""

MEASURED = ("q_measured", "qd_measured")
"""The entries a sensor-noise scenario adds."""


class ArmEnv(dm_env.Environment):
    """The arm, reference and scenario of one validated comparison (:func:`arm_clac.env.load`).

    Attributes:
        physics: ``physics.model``, ``physics.data``: the plant's MuJoCo model and data
            (a plant switch replaces them; read them, do not step them).
        dt: Control period [s].
        theta: (p,) the plant's true θ in the config's parameterisation (it follows a
            plant switch), for oracle baselines.
        param_names: The p parameter names.
        joint_names: The n controlled joints.
        setup: The loaded comparison (config, robot, regressor).
        reference: The episode's reference (a :class:`~arm_clac.reference.Task`; after
            ``reset()``).
        events: Its named instants [s] (task and scenario events; after ``reset()``).
        carries: Whether its task attaches and releases a payload (after ``reset()``).
        record: What the episode has recorded so far (:class:`EnvRecord`; after ``reset()``).
    """

    def __init__(self, setup: ArmSetup, name: str = "env") -> None:
        self.setup = setup
        self.name = name
        cfg = setup.config
        self._sim, self._bounds = cfg.simulation, cfg.divergence
        self.dt = float(self._sim.dt)
        robot = setup.robot
        self.joint_names = tuple(robot.joint_names)
        self.param_names = setup.param_names
        self._qidx = np.asarray(robot.mj_qpos_index, dtype=np.int64)
        self._vidx = np.asarray(robot.mj_dof_index, dtype=np.int64)
        self._limits = np.asarray(robot.effort_limits, dtype=float)[: len(self._vidx)]
        self._noisy = setup.scenario is not None and setup.scenario.config.noise is not None
        self._momentum = cfg.controller.regression == "momentum"
        self._record: EnvRecord | None = None
        self._done = True
        self.theta = setup.theta_true
        self._torque2 = self._bounds.torque_bound**2
        self._velocity2 = self._bounds.velocity_bound**2
        self._use(PhysicsView(robot.mj_model, mujoco.MjData(robot.mj_model)))

    # -- dm_env ----------------------------------------------------------------------------

    def reset(self) -> dm_env.TimeStep:
        """A fresh plant at ``(q0, q̇0)``, fresh scenario sources; the FIRST step at t = 0."""
        s = self.setup
        self.reference = self._reference = s.reference()
        hooks, carry, self.events = run_hooks(s, self._reference)
        self._switches = {w.step: w for w in hooks.plant_switches} if hooks else {}
        self._noise = hooks.sensor_noise if hooks else None
        self._disturbance = hooks.disturbance if hooks else None
        self.carries = bool(carry)
        m, d = start_plant(s.robot.mj_model, self._qidx, self._vidx, s.q0, s.qd0, self._sim)
        self._use(PhysicsView(m, d))
        self._site, self._body = m.nsite - 1, m.nbody - 1
        self.theta = s.theta_true
        n, p = len(self._vidx), len(self.param_names)
        self._qdd, self._applied = np.zeros(n), np.zeros(n)
        self._forward_first = self._sim.substeps > 1 or self._sim.integrator == "RK4"
        self._record = EnvRecord(self._sim.n_steps + 1, n, p, self.dt)
        self._chunk_start = -REFERENCE_CHUNK
        self._k, self._done = 0, False
        self._start = time.perf_counter()
        return dm_env.restart(self._observe())

    def step(self, action: Any) -> dm_env.TimeStep:
        """Hold τ = ``action`` for one period; LAST at the end or on a divergence."""
        if self._done:
            return self.reset()
        rec, k = self._record, self._k
        assert rec is not None
        tau = np.asarray(action, dtype=float)
        if tau.shape != self._limits.shape:
            raise ValueError(f"action must have shape {self._limits.shape}, got {tau.shape}")
        rec.tau[k] = tau
        if not float(tau @ tau) <= self._torque2:  # NaN fails too
            return self._stop(f"‖τ‖ beyond {self._bounds.torque_bound:g} or not finite", k)
        m, d = self.physics.model, self.physics.data
        _, qvel, qacc, qfrc, warn = self._arrays
        dist = self._disturbance.at(k) if self._disturbance is not None else None
        hold_torque(m, d, tau, dist, self._vidx, self._qdd, self._applied, qacc, qfrc,
                    self._forward_first, self._sim.substeps, True)  # fmt: skip
        if self._noise is not None and self._momentum is False:  # as the loop: q̈ is measured
            self._noise.measure_acceleration(k, self._qdd)
        self._k = k = k + 1
        if warn[BAD_WARNINGS].any() or not math.isfinite(float(self._qdd @ self._qdd)):
            return self._stop("MuJoCo instability warning (bad qacc/qpos/qvel)", k)
        if not float(qvel @ qvel) <= self._velocity2:
            return self._stop(f"‖q̇‖ beyond {self._bounds.velocity_bound:g}", k)
        switch = self._switches.get(k)
        if switch is not None:
            m, d, self._site, self._body = switched_plant(
                m, d, switch, self._sim, self._site, self._body
            )
            self._use(PhysicsView(m, d))
            self.theta = np.array(switch.theta_true, dtype=float)
        observation = self._observe()
        reward = -float(rec.error[k] @ rec.error[k]) * self.dt
        if k == self._sim.n_steps:
            self._done = True
            return dm_env.truncation(reward, observation)
        return dm_env.transition(reward, observation)

    def observation_spec(self) -> OrderedDict[str, specs.Array]:
        """``time`` () and the (n,) vectors of the module docstring, float64."""
        n = len(self._vidx)
        out: OrderedDict[str, specs.Array] = OrderedDict(time=specs.Array((), float, "time"))
        for key in VECTORS + (MEASURED if self._noisy else ()):
            out[key] = specs.Array((n,), float, key)
        return out

    def action_spec(self) -> specs.BoundedArray:
        """τ (n,) [N·m or N] within ± the arm's effort limits."""
        n = len(self._vidx)
        return specs.BoundedArray((n,), float, -self._limits, self._limits, "tau")

    def control_timestep(self) -> float:
        """``dt`` [s], under dm_control's name for it."""
        return self.dt

    # -- what a model-based controller needs -----------------------------------------------

    def regressor(self, q: np.ndarray, qd: np.ndarray, v: np.ndarray, vd: np.ndarray) -> np.ndarray:
        """``Y(q, q̇, v, v̇)`` (n, p) in the config's parameterisation (``Y θ = M v̇ + C v + …``)."""
        return np.asarray(self.setup.regressor(q, qd, v, vd))

    def report(self, theta_hat: np.ndarray, W: np.ndarray | None = None) -> None:
        """The controller's θ̂ (and W, if it keeps one) for the current sample's metrics.

        Call it once per step, before returning τ (the sample of the current observation);
        without a call the sample keeps the previous report (θ̂ = 0 at first; W undefined,
        NaN, until one is reported).
        """
        assert self._record is not None, "reset() first"
        self._record.report(self._k, theta_hat, W)

    def metrics(self) -> RunMetrics:
        """The run's :class:`~arm_clac.metrics.RunMetrics` so far (the metrics.json fields)."""
        assert self._record is not None, "reset() first"
        return self._record.metrics(
            self._k, self.theta, self.setup.config.estimator.rank_threshold, self._limits,
            time.perf_counter() - self._start, self.name,
        )  # fmt: skip

    @property
    def record(self) -> EnvRecord:
        """The episode's record: e, τ, the reported θ̂ and W (read it)."""
        assert self._record is not None, "reset() first"
        return self._record

    @property
    def sample(self) -> int:
        """k, the index of the current observation's sample (t_k = k dt)."""
        return self._k

    def disturbance(self) -> np.ndarray | None:
        """d_k [N·m] of the current step, with a disturbance scenario (else None)."""
        return self._disturbance.at(self._k) if self._disturbance is not None else None

    def tool(self) -> tuple[np.ndarray, int]:
        """The drawn tool point's array and row: the last site's, else the last body's."""
        d = self.physics.data
        return (d.site_xpos, self._site) if self._site >= 0 else (d.xpos, self._body)

    # -- inside ----------------------------------------------------------------------------

    def _use(self, physics: PhysicsView) -> None:
        """Step ``physics`` from now on (its arrays fetched once: MuJoCo's are views)."""
        self.physics = physics
        d = physics.data
        self._arrays = (d.qpos, d.qvel, d.qacc, d.qfrc_actuator, d.warning.number)

    def _observe(self, record: bool = True) -> OrderedDict[str, Any]:
        rec, k = self._record, self._k
        assert rec is not None
        if k - self._chunk_start >= REFERENCE_CHUNK:  # the loop's chunks, the same times
            self._chunk_start = k
            times = sample_times(self.dt, k, k + REFERENCE_CHUNK, self._sim.n_steps)
            self._chunk = self._reference.evaluate_many(times)
        row, chunk = k - self._chunk_start, self._chunk
        q_r, qd_r, qdd_r = chunk[0][row].copy(), chunk[1][row].copy(), chunk[2][row].copy()
        qpos, qvel = self._arrays[:2]
        q, qd = qpos[self._qidx], qvel[self._vidx]  # fancy indexing: copies
        if record:
            rec.sample(k, q - q_r)
        out: OrderedDict[str, Any] = OrderedDict(
            time=np.asarray(rec.time[k]), q=q, qd=qd, q_ref=q_r, qd_ref=qd_r, qdd_ref=qdd_r,
            qdd=self._qdd.copy(), tau_applied=self._applied.copy(),
        )  # fmt: skip
        if self._noisy:
            qm, qdm = q.copy(), qd.copy()
            if self._noise is not None and record:
                self._noise.measure(k, qm, qdm)
            out.update(q_measured=qm, qd_measured=qdm)
        return out

    def _stop(self, reason: str, k: int) -> dm_env.TimeStep:
        """End the episode at t_k: samples before k (k itself when it was recorded) kept."""
        assert self._record is not None
        self._done = True
        self._record.divergence = (round(k * self.dt, 12), reason)
        with np.errstate(invalid="ignore", over="ignore"):
            observation = self._observe(record=False)
        return dm_env.termination(0.0, observation)
