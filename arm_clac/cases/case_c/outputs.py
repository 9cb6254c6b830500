"""Case C's outputs: the figure panels and names, the overlays and :func:`run_case_c`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from arm_clac import cases
from arm_clac.cases.case_c.config import CaseCConfig
from arm_clac.cases.case_c.simulation import RUNS, simulate_run
from arm_clac.cases.rbf import N_STATES, THETA_TRUE_DEFINITION


def _panels(n_params: int) -> list[Any]:
    from arm_clac.figures import Panel

    panels = [
        Panel(("x",), ("x_ref",), components=(0,), ylabel="x1", title="x1 (dashed: x_r = sin t)"),
        Panel(("x",), components=(1,), ylabel="x2", title="state x2"),
        Panel(("x",), components=(2,), ylabel="x3", title="state x3"),
        Panel(("z",), components=(0,), ylabel="z1", title="tracking error z1 = x1 − x_r"),
        Panel(("u",), ylabel="u", title="control input u"),
        Panel(("eigenvalues",), ylabel="λ(W)", title=f"the {n_params} eigenvalues of W",
              legend=False),
    ]  # fmt: skip
    panels += [
        Panel(("psi_hat",), ("psi",), components=(j,), ylabel=f"ψ{j + 1}",
              title=f"ψ̂{j + 1} (dashed: ψ{j + 1})")
        for j in range(N_STATES)
    ]  # fmt: skip
    return panels


COMPARISON_FIGURES: tuple[str, ...] = ("case_c_tracking.png", "case_c_psi_error.png")
"""The overlay PNGs of C.I and C.II: z1, and ψ̂_j − ψ_j per subsystem."""


def run_case_c(config: CaseCConfig, out_dir: Path) -> dict[str, Any]:
    """Run Case C and write its outputs into ``out_dir``; return the ``metrics.json`` object.

    ``out_dir`` is an existing, writable folder (e.g. the staging folder of
    :func:`arm_clac.outputs.staged_output`). Writes ``metrics.json`` (common schema,
    experiment ``"case_c"``, runs ``C.I`` and ``C.II``, plus ``psi_estimation_rms`` per
    subsystem), ``case_c.rrd`` (x, z, u, ψ̂_j and ψ_j, θ̂, eigenvalues of W), one PNG per
    run (the paper's Figs. 12–13 layout), the two overlays :data:`COMPARISON_FIGURES` and
    ``config.toml`` (the resolved config).
    """
    from arm_clac.figures import plot_comparison

    out_dir = Path(out_dir)
    ideal = config.ideal_weights()
    runs = {name: simulate_run(config, name, ideal) for name in RUNS}
    metrics = cases.write_ode_outputs(
        out_dir,
        "case_c",
        config,
        {
            name: (
                run.trace,
                run.metrics,
                f"Case {name}: {run.law} update, {config.dsc_coupling} DSC coupling",
            )
            for name, run in runs.items()
        },
        [("x", "x_ref"), "z", "u", ("psi_hat", "psi"), "psi_error", "eigenvalues", "rank",
         "theta_hat", "alpha_bar"],
        _panels(config.n_params),
        dt=config.dt,
        duration=config.n_steps * config.dt,
        overview=_overview(),
        extra={
            "theta_true_definition": THETA_TRUE_DEFINITION,
            "ideal_weight_fit_rms": ideal.fit_rms.tolist(),
            "ideal_weight_fit_max": ideal.fit_max.tolist(),
            "rbf_input": config.rbf_input,
            "dsc_coupling": config.dsc_coupling,
        },
    )  # fmt: skip
    traces = {name: run.trace for name, run in runs.items()}
    plot_comparison(out_dir / COMPARISON_FIGURES[0], traces, "z", components=(0,),
                    title="tracking error z1 = x1 − x_r")  # fmt: skip
    plot_comparison(out_dir / COMPARISON_FIGURES[1], traces, "psi_error",
                    title="estimation error ψ̂_j − ψ_j")  # fmt: skip
    return metrics


def _overview() -> list[Any]:
    """The recording's overview: ‖z‖, log10 ‖z‖, λ_min/λ_max(W), rank W, ‖ψ̂ − ψ‖."""
    from arm_clac.recorder.overview import OverviewPlot, error_plots, excitation_plots

    return [
        *error_plots("z", "z"),
        *excitation_plots(),
        OverviewPlot("psi_error", "‖ψ̂ − ψ‖ (network error)", "psi_error", "norm"),
    ]
