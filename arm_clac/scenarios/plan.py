"""Scenarios that test what forgetting is for: a payload change, sensor noise, torque disturbances.

Forgetting exists so an adaptive controller can track parameters that change and stay sane
when its data are impure. A ``[scenario]`` table in an arm comparison's config adds any of:

* **payload** (:class:`~arm_clac.scenarios.payload.PayloadConfig`): at ``time`` the plant's
  end link gains a rigid payload; the composed plant is built with :mod:`dm_control.mjcf`
  and loaded into MuJoCo *and* Pinocchio (:mod:`arm_clac.scenarios.payload`).
* **noise** (:class:`~arm_clac.scenarios.noise.NoiseConfig`): white Gaussian noise on the
  measured ``q``, ``q̇`` and ``q̈``, at the sensor (:mod:`arm_clac.scenarios.noise`).
* **disturbance** (:class:`~arm_clac.scenarios.disturbance.DisturbanceConfig`): an
  additive joint torque the controller does not know, sinusoids plus band-limited noise
  (:mod:`arm_clac.scenarios.disturbance`).

:class:`ScenarioPlan` is prepared once per comparison (validation, composition, θ after
the switch); :meth:`ScenarioPlan.hooks` gives each variant fresh, identically seeded noise
and disturbance sources, so every variant sees the same sequences. The simulation loop
(:func:`arm_clac.simulation.run_closed_loop`) applies the hooks; with no scenario it runs
exactly as before. :func:`~arm_clac.scenarios.payload.payload_recovery` computes the
payload metrics from a trace.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from arm_clac.errors import ConfigError
from arm_clac.scenarios.disturbance import (
    DisturbanceConfig,
    TorqueDisturbance,
    check_disturbance,
    disturbance_summary,
)
from arm_clac.scenarios.noise import NoiseConfig, SensorNoise, noise_summary
from arm_clac.scenarios.payload import (
    PayloadConfig,
    PlantSwitch,
    composed_theta,
    load_composed_robot,
    payload_recovery,
)
from arm_clac.trace import SignalSpec, Trace

if TYPE_CHECKING:
    from arm_clac.regressor import Regressor
    from arm_clac.robot import RobotModel

PAYLOAD_SWITCH = "payload switch"
"""Name of the payload switch event in traces, recordings and figures."""


@dataclass(frozen=True)
class ScenarioConfig:
    """The ``[scenario]`` table: any combination of payload, noise and disturbance.

    Attributes:
        payload: Payload change, or None.
        noise: Sensor noise, or None.
        disturbance: Torque disturbance, or None.
    """

    payload: PayloadConfig | None = None
    noise: NoiseConfig | None = None
    disturbance: DisturbanceConfig | None = None

    @property
    def active(self) -> bool:
        """Whether any scenario is set (otherwise the run is the plain comparison)."""
        return any(x is not None for x in (self.payload, self.noise, self.disturbance))

    def check_against(self, duration: float, dt: float) -> None:
        """Refuse settings that do not fit the run's time settings (ConfigError)."""
        p = self.payload
        if p is not None and not p.time < duration:
            raise ConfigError(
                f"scenario.payload.time must be < simulation.duration = {duration!r} s "
                f"(the switch must happen during the run), got {p.time!r}"
            )
        if p is not None and round(p.time / dt) < 1:
            raise ConfigError(
                f"scenario.payload.time must be at least one period dt = {dt!r} s, got {p.time!r}"
            )
        if p is not None and abs(p.time / dt - round(p.time / dt)) > 1e-9 * max(1.0, p.time / dt):
            raise ConfigError(
                f"scenario.payload.time must be a whole number of periods dt = {dt!r} s (the "
                f"plant switches at a control step), got {p.time!r}"
            )


@dataclass(frozen=True)
class ScenarioHooks:
    """What the simulation loop applies for one run (fresh sources, identical seeds).

    ``task_switches``: the plant switches of the task (a payload attached and released,
    ``reference.kind = "pick_and_place"``), besides the payload scenario's one.
    """

    plant_switch: PlantSwitch | None = None
    sensor_noise: SensorNoise | None = None
    disturbance: TorqueDisturbance | None = None
    task_switches: tuple[PlantSwitch, ...] = ()

    @property
    def plant_switches(self) -> tuple[PlantSwitch, ...]:
        """Every plant switch of the run, in step order."""
        one = (self.plant_switch,) if self.plant_switch is not None else ()
        return tuple(sorted((*one, *self.task_switches), key=lambda s: s.step))


