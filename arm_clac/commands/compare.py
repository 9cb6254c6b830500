"""``arm-clac compare MODEL``: the forgetting-variant comparison of Case A on any arm.

Runs the same pipeline as ``arm-clac case-a`` (:func:`~arm_clac.comparison.run_comparison`)
on a user's URDF or MJCF arm, with settings that fit any arm (:func:`default_config`):
the ``base`` parameterisation, a seeded sum-of-sinusoids reference per joint inside the
joint ranges (:func:`~arm_clac.reference.sinusoid_excitation`), and gains and σ_min/σ_max
derived from the arm (:mod:`arm_clac.tuning`). ``--config FILE`` starts from a TOML file
instead (e.g. ``experiments/compare_three_link.toml``); flags override either.

Outputs (into ``--out``, default ``runs/compare_<model>-<time>``): ``metrics.json`` (runs
named by variant), ``config.toml`` (the resolved config, derived gains included),
``compare_<model>.rrd`` and the figures, as for Case A.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path
from typing import Any

from arm_clac.commands._comparison import (
    add_common_arguments,
    execute,
    overrides,
    set_overrides,
)
from arm_clac.commands._experiment import add_set_argument, name_list
from arm_clac.comparison import (
    ArmExperimentConfig,
    RobotConfig,
    load_config,
    with_overrides,
)
from arm_clac.config import check_int_range
from arm_clac.errors import ConfigError
from arm_clac.plant import SimulationConfig
from arm_clac.reference import ReferenceConfig
from arm_clac.tuning import TuningConfig

DEFAULT_DURATION = 20.0
"""Simulated seconds per variant of a compare run (Case A's length)."""


def experiment_name(model: str | Path) -> str:
    """``compare_<file stem>``, the stem reduced to letters, digits, ``_`` and ``-``."""
    stem = re.sub(r"[^A-Za-z0-9_-]+", "_", Path(model).stem).strip("_") or "arm"
    return f"compare_{stem}"


def default_config(model: str | Path) -> ArmExperimentConfig:
    """The comparison ``arm-clac compare MODEL`` runs when no ``--config`` is given.

    Variants none, uniform, spectral; ``base`` regressor; ``sinusoids`` reference with
    its defaults (seed 0); ``tuning.auto`` on; :data:`DEFAULT_DURATION` seconds; every
    other setting as in Case A.
    """
    return ArmExperimentConfig(
        experiment=experiment_name(model),
        robot=RobotConfig(model=str(model), regressor="base"),
        simulation=SimulationConfig(duration=DEFAULT_DURATION),
        reference=ReferenceConfig(kind="sinusoids"),
        tuning=TuningConfig(auto=True),
    )


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register ``compare``."""
    p = sub.add_parser(
        "compare",
        help="run the none/uniform/spectral comparison on any URDF or MJCF arm",
        description="Run the LRE forgetting-variant comparison of Case A on a URDF/MJCF arm.",
    )
    p.add_argument("model", nargs="?", metavar="MODEL", help="URDF/MJCF file or shipped asset name")
    p.add_argument("--config", type=Path, help="TOML config to start from (MODEL overrides it)")
    p.add_argument(
        "--joints", help="comma-separated joints to control (default: every non-mimic joint)"
    )
    p.add_argument("--seed", type=int, help="seed of the sinusoid reference")
    p.add_argument(
        "--friction",
        choices=("model", "ignore"),
        help="an MJCF's frictionloss: model it (Coulomb column, default) or drop it from the plant",
    )
    p.add_argument(
        "--rotor-inertia",
        type=float,
        metavar="KG_M2",
        help="least armature of every controlled joint: the rotor inertia a URDF omits "
        "(a model change, noted; default: the file's)",
    )
    add_common_arguments(p)
    add_set_argument(p, "tuning.parameter_scale=probe")
    p.set_defaults(func=run)


def compare_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """Dotted-path overrides of the compare flags (the common ones included)."""
    changes = overrides(args)
    if args.model is not None:
        changes["robot.model"] = str(args.model)
    if args.joints is not None:
        changes["robot.joints"] = name_list("--joints", args.joints, "joint")
    if args.friction is not None:
        changes["robot.friction"] = args.friction
    if args.rotor_inertia is not None:
        changes["robot.rotor_inertia"] = args.rotor_inertia
    if args.seed is not None:
        check_int_range("--seed", args.seed, 0)
        changes["reference.seed"] = args.seed
    return set_overrides(args, changes)


def run(args: argparse.Namespace) -> int:
    """Build the comparison from MODEL and/or ``--config`` and the flags; run it."""
    if args.config is not None:
        config = load_config(args.config)
    elif args.model is not None:
        config = default_config(args.model)
    else:
        raise ConfigError("give a MODEL (URDF/MJCF file) or --config FILE")
    return execute(with_overrides(config, **compare_overrides(args)), args, source=args.config)
