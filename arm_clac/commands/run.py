"""``arm-clac run FILE.toml``: run any experiment config.

The file's top-level ``experiment`` key selects the runner: ``case_b`` and ``case_c`` are
the paper's ODE examples; any other name is a forgetting-variant comparison on an arm
(:class:`~arm_clac.comparison.ArmExperimentConfig`, e.g. ``experiments/case_a.toml``).
"""

from __future__ import annotations

import argparse
import importlib
from pathlib import Path

from arm_clac.commands import _experiment
from arm_clac.commands._comparison import (
    add_jobs_argument,
    add_plugin_argument,
    add_regression_argument,
)
from arm_clac.commands.live import add_live_arguments
from arm_clac.config import apply_overrides, load_toml, parse_assignments
from arm_clac.errors import ConfigError

ODE_EXPERIMENTS: dict[str, str] = {
    "case_b": "arm_clac.commands.case_b",
    "case_c": "arm_clac.commands.case_c",
}
"""``experiment`` name → command module whose ``COMMAND`` (an ``OdeCommand``) runs it."""


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register ``run``."""
    p = sub.add_parser(
        "run",
        help="run an experiment config (TOML)",
        description="Run an experiment config: case_a-style arm comparisons, case_b, case_c.",
    )
    p.add_argument("file", type=Path, help="experiment config, e.g. experiments/case_a.toml")
    p.add_argument("--out", type=Path, help="output folder (default: runs/<experiment>-<time>)")
    p.add_argument("--overwrite", action="store_true", help="replace a non-empty --out")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no table")
    add_jobs_argument(p)
    add_live_arguments(p)
    add_regression_argument(p)
    add_plugin_argument(p)
    _experiment.add_set_argument(p, "simulation.duration=5")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Validate the file, then run it into ``--out``."""
    data = load_toml(args.file)
    name = data.get("experiment", "")
    if name in ODE_EXPERIMENTS:
        if args.regression is not None:
            raise ConfigError(f"--regression applies to arm comparisons, not {name}")
        command = importlib.import_module(ODE_EXPERIMENTS[name]).COMMAND
        data = apply_overrides(data, args.set)
        config = _experiment.in_file(args.file, command.from_mapping, data)
        return int(command.run_config(config, args))
    if "robot" not in data:
        raise ConfigError(
            f"{args.file}: experiment {name!r} is neither "
            f"{' nor '.join(sorted(ODE_EXPERIMENTS))} and the file has no [robot] table "
            "of an arm comparison"
        )
    from arm_clac.commands._comparison import execute
    from arm_clac.comparison import load_config, with_overrides

    config = load_config(args.file)
    if args.regression is not None:
        config = with_overrides(config, **{"controller.regression": args.regression})
    if args.plugin:
        config = with_overrides(config, plugins=args.plugin)
    if args.set:
        config = with_overrides(config, **parse_assignments(args.set))
    return execute(config, args, source=args.file)
