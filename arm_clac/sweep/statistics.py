"""Paired statistics over seeds: is one variant really better than another, per metric?

Every variant of a group runs the same seeds (the values of the sweep's seed-like keys,
:func:`~arm_clac.sweep.spec.is_seed_key`), so variants are compared seed by seed. For a
group (the values of the swept keys that are neither seeds nor tuned) and a metric ``m``
(lower is better), a run's value is ``m`` when its status is ``ok``, ``+∞`` when it
diverged (a loss) and missing when it failed (excluded, and counted). The variant with
the lowest median (diverged runs included as ``+∞``; ties: the first listed) is the
reference ``b``, and every variant ``v`` is compared with it on the seeds where neither
failed:

* the per-seed ratio ``r_s = m_v(s) / m_b(s)`` (``∞/∞`` and ``0/0`` are 1; a ratio is
  clipped to ``[1/RATIO_CAP, RATIO_CAP]`` so that a diverged run is a finite, huge
  number the bootstrap can resample; shown as ``∞``);
* its median with a 95 % confidence interval: SciPy's ``bootstrap`` (percentile method,
  :data:`RESAMPLES` resamples, a generator seeded by ``seed``), NaN with fewer than two
  paired seeds;
* the win rate ``(#{m_v < m_b} + ½ #{m_v = m_b}) / n``;
* the Wilcoxon signed-rank p-value (SciPy, two-sided) of ``log r_s`` (1 when every
  ratio is 1).

``b`` is declared **best** only when the interval of every other variant lies above 1;
otherwise the variants whose interval contains 1 (or has none) tie with it.

Ratios need values ≥ 0: a metric that some run reports below 0 (a change, such as
``phases.still.excited_parameter_error_change_max``) is not compared (:func:`signed`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from arm_clac.sweep.spec import is_seed_key
from arm_clac.sweep.summary import STATUSES
from arm_clac.sweep.table import Row, number

RATIO_CAP = 1e12
"""Largest per-seed ratio kept (a diverged run against a finite one)."""

RESAMPLES = 2000
"""Bootstrap resamples per interval."""

CONFIDENCE = 0.95
"""Confidence level of the intervals."""

STAT_METRICS = (
    "rms_tracking_error",
    "rms_tracking_error_last_half",
    "parameter_error_final",
    "excited_parameter_error_final",
)
"""Metrics compared by default (with the tuning objectives)."""


@dataclass(frozen=True)
class Comparison:
    """One variant against the group's reference on one metric.

    Attributes:
        variant: The variant.
        runs: Its runs in the group; ``ok``, ``diverged``, ``failed`` of them.
        median: Median of the metric over its ``ok`` runs (NaN when none).
        iqr: Their interquartile range q75 − q25.
        paired: Seeds compared with the reference (neither failed).
        ratio: Median per-seed ratio to the reference (1 for the reference itself).
        low: Lower bound of its 95 % bootstrap interval (NaN: fewer than two seeds).
        high: Upper bound.
        win_rate: Share of paired seeds where it beats the reference (ties count ½).
        p: Wilcoxon signed-rank p-value of the log ratios (NaN: no paired seed).
    """

    variant: str
    runs: int
    ok: int
    diverged: int
    failed: int
    median: float
    iqr: float
    paired: int
    ratio: float
    low: float
    high: float
    win_rate: float
    p: float

    @property
    def above_one(self) -> bool:
        """Whether its interval lies above 1 (the reference is strictly better)."""
        return math.isfinite(self.low) and self.low > 1.0


@dataclass(frozen=True)
class Verdict:
    """The comparison of a group's variants on one metric.

    Attributes:
        metric: The metric (lower is better).
        setting: Group key → value.
        reference: The variant of lowest median (all others are compared with it).
        best: ``reference`` if every interval lies above 1, else None.
        ties: The variants whose interval contains 1 or is undefined (not the reference).
        rows: One :class:`Comparison` per variant, ranked (reference first).
    """

    metric: str
    setting: dict[str, Any]
    reference: str
    best: str | None
    ties: tuple[str, ...]
    rows: tuple[Comparison, ...]


def compared_metrics(rows: Sequence[Row], objectives: Sequence[str]) -> list[str]:
    """The objectives, then :data:`STAT_METRICS`, that some run of ``rows`` reports (≥ 0)."""
    names = dict.fromkeys([*objectives, *STAT_METRICS])
    return [
        m
        for m in names
        if any(not math.isnan(number(r.get(m))) for r in rows) and signed(rows, m) is None
    ]


def signed(rows: Sequence[Row], metric: str) -> float | None:
    """The lowest value below 0 that an ``ok`` run of ``rows`` reports for ``metric``, or None."""
    values = [number(r.get(metric)) for r in rows if r["status"] == "ok"]
    low = min((v for v in values if v < 0.0), default=None)
    return low


def run_value(row: Row, metric: str) -> float | None:
    """A run's value: the metric if ``ok`` (NaN → missing), ``+∞`` if diverged, None if failed."""
    if row["status"] == "diverged":
        return math.inf
    value = number(row.get(metric))
    return value if row["status"] == "ok" and not math.isnan(value) else None


def median_iqr(rows: Sequence[Row], metric: str) -> tuple[float, float]:
    """Median and interquartile range of ``metric`` over the ``ok`` runs with a finite value.

    Diverged runs (``+∞``) and failed ones are left out; NaN, NaN when none is left.
    """
    values = np.array([x for x in (run_value(r, metric) for r in rows) if x is not None], float)
    values = values[np.isfinite(values)]
    if not values.size:
        return math.nan, math.nan
    q25, q50, q75 = np.percentile(values, [25, 50, 75])
    return float(q50), float(q75 - q25)


