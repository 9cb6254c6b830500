"""``summary.csv`` and ``tuning.csv``: the results per group, median and spread over seeds.

A group is a variant and the values of every swept key that is not a seed
(:func:`~arm_clac.sweep.spec.is_seed_key`: the key's last part ends with ``seed``, e.g.
``reference.seed``). In a tuning study only the test runs are summarised, so each
variant appears at its tuned setting (the tuned keys are columns) over the held-out test
seeds (with several tuning objectives, one group per objective: the ``objective``
column names it). Per group: ``runs``, ``ok``, ``diverged``, ``failed``, then for each
numeric metric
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

NOT_METRICS = ("variant", "phase", "trial", "objective", "status", "run", "divergence_reason")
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
        ident = (row["variant"], row.get("objective"), *(repr(row.get(k)) for k in keys))
        groups.setdefault(ident, []).append(row)
    metrics = metric_names(chosen, swept)
    out = []
    for members in groups.values():
        first = members[0]
        summary: Row = {"variant": first["variant"], **{k: first.get(k) for k in keys}}
        if tuning:
            summary["objective"] = first.get("objective")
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

Score = tuple[float, ...]
"""A candidate's score on an objective: the median of each of its metrics."""


def candidate_scores(rows: Sequence[Row], metrics: Sequence[str]) -> dict[Candidate, Score]:
    """Each candidate's score over its tune runs (:func:`~arm_clac.sweep.tune.score`).

    ``rows``: the tune-phase rows, each with its group index under ``"_group"``. A run
    whose status is not ``ok`` scores +∞.
    """
    from arm_clac.sweep.tune import score

    found: dict[Candidate, list[Row]] = {}
    for row in rows:
        found.setdefault((row["_group"], row["variant"], row["trial"]), []).append(row)
    return {
        c: tuple(
            score([number(r.get(m)) if r["status"] == "ok" else math.inf for r in runs])
            for m in metrics
        )
        for c, runs in found.items()
    }


def winners(scores: dict[Candidate, Score]) -> dict[tuple[int, str], int]:
    """(group, variant) → the trial of the lowest score (lexicographic; the first of equal)."""
    best: dict[tuple[int, str], tuple[Score, int]] = {}
    for (group, variant, trial), value in scores.items():
        current = best.get((group, variant))
        if current is None or (value, trial) < current:
            best[group, variant] = (value, trial)
    return {k: trial for k, (_, trial) in best.items()}


def tuning_rows(
    rows: Sequence[Row], swept: Sequence[str], objectives: Sequence[tuple[str, ...]]
) -> list[Row]:
    """``tuning.csv``: per group, variant and candidate: its values, scores, and the curves.

    Columns after the candidate's values: ``runs``; ``<metric>.score`` per metric of the
    objectives; ``chosen`` (the winner of some objective) and ``chosen_by`` (the objectives
    it won, ``; ``-separated); per objective ``best.<objective>``, the tuning curve: the
    first metric's score of the best candidate (lexicographically) among this variant's
    trials up to this one.
    """
    from arm_clac.sweep.tune import objective_name

    keys = group_keys(swept)
    metrics = list(dict.fromkeys(m for o in objectives for m in o))
    scores = candidate_scores(rows, metrics)
    by_objective = {
        objective_name(o): {c: tuple(s[metrics.index(m)] for m in o) for c, s in scores.items()}
        for o in objectives
    }
    chosen = {name: winners(sc) for name, sc in by_objective.items()}
    first: dict[Candidate, Row] = {}
    counts: dict[Candidate, int] = {}
    for row in rows:
        c = (row["_group"], row["variant"], row["trial"])
        first.setdefault(c, row)
        counts[c] = counts.get(c, 0) + 1
    curves: dict[tuple[str, int, str], Score] = {}
    out = []
    for c in first:  # the plan's order: group, variant, trial
        row = first[c]
        won = [name for name, w in chosen.items() if w[c[0], c[1]] == c[2]]
        table: Row = {"variant": c[1], **{k: row.get(k) for k in keys}, "trial": c[2]}
        table["runs"] = counts[c]
        table.update({f"{m}.score": scores[c][i] for i, m in enumerate(metrics)})
        table["chosen"] = bool(won)
        table["chosen_by"] = "; ".join(won)
        for name, sc in by_objective.items():
            so_far = curves.get((name, c[0], c[1]))
            if so_far is None or sc[c] < so_far:
                curves[name, c[0], c[1]] = so_far = sc[c]
            table[f"best.{name}"] = so_far[0]
        out.append(table)
    return out
