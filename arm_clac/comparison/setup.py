"""A validated arm comparison ready to run: the loaded arm and everything derived from it."""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from arm_clac.comparison.config import ArmExperimentConfig, RobotConfig
from arm_clac.comparison.effort import fit_effort
from arm_clac.errors import ConfigError
from arm_clac.memory import SpectralConfig
from arm_clac.param_scale import probe_scale
from arm_clac.paths import resolve_model_path
from arm_clac.probe import Probe
from arm_clac.reference import Task
from arm_clac.regressor import Regressor, make_regressor
from arm_clac.robot import RobotModel, load_robot
from arm_clac.robot.damping import armature_reason, damping_armature
from arm_clac.robot.rotor import ROTOR_REASON, rotor_armature
from arm_clac.scenarios import ScenarioPlan, prepare_scenario
from arm_clac.scenarios.payload import PayloadConfig, composed_theta, load_composed_robot
from arm_clac.task_metrics import task_excitation
from arm_clac.tuning import Tuning, arm_info, tune


@dataclass
class ArmSetup:
    """A validated comparison, ready to run: the loaded arm and everything derived.

    Attributes:
        config: The configuration.
        robot: The arm in both engines.
        regressor: Its regressor in the configured parameterisation, shared by the variants
            (runs are sequential within a process; worker processes get their own copy).
        q0: (n,) initial joint positions [rad].
        qd0: (n,) initial joint velocities [rad/s].
        theta_hat0: (p,) initial estimate.
        tuning: The derived gains when ``tuning.auto`` was on.
        scenario: The scenario plan, when a scenario is active.
        carried: The plant with the task's payload attached (``pick_and_place``), else None.
        theta_carried: (p,) its true θ, else None.
        reference_notes: How the derived reference was fitted to the arm (effort scaling,
            :mod:`arm_clac.comparison.effort`), one sentence each.
    """

    config: ArmExperimentConfig
    robot: RobotModel
    regressor: Regressor
    q0: np.ndarray
    qd0: np.ndarray
    theta_hat0: np.ndarray
    tuning: Tuning | None = None
    scenario: ScenarioPlan | None = None
    carried: RobotModel | None = None
    theta_carried: np.ndarray | None = None
    reference_notes: tuple[str, ...] = ()

    @property
    def theta_true(self) -> np.ndarray:
        """(p,) the nominal plant's true θ in the configured parameterisation."""
        return np.array(self.regressor.theta_true, dtype=float)

    @property
    def param_names(self) -> tuple[str, ...]:
        """Name of each parameter (p,)."""
        return tuple(self.regressor.param_names)

    @functools.cached_property
    def excitation(self) -> dict[str, Any]:
        """Rank and condition of the task's ``∫ Φ_f Φ_fᵀ dt`` (computed once, on first use)."""
        cfg = self.config
        sim = cfg.simulation
        return task_excitation(
            self.regressor, self.reference(), sim.dt, sim.duration, cfg.controller.a,
            cfg.estimator.rank_threshold,
        )  # fmt: skip

    def task_excitation(self) -> dict[str, Any]:
        """:attr:`excitation` (the ``phases.task`` block of every run)."""
        return self.excitation

    def reference(self) -> Task:
        """A fresh reference object for the arm."""
        sim = self.config.simulation
        return self.config.reference.build(arm_info(self.robot, sim.dt, sim.duration))


def _vector(name: str, value: tuple[float, ...] | None, n: int, default: np.ndarray) -> np.ndarray:
    if value is None:
        return default
    if len(value) != n:
        raise ConfigError(f"{name} must have {n} entries, got {len(value)}")
    return np.asarray(value, dtype=float)


def load_arm(robot: RobotConfig, dt: float) -> RobotModel:
    """Load ``robot`` for a loop at ``dt`` [s]: its rotor inertia, the armature its damping needs.

    Loads once, again with ``robot.rotor_inertia`` (:mod:`arm_clac.robot.rotor`) when it is
    set, and again with :func:`~arm_clac.robot.damping.damping_armature`'s armature when a
    joint's damping step ``dt D_j / M_jj`` then exceeds ``robot.max_damping_step``.
    """
    options: dict[str, Any] = {
        "joints": robot.joints,
        "locked_posture": robot.locked_posture,
        "friction": robot.friction,
        "coulomb_velocity": robot.coulomb_velocity,
        "self_collision": robot.self_collision,
    }
    path = resolve_model_path(robot.model)
    loaded = load_robot(path, **options)
    raises: list[tuple[dict[str, float], str]] = []
    if robot.rotor_inertia is not None:
        least = rotor_armature(robot.rotor_inertia, loaded.joint_names, robot.model)
        raises.append((least, ROTOR_REASON))
        loaded = load_robot(path, armature=raises, **options)
    armature = damping_armature(loaded, dt, robot.max_damping_step)
    if not armature:
        return loaded
    raises.append((armature, armature_reason(dt, robot.max_damping_step)))
    return load_robot(path, armature=raises, **options)


