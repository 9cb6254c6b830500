"""What the arm comparison commands share: flags, overrides, scenarios, the staged run.

Used by ``case-a``, ``compare``, ``run``, ``bench`` and ``sweep``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from arm_clac.commands._experiment import name_list
from arm_clac.commands.live import add_live_arguments, check_live, live_address, stream_recording
from arm_clac.comparison import (
    ArmExperimentConfig,
    default_jobs,
    run_comparison,
)
from arm_clac.config import check_choice, check_int_range, load_toml, parse_assignments
from arm_clac.errors import ConfigError
from arm_clac.outputs import default_run_dir
from arm_clac.paths import experiment
from arm_clac.variants import all_variants

SCENARIOS: tuple[str, ...] = ("disturbance", "noise", "payload")
"""``--scenario`` names: the ``[scenario.NAME]`` table of ``experiments/case_a_NAME.toml``."""


def add_common_arguments(p: argparse.ArgumentParser) -> None:
    """Flags shared by every arm comparison command."""
    p.add_argument("--out", type=Path, help="output folder (default: runs/<experiment>-<time>)")
    p.add_argument("--overwrite", action="store_true", help="replace a non-empty --out")
    p.add_argument("--duration", type=float, help="simulated seconds per variant")
    p.add_argument(
        "--variants",
        help="comma-separated LRE variants, MEMORY or MEMORY+LAW (e.g. none,uniform,spectral), "
        "or all (every registered memory, then every other law; the bounds pd and oracle "
        "are named); an external controller is module:Class or a name a --plugin registered",
    )
    p.add_argument("--regressor", help="parameterisation: paper, base or standard")
    add_regression_argument(p)
    p.add_argument("--update", help="θ̂ update discretisation: explicit (default) or semi-implicit")
    p.add_argument(
        "--scenario",
        help="comma-separated scenarios (payload, noise, disturbance): add the [scenario] "
        "table of experiments/case_a_<name>.toml",
    )
    add_jobs_argument(p)
    add_live_arguments(p)
    add_plugin_argument(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar, no table")


def add_plugin_argument(p: argparse.ArgumentParser) -> None:
    """``--plugin MODULE`` (repeatable): imported before the config is read (``plugins``)."""
    p.add_argument(
        "--plugin",
        action="append",
        default=[],
        metavar="MODULE",
        help="import this module first (it registers memories, laws, references...; "
        "repeatable; added to the config's plugins, so workers import it too)",
    )


def add_regression_argument(p: argparse.ArgumentParser) -> None:
    """``--regression FORM``: the regression form (``controller.regression``)."""
    p.add_argument(
        "--regression",
        help="regression form: acceleration (the paper's, from the measured q̈) or momentum "
        "(q̈-free: filtered ṗ − Cᵀq̇ + g + Dq̇ = τ)",
    )


def set_overrides(args: argparse.Namespace, changes: dict[str, Any]) -> dict[str, Any]:
    """``changes`` with the ``--set`` assignments of ``args`` applied last (a later one wins)."""
    return {**changes, **parse_assignments(getattr(args, "set", None) or ())}


def add_jobs_argument(p: argparse.ArgumentParser) -> None:
    """``--jobs N``: worker processes for the variants (results do not depend on it)."""
    p.add_argument(
        "--jobs",
        type=int,
        help="worker processes for the variants (default: one per variant, at most one "
        "per CPU core; 1 runs them one after the other)",
    )


def overrides(args: argparse.Namespace) -> dict[str, Any]:
    """Dotted-path config overrides from the common flags (one a command lacks: not given)."""
    changes: dict[str, Any] = {}
    if getattr(args, "plugin", None):
        changes["plugins"] = list(args.plugin)
    if args.duration is not None:
        if not args.duration > 0:
            raise ConfigError(f"--duration must be > 0 seconds, got {args.duration}")
        changes["simulation.duration"] = args.duration
    if args.variants == "all":
        changes["variants"] = all_variants()
    elif args.variants is not None:
        changes["variants"] = name_list("--variants", args.variants, "variant")
    if args.regressor is not None:
        changes["robot.regressor"] = args.regressor
    if getattr(args, "regression", None) is not None:
        changes["controller.regression"] = args.regression
    if getattr(args, "update", None) is not None:
        changes["adaptive_law.discretisation"] = args.update
    for name in scenario_names(args):
        changes[f"scenario.{name}"] = shipped_scenario(name)
    return changes


def scenario_names(args: argparse.Namespace) -> list[str]:
    """The validated names of ``--scenario`` (empty without the flag)."""
    if getattr(args, "scenario", None) is None:
        return []
    names = [s.strip() for s in args.scenario.split(",") if s.strip()]
    if not names:
        raise ConfigError(f"--scenario must name one of: {', '.join(SCENARIOS)}")
    for name in names:
        check_choice("--scenario", name, SCENARIOS)
    return names


def shipped_scenario(name: str) -> dict[str, Any]:
    """The ``[scenario.NAME]`` table of the shipped ``experiments/case_a_NAME.toml``."""
    path = experiment(f"case_a_{name}.toml")
    table = load_toml(path).get("scenario", {}).get(name)
    if not isinstance(table, dict):
        raise ConfigError(f"{path.name}: has no [scenario.{name}] table")
    return table


FAILED_RUNS = 3
"""Exit status when some runs failed (their worker died, or an external controller raised or
returned a bad τ); the others were written."""


def execute(
    config: ArmExperimentConfig, args: argparse.Namespace, source: str | Path | None = None
) -> int:
    """Run a validated comparison into ``--out`` and print the table.

    ``source``: the config file, named in errors found once the arm is loaded.
    """
    jobs = getattr(args, "jobs", None)
    if jobs is None:
        jobs = default_jobs(len(config.variants))
    check_int_range("--jobs", jobs, 1, 64)
    check_live(args)
    out = args.out if args.out is not None else default_run_dir(config.experiment)
    live = live_address(args)
    data, table = run_comparison(
        config, out, overwrite=args.overwrite, progress=not args.quiet, jobs=jobs, source=source,
        live=live,
    )  # fmt: skip
    if not args.quiet:
        print(table)
        for hint in data.get("model_hints", ()):
            print(f"hint: {hint}")
    print(f"wrote {out}")
    if config.output.recording:
        stream_recording(out / f"{config.experiment}.rrd", args)
    failed = {k: r for k, r in data["runs"].items() if r["status"] == "failed"}
    for name, r in failed.items():
        print(
            f"arm-clac {args.command}: run {name!r} failed: {r['divergence_reason']}",
            file=sys.stderr,
        )
    return FAILED_RUNS if failed else 0
