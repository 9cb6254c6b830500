"""The golden records of Case A: what a run's record holds, and how it is made.

A finished run's record is its ``metrics.json`` entry (wall-clock fields dropped). A
diverged run's record is *not* its blow-up: once the run is unstable, round-off is
amplified until a bound trips, so which bound trips and when is set by the last bits of
every operation — another CPU, another BLAS kernel or another order of a sum moves it
(measured: a change of q̇(0) by 1e-15…1e-13 rad/s moves ``standard``/``uniform``'s
divergence anywhere in 0.385–0.436 s, and the bound that trips between ‖θ̂‖, ‖q̇‖ and ‖τ‖).
Its record is therefore

- its status and divergence time, compared within :data:`DIVERGENCE_RTOL`, and
- ``early``: the metrics of the same run stopped at :func:`early_time` (half its divergence
  time), well before the blow-up, compared like a finished run's.

Regenerate deliberately, after a change of results, with ``python tests/golden.py``
(writes the ``early`` records of the files in ``tests/data``; the finished runs' records
and the divergence times are kept, so that a regeneration cannot hide a change of them).
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from arm_clac.comparison import load_config, prepare, run_variant, with_overrides
from arm_clac.metrics import WALL_CLOCK_FIELDS
from arm_clac.paths import experiment

DATA = Path(__file__).parent / "data"
CONFIGS = {
    ("paper", "explicit"): "golden_case_a_paper_5s.json",
    ("base", "explicit"): "golden_case_a_base_5s.json",
    ("standard", "explicit"): "golden_case_a_standard_5s.json",
    ("base", "semi-implicit"): "golden_case_a_base_semi-implicit_5s.json",
}
"""(regressor, θ̂ update) → golden file; each holds variants :data:`VARIANTS`, 5 s."""
VARIANTS = ("none", "uniform", "spectral", "periodic")
DURATION = 5.0
EARLY_FRACTION = 0.5
"""A diverged run's ``early`` record stops at this fraction of its divergence time.

Measured (q̇(0) changed by ±1e-15, ±3e-15, ±1e-14 and 1e-13 rad/s, every diverged run of
the four files): at half the divergence time every figure moved by at most 4e-13 relative;
at 0.75 ``standard``/``uniform``'s θ̂ moved by 2.4e-5 and at 0.9 by 18× itself. Half keeps
a margin of three orders of magnitude below the 1e-9 rule.
"""
DIVERGENCE_RTOL = 0.25
"""A diverged run's divergence time, relative to the golden one.

The perturbations above spread ``standard``/``uniform``'s time over 0.385–0.436 s (13 %);
the other diverged runs did not move. 25 % is that spread with a margin of two, and still
tells a run that diverges at a different stage (e.g. ``base``/``none`` at 0.24 s from
``base``/``uniform`` at 1.40 s).
"""
DIVERGED_KEYS = ("status", "divergence_time", "early")
"""What a diverged run's golden record holds."""


def early_time(divergence_time: float) -> float:
    """Where a diverged run's ``early`` record stops [s]: :data:`EARLY_FRACTION` of its
    divergence time, on the 1 ms grid."""
    return round(EARLY_FRACTION * divergence_time, 3)


def run_record(
    regressor: str,
    update: str,
    variant: str,
    duration: float,
    qd0: Sequence[float] | None = None,
) -> dict[str, Any]:
    """The metrics of one Case A variant run for ``duration`` s (wall-clock fields dropped).

    ``qd0``: the initial joint velocities [rad/s] (default: the shipped config's, zero);
    a tiny change of them perturbs the run's round-off.
    """
    changes: dict[str, Any] = {
        "robot.regressor": regressor,
        "adaptive_law.discretisation": update,
        "simulation.duration": duration,
        "variants": [variant],
    }
    if qd0 is not None:
        changes["initial.qd0"] = list(qd0)
    config = with_overrides(load_config(experiment("case_a.toml")), **changes)
    record = run_variant(prepare(config), variant).metrics.to_dict()
    for key in WALL_CLOCK_FIELDS:
        record.pop(key, None)
    return record


def early_record(regressor: str, update: str, variant: str, divergence_time: float) -> dict:
    """The ``early`` record of a diverged run: its metrics at :func:`early_time`."""
    return {"time": early_time(divergence_time)} | run_record(
        regressor, update, variant, early_time(divergence_time)
    )


def regenerate(names: Sequence[str] = ()) -> None:
    """Rewrite the ``early`` records of the golden files (all, or those named)."""
    for (regressor, update), name in CONFIGS.items():
        if names and name not in names:
            continue
        path = DATA / name
        golden = json.loads(path.read_text())
        for variant, run in golden["runs"].items():
            if run["status"] == "diverged":
                t = run["divergence_time"]
                golden["runs"][variant] = {
                    "status": "diverged",
                    "divergence_time": t,
                    "early": early_record(regressor, update, variant, t),
                }
        path.write_text(json.dumps(golden, indent=2, ensure_ascii=False) + "\n")
        print(f"wrote {path}")


if __name__ == "__main__":
    regenerate(sys.argv[1:])
