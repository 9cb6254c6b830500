"""The deviation table of ``study_eigen_period.toml``: each N against N = 1 on the same runs.

    python experiments/eigen_period_table.py runs/study_eigen_period/results.csv [BENCH.json]

For every (arm, θ̂ update, variant) the relative change ``|x_N − x_1| / |x_1|`` of the RMS
tracking error (whole run and last half), of ‖θ̃_e‖ (the final θ − θ̂ on R[W]) and of
λ_max(W) (the run's maximum); printed per N, arm and update as the largest over the
variants, then the rule of thumb: the largest N whose deviations all stay ≤ 1e-3. Also the
median real-time factor of each N relative to N = 1 (machine-dependent).

With ``BENCH.json`` (``arm-clac bench ... --eigen-period 1,2,... --json``, one invocation so
that every N is timed in the same sitting) it also prints the trade-off curve: per N, the
bench's RTF of each variant and the largest deviation of the sweep, over every arm and on
the bench's arm alone.
"""

from __future__ import annotations

import csv
import json
import statistics
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

METRICS = {
    "rms e": "rms_tracking_error",
    "rms e 2nd½": "rms_tracking_error_last_half",
    "‖θ̃_e‖": "excited_parameter_error_final",
    "λmax(W)": "eigenvalue_max",
}
RULE = 1e-3


def main(path: str, bench: str | None = None) -> None:
    """Print the sweep's deviation table, the rules of thumb and (``bench``) the trade-off.

    Args:
        path: The sweep's ``results.csv``.
        bench: ``arm-clac bench --json`` output for several N, or None.
    """
    rows = list(csv.DictReader(Path(path).open()))
    runs: dict[tuple[str, str, str], dict[int, dict[str, str]]] = defaultdict(dict)
    for row in rows:
        key = (Path(row["robot.model"]).stem, row["adaptive_law.discretisation"], row["variant"])
        runs[key][int(row["estimator.eigen_period"])] = row
    periods = sorted({n for by_n in runs.values() for n in by_n if n > 1})
    arms = sorted({key[:2] for key in runs})
    print("| N | arm | update | " + " | ".join(METRICS) + " | RTF / RTF(N=1) |")
    print("|---|---|---|" + "---|" * (len(METRICS) + 1))
    worst_of: dict[int, float] = {}
    rms_of: dict[int, float] = {}
    for n in periods:
        worst_of[n] = 0.0
        for arm in arms:
            worst = dict.fromkeys(METRICS, 0.0)
            speedups: list[float] = []
            for key, by_n in runs.items():
                if key[:2] != arm or n not in by_n or 1 not in by_n:
                    continue
                base, row = by_n[1], by_n[n]
                for label, change in changes(base, row).items():
                    worst[label] = max(worst[label], change)
                if base["status"] != "ok" or row["status"] != "ok":
                    continue
                speedups.append(float(row["real_time_factor"]) / float(base["real_time_factor"]))
            if not speedups:
                continue
            worst_of[n] = max(worst_of[n], *worst.values())
            rms_of[n] = max(rms_of.get(n, 0.0), worst["rms e"], worst["rms e 2nd½"])
            cells = " | ".join(f"{worst[label]:.1e}" for label in METRICS)
            speed = f"{statistics.median(speedups):.2f}"
            print(f"| {n} | {arm[0]} | {arm[1]} | {cells} | {speed} |")
    kept = [n for n in periods if all(worst_of[m] <= RULE for m in periods if m <= n)]
    print(f"\nlargest N with every deviation <= {RULE:g}: {max(kept) if kept else 1}")
    rms = [n for n in periods if all(rms_of.get(m, 0.0) <= RULE for m in periods if m <= n)]
    print(f"largest N with the RMS deviations <= {RULE:g}: {max(rms) if rms else 1}")
    for n in [1, *periods]:
        residual = [float(by_n[n]["lre_residual_final"]) for by_n in runs.values() if n in by_n]
        print(f"N = {n}: largest final |Z - W theta| over the runs {max(residual):.1e}")
    if bench is not None:
        trade_off(runs, worst_of, json.loads(Path(bench).read_text()))


def changes(base: dict[str, str], row: dict[str, str]) -> dict[str, float]:
    """Per :data:`METRICS` label, ``|x_N − x_1| / |x_1|`` (inf where a run is not ``ok``)."""
    if base["status"] != "ok" or row["status"] != "ok":
        return dict.fromkeys(METRICS, float("inf"))
    return {
        label: abs(float(row[c]) - float(base[c])) / abs(float(base[c]))
        for label, c in METRICS.items()
    }


def trade_off(
    runs: dict[tuple[str, str, str], dict[int, dict[str, str]]],
    worst_of: dict[int, float],
    benches: list[dict[str, Any]] | dict[str, Any],
) -> None:
    """Print RTF (the bench's, per variant) against the sweep's largest deviation, per N."""
    benches = benches if isinstance(benches, list) else [benches]
    arm = Path(str(benches[0]["robot"])).stem
    names = list(benches[0]["runs"])
    print(f"\ntrade-off on {arm} (RTF: arm-clac bench, one sitting)")
    print(
        "| N | " + " | ".join(f"{v} RTF" for v in names) + " | largest deviation, "
        f"{arm} | largest deviation, all arms |"
    )
    print("|---|" + "---|" * (len(names) + 2))
    for entry in benches:
        n = int(entry["eigen_period"])
        own = max(
            (
                max(changes(by_n[1], by_n[n]).values())
                for key, by_n in runs.items()
                if key[0] == arm and n in by_n and 1 in by_n and n > 1
            ),
            default=0.0,
        )
        rtfs = " | ".join(f"{entry['runs'][v]['rtf']:.2f}" for v in names)
        print(f"| {n} | {rtfs} | {own:.1e} | {worst_of.get(n, 0.0):.1e} |")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else None)
