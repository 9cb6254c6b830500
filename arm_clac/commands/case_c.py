"""``arm-clac case-c``: the paper's Case C (third-order system, RBFNN + DSC, runs C.I and C.II).

Flags, configuration (``experiments/case_c.toml``, ``--set``, e.g. ``--set
dsc_coupling=printed``, ``--duration``) and validation as for every ODE case
(:mod:`arm_clac.commands._experiment`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from arm_clac.cases.case_c import CaseCConfig, config_from_mapping, run_case_c
from arm_clac.commands._experiment import OdeCommand


def _describe(name: str, r: Mapping[str, Any]) -> str:
    psi = ", ".join(f"{v:.4f}" for v in r["psi_estimation_rms"])
    return (
        f"{name}: {r['law']} update, RMS(ψ̂_j − ψ_j) over the last half = [{psi}], "
        f"max|x| = {max(r['max_abs_state']):.3f}, max|u| = {r['max_abs_input']:.3f}, "
        f"loop {r['wall_time']:.2f} s"
    )


COMMAND = OdeCommand[CaseCConfig](
    name="case_c",
    help="run the paper's Case C (third-order system, RBFNN dynamic surface control)",
    description="Run the paper's Case C: C.I (σ-modification) and C.II (composite law "
    "with the spectral LRE) on the third-order system of §IV-C.",
    default_duration=20.0,
    set_example="dsc_coupling=printed",
    from_mapping=config_from_mapping,
    runner=run_case_c,
    describe=_describe,
)
"""The subcommand (also run by ``arm-clac run`` for an ``experiment = "case_c"`` file)."""

add_parser = COMMAND.add_parser
resolve_config = COMMAND.resolve_config
run = COMMAND.run
