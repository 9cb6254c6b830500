"""``arm-clac case-c``: the paper's Case C (third-order system, RBFNN + DSC, runs C.I and C.II).

Configuration: the shipped ``experiments/case_c.toml`` (or ``--config FILE``), then
``--set KEY=VALUE`` overrides (dotted keys, TOML values: ``--set estimator.spectral.sigma_min=2``,
``--set dsc_coupling=printed``), then ``--duration``. Everything is validated before the
output folder is touched; a bad value is one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from arm_clac.cases.case_c import CaseCConfig, config_from_mapping, run_case_c
from arm_clac.commands import _experiment


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register ``case-c``."""
    p = sub.add_parser(
        "case-c",
        help="run the paper's Case C (third-order system, RBFNN dynamic surface control)",
        description="Run the paper's Case C: C.I (σ-modification) and C.II (composite law "
        "with the spectral LRE) on the third-order system of §IV-C.",
    )
    _experiment.add_experiment_arguments(p, "case_c", 20.0, "dsc_coupling=printed")
    p.set_defaults(func=run)


def resolve_config(
    config_path: Path | None, assignments: Sequence[str] = (), duration: float | None = None
) -> CaseCConfig:
    """The validated config from a TOML file (default: the shipped one) and overrides."""
    return _experiment.resolve_config(
        "case_c", config_from_mapping, config_path, assignments, duration
    )


def _describe(name: str, r: Mapping[str, Any]) -> str:
    psi = ", ".join(f"{v:.4f}" for v in r["psi_estimation_rms"])
    return (
        f"{name}: {r['law']} update, RMS(ψ̂_j − ψ_j) over the last half = [{psi}], "
        f"max|x| = {max(r['max_abs_state']):.3f}, max|u| = {r['max_abs_input']:.3f}, "
        f"loop {r['wall_time']:.2f} s"
    )


def run_config(config: CaseCConfig, args: argparse.Namespace) -> int:
    """Run a validated config into ``--out`` (also used by ``arm-clac run``)."""
    return _experiment.run_experiment("case_c", run_case_c, config, args, _describe)


def run(args: argparse.Namespace) -> int:
    """Run Case C into ``--out``; print the summary table and ψ estimation errors."""
    return run_config(resolve_config(args.config, args.set, args.duration), args)
