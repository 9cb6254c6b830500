"""``arm-clac case-b``: the paper's Case B (first-order system, runs B.I and B.II).

Configuration: the shipped ``experiments/case_b.toml`` (or ``--config FILE``), then
``--set KEY=VALUE`` overrides (dotted keys, TOML values: ``--set estimator.spectral.sigma_min=2``,
``--set variant='"uniform"'`` or simply ``--set variant=uniform``), then ``--duration``.
Everything is validated before the output folder is touched; a bad value is one line on
stderr and exit status 2.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from arm_clac.cases.case_b import CaseBConfig, config_from_mapping, run_case_b
from arm_clac.commands import _experiment


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register ``case-b``."""
    p = sub.add_parser(
        "case-b",
        help="run the paper's Case B (first-order system, B.I and B.II)",
        description="Run the paper's Case B: B.I (sufficient) and B.II (partial excitation).",
    )
    _experiment.add_experiment_arguments(p, "case_b", 40.0, "estimator.spectral.sigma_min=2")
    p.set_defaults(func=run)


def resolve_config(
    config_path: Path | None, assignments: Sequence[str] = (), duration: float | None = None
) -> CaseBConfig:
    """The validated config from a TOML file (default: the shipped one) and overrides."""
    return _experiment.resolve_config(
        "case_b", config_from_mapping, config_path, assignments, duration
    )


def _describe(name: str, r: Mapping[str, Any]) -> str:
    theta_hat = ", ".join(f"{v:.4f}" for v in r["theta_hat_final"])
    e_max = r["tracking_error_max_last_10s"]
    return (
        f"{name}: θ̂(end) = [{theta_hat}], max|e| over last 10 s = {e_max:.2e}, "
        f"rank W = {r['rank_final']}"
    )


def run_config(config: CaseBConfig, args: argparse.Namespace) -> int:
    """Run a validated config into ``--out`` (also used by ``arm-clac run``)."""
    return _experiment.run_experiment("case_b", run_case_b, config, args, _describe)


def run(args: argparse.Namespace) -> int:
    """Run Case B into ``--out``; print the summary table."""
    return run_config(resolve_config(args.config, args.set, args.duration), args)