def prepare(config: ArmExperimentConfig) -> ArmSetup:
    """Load the arm, build the regressor and check every size; touches no output.

    Raises:
        ConfigError: a setting does not fit the arm (e.g. wrong length of ``initial.q0``).
        ModelError: the arm cannot be loaded or its engines disagree.
    """
    robot = load_arm(config.robot, config.simulation.dt)
    sinusoids = config.reference.settings("sinusoids")
    uses = config.reference.kind in ("sinusoids", "intermittent")
    if robot.home is not None and uses and sinusoids.centre is None:
        centre = tuple(float(x) for x in robot.home)  # the file's home keyframe, resolved
        resolved = config.reference.with_settings("sinusoids", replace(sinusoids, centre=centre))
        config = replace(config, reference=resolved)
    fit = fit_effort(robot, config)
    config = fit.config
    regressor = make_regressor(robot, config.robot.regressor)
    n, p = len(robot.joint_names), regressor.n_params
    sim = config.simulation
    reference = config.reference.build(arm_info(robot, sim.dt, sim.duration))
    tuning = None
    rates = {"dt": config.simulation.dt, "filter_bandwidth": config.controller.a}
    probe = None  # taken once: the scale and the gains both come from it
    if config.tuning.parameter_scale == "probe":  # before the gains: they are in its units
        probe = Probe.of(regressor, reference, config.tuning.probe_duration, **rates)
        scale = probe_scale(probe.gram, config.tuning.scale_floor)
        regressor.rescale(scale)
        probe = probe.rescaled(scale)
    if config.tuning.auto:
        tuning = tune(robot, regressor, reference, config.tuning, probe=probe, **rates)
        config = _apply_tuning(config, tuning)
    if isinstance(config.controller.k_q, tuple) and len(config.controller.k_q) != n:
        raise ConfigError(f"controller.k_q must have {n} entries, got {len(config.controller.k_q)}")
    carried, theta_carried = _carried(config, robot, regressor)
    q_r = reference.evaluate_many(np.zeros(1))[0][0]
    init = config.initial
    return ArmSetup(
        config=config,
        robot=robot,
        q0=_vector("initial.q0", init.q0, n, q_r),
        qd0=_vector("initial.qd0", init.qd0, n, np.zeros(n)),
        theta_hat0=_vector("initial.theta_hat0", init.theta_hat0, p, np.zeros(p)),
        regressor=regressor,
        tuning=tuning,
        scenario=prepare_scenario(config.scenario, robot, regressor, config.simulation.dt)
        if config.scenario.active
        else None,
        carried=carried,
        theta_carried=theta_carried,
        reference_notes=tuple(fit.notes()),
    )


def _carried(
    config: ArmExperimentConfig, robot: RobotModel, regressor: Regressor
) -> tuple[RobotModel | None, np.ndarray | None]:
    """The plant with the pick-and-place payload attached and its θ (else None, None)."""
    if config.reference.kind != "pick_and_place":
        return None, None
    if config.scenario.payload is not None:
        raise ConfigError(
            "reference.kind 'pick_and_place' attaches its own payload: remove scenario.payload"
        )
    s = config.reference.settings()
    try:
        payload = PayloadConfig(1.0, s.mass, s.offset, s.inertia, s.body)
        composed = load_composed_robot(robot, payload)
        theta = composed_theta(regressor, composed)
    except ConfigError as exc:
        raise ConfigError(
            str(exc).replace("scenario.payload", "reference.pick_and_place")
        ) from None
    return composed, theta


def _apply_tuning(config: ArmExperimentConfig, tuning: Tuning) -> ArmExperimentConfig:
    """``config`` with the derived gains and σ bounds, and ``tuning.auto`` off."""
    return replace(
        config,
        controller=replace(config.controller, k_q=tuning.k_q),
        adaptive_law=replace(config.adaptive_law, gamma=tuning.gamma, k_theta=tuning.k_theta),
        estimator=config.estimator.replace(
            rank_threshold=tuning.rank_threshold,
            spectral=SpectralConfig(sigma_min=tuning.sigma_min, sigma_max=tuning.sigma_max),
            periodic=replace(config.estimator.settings("periodic"), eta=tuning.eta),
        ),
        tuning=replace(config.tuning, auto=False),
    )
