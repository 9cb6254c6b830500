"""The paper's experiments: Case A (a preset of the comparison), Case B and Case C (ODEs)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from arm_clac.config import check_int_range, check_positive, check_steps, dump_toml, to_mapping
from arm_clac.errors import ConfigError
from arm_clac.laws import AdaptiveLawConfig
from arm_clac.metrics import RunMetrics, write_metrics
from arm_clac.trace import Trace
from arm_clac.variants import EstimatorConfig, check_variant


def check_ode_settings(config: Any, experiment: str) -> None:
    """The checks every ODE case (B, C) makes on the settings its config shares.

    Raises:
        ConfigError: ``config.experiment`` is not ``experiment``, ``duration`` or ``dt`` is
            not > 0, ``duration < dt``, ``plant_substeps`` is outside [1, 1000], the variant
            is unknown or its settings do not fit ``dt``, ``divergence_bound`` is not > 0, or
            ``adaptive_law``/``estimator`` are not an AdaptiveLawConfig/EstimatorConfig.
    """
    if config.experiment != experiment:
        raise ConfigError(f"experiment must be {experiment!r}, got {config.experiment!r}")
    duration, dt = config.duration, config.dt
    check_positive("duration", duration)
    check_positive("dt", dt)
    if duration < dt:
        raise ConfigError(f"duration must be >= dt (= {dt!r}), got {duration!r}")
    check_steps(duration, dt)
    check_int_range("plant_substeps", config.plant_substeps, 1, 1000)
    check_variant(config.variant)
    check_positive("divergence_bound", config.divergence_bound)
    if not isinstance(config.adaptive_law, AdaptiveLawConfig):
        raise ConfigError("adaptive_law must be an AdaptiveLawConfig")
    if not isinstance(config.estimator, EstimatorConfig):
        raise ConfigError("estimator must be an EstimatorConfig")
    # Variant-specific limits that depend on dt (e.g. uniform: β·dt < 1).
    check_variant(config.variant, config.estimator, dt, config.adaptive_law)


def check_vector(name: str, vec: tuple[float, ...], size: int, check: Any) -> None:
    """Require ``size`` entries, each passing ``check(f"{name}[{i}]", value)``."""
    if len(vec) != size:
        raise ConfigError(f"{name} must have {size} entries, got {len(vec)}")
    for i, v in enumerate(vec):
        check(f"{name}[{i}]", v)


def figure_name(experiment: str, run_name: str) -> str:
    """File name of a run's PNG: ``<experiment>_<run>.png`` (run sanitised, ``.`` → ``_``)."""
    from arm_clac.recorder import entity_name

    return f"{experiment}_{entity_name(run_name)}.png"


def write_ode_outputs(
    out_dir: Path,
    experiment: str,
    config: Any,
    runs: Mapping[str, tuple[Trace, RunMetrics, str]],
    overlay: Sequence[str | Sequence[str]],
    panels: Sequence[Any],
    *,
    dt: float,
    duration: float,
    extra: dict[str, Any] | None = None,
    overview: Sequence[Any] = (),
) -> dict[str, Any]:
    """Write what every ODE case (B, C) writes into the existing folder ``out_dir``.

    ``config.toml`` (the resolved config), ``<experiment>.rrd`` (every run, the views of
    ``overlay``), one PNG per run (:func:`figure_name`, the given ``panels`` in three
    columns) and ``metrics.json`` (common schema).

    Args:
        out_dir: Existing, writable folder (e.g. a staging folder).
        experiment: ``"case_b"`` or ``"case_c"``.
        config: The validated config dataclass.
        runs: Run name → (trace, metrics, figure title), in order.
        overlay: The recording's views.
        panels: The figure's panels.
        dt: Sampling period [s].
        duration: Simulated duration [s].
        extra: Top-level additions to ``metrics.json``.
        overview: The recording's overview plots
            (:class:`~arm_clac.recorder.overview.OverviewPlot`, one line per run), shown
            with the metrics table.

    Returns:
        The object written to ``metrics.json``.
    """
    from arm_clac.figures import plot_run
    from arm_clac.recorder import write_recording
    from arm_clac.recorder.overview import diverged_runs, summary_markdown

    out_dir = Path(out_dir)
    (out_dir / "config.toml").write_text(dump_toml(to_mapping(config)))
    traces = {name: trace for name, (trace, _, _) in runs.items()}
    metrics = {name: m for name, (_, m, _) in runs.items()}
    write_recording(
        out_dir / f"{experiment}.rrd",
        f"arm_clac.{experiment}",
        traces,
        overlay=overlay,
        overview=overview,
        diverged=diverged_runs(metrics),
        documents={"summary": summary_markdown(f"{experiment}: {len(runs)} runs", metrics)},
        references=("x_ref", "theta_true", "psi"),
    )
    for name, (trace, _, title) in runs.items():
        plot_run(out_dir / figure_name(experiment, name), trace, panels, title, columns=3)
    return write_metrics(
        out_dir / "metrics.json",
        experiment=experiment,
        dt=dt,
        duration=duration,
        runs={name: metrics for name, (_, metrics, _) in runs.items()},
        extra=extra,
    )
