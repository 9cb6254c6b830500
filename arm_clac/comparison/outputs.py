"""What an arm comparison writes: metrics, resolved config, the Rerun recording, figures."""

from __future__ import annotations

import sys
import uuid
from collections.abc import Callable, Mapping
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from arm_clac.comparison.config import ArmExperimentConfig
from arm_clac.comparison.recording import RecordingRate, overview_plots, setup_rate
from arm_clac.comparison.run import FailedVariant, VariantResult, run_variants
from arm_clac.comparison.setup import ArmSetup, prepare
from arm_clac.config import dump_toml, to_mapping
from arm_clac.errors import ConfigError, OutputError
from arm_clac.figures import Panel, plot_comparison, plot_run
from arm_clac.metrics import RunMetrics, format_table, write_metrics
from arm_clac.outputs import check_output_dir, staged_output
from arm_clac.recorder import ArmGeometry, write_recording
from arm_clac.recorder.live import LiveTarget
from arm_clac.robot import RobotModel
from arm_clac.robot.rotor import rotor_hint
from arm_clac.scenarios import ScenarioPlan
from arm_clac.trace import Trace
from arm_clac.workers import Failure, can_fork, run_tasks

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


def scenario_views(plan: ScenarioPlan) -> tuple[tuple[str, ...], ...]:
    """The recording views a scenario adds: measured vs true q, the disturbance."""
    views: list[tuple[str, ...]] = []
    if plan.config.noise is not None:
        views.append(("q_measured", "q"))
    if plan.config.disturbance is not None:
        views.append(("disturbance",))
    return tuple(views)


def scenario_figure_panels(plan: ScenarioPlan) -> list[Panel]:
    """The panels a scenario adds to each run's figure: the disturbance torque.

    (Here, not in :mod:`arm_clac.scenarios`: the scenarios hold no viewer or figure layout.)
    """
    if plan.config.disturbance is None:
        return []
    return [Panel(("disturbance",), title="disturbance torque d")]


def write_outputs(
    out: Path,
    setup: ArmSetup,
    results: dict[str, VariantResult | FailedVariant],
    *,
    jobs: int = 1,
    rate: RecordingRate | None = None,
) -> dict[str, Any]:
    """Write metrics, resolved config, recording and figures of a comparison into ``out``.

    ``rate``: the recording's signal rate (None: :func:`setup_rate` of ``setup``); it is
    recorded in ``metrics.json`` as ``signal_rate`` [Hz] and ``signal_stride``.

    With ``jobs > 1`` the figures are drawn in forked worker processes while this one
    writes the recording (the files do not depend on ``jobs``). A failed run (no trace) is
    in ``metrics.json`` only.
    """
    cfg = setup.config
    name = cfg.experiment
    runs = {v: r.metrics for v, r in results.items()}
    rate = rate or setup_rate(setup)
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
            "regression": cfg.controller.regression,
            "param_names": list(setup.param_names),
            "parameter_scale": _parameter_scale(cfg, setup),
            "sigma_max": cfg.estimator.settings("spectral").sigma_max,
            "locked_joints": dict(
                zip(setup.robot.locked_joints, setup.robot.locked_posture, strict=True)
            ),
            "model_notes": list(setup.robot.notes),
            "model_hints": model_hints(setup),
            "reference_notes": list(setup.reference_notes),
            **_plant_limits(setup.robot),
            "tuning": None if setup.tuning is None else setup.tuning.as_dict(),
            **({"scenario": setup.scenario.summary()} if setup.scenario else {}),
            "signal_rate": rate.rate,
            "signal_stride": rate.stride,
        },
    )
    (out / "config.toml").write_text(dump_toml(to_mapping(cfg)))
    finished = {v: r.result for v, r in results.items() if r.result is not None}
    traces = {v: r.trace for v, r in finished.items()}
    figures: list[tuple[Callable[..., None], tuple[Any, ...]]] = []
    if cfg.output.figures:
        p = len(setup.theta_true)
        panels = figure_panels(p) + (
            scenario_figure_panels(setup.scenario) if setup.scenario else []
        )
        for v, trace in traces.items():
            figures.append((plot_run, (out / f"{name}_{v}.png", trace, panels, f"{name}: {v}")))
        if traces:
            figures.append(
                (plot_comparison, (out / f"{name}_eigenvalues.png", traces, "eigenvalues"))
            )
    if jobs > 1 and len(figures) > 1 and can_fork():  # drawn while the recording is written
        tasks: list[Callable[[], Any]] = [
            partial(_write_recording, out, setup, traces, finished, rate.rate, runs)
        ]
        tasks += [partial(f, *args) for f, args in figures]
        for outcome in run_tasks(_call, tasks, min(jobs, len(tasks))):
            if isinstance(outcome, Failure):
                raise OutputError(f"{out}: a figure was not drawn: {outcome.reason}")
    else:
        _write_recording(out, setup, traces, finished, rate.rate, runs)
        for f, args in figures:
            f(*args)
    return data


def _call(task: Callable[[], Any]) -> Any:
    return task()


