"""``arm-clac bench``: real-time factors of the closed loop against its bare floor."""

from __future__ import annotations

import argparse
import json

from arm_clac.commands._comparison import add_plugin_argument, add_regression_argument, overrides
from arm_clac.commands._experiment import name_list
from arm_clac.comparison import ArmExperimentConfig, load_config, with_overrides
from arm_clac.config import check_int_range
from arm_clac.errors import ConfigError
from arm_clac.paths import experiment


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register ``bench``."""
    p = sub.add_parser(
        "bench",
        help="measure loop speed (real-time factors) against the bare-loop floor",
        description="Time each variant's 1 kHz loop, with and without recording, and the "
        "bare loop of unavoidable work (mj_step, 3 Pinocchio regressor calls, one eigh).",
    )
    p.add_argument(
        "--robot",
        default=None,
        help="MJCF/URDF arm, run with the settings of `arm-clac compare` "
        "(default: Case A, experiments/case_a.toml)",
    )
    p.add_argument(
        "--config",
        default=None,
        help="experiment config to time instead (e.g. experiments/task_pick_and_place.toml)",
    )
    p.add_argument("--joints", default=None, help="comma-separated joints to control")
    p.add_argument("--regressor", default=None, help="paper, base or standard")
    add_regression_argument(p)
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        help="simulated seconds (default: the configuration's, 20 s for Case A)",
    )
    p.add_argument("--repeat", type=int, default=3, help="repeats per figure (default 3)")
    p.add_argument("--variants", default=None, help="comma-separated variants, or all")
    p.add_argument("--update", help="θ̂ update discretisation: explicit (default) or semi-implicit")
    p.add_argument(
        "--end-to-end",
        action="store_true",
        help="also time `arm-clac case-a` as a process: first run (empty kernel cache), warm",
    )
    p.add_argument(
        "--eigen-period",
        default=None,
        help="comma-separated N: W's eigendecomposition every N periods "
        "(estimator.eigen_period; default the configuration's, 1); each N is benched in turn",
    )
    p.add_argument(
        "--json", action="store_true", help="print one JSON object (a list for several N)"
    )
    p.add_argument(
        "--controller",
        metavar="MODULE:CLASS",
        help="time this controller through arm_clac.env instead (RTF, the env's overhead "
        "per step; arm_clac.env.external:ZeroTorque is the trivial one)",
    )
    add_plugin_argument(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the benchmark and print its table (or JSON)."""
    from arm_clac.bench import format_bench, run_bench  # compiled kernels: load on use

    changes = overrides(args)  # --duration, --variants, --regressor, --regression, --update,
    # --plugin
    if args.joints is not None:
        changes["robot.joints"] = name_list("--joints", args.joints, "joint")
    if args.config is not None and args.robot is not None:
        raise ConfigError("give --config or --robot, not both")
    if args.config is not None:
        base = load_config(args.config)
    elif args.robot is None:
        base = load_config(experiment("case_a.toml"))
    else:
        from arm_clac.commands.compare import default_config

        base = default_config(args.robot)
    config = with_overrides(base, **changes)
    if args.controller is not None:
        return bench_controller(config, args)
    periods = [config.estimator.eigen_period]
    if args.eigen_period is not None:
        periods = [
            eigen_period(text) for text in name_list("--eigen-period", args.eigen_period, "N")
        ]
    configs = [with_overrides(config, **{"estimator.eigen_period": n}) for n in periods]
    results = [run_bench(c, args.repeat) for c in configs]
    if args.end_to_end:
        from arm_clac.bench import end_to_end

        results[0].end_to_end.update(end_to_end(args.repeat))
    if args.json:
        objects = [r.to_dict() for r in results]
        print(json.dumps(objects[0] if len(objects) == 1 else objects, indent=2))
    else:
        print("\n\n".join(format_bench(r) for r in results))
    return 0


def bench_controller(config: ArmExperimentConfig, args: argparse.Namespace) -> int:
    """``--controller``: an external controller's speed through the env."""
    from arm_clac.env import load
    from arm_clac.env.external import time_controller

    check_int_range("--repeat", args.repeat, 1)
    timing = time_controller(load(config), args.controller, args.repeat)
    print(json.dumps(timing.to_dict(), indent=2) if args.json else timing.format())
    return 0


def eigen_period(text: str) -> int:
    """One ``--eigen-period`` value: a whole number ≥ 1 (else ConfigError, one line)."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1 or str(value) != text.strip():
        raise ConfigError(f"--eigen-period must be whole numbers >= 1, got {text!r}")
    return value
