"""``arm-clac case-a``: the paper's Case A comparison (shortcut for ``experiments/case_a.toml``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from arm_clac.cases.case_a import preset
from arm_clac.commands._comparison import (
    add_common_arguments,
    execute,
    overrides,
    scenario_names,
    set_overrides,
)
from arm_clac.commands._experiment import add_set_argument
from arm_clac.comparison import load_config, with_overrides


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register ``case-a``."""
    p = sub.add_parser(
        "case-a",
        help="run the paper's Case A comparison (two-link arm, none/uniform/spectral)",
        description="Run the paper's Case A: the LRE forgetting variants on the two-link arm.",
    )
    p.add_argument("--config", type=Path, help="TOML config (default: experiments/case_a.toml)")
    add_common_arguments(p)
    add_set_argument(p, "estimator.uniform.forgetting_rate=1")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run Case A from the shipped (or given) config with the flags' overrides.

    ``--scenario NAME`` alone runs the shipped ``experiments/case_a_NAME.toml`` (its
    duration and experiment name included); with ``--config`` or several names, the
    scenario tables are added to that config (default ``experiments/case_a.toml``).
    """
    path = args.config if args.config is not None else preset(scenario_names(args))
    config = load_config(path)
    changes = set_overrides(args, overrides(args))
    return execute(with_overrides(config, **changes), args, source=path)