@dataclass(frozen=True)
class ScenarioPlan:
    """A validated scenario of one comparison, prepared before the first run.

    Attributes:
        config: The ``[scenario]`` table.
        n: Number of joints.
        dt: Control period [s].
        theta_before: (p,) the nominal plant's true θ.
        theta_after: (p,) the true θ after the payload switch (= ``theta_before`` without
            a payload).
        composed: The composed robot (payload scenario), else None.
    """

    config: ScenarioConfig
    n: int
    dt: float
    theta_before: np.ndarray
    theta_after: np.ndarray
    composed: RobotModel | None = field(default=None, repr=False)

    @property
    def switch_step(self) -> int | None:
        """k_s = round(t_s/dt), or None without a payload."""
        p = self.config.payload
        return None if p is None else round(p.time / self.dt)

    def hooks(self) -> ScenarioHooks:
        """Fresh sources for one run (each variant gets the same noise and disturbance)."""
        cfg = self.config
        switch = None
        if cfg.payload is not None and self.composed is not None:
            switch = PlantSwitch(
                int(self.switch_step or 0),
                self.composed.mj_model,
                self.theta_after,
                cfg.payload.time,
            )
        noise = SensorNoise(cfg.noise, self.n, self.dt) if cfg.noise is not None else None
        dist = None
        if cfg.disturbance is not None:
            dist = TorqueDisturbance(cfg.disturbance, self.n, self.dt)
        return ScenarioHooks(switch, noise, dist)

    def signal_specs(
        self, joint_names: tuple[str, ...], param_names: tuple[str, ...]
    ) -> list[SignalSpec]:
        """Signals recorded besides the arm's (see ``arm_signal_specs`` of the loop)."""
        specs = []
        if self.config.payload is not None:
            specs.append(SignalSpec("theta_true", param_names, "", "true θ of the plant"))
        if self.config.noise is not None:
            specs.append(SignalSpec("q_measured", joint_names, "rad", "measured q (with noise)"))
        if self.config.disturbance is not None:
            specs.append(SignalSpec("disturbance", joint_names, "N·m", "disturbance torque d"))
        return specs

    def run_metrics(self, trace: Trace, diverged: bool) -> dict[str, Any]:
        """The per-run ``scenario`` block of ``metrics.json``."""
        out: dict[str, Any] = {}
        if self.config.payload is not None:
            out["payload"] = {
                "theta_true_before": [float(x) for x in self.theta_before],
                "theta_true_after": [float(x) for x in self.theta_after],
                **payload_recovery(trace, self.config.payload, diverged),
            }
        if self.config.noise is not None:
            out["noise"] = noise_summary(trace)
        if self.config.disturbance is not None:
            out["disturbance"] = disturbance_summary(trace)
        return out

    def events(self) -> dict[str, float]:
        """Scenario instants to mark (the payload switch)."""
        p = self.config.payload
        return {} if p is None else {PAYLOAD_SWITCH: p.time}

    def summary(self) -> dict[str, Any]:
        """The comparison-level ``scenario`` block of ``metrics.json``."""
        from arm_clac.config import to_mapping

        out: dict[str, Any] = {k: v for k, v in to_mapping(self.config).items() if v is not None}
        if self.config.payload is not None:
            out["payload"]["theta_true_before"] = [float(x) for x in self.theta_before]
            out["payload"]["theta_true_after"] = [float(x) for x in self.theta_after]
        return out


def prepare_scenario(
    config: ScenarioConfig,
    robot: RobotModel,
    regressor: Regressor,
    dt: float,
) -> ScenarioPlan:
    """Validate ``config`` against the arm and build what the runs need.

    Raises:
        ConfigError: settings that do not fit the arm (sizes, body, parameterisation).
        ModelError: the composed plant cannot be loaded or disagrees between engines.
    """
    n = len(robot.joint_names)
    if config.disturbance is not None:
        check_disturbance(config.disturbance, n)
    before = np.array(regressor.theta_true, dtype=float)
    after, composed = before, None
    if config.payload is not None:
        composed = load_composed_robot(robot, config.payload)
        after = composed_theta(regressor, composed)
    before.flags.writeable = False
    after.flags.writeable = False
    return ScenarioPlan(config, n, float(dt), before, after, composed)
