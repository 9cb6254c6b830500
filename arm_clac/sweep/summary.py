"""``summary.csv`` and ``tuning.csv``: the results per group, median and spread over seeds.

A group is a variant and the values of every swept key that is not a seed
(:func:`~arm_clac.sweep.spec.is_seed_key`: the key's last part ends with ``seed``, e.g.
``reference.seed``). In a tuning study only the test runs are summarised, so each
variant appears at its tuned setting (the tuned keys are columns) over the held-out test
seeds. Per group: ``runs``, ``ok``, ``diverged``, ``failed``, then for each numeric metric
``<metric>.median`` and ``<metric>.iqr`` (interquartile range, q75 − q25) over the
group's runs with status ``ok`` (NaN when none is: read them with ``diverged``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from arm_clac.metrics import WALL_CLOCK_FIELDS
from arm_clac.sweep.spec import is_seed_key
from arm_clac.sweep.table import Row, number

STATUSES = ("ok", "diverged", "failed")
"""Run statuses counted per group."""

NOT_METRICS = ("variant", "phase", "trial", "status", "run", "divergence_reason")
"""Row columns that are not metrics."""


def group_keys(swept: Sequence[str]) -> list[str]:
    """The swept keys that define a group (all but the seed-like ones)."""
    return [k for k in swept if not is_seed_key(k)]


def metric_names(rows: Sequence[Row], swept: Sequence[str]) -> list[str]:
    """The numeric metric columns (wall-clock ones last)."""
    names = [
        k for k in dict.fromkeys(k for row in rows for k in row)
        if k not in NOT_METRICS and k not in swept
        and any(not math.isnan(number(row.get(k))) for row in rows)
    ]  # fmt: skip
    return [k for k in names if k not in WALL_CLOCK_FIELDS] + [
        k for k in names if k in WALL_CLOCK_FIELDS
    ]


def summarize(rows: Sequence[Row], swept: Sequence[str], tuning: bool) -> list[Row]:
    """One row per group, in order of first appearance."""
    keys = group_keys(swept)
    chosen = [r for r in rows if not tuning or r.get("phase") == "test"]
    groups: dict[tuple[Any, ...], list[Row]] = {}
    for row in chosen:
        ident = (row["variant"], *(repr(row.get(k)) for k in keys))
        groups.setdefault(ident, []).append(row)
    metrics = metric_names(chosen, swept)
    out = []
    for members in groups.values():
        first = members[0]
        summary: Row = {"variant": first["variant"], **{k: first.get(k) for k in keys}}
        if tuning:
            summary["trial"] = first.get("trial")
        summary["runs"] = len(members)
        for status in STATUSES:
            summary[status] = sum(r["status"] == status for r in members)
        ok = [r for r in members if r["status"] == "ok"]
        for name in metrics:
            values = np.array([number(r.get(name)) for r in ok], dtype=float)
            values = values[np.isfinite(values)]
            if values.size:
                q25, q50, q75 = np.percentile(values, [25, 50, 75])
                summary[f"{name}.median"], summary[f"{name}.iqr"] = float(q50), float(q75 - q25)
            else:
                summary[f"{name}.median"] = summary[f"{name}.iqr"] = math.nan
        out.append(summary)
    return out


Candidate = tuple[int, str, int]
"""(group, variant, trial) of a tuning candidate at one grid point."""


def candidate_scores(rows: Sequence[Row], metric: str) -> dict[Candidate, float]:
    """Each candidate's score over its tune runs (:func:`~arm_clac.sweep.tune.score`).

    ``rows``: the tune-phase rows, each with its group index under ``"_group"``. A run
    whose status is not ``ok`` scores +∞.
    """
    from arm_clac.sweep.tune import score

    found: dict[Candidate, list[float]] = {}
    for row in rows:
        value = number(row.get(metric)) if row["status"] == "ok" else math.inf
        found.setdefault((row["_group"], row["variant"], row["trial"]), []).append(value)
    return {c: score(values) for c, values in found.items()}


def winners(scores: dict[Candidate, float]) -> dict[tuple[int, str], int]:
    """(group, variant) → the trial of the lowest score (the first of equal ones)."""
    best: dict[tuple[int, str], tuple[float, int]] = {}
    for (group, variant, trial), value in scores.items():
        current = best.get((group, variant))
        if current is None or (value, trial) < current:
            best[group, variant] = (value, trial)
    return {k: trial for k, (_, trial) in best.items()}


def tuning_rows(
    rows: Sequence[Row], swept: Sequence[str], metric: str, scores: dict[Candidate, float]
) -> list[Row]:
    """``tuning.csv``: per group, variant and candidate: its values, score, and if it won."""
    keys = group_keys(swept)
    chosen = winners(scores)
    first: dict[Candidate, Row] = {}
    counts: dict[Candidate, int] = {}
    for row in rows:
        c = (row["_group"], row["variant"], row["trial"])
        first.setdefault(c, row)
        counts[c] = counts.get(c, 0) + 1
    return [
        {
            "variant": c[1],
            **{k: row.get(k) for k in keys},
            "trial": c[2],
            "runs": counts[c],
            f"{metric}.score": scores[c],
            "chosen": chosen[c[0], c[1]] == c[2],
        }
        for c, row in first.items()
    ]
