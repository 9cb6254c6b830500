"""``arm-clac case-b``: the paper's Case B (first-order system, runs B.I and B.II).

Configuration: the shipped ``experiments/case_b.toml`` (or ``--config FILE``), then
``--set KEY=VALUE`` overrides (dotted keys, TOML values: ``--set estimator.sigma_min=2``,
``--set variant='"uniform"'`` or simply ``--set variant=uniform``), then ``--duration``.
Everything is validated before the output folder is touched; a bad value is one line on
stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from arm_clac.cases.case_b import CaseBConfig, config_from_mapping, run_case_b
from arm_clac.config import apply_overrides, load_toml
from arm_clac.metrics import RunMetrics, format_table
from arm_clac.outputs import check_output_dir, default_run_dir, staged_output
from arm_clac.paths import experiment


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register ``case-b``."""
    p = sub.add_parser(
        "case-b",
        help="run the paper's Case B (first-order system, B.I and B.II)",
        description="Run the paper's Case B: B.I (sufficient) and B.II (partial excitation).",
    )
    p.add_argument("--config", type=Path, help="TOML config (default: experiments/case_b.toml)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one setting, e.g. --set estimator.sigma_min=2 (repeatable)",
    )
    p.add_argument("--out", type=Path, help="output folder (default: runs/case_b-<time>)")
    p.add_argument("--duration", type=float, help="simulated seconds per run (default 40)")
    p.add_argument("--overwrite", action="store_true", help="replace a non-empty --out")
    p.add_argument("--quiet", action="store_true", help="print only the output folder")
    p.set_defaults(func=run)


def resolve_config(
    config_path: Path | None, assignments: Sequence[str] = (), duration: float | None = None
) -> CaseBConfig:
    """The validated config from a TOML file (default: the shipped one) and overrides."""
    path = config_path if config_path is not None else experiment("case_b.toml")
    data = apply_overrides(load_toml(path), assignments)
    if duration is not None:
        data["duration"] = duration
    return config_from_mapping(data, where=str(path.name))


def run(args: argparse.Namespace) -> int:
    """Run Case B into ``--out``; print the summary table."""
    config = resolve_config(args.config, args.set, args.duration)
    out = args.out if args.out is not None else default_run_dir("case_b")
    check_output_dir(out, args.overwrite)
    start = time.perf_counter()
    with staged_output(out, args.overwrite) as stage:
        metrics = run_case_b(config, stage)
    wall = time.perf_counter() - start
    if not args.quiet:
        runs = {name: RunMetrics(**_run_fields(run)) for name, run in metrics["runs"].items()}
        print(format_table(runs))
        for name, r in metrics["runs"].items():
            theta_hat = ", ".join(f"{v:.4f}" for v in r["theta_hat_final"])
            e_max = r["tracking_error_max_last_10s"]
            print(f"{name}: θ̂(end) = [{theta_hat}], max|e| over last 10 s = {e_max:.2e}, "
                  f"rank W = {r['rank_final']}")  # fmt: skip
        print(f"wall time {wall:.1f} s")
    print(f"wrote {out}")
    return 0


def _run_fields(run: dict[str, Any]) -> dict[str, Any]:
    """Split a run's JSON object back into RunMetrics fields and ``extra``."""
    import dataclasses

    names = {f.name for f in dataclasses.fields(RunMetrics)} - {"extra"}
    fields = {k: v for k, v in run.items() if k in names}
    fields["extra"] = {k: v for k, v in run.items() if k not in names}
    return fields
