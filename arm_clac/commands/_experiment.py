"""What the ``case-b`` and ``case-c`` commands share: flags, config resolution, staged run.

Configuration of such a command: the shipped ``experiments/<name>.toml`` (or
``--config FILE``), then ``--set KEY=VALUE`` overrides (dotted keys, TOML values), then
``--duration``. Everything is validated before the output folder is touched; a bad value
is one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

from arm_clac.config import apply_overrides, load_toml
from arm_clac.errors import ConfigError
from arm_clac.metrics import RunMetrics, format_table
from arm_clac.outputs import check_output_dir, default_run_dir, staged_output
from arm_clac.paths import experiment

C = TypeVar("C")


def add_experiment_arguments(
    p: argparse.ArgumentParser, name: str, default_duration: float, set_example: str
) -> None:
    """``--config``, ``--set``, ``--out``, ``--duration``, ``--overwrite``, ``--quiet``."""
    p.add_argument("--config", type=Path, help=f"TOML config (default: experiments/{name}.toml)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help=f"override one setting, e.g. --set {set_example} (repeatable)",
    )
    p.add_argument("--out", type=Path, help=f"output folder (default: runs/{name}-<time>)")
    p.add_argument(
        "--duration", type=float, help=f"simulated seconds per run (default {default_duration:g})"
    )
    p.add_argument("--overwrite", action="store_true", help="replace a non-empty --out")
    p.add_argument("--quiet", action="store_true", help="print only the output folder")


def resolve_config(
    name: str,
    from_mapping: Callable[..., C],
    config_path: Path | None,
    assignments: Sequence[str] = (),
    duration: float | None = None,
) -> C:
    """The validated config from a TOML file (default: the shipped one) and overrides."""
    path = config_path if config_path is not None else experiment(f"{name}.toml")
    data = apply_overrides(load_toml(path), assignments)
    if duration is not None:
        data["duration"] = duration
    return in_file(path, from_mapping, data)


def in_file(path: Path, from_mapping: Callable[..., C], data: Mapping[str, Any]) -> C:
    """``from_mapping(data)``, with a ConfigError prefixed by the file's name."""
    try:
        return from_mapping(data)
    except ConfigError as exc:
        raise ConfigError(f"{path.name}: {exc}") from None


def run_experiment(
    name: str,
    runner: Callable[[Any, Path], dict[str, Any]],
    config: Any,
    args: argparse.Namespace,
    describe: Callable[[str, Mapping[str, Any]], str],
) -> int:
    """Run ``runner(config, folder)`` into a staged ``--out``; print the table and a line a run."""
    out = args.out if args.out is not None else default_run_dir(name)
    check_output_dir(out, args.overwrite)
    start = time.perf_counter()
    with staged_output(out, args.overwrite) as stage:
        metrics = runner(config, stage)
    wall = time.perf_counter() - start
    if not args.quiet:
        runs = {run: RunMetrics.from_dict(r) for run, r in metrics["runs"].items()}
        print(format_table(runs))
        for run, r in metrics["runs"].items():
            print(describe(run, r))
        print(f"wall time {wall:.1f} s")
    print(f"wrote {out}")
    return 0