def status_counts(rows: Sequence[Row]) -> tuple[int, int, int]:
    """How many of ``rows`` are ``ok``, ``diverged`` and ``failed``."""
    ok, diverged, failed = (sum(r["status"] == s for r in rows) for s in STATUSES)
    return ok, diverged, failed


def ratio(a: float, b: float) -> float:
    """``a / b`` of two values ≥ 0 (``∞/∞``, ``0/0``: 1), clipped to ``RATIO_CAP``."""
    if a == b:
        return 1.0
    if b == 0.0 or math.isinf(a):
        return RATIO_CAP
    if math.isinf(b):
        return 1.0 / RATIO_CAP
    return min(max(a / b, 1.0 / RATIO_CAP), RATIO_CAP)


def interval(ratios: np.ndarray, seed: int) -> tuple[float, float]:
    """95 % percentile-bootstrap interval of the median of ``ratios`` (NaN for n < 2)."""
    if ratios.size < 2:
        return math.nan, math.nan
    if np.all(ratios == ratios[0]):
        return float(ratios[0]), float(ratios[0])
    from scipy.stats import bootstrap

    res = bootstrap(
        (ratios,), np.median, confidence_level=CONFIDENCE, n_resamples=RESAMPLES,
        method="percentile", rng=np.random.default_rng(seed),
    )  # fmt: skip
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def signed_rank_p(ratios: np.ndarray) -> float:
    """Two-sided Wilcoxon signed-rank p of ``log ratios`` (1 when all are 1, NaN for none)."""
    if ratios.size == 0:
        return math.nan
    logs = np.log(ratios)
    if np.all(logs == 0.0):
        return 1.0
    from scipy.stats import wilcoxon

    return float(wilcoxon(logs).pvalue)


def compare(
    members: dict[str, list[Row]], seed_keys: Sequence[str], metric: str, seed: int
) -> tuple[str, list[Comparison]]:
    """The reference of one group (variant → its runs) and every variant against it."""
    values = {
        v: {tuple(repr(r.get(k)) for k in seed_keys): run_value(r, metric) for r in rows}
        for v, rows in members.items()
    }
    order = list(members)

    def rank(v: str) -> tuple[float, int]:
        kept = [x for x in values[v].values() if x is not None]
        return (float(np.median(kept)) if kept else math.inf, order.index(v))

    ranked = sorted(order, key=rank)
    ref = ranked[0]
    out = []
    for v in ranked:
        rows = members[v]
        median, iqr = median_iqr(rows, metric)
        pairs = [
            (x, y)
            for s, x in values[v].items()
            if x is not None and (y := values[ref].get(s)) is not None
        ]
        ratios = np.array([ratio(a, b) for a, b in pairs], dtype=float)
        low, high = interval(ratios, seed) if v != ref else (1.0, 1.0)
        wins = sum(a < b for a, b in pairs) + 0.5 * sum(a == b for a, b in pairs)
        out.append(
            Comparison(
                v, len(rows), *status_counts(rows), median, iqr,
                len(pairs), float(np.median(ratios)) if ratios.size else math.nan, low, high,
                wins / len(pairs) if pairs else math.nan,
                signed_rank_p(ratios) if v != ref else math.nan,
            )
        )  # fmt: skip
    return ref, out


def verdicts(
    rows: Sequence[Row],
    swept: Sequence[str],
    tuned: Sequence[str],
    metrics: Sequence[str],
    seed: int = 0,
) -> list[Verdict]:
    """Per group (swept keys that are neither seeds nor tuned) and metric, the verdict.

    ``rows``: the runs compared (in a tuning study, the test runs of the winners).
    """
    keys = [k for k in swept if not is_seed_key(k) and k not in tuned]
    seed_keys = [k for k in swept if is_seed_key(k)]
    groups: dict[tuple[str, ...], dict[str, list[Row]]] = {}
    for row in rows:
        ident = tuple(repr(row.get(k)) for k in keys)
        groups.setdefault(ident, {}).setdefault(row["variant"], []).append(row)
    out = []
    for members in groups.values():
        first = next(iter(members.values()))[0]
        setting = {k: first.get(k) for k in keys}
        for metric in metrics:
            ref, compared = compare(members, seed_keys, metric, seed)
            others = [c for c in compared if c.variant != ref]
            best = ref if others and all(c.above_one for c in others) else None
            ties = () if best else tuple(c.variant for c in others if not c.above_one)
            out.append(Verdict(metric, setting, ref, best, ties, tuple(compared)))
    return out


def statistics_rows(found: Sequence[Verdict]) -> list[Row]:
    """``statistics.csv``: one row per group, metric and variant."""
    return [
        {
            **v.setting,
            "metric": v.metric,
            "variant": c.variant,
            "rank": i + 1,
            "runs": c.runs,
            "ok": c.ok,
            "diverged": c.diverged,
            "failed": c.failed,
            "median": c.median,
            "iqr": c.iqr,
            "paired": c.paired,
            "ratio": c.ratio,
            "ratio_low": c.low,
            "ratio_high": c.high,
            "win_rate": c.win_rate,
            "p": c.p,
            "verdict": standing(v, c.variant),
        }
        for v in found
        for i, c in enumerate(v.rows)
    ]


def standing(verdict: Verdict, variant: str) -> str:
    """``best``, ``tie`` (with the reference, or the reference itself undeclared) or ``worse``."""
    if verdict.best == variant:
        return "best"
    return "tie" if variant == verdict.reference or variant in verdict.ties else "worse"
