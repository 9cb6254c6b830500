"""The configuration of an arm comparison (Case A and ``compare``): typed, validated, TOML."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from arm_clac.config import (
    check_choice,
    check_positive,
    fields_to_mapping,
    from_fields,
    from_mapping,
    load_toml,
    set_dotted,
    to_mapping,
)
from arm_clac.controller import ControllerConfig
from arm_clac.errors import ConfigError
from arm_clac.laws import AdaptiveLawConfig
from arm_clac.paths import experiment
from arm_clac.plant import SimulationConfig
from arm_clac.plugins import check_plugin_list, load_plugins
from arm_clac.reference import REFERENCES, ReferenceConfig
from arm_clac.regressor import REGRESSORS
from arm_clac.robot.damping import DEFAULT_MAX_DAMPING_STEP
from arm_clac.robot.friction import DEFAULT_COULOMB_VELOCITY
from arm_clac.robot.rotor import check_rotor_inertia
from arm_clac.scenarios import ScenarioConfig
from arm_clac.simulation import DivergenceConfig
from arm_clac.tuning import TuningConfig
from arm_clac.variants import EstimatorConfig, check_variant

RegressorKind = str
"""A key of :data:`arm_clac.regressor.REGRESSORS`: ``paper``, ``base``, ``standard`` or a
plugin's (``REGRESSORS["mine"] = MyRegressor``)."""


@dataclass(frozen=True)
class RobotConfig:
    """Which arm, and how its dynamics are parameterised.

    Attributes:
        model: MJCF or URDF path, or the name of a shipped asset (``two_link_arm.xml``).
        regressor: ``paper`` (the paper's 7 parameters, two-link arm only), ``base``
            (identifiable combinations), ``standard`` (10 per body + friction), or a
            plugin's key of :data:`arm_clac.regressor.REGRESSORS`.
        joints: Joints to control; None: every non-mimic joint (the rest are locked).
        locked_posture: Position [rad or m] of locked joints by name; others at the
            file's home keyframe, else 0 (or mid-range when 0 is outside the range).
        friction: ``model``: an MJCF's dry friction (``frictionloss``) stays in the plant
            and the regressor gets a Coulomb column; ``ignore``: it is dropped from the
            plant (noted in ``model_notes``).
        coulomb_velocity: Smoothing speed v_s [rad/s or m/s] of the Coulomb column
            ``f_c tanh(q̇/v_s)``.
        self_collision: Simulate contacts between the arm's own geoms; False (default,
            the arm-only benchmark): contacts off, noted in ``model_notes``.
        max_damping_step: Largest ``dt D_j / M_jj`` a joint's own damping may take per
            control period; a joint beyond it gets the armature that brings it there, a
            model change noted in ``model_notes`` (:mod:`arm_clac.robot.damping`).
            ``inf``: the file's armature as it is.
        rotor_inertia: Least armature [kg·m² or kg] of every controlled joint (a number) or
            by joint name (a table): the rotor inertia reflected through the gear, which
            URDF cannot state; a joint whose file states less is raised to it, a model
            change noted in ``model_notes`` (:mod:`arm_clac.robot.rotor`). None: the file's.
    """

    model: str = "two_link_arm.xml"
    regressor: RegressorKind = "paper"
    joints: tuple[str, ...] | None = None
    locked_posture: dict[str, float] | None = None
    friction: Literal["model", "ignore"] = "model"
    coulomb_velocity: float = DEFAULT_COULOMB_VELOCITY
    self_collision: bool = False
    max_damping_step: float = DEFAULT_MAX_DAMPING_STEP
    rotor_inertia: float | dict[str, float] | None = None

    def __post_init__(self) -> None:
        check_choice("robot.friction", self.friction, ("model", "ignore"))
        check_rotor_inertia(self.rotor_inertia)
        h = self.max_damping_step
        if isinstance(h, bool) or not isinstance(h, int | float) or not h > 0:  # NaN fails
            raise ConfigError(
                f"robot.max_damping_step must be a number > 0 (inf keeps the file's armature), "
                f"got {h!r}"
            )
        check_positive("robot.coulomb_velocity", self.coulomb_velocity)
        if self.regressor not in REGRESSORS:
            raise ConfigError(
                f"unknown robot.regressor {self.regressor!r}; choose one of: "
                f"{', '.join(sorted(REGRESSORS))}"
            )


