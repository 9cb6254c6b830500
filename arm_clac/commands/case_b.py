"""``arm-clac case-b``: the paper's Case B (first-order system, runs B.I and B.II).

Flags, configuration (``experiments/case_b.toml``, ``--set``, ``--duration``) and
validation as for every ODE case (:mod:`arm_clac.commands._experiment`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from arm_clac.cases.case_b import CaseBConfig, config_from_mapping, run_case_b
from arm_clac.commands._experiment import OdeCommand


def _describe(name: str, r: Mapping[str, Any]) -> str:
    theta_hat = ", ".join(f"{v:.4f}" for v in r["theta_hat_final"])
    e_max = r["tracking_error_max_last_10s"]
    return (
        f"{name}: θ̂(end) = [{theta_hat}], max|e| over last 10 s = {e_max:.2e}, "
        f"rank W = {r['rank_final']}"
    )


COMMAND = OdeCommand[CaseBConfig](
    name="case_b",
    help="run the paper's Case B (first-order system, B.I and B.II)",
    description="Run the paper's Case B: B.I (sufficient) and B.II (partial excitation).",
    default_duration=40.0,
    set_example="estimator.spectral.sigma_min=2",
    from_mapping=config_from_mapping,
    runner=run_case_b,
    describe=_describe,
)
"""The subcommand (also run by ``arm-clac run`` for an ``experiment = "case_b"`` file)."""

add_parser = COMMAND.add_parser
resolve_config = COMMAND.resolve_config
run = COMMAND.run
