"""Case A (paper §IV-A): the forgetting variants compared on a MuJoCo arm at 1 kHz.

A run of the comparison is a pure function of its :class:`ArmExperimentConfig`: the config
is validated and the robot loaded (:func:`prepare`) before anything touches the disk;
each variant then runs on a fresh plant, controller and estimator (:func:`run_variant`);
:func:`write_outputs` writes ``metrics.json``, ``config.toml``, ``<experiment>.rrd`` and
the figures into a folder.

The shipped ``experiments/case_a.toml`` is the paper's experiment: two-link arm, the
paper's 7-parameter regressor (computed from Pinocchio), variants ``none`` (A.I),
``uniform`` (A.II) and ``spectral`` (A.III).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import sys
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np

from arm_clac.adaptive_law import AdaptiveLawConfig, CompositeAdaptiveLaw
from arm_clac.cases.presentation import scenario_figure_panels, scenario_views
from arm_clac.config import dump_toml, from_mapping, load_toml, to_mapping
from arm_clac.controller import CompositeLearningController, ControllerConfig
from arm_clac.errors import ConfigError
from arm_clac.estimators import EstimatorConfig, check_variant, make_estimator
from arm_clac.figures import Panel, plot_comparison, plot_run
from arm_clac.metrics import RunMetrics, format_table, summarize_run, write_metrics
from arm_clac.outputs import check_output_dir, staged_output
from arm_clac.paths import resolve_model_path
from arm_clac.recorder import ArmGeometry, write_recording
from arm_clac.reference import Reference, ReferenceConfig
from arm_clac.regressor import Regressor, make_regressor
from arm_clac.robot import RobotModel, load_robot
from arm_clac.scenarios import ScenarioConfig, ScenarioPlan, prepare_scenario
from arm_clac.simulation import (
    ClosedLoopResult,
    DivergenceConfig,
    SimulationConfig,
    arm_signal_specs,
    run_closed_loop,
)
from arm_clac.trace import Trace
from arm_clac.tuning import Tuning, TuningConfig, joint_limits, tune

RegressorKind = Literal["paper", "base", "standard"]


@dataclass(frozen=True)
class RobotConfig:
    """Which arm, and how its dynamics are parameterised.

    Attributes:
        model: MJCF or URDF path, or the name of a shipped asset (``two_link_arm.xml``).
        regressor: ``paper`` (the paper's 7 parameters, two-link arm only), ``base``
            (identifiable combinations) or ``standard`` (10 per body + friction).
        joints: Joints to control; None: every non-mimic joint (the rest are locked).
        locked_posture: Position [rad or m] of locked joints by name; others at 0 (or
            mid-range when 0 is outside the range).
    """

    model: str = "two_link_arm.xml"
    regressor: RegressorKind = "paper"
    joints: tuple[str, ...] | None = None
    locked_posture: dict[str, float] | None = None

    def __post_init__(self) -> None:
        if self.regressor not in ("paper", "base", "standard"):
            raise ConfigError(
                f"unknown robot.regressor {self.regressor!r}; choose one of: base, paper, standard"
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
    """

    recording: bool = True
    figures: bool = True
    pose_rate: float = 50.0


@dataclass(frozen=True)
class ArmExperimentConfig:
    """Everything a forgetting-variant comparison on an arm depends on.

    Attributes:
        experiment: Name of the experiment (output file names, metrics).
        variants: LRE variants to compare, in order (registry names).
        robot: The arm and its parameterisation.
        simulation: Duration, control period, plant integrator.
        controller: Feedback gains and regression filter.
        adaptive_law: γ, k_θ, μ and the discretisation of the θ̂ update.
        estimator: σ_min, σ_max, β, ε, ... of the LRE variants.
        reference: The joint reference.
        initial: Initial state and estimate.
        divergence: Bounds that stop a diverging run.
        output: Recording and figures.
        scenario: Payload change, sensor noise, torque disturbance (:mod:`arm_clac.scenarios`);
            default none: the plain comparison.
        tuning: Derive gains and σ bounds from the arm (:mod:`arm_clac.tuning`).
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

    def __post_init__(self) -> None:
        if not self.variants:
            raise ConfigError("variants must name at least one LRE variant")
        for v in self.variants:
            check_variant(v, "variant")
        self.scenario.check_against(self.simulation.duration, self.simulation.dt)
        if len(set(self.variants)) != len(self.variants):
            raise ConfigError(f"variants must not repeat, got {list(self.variants)}")
        if not self.experiment.replace("_", "").replace("-", "").isalnum():
            raise ConfigError(
                f"experiment must be letters, digits, '_' or '-', got {self.experiment!r}"
            )


def load_config(path: str | Path) -> ArmExperimentConfig:
    """Parse and validate an arm-comparison TOML file (errors name the file and the key)."""
    data = load_toml(path)
    try:
        return from_mapping(ArmExperimentConfig, data)
    except ConfigError as exc:
        raise ConfigError(f"{Path(path).name}: {exc}") from None


def with_overrides(config: ArmExperimentConfig, **changes: Any) -> ArmExperimentConfig:
    """A copy of ``config`` with dotted-path overrides, e.g. ``{"simulation.duration": 5}``.

    Each override is re-validated through :func:`~arm_clac.config.from_mapping`.
    """
    data = to_mapping(config)
    for dotted, value in changes.items():
        node = data
        *parents, leaf = dotted.split(".")
        for key in parents:
            node = node[key]
        node[leaf] = value
    return from_mapping(ArmExperimentConfig, _drop_none(data))


def _drop_none(data: dict[str, Any]) -> dict[str, Any]:
    return {
        k: _drop_none(v) if isinstance(v, dict) else v for k, v in data.items() if v is not None
    }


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
    """

    config: ArmExperimentConfig
    robot: RobotModel
    regressor: Regressor
    q0: np.ndarray
    qd0: np.ndarray
    theta_hat0: np.ndarray
    tuning: Tuning | None = None
    scenario: ScenarioPlan | None = None

    @property
    def theta_true(self) -> np.ndarray:
        """(p,) the nominal plant's true θ in the configured parameterisation."""
        return np.array(self.regressor.theta_true, dtype=float)

    @property
    def param_names(self) -> tuple[str, ...]:
        """Name of each parameter (p,)."""
        return tuple(self.regressor.param_names)

    def reference(self) -> Reference:
        """A fresh reference object for the arm."""
        return self.config.reference.build(len(self.robot.joint_names), joint_limits(self.robot))


def _vector(name: str, value: tuple[float, ...] | None, n: int, default: np.ndarray) -> np.ndarray:
    if value is None:
        return default
    if len(value) != n:
        raise ConfigError(f"{name} must have {n} entries, got {len(value)}")
    return np.asarray(value, dtype=float)


def prepare(config: ArmExperimentConfig) -> ArmSetup:
    """Load the arm, build the regressor and check every size; touches no output.

    Raises:
        ConfigError: a setting does not fit the arm (e.g. wrong length of ``initial.q0``).
        ModelError: the arm cannot be loaded or its engines disagree.
    """
    robot = load_robot(
        resolve_model_path(config.robot.model),
        joints=config.robot.joints,
        locked_posture=config.robot.locked_posture,
    )
    regressor = make_regressor(robot, config.robot.regressor)
    n, p = len(robot.joint_names), regressor.n_params
    reference = config.reference.build(n, joint_limits(robot))
    tuning = None
    if config.tuning.auto:
        tuning = tune(
            robot,
            regressor,
            reference,
            config.tuning,
            dt=config.simulation.dt,
            filter_bandwidth=config.controller.a,
            gamma=config.adaptive_law.gamma,
        )
        config = _apply_tuning(config, tuning)
    if isinstance(config.controller.k_q, tuple) and len(config.controller.k_q) != n:
        raise ConfigError(f"controller.k_q must have {n} entries, got {len(config.controller.k_q)}")
    q_r, qd_r, qdd_r = np.zeros(n), np.zeros(n), np.zeros(n)
    reference.evaluate(0.0, q_r, qd_r, qdd_r)
    init = config.initial
    return ArmSetup(
        config=config,
        robot=robot,
        q0=_vector("initial.q0", init.q0, n, q_r),
        qd0=_vector("initial.qd0", init.qd0, n, np.zeros(n)),
        theta_hat0=_vector("initial.theta_hat0", init.theta_hat0, p, np.zeros(p)),
        regressor=regressor,
        tuning=tuning,
        scenario=prepare_scenario(
            config.scenario, robot, regressor, config.robot.regressor, config.simulation.dt
        )
        if config.scenario.active
        else None,
    )


def _apply_tuning(config: ArmExperimentConfig, tuning: Tuning) -> ArmExperimentConfig:
    """``config`` with the derived gains and σ bounds, and ``tuning.auto`` off."""
    return replace(
        config,
        controller=replace(config.controller, k_q=tuning.k_q),
        adaptive_law=replace(config.adaptive_law, k_theta=tuning.k_theta),
        estimator=replace(
            config.estimator,
            sigma_min=tuning.sigma_min,
            sigma_max=tuning.sigma_max,
            rank_threshold=tuning.rank_threshold,
            eta=tuning.eta,
        ),
        tuning=replace(config.tuning, auto=False),
    )


@dataclass(frozen=True)
class VariantResult:
    """One variant's run: its closed-loop result and its metrics."""

    variant: str
    result: ClosedLoopResult
    metrics: RunMetrics


def run_variant(
    setup: ArmSetup, variant: str, progress: Callable[[float], None] | None = None
) -> VariantResult:
    """Run one LRE variant on a fresh plant, controller and estimator."""
    cfg = setup.config
    dt = cfg.simulation.dt
    p = len(setup.theta_true)
    estimator = make_estimator(variant, p, cfg.estimator, dt=dt)
    plan = setup.scenario
    floor = cfg.estimator.noise_floor if variant == "spectral" else 0.0  # Remark 7: spectral
    law = CompositeAdaptiveLaw(p, dt, cfg.adaptive_law, setup.theta_hat0, noise_floor=floor)
    controller = CompositeLearningController(
        setup.regressor, setup.reference(), estimator, law, cfg.controller, dt
    )
    robot = setup.robot
    result = run_closed_loop(
        robot.mj_model,
        robot.mj_qpos_index,
        robot.mj_dof_index,
        np.array([robot.mj_model.joint(j).id for j in robot.joint_names]),
        controller,
        setup.theta_true,
        setup.q0,
        setup.qd0,
        cfg.simulation,
        cfg.divergence,
        arm_signal_specs(robot.joint_names, setup.param_names)
        + (plan.signal_specs(robot.joint_names, setup.param_names) if plan else []),
        progress,
        events={**cfg.reference.events, **(plan.events() if plan else {})},
        scenario=plan.hooks() if plan else None,
    )
    trace = result.trace
    div = result.divergence
    theta_final = trace["theta_true"][-1] if "theta_true" in trace.signals else setup.theta_true
    metrics = summarize_run(
        time=trace.time,
        tracking_error=trace["error"],
        eigenvalues=trace["eigenvalues"],
        excitation_matrix_final=np.array(estimator.W),
        theta_true=setup.theta_true if plan is None else plan.theta_after,
        theta_hat_final=trace["theta_hat"][-1],
        threshold=cfg.estimator.rank_threshold,
        wall_time=result.wall_time,
        divergence_time=None if div is None else div.time,
        divergence_reason=None if div is None else div.reason,
        extra={
            "variant": variant,
            "loop": result.loop,
            "max_step_growth": controller.max_step_growth,
            "steps": len(trace) - 1,
            "saturated_samples": int(
                np.sum(np.any(np.abs(trace["tau"]) > robot.effort_limits, axis=1))
            ),
            # ‖Z − W θ‖ of the final LRE: round-off when every sample was exact.
            "lre_residual_final": float(np.linalg.norm(estimator.Z - estimator.W @ theta_final)),
        },
    )
    if plan is not None:
        metrics.extra["scenario"] = plan.run_metrics(trace, diverged=div is not None)
    return VariantResult(variant, result, metrics)


RECORDING_VIEWS: tuple[tuple[str, ...], ...] = (
    ("q", "q_ref"),
    ("error",),
    ("tau",),
    ("eigenvalues",),
    ("rank",),
    ("theta_hat", "theta_true"),
    ("param_error",),
    ("H_hat", "H"),
)
"""The recording's plots: each overlays these signals of every variant."""


def figure_panels(p: int) -> list[Panel]:
    """The paper's Figs. 7–9 layout: q and q_r, e, τ, λ_min/λ_max(W), Ĥ vs H."""
    return [
        Panel(("q",), reference=("q_ref",), title="joint angles q (solid) and q_r (dashed)"),
        Panel(("error",), title="tracking error e"),
        Panel(("tau",), title="torque τ"),
        Panel(("eigenvalues",), components=(0, p - 1), title="λ_min and λ_max of W"),
        Panel(("H_hat",), reference=("H",), title="Ĥ (solid) and H (dashed)"),
        Panel(("param_error",), title="‖θ̃‖ on the excited / unexcited subspace"),
    ]


def write_outputs(
    out: Path, setup: ArmSetup, results: dict[str, VariantResult], *, jobs: int = 1
) -> dict[str, Any]:
    """Write metrics, resolved config, recording and figures of a comparison into ``out``.

    With ``jobs > 1`` the figures are drawn in forked worker processes while this one
    writes the recording (the files do not depend on ``jobs``).
    """
    cfg = setup.config
    name = cfg.experiment
    runs = {v: r.metrics for v, r in results.items()}
    data = write_metrics(
        out / "metrics.json",
        experiment=name,
        dt=cfg.simulation.dt,
        duration=cfg.simulation.duration,
        runs=runs,
        extra={
            "robot": str(setup.robot.path),
            "joints": list(setup.robot.joint_names),
            "regressor": cfg.robot.regressor,
            "param_names": list(setup.param_names),
            "sigma_max": cfg.estimator.sigma_max,
            "locked_joints": dict(
                zip(setup.robot.locked_joints, setup.robot.locked_posture, strict=True)
            ),
            "model_notes": list(setup.robot.notes),
            "tuning": None if setup.tuning is None else setup.tuning.as_dict(),
            **({"scenario": setup.scenario.summary()} if setup.scenario else {}),
        },
    )
    (out / "config.toml").write_text(dump_toml(to_mapping(cfg)))
    traces = {v: r.result.trace for v, r in results.items()}
    figures: list[tuple[Callable[..., None], tuple[Any, ...]]] = []
    if cfg.output.figures:
        p = len(setup.theta_true)
        panels = figure_panels(p) + (
            scenario_figure_panels(setup.scenario) if setup.scenario else []
        )
        for v, trace in traces.items():
            figures.append((plot_run, (out / f"{name}_{v}.png", trace, panels, f"{name}: {v}")))
        figures.append((plot_comparison, (out / f"{name}_eigenvalues.png", traces, "eigenvalues")))
    pool = None
    if jobs > 1 and len(figures) > 1 and "fork" in mp.get_all_start_methods():
        pool = ProcessPoolExecutor(
            max_workers=min(jobs, len(figures)), mp_context=mp.get_context("fork")
        )
    try:
        pending = [pool.submit(f, *args) for f, args in figures] if pool is not None else []
        _write_recording(out, setup, traces, results)
        if pool is None:
            for f, args in figures:
                f(*args)
        for future in pending:
            future.result()
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    return data


def _write_recording(
    out: Path, setup: ArmSetup, traces: dict[str, Trace], results: dict[str, VariantResult]
) -> None:
    """The comparison's ``<experiment>.rrd`` (when ``output.recording``)."""
    cfg = setup.config
    name = cfg.experiment
    if cfg.output.recording:
        write_recording(
            out / f"{name}.rrd",
            f"arm_clac_{name}",
            traces,
            arm=ArmGeometry(points={v: r.result.arm_points for v, r in results.items()}),
            overlay=RECORDING_VIEWS + (scenario_views(setup.scenario) if setup.scenario else ()),
            static={}
            if setup.scenario and setup.scenario.config.payload
            else {"theta_true": setup.theta_true},
            pose_rate=cfg.output.pose_rate,
        )


class Progress:
    """A one-line progress bar on stderr (silent when disabled or not a terminal)."""

    def __init__(self, label: str, enabled: bool) -> None:
        self.label = label
        self.enabled = enabled and sys.stderr.isatty()
        self._last = -1

    def __call__(self, fraction: float) -> None:
        """Show ``fraction`` ∈ [0, 1] done."""
        if not self.enabled:
            return
        pct = int(100 * fraction)
        if pct == self._last:
            return
        self._last = pct
        bar = "#" * (pct // 4)
        end = "\n" if pct >= 100 else ""
        sys.stderr.write(f"\r{self.label:<12} [{bar:<25}] {pct:3d}%{end}")
        sys.stderr.flush()


_WORKER_SETUP: ArmSetup | None = None
"""The comparison a worker process of :func:`run_variants` runs (set once per worker)."""


def _init_worker(setup: ArmSetup) -> None:
    global _WORKER_SETUP
    _WORKER_SETUP = setup


def _run_in_worker(variant: str) -> VariantResult:
    if _WORKER_SETUP is None:  # pragma: no cover - the initializer always runs first
        raise RuntimeError("worker has no comparison to run")
    return run_variant(_WORKER_SETUP, variant)


def default_jobs(n_variants: int) -> int:
    """Worker processes used by default: one per variant, at most one per CPU core."""
    return max(1, min(n_variants, os.cpu_count() or 1))


def run_variants(
    setup: ArmSetup, *, jobs: int = 1, progress: bool = False
) -> dict[str, VariantResult]:
    """Run every variant of ``setup``, in ``jobs`` worker processes when ``jobs > 1``.

    Each variant is a pure function of the setup, so the results do not depend on
    ``jobs`` (only the wall-clock fields do: parallel runs share the machine). Workers
    are forked, inheriting the loaded arm; on platforms without ``fork`` the variants run
    one after the other.
    """
    variants = setup.config.variants
    if jobs <= 1 or len(variants) <= 1 or "fork" not in mp.get_all_start_methods():
        return {v: run_variant(setup, v, Progress(v, progress)) for v in variants}
    results: dict[str, VariantResult] = {}
    with ProcessPoolExecutor(
        max_workers=min(jobs, len(variants)),
        mp_context=mp.get_context("fork"),
        initializer=_init_worker,
        initargs=(setup,),
    ) as pool:
        futures = {pool.submit(_run_in_worker, v): v for v in variants}
        for future in as_completed(futures):
            result = future.result()
            results[result.variant] = result
            if progress and sys.stderr.isatty():
                sys.stderr.write(f"{result.variant:<12} done ({result.metrics.status})\n")
    return {v: results[v] for v in variants}


def run_comparison(
    config: ArmExperimentConfig,
    out: Path,
    *,
    overwrite: bool = False,
    progress: bool = False,
    jobs: int = 1,
    source: str | Path | None = None,
) -> tuple[dict[str, Any], str]:
    """Run every variant of ``config`` and write the outputs into the folder ``out``.

    Everything is validated (config, arm, output folder) before the first run; the outputs
    are staged and moved into ``out`` only when complete.

    Args:
        config: The comparison.
        out: Output folder (must be absent or empty unless ``overwrite``).
        overwrite: Replace a non-empty ``out``.
        progress: Show progress on stderr (when it is a terminal).
        jobs: Worker processes for the variants (:func:`run_variants`).
        source: The config file ``config`` was read from: named in the errors of
            :func:`prepare` (those that need the arm, e.g. a ``k_q`` of the wrong length).

    Returns:
        The metrics object written to ``metrics.json`` and the summary table.
    """
    try:
        setup = prepare(config)
    except ConfigError as exc:
        if source is None or str(exc).startswith(f"{Path(source).name}:"):
            raise
        raise ConfigError(f"{Path(source).name}: {exc}") from None
    check_output_dir(out, overwrite)
    with staged_output(out, overwrite) as stage:
        results = run_variants(setup, jobs=jobs, progress=progress)
        data = write_outputs(stage, setup, results, jobs=jobs)
    return data, format_table({v: r.metrics for v, r in results.items()})


__all__ = [
    "ArmExperimentConfig",
    "ArmSetup",
    "InitialConfig",
    "OutputConfig",
    "RobotConfig",
    "VariantResult",
    "load_config",
    "prepare",
    "run_comparison",
    "run_variant",
    "run_variants",
    "with_overrides",
    "write_outputs",
]
