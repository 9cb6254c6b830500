"""Case B's outputs: the figure panels, the figure names and :func:`run_case_b`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from arm_clac import cases
from arm_clac.cases.case_b.config import N_PARAMS, N_STATES, CaseBConfig
from arm_clac.cases.case_b.simulation import simulate_case_b


def _panels() -> list[Any]:
    from arm_clac.figures import Panel

    panels = [
        Panel(("x",), ("x_ref",), components=(i,), ylabel=f"x{i + 1}", title=f"state x{i + 1}")
        for i in range(N_STATES)
    ]
    panels += [
        Panel(("theta_hat",), ("theta_true",), components=(i,), ylabel=f"θ̂{i + 1}",
              title=f"estimate θ̂{i + 1} (dashed: θ{i + 1})")
        for i in range(N_PARAMS)
    ]  # fmt: skip
    panels += [
        Panel(("u",), ylabel="u", title="control input u"),
        Panel(("eigenvalues",), components=(0, N_PARAMS - 1), ylabel="λ(W)",
              title="λ_min(W), λ_max(W)"),
        Panel(("lyapunov",), ylabel="V", title="Lyapunov functions", log_scale=True),
    ]  # fmt: skip
    return panels


def run_case_b(config: CaseBConfig, out_dir: Path) -> dict[str, Any]:
    """Run Case B and write its outputs into ``out_dir``; return the ``metrics.json`` object.

    ``out_dir`` is an existing, writable folder (e.g. the staging folder of
    :func:`arm_clac.outputs.staged_output`). Writes ``metrics.json`` (common schema,
    experiment ``"case_b"``), ``case_b.rrd`` (every run), one PNG per run (the paper's
    Figs. 10–11 layout) and ``config.toml`` (the resolved config).
    """
    runs = simulate_case_b(config)
    return cases.write_ode_outputs(
        out_dir,
        "case_b",
        config,
        {
            name: (
                run.trace,
                run.metrics,
                f"Case {name}: x(0) = {list(run.initial_state)}, {config.variant} LRE",
            )
            for name, run in runs.items()
        },
        [("x", "x_ref"), "e", "u", ("theta_hat", "theta_true"), "eigenvalues", "rank", "lyapunov"],
        _panels(),
        dt=config.dt,
        duration=config.n_steps * config.dt,
        overview=_overview(),
    )


def _overview() -> list[Any]:
    """The recording's overview: ‖e‖, log10 ‖e‖, λ_min/λ_max(W), rank W, ‖θ − θ̂‖."""
    from arm_clac.recorder.overview import OverviewPlot, error_plots, excitation_plots

    return [
        *error_plots("e"),
        *excitation_plots(),
        OverviewPlot("theta_error", "‖θ − θ̂‖", "theta_hat", "diffnorm", other="theta_true"),
    ]
