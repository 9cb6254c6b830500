"""``arm-clac report SWEEP_DIR``: the verdicts of a sweep as a page (Markdown + PNGs, HTML).

Reads the sweep folder (:mod:`arm_clac.sweep.folder`) and writes ``report.md``,
``report.html`` and ``figures/`` into ``--out`` (default ``SWEEP_DIR/report``); the page
is described in :mod:`arm_clac.sweep.report`. A folder that is not a sweep, an unfinished
sweep (its missing runs named; ``--partial`` reports the runs that are there) or a
``--metric`` or ``--describe`` no run reports: one line, exit status 2, nothing written.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register ``report``."""
    p = sub.add_parser(
        "report",
        help="a sweep's paired statistics, Pareto fronts and tuning curves as a page",
        description="Write a sweep's verdicts as a page: Markdown with PNGs, and HTML.",
    )
    p.add_argument("sweep_dir", metavar="SWEEP_DIR", type=Path, help="a sweep's --out folder")
    p.add_argument("--out", type=Path, help="output folder (default: SWEEP_DIR/report)")
    p.add_argument(
        "--partial", action="store_true", help="report an unfinished sweep's finished runs"
    )
    p.add_argument(
        "--metric", action="append", default=[],
        help="metric to compare (repeatable; default: the objectives and the usual four)",
    )  # fmt: skip
    p.add_argument(
        "--describe", action="append", default=[], metavar="METRIC",
        help="metric to describe, not compare: each variant's median [IQR] over its ok test "
             "runs (repeatable; any sign, e.g. phases.still.excited_parameter_error_change_max)",
    )  # fmt: skip
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Read the sweep folder, write the page."""
    from arm_clac.outputs import staged_output
    from arm_clac.sweep.folder import read_sweep
    from arm_clac.sweep.report import write_report

    folder = read_sweep(args.sweep_dir, args.partial)
    out = args.out if args.out is not None else args.sweep_dir / "report"
    with staged_output(out, overwrite=True) as stage:  # bad input: the stage is removed
        pages = write_report(folder, stage, args.metric, args.describe)
    print(f"wrote {out / pages[0].name} and {out / pages[1].name}")
    return 0
