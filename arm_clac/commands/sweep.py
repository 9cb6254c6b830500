"""``arm-clac sweep FILE.toml``: one arm comparison per grid point and variant, tabulated.

The sweep file (:mod:`arm_clac.sweep.spec`) names a base config and the dotted keys to
change; every run's config is validated before anything runs or is written (a bad file:
one line, exit status 2). Outputs go to ``--out`` (default ``runs/sweep_<file>-<time>``;
layout in :mod:`arm_clac.sweep.store`). Exit status 3 when some runs failed (their rows
say why); a diverged run is a result, not a failure. Interrupted, the finished runs stay
in ``--out`` and ``--resume`` runs only the others.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from signal import Signals

from arm_clac.commands._comparison import FAILED_RUNS, add_plugin_argument
from arm_clac.config import check_int_range
from arm_clac.interrupts import Interrupted, signal_number
from arm_clac.outputs import check_output_dir, default_run_dir
from arm_clac.sweep.backends import BACKENDS, check_backend, start_backend
from arm_clac.sweep.lock import folder_lock
from arm_clac.sweep.progress import SweepProgress
from arm_clac.sweep.runner import Executor, format_summary, prepare_sweep, run_sweep, write_tables
from arm_clac.sweep.sessions import SessionClock, append_session
from arm_clac.sweep.spec import load_sweep
from arm_clac.sweep.store import SweepStore
from arm_clac.sweep.summary import group_keys


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register ``sweep``."""
    p = sub.add_parser(
        "sweep",
        help="run an arm comparison over a grid of config keys, seeds and variants",
        description="Run a sweep file: a base arm comparison, [set], [grid], [zip], [tune].",
    )
    p.add_argument("file", type=Path, help="sweep file (TOML)")
    p.add_argument("--out", type=Path, help="output folder (default: runs/sweep_<file>-<time>)")
    p.add_argument("--backend", default="local", help=f"{' or '.join(BACKENDS)} (default local)")
    p.add_argument(
        "--jobs", type=int, help="runs at once (default: one per CPU core; ray: CPUs of the "
        "local Ray it starts)",
    )  # fmt: skip
    p.add_argument("--address", help="--backend ray: address of a running Ray cluster")
    p.add_argument("--overwrite", action="store_true", help="replace a non-empty --out")
    p.add_argument(
        "--resume", action="store_true", help="keep the runs already in --out, run the others"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary table")
    add_plugin_argument(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Validate the sweep, run what is missing, write the tables."""
    if args.overwrite and args.resume:
        from arm_clac.errors import ConfigError

        raise ConfigError("--overwrite and --resume exclude each other")
    jobs = args.jobs if args.jobs is not None else (os.cpu_count() or 1)
    check_int_range("--jobs", jobs, 1, 1024)
    check_backend(args.backend)
    spec = load_sweep(args.file, args.plugin)
    prepared = prepare_sweep(spec)
    stem = args.file.stem.replace(".", "_")
    out = args.out if args.out is not None else default_run_dir(f"sweep_{stem}")
    check_output_dir(out, args.overwrite or args.resume)
    store = SweepStore(out)
    if args.resume:
        store.check_resumable(run.key for run in prepared.first)
    backend = start_backend(args.backend, jobs, args.address)
    try:
        with folder_lock(out):
            store.open(spec, args.overwrite, args.resume)
            session = SessionClock()
            progress = SweepProgress(prepared.total, not args.quiet)
            executor = Executor(store, backend, progress)
            try:
                rows = run_sweep(prepared, executor, jobs)
                summary = write_tables(prepared, store, rows)
                session.ended = "done"
            except (KeyboardInterrupt, Interrupted) as exc:
                signum = signal_number(exc)
                session.ended = "stopped"
                print(
                    f"arm-clac sweep: stopped by {Signals(signum).name}; the {executor.ran} "
                    f"runs finished are kept in {out}: rerun with --resume to run the others",
                    file=sys.stderr,
                )
                return 128 + signum
            finally:
                append_session(store, session.row(executor.ran, prepared.total))
    finally:
        backend.close()
    if not args.quiet:
        print(format_summary(summary, [*group_keys(prepared.swept), "objective"]))
    print(f"wrote {out} ({len(rows)} runs, {executor.ran} run now)")
    failed = [r for r in rows if r["status"] == "failed"]
    for r in failed[:5]:
        print(f"arm-clac sweep: run {r['run']} ({r['variant']}) failed: "
              f"{r['divergence_reason']}", file=sys.stderr)  # fmt: skip
    return FAILED_RUNS if failed else 0