def _write_recording(
    out: Path,
    setup: ArmSetup,
    traces: dict[str, Trace],
    results: dict[str, Any],
    signal_rate: float,
    metrics: dict[str, RunMetrics] | None = None,
) -> None:
    """The comparison's ``<experiment>.rrd`` (when ``output.recording``).

    Its signals and overview lines are recorded at ``signal_rate`` [Hz].

    Overview: ‖e‖, log10 ‖e‖, λ_min/λ_max(W), rank W, ‖θ̃_e‖, ‖θ̃_u‖ (one line per
    variant), the arms, the metrics table and the parameters θ1…θp; then a tab per variant.
    """
    from arm_clac.recorder.overview import (
        diverged_runs,
        parameter_labels,
        parameters_markdown,
        summary_markdown,
    )
    from arm_clac.task_metrics import phases_markdown

    cfg = setup.config
    name = cfg.experiment
    if not (cfg.output.recording and traces):
        return
    metrics = metrics or {v: r.metrics for v, r in results.items()}
    p = len(setup.theta_true)
    write_recording(
        out / f"{name}.rrd",
        f"arm_clac_{name}",
        traces,
        arm=ArmGeometry(points={v: r.arm_points for v, r in results.items()}),
        overlay=RECORDING_VIEWS
        + (scenario_views(setup.scenario) if setup.scenario else ())
        + ((("phase",),) if any("phase" in t.signals for t in traces.values()) else ()),
        static={}
        if (setup.scenario and setup.scenario.config.payload) or setup.carried is not None
        else {"theta_true": setup.theta_true},
        pose_rate=cfg.output.pose_rate,
        signal_rate=signal_rate,
        overview=overview_plots(),
        diverged=diverged_runs(metrics),
        documents={
            "summary": summary_markdown(f"{name}: {len(metrics)} variants", metrics),
            "parameters": parameters_markdown(
                setup.param_names, setup.regressor.param_descriptions, setup.regressor.symbols
            ),
            "phases": phases_markdown(
                {v: m.extra["phases"] for v, m in metrics.items() if "phases" in m.extra}
            ),
        },
        labels={
            "theta_hat": parameter_labels(p, True),
            "theta_true": parameter_labels(p, False),
            "q_ref": tuple(f"{j} q_r" for j in setup.robot.joint_names),
            "H": tuple(f"{j} H" for j in setup.robot.joint_names),
            "H_hat": tuple(f"{j} Ĥ" for j in setup.robot.joint_names),
        },
        references=("q_ref", "H", "theta_true"),
    )


def run_comparison(
    config: ArmExperimentConfig,
    out: Path,
    *,
    overwrite: bool = False,
    progress: bool = False,
    jobs: int = 1,
    source: str | Path | None = None,
    live: str | None = None,
    controllers: Mapping[str, object] | None = None,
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
        live: A Rerun viewer's gRPC URL: every run streams its samples there while it runs
            (:class:`~arm_clac.recorder.live.LiveStream`, one recording for all runs).
        controllers: Variant name → a controller instance to run under that name
            (:func:`arm_clac.env.compare`).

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
    rate = setup_rate(setup)
    with staged_output(out, overwrite) as stage:
        target = None
        if live is not None:
            runs = tuple(config.variants)
            target = LiveTarget(
                live, f"arm_clac_{config.experiment}", str(uuid.uuid4()), runs, rate.rate
            )
        results = run_variants(
            setup, jobs=jobs, progress=progress, live=target, controllers=controllers
        )
        data = write_outputs(stage, setup, results, jobs=jobs, rate=rate)
    note = rate.note()  # once written: a stopped run says only that nothing was
    if note is not None and (config.output.recording or live is not None):
        print(note, file=sys.stderr)
    return data, format_table({v: r.metrics for v, r in results.items()})


def model_hints(setup: ArmSetup) -> list[str]:
    """What the arm's file lacks that its user may want to give (``model_hints``).

    Today the rotor inertia a URDF cannot state (:func:`~arm_clac.robot.rotor.rotor_hint`).
    """
    hint = rotor_hint(setup.robot, setup.config.robot.rotor_inertia)
    return [] if hint is None else [hint]


def _plant_limits(robot: RobotModel) -> dict[str, Any]:
    """``effort_limits`` [N·m or N] (when the file states one) and ``friction_mismatch``.

    Both are left out for an arm without effort limits or dry friction (the paper's).
    """
    out: dict[str, Any] = {}
    if np.isfinite(robot.effort_limits).any():
        out["effort_limits"] = [float(x) if np.isfinite(x) else None for x in robot.effort_limits]
    if robot.friction is not None:
        out["friction_mismatch"] = robot.friction.as_dict()
    return out


def _parameter_scale(cfg: ArmExperimentConfig, setup: ArmSetup) -> list[float] | None:
    """The column scale ``s`` θ is measured in (``θ_s = θ / s``), None when unscaled."""
    if cfg.tuning.parameter_scale == "none":
        return None
    return [float(x) for x in setup.regressor.parameter_scale]