@dataclass(frozen=True)
class InitialConfig:
    """Initial conditions the paper leaves open.

    Attributes:
        q0: Initial joint positions [rad]; None: the reference's ``q_r(0)``.
        qd0: Initial joint velocities [rad/s]; None: zero.
        theta_hat0: Initial estimate θ̂(0); None: zero.
    """

    q0: tuple[float, ...] | None = None
    qd0: tuple[float, ...] | None = None
    theta_hat0: tuple[float, ...] | None = None


@dataclass(frozen=True)
class OutputConfig:
    """What is written besides ``metrics.json`` and ``config.toml``.

    Attributes:
        recording: Write the Rerun recording ``<experiment>.rrd``.
        figures: Write the PNG figures.
        pose_rate: Rate [Hz] at which the arm's 3-D pose is logged to Rerun.
        signal_rate: Rate [Hz] of the recorded signals (file, live stream, overview),
            at most 1/dt; ``"auto"``: the control rate while the estimated recording
            stays under :data:`~arm_clac.recorder.budget.AUTO_BUDGET` bytes, else the
            largest rate 1/(k·dt) that fits (:mod:`arm_clac.comparison.recording`).
    """

    recording: bool = True
    figures: bool = True
    pose_rate: float = 50.0
    signal_rate: float | Literal["auto"] = "auto"

    def __post_init__(self) -> None:
        check_positive("output.pose_rate", self.pose_rate)
        if self.signal_rate != "auto":
            check_positive("output.signal_rate", self.signal_rate)


