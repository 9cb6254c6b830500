"""The deviation table of ``study_eigen_period.toml``: each N against N = 1 on the same runs.

    python experiments/eigen_period_table.py runs/study_eigen_period/results.csv

For every (arm, θ̂ update, variant) the relative change ``|x_N − x_1| / |x_1|`` of the RMS
tracking error (whole run and last half), of ‖θ̃_e‖ (the final θ − θ̂ on R[W]) and of
λ_max(W) (the run's maximum); printed per N, arm and update as the largest over the
variants, then the rule of thumb: the largest N whose deviations all stay ≤ 1e-3. Also the
median real-time factor of each N relative to N = 1 (machine-dependent).
"""

from __future__ import annotations

import csv
import statistics
import sys
from collections import defaultdict
from pathlib import Path

METRICS = {
    "rms e": "rms_tracking_error",
    "rms e 2nd½": "rms_tracking_error_last_half",
    "‖θ̃_e‖": "excited_parameter_error_final",
    "λmax(W)": "eigenvalue_max",
}
RULE = 1e-3


def main(path: str) -> None:
    """Print the table of the sweep's ``results.csv`` at ``path`` and the rules of thumb."""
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
                if base["status"] != "ok" or row["status"] != "ok":
                    worst = dict.fromkeys(METRICS, float("inf"))
                    continue
                for label, column in METRICS.items():
                    ref, value = float(base[column]), float(row[column])
                    worst[label] = max(worst[label], abs(value - ref) / abs(ref))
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


if __name__ == "__main__":
    main(sys.argv[1])
