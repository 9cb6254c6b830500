"""``arm-clac case-c``: the paper's Case C (third-order system, RBFNN + DSC, runs C.I and C.II).

Configuration: the shipped ``experiments/case_c.toml`` (or ``--config FILE``), then
``--set KEY=VALUE`` overrides (dotted keys, TOML values: ``--set estimator.sigma_min=2``,
``--set dsc_coupling=printed``), then ``--duration``. Everything is validated before the
output folder is touched; a bad value is one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path
from typing import Any

from arm_clac.cases.case_c import CaseCConfig, config_from_mapping, run_case_c
from arm_clac.config import apply_overrides, load_toml
from arm_clac.metrics import RunMetrics, format_table
from arm_clac.outputs import check_output_dir, default_run_dir, staged_output
from arm_clac.paths import experiment


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register ``case-c``."""
    p = sub.add_parser(
        "case-c",
        help="run the paper's Case C (third-order system, RBFNN dynamic surface control)",
        description="Run the paper's Case C: C.I (σ-modification) and C.II (composite law "
        "with the spectral LRE) on the third-order system of §IV-C.",
    )
    p.add_argument("--config", type=Path, help="TOML config (default: experiments/case_c.toml)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one setting, e.g. --set dsc_coupling=printed (repeatable)",
    )
    p.add_argument("--out", type=Path, help="output folder (default: runs/case_c-<time>)")
    p.add_argument("--duration", type=float, help="simulated seconds per run (default 20)")
    p.add_argument("--overwrite", action="store_true", help="replace a non-empty --out")
    p.add_argument("--quiet", action="store_true", help="print only the output folder")
    p.set_defaults(func=run)


def resolve_config(
    config_path: Path | None,
    assignments: list[str] | tuple[str, ...] = (),
    duration: float | None = None,
) -> CaseCConfig:
    """The validated config from a TOML file (default: the shipped one) and overrides."""
    path = config_path if config_path is not None else experiment("case_c.toml")
    data = apply_overrides(load_toml(path), assignments)
    if duration is not None:
        data["duration"] = duration
    return config_from_mapping(data, where=str(path.name))


def run(args: argparse.Namespace) -> int:
    """Run Case C into ``--out``; print the summary table and ψ estimation errors."""
    config = resolve_config(args.config, args.set, args.duration)
    out = args.out if args.out is not None else default_run_dir("case_c")
    check_output_dir(out, args.overwrite)
    start = time.perf_counter()
    with staged_output(out, args.overwrite) as stage:
        metrics = run_case_c(config, stage)
    wall = time.perf_counter() - start
    if not args.quiet:
        runs = {name: _run_metrics(r) for name, r in metrics["runs"].items()}
        print(format_table(runs))
        for name, r in metrics["runs"].items():
            psi = ", ".join(f"{v:.4f}" for v in r["psi_estimation_rms"])
            print(f"{name}: {r['law']} update, RMS(ψ̂_j − ψ_j) over the last half = [{psi}], "
                  f"max|x| = {max(r['max_abs_state']):.3f}, max|u| = {r['max_abs_input']:.3f}, "
                  f"loop {r['wall_time']:.2f} s")  # fmt: skip
        print(f"wall time {wall:.1f} s")
    print(f"wrote {out}")
    return 0


def _run_metrics(run: dict[str, Any]) -> RunMetrics:
    """A run's JSON object back as RunMetrics (unknown keys go to ``extra``)."""
    names = {f.name for f in dataclasses.fields(RunMetrics)} - {"extra"}
    fields = {k: v for k, v in run.items() if k in names}
    return RunMetrics(**fields, extra={k: v for k, v in run.items() if k not in names})