@dataclass(frozen=True)
class ArmExperimentConfig:
    """Everything a forgetting-variant comparison on an arm depends on.

    Attributes:
        experiment: Name of the experiment (output file names, metrics).
        variants: Variants to compare, in order: ``MEMORY`` or ``MEMORY+LAW``
            (:mod:`arm_clac.variants`).
        robot: The arm and its parameterisation.
        simulation: Duration, control period, plant integrator.
        controller: Feedback gains and regression filter.
        adaptive_law: γ, k_θ, μ and the discretisation of the θ̂ update.
        estimator: ε and each memory's own settings (``[estimator.NAME]`` tables).
        reference: The joint reference.
        initial: Initial state and estimate.
        divergence: Bounds that stop a diverging run.
        output: Recording and figures.
        scenario: Payload change, sensor noise, torque disturbance (:mod:`arm_clac.scenarios`);
            default none: the plain comparison.
        tuning: Derive gains and σ bounds from the arm (:mod:`arm_clac.tuning`).
        plugins: Modules imported before the rest of the config is read, to register
            the components it names (:mod:`arm_clac.plugins`).
    """

    experiment: str = "case_a"
    variants: tuple[str, ...] = ("none", "uniform", "spectral")
    robot: RobotConfig = field(default_factory=RobotConfig)
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    adaptive_law: AdaptiveLawConfig = field(default_factory=AdaptiveLawConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    reference: ReferenceConfig = field(default_factory=ReferenceConfig)
    initial: InitialConfig = field(default_factory=InitialConfig)
    divergence: DivergenceConfig = field(default_factory=DivergenceConfig)
    output: OutputConfig = field(default_factory=OutputConfig)
    scenario: ScenarioConfig = field(default_factory=ScenarioConfig)
    tuning: TuningConfig = field(default_factory=TuningConfig)
    plugins: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        check_plugin_list(self.plugins, "plugins")
        if not self.variants:
            raise ConfigError("variants must name at least one LRE variant")
        for v in self.variants:
            check_variant(v, self.estimator, self.simulation.dt, self.adaptive_law)
        self.scenario.check_against(self.simulation.duration, self.simulation.dt)
        rate, dt = self.output.signal_rate, self.simulation.dt
        if rate != "auto" and rate * dt > 1.0 + 1e-9:
            raise ConfigError(
                f"output.signal_rate must be at most 1/simulation.dt = {1.0 / dt:g} Hz "
                f'(or "auto"), got {rate:g}'
            )
        if len(set(self.variants)) != len(self.variants):
            raise ConfigError(f"variants must not repeat, got {list(self.variants)}")
        if not self.experiment.replace("_", "").replace("-", "").isalnum():
            raise ConfigError(
                f"experiment must be letters, digits, '_' or '-', got {self.experiment!r}"
            )

    @classmethod
    def from_table(cls, data: Mapping[str, Any], where: str) -> ArmExperimentConfig:
        """Import the table's ``plugins`` first, then read its fields (they may name them)."""
        key = "plugins" if where == cls.__name__ else f"{where}.plugins"
        load_plugins(check_plugin_list(data.get("plugins", ()), key), key)
        return from_fields(cls, data, "" if where == cls.__name__ else where)

    def to_table(self) -> dict[str, Any]:
        """The resolved config's table (``plugins`` only when there are some)."""
        table = fields_to_mapping(self)
        if not self.plugins:
            del table["plugins"]
        return table


def load_config(path: str | Path) -> ArmExperimentConfig:
    """Parse and validate an arm-comparison TOML file (errors name the file and the key)."""
    data = load_toml(path)
    table = data.get("reference")
    source = table.get("file") if isinstance(table, dict) else None
    if isinstance(source, dict) and isinstance(source.get("path"), str) and source["path"]:
        source["path"] = str(Path(path).parent / Path(source["path"]).expanduser())  # beside it
    try:
        return from_mapping(ArmExperimentConfig, data)
    except ConfigError as exc:
        raise ConfigError(f"{Path(path).name}: {exc}") from None


def with_overrides(config: ArmExperimentConfig, **changes: Any) -> ArmExperimentConfig:
    """A copy of ``config`` with dotted-path overrides, e.g. ``{"simulation.duration": 5}``.

    ``plugins`` is added to the config's list (``--plugin``), not replacing it.

    Each override is re-validated through :func:`~arm_clac.config.from_mapping`.
    """
    data = to_mapping(config)
    for dotted, value in changes.items():
        if dotted == "plugins":  # added to the config's own, in order, each once
            value = list(dict.fromkeys([*config.plugins, *check_plugin_list(value, "plugins")]))
        set_dotted(data, dotted, value, "override")
    return from_mapping(ArmExperimentConfig, _drop_none(data))


def _drop_none(data: dict[str, Any]) -> dict[str, Any]:
    return {
        k: _drop_none(v) if isinstance(v, dict) else v for k, v in data.items() if v is not None
    }


def resolve_config(
    config: str | Path | ArmExperimentConfig, seed: int | None = None
) -> ArmExperimentConfig:
    """The validated config of a shipped name, a TOML path or a config, with ``seed`` set.

    Raises:
        ConfigError: an unknown name, a bad file or value (one line naming it).
    """
    if not isinstance(config, ArmExperimentConfig):
        path = Path(config)
        if not path.is_file():
            name = str(config)
            path = experiment(name if name.endswith(".toml") else f"{name}.toml")
        config = load_config(path)
    if seed is not None:
        changes: dict[str, Any] = {}
        if REFERENCES[config.reference.kind].seeded:
            changes["reference.seed"] = seed
        if config.scenario.noise is not None:
            changes["scenario.noise.seed"] = seed
        config = with_overrides(config, **changes)
    if not isinstance(config, ArmExperimentConfig):  # pragma: no cover - typed above
        raise ConfigError("config must be a name, a path or an ArmExperimentConfig")
    return config
