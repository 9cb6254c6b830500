"""The overview of a comparison: one scalar per run per quantity, and axes that show them.

An :class:`OverviewPlot` reduces a run's signal to one line (‖e‖, log10 ‖e‖, λ_min(W),
…), so the first tab of the viewer has one plot per quantity with one line per run. The
y-range of each plot (:func:`axis_range`) comes from the runs that finished: a diverged
run's blow-up ends its line at the divergence and never sets the axes of plots it shares.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from arm_clac.metrics import RunMetrics, format_table
from arm_clac.reference.base import PHASE_KINDS
from arm_clac.trace import Trace

Reduce = Literal["norm", "log10norm", "first", "last", "diffnorm"]


@dataclass(frozen=True)
class OverviewPlot:
    """One plot of the overview: a scalar per sample of each run.

    Attributes:
        name: Entity leaf (``/{run}/overview/{name}``): letters, digits, ``_``, ``-``.
        title: The plot's title (e.g. ``"‖e‖ [rad]"``).
        signal: The run's signal it is computed from.
        reduce: ``"norm"`` (Euclidean norm over components), ``"log10norm"`` (log10 of
            it), ``"first"``/``"last"`` (first/last component: λ_min/λ_max of the
            ascending eigenvalues, ‖θ̃_e‖/‖θ̃_u‖), ``"diffnorm"`` (‖signal − other‖).
        other: The second signal of ``"diffnorm"``.
        legend: Show the legend (one entry per run) in this plot's top-right corner.
        integer: The quantity is an integer (rank): its range starts at 0.
    """

    name: str
    title: str
    signal: str
    reduce: Reduce = "norm"
    other: str | None = None
    legend: bool = False
    integer: bool = False


LOG_FLOOR = 1e-12
"""log10 ‖e‖ of an exact zero is drawn at log10(LOG_FLOOR)."""


def error_plots(signal: str, symbol: str = "e", unit: str = "") -> list[OverviewPlot]:
    """‖e‖ (with the legend) and log10 ‖e‖ of the tracking error ``signal``.

    Rerun 0.41's time-series view has no logarithmic axis, so log10 ‖e‖ is its own series.
    """
    suffix = f" [{unit}]" if unit else ""
    return [
        OverviewPlot("e_norm", f"tracking ‖{symbol}‖{suffix}", signal, "norm", legend=True),
        OverviewPlot("e_log10", f"log10 ‖{symbol}‖", signal, "log10norm"),
    ]


def excitation_plots() -> list[OverviewPlot]:
    """λ_min(W), λ_max(W) (of the ascending ``eigenvalues``) and ``rank`` W."""
    return [
        OverviewPlot("lambda_min", "λ_min(W)", "eigenvalues", "first"),
        OverviewPlot("lambda_max", "λ_max(W)", "eigenvalues", "last"),
        OverviewPlot("rank", "rank W", "rank", "first", integer=True),
    ]


def reduce_signal(trace: Trace, plot: OverviewPlot) -> np.ndarray | None:
    """(N,) values of ``plot`` for one run, or None when the run lacks its signal."""
    if plot.signal not in trace.signals:
        return None
    y = np.asarray(trace.signals[plot.signal], dtype=np.float64)
    if plot.reduce == "first":
        return y[:, 0].copy()
    if plot.reduce == "last":
        return y[:, -1].copy()
    if plot.reduce == "diffnorm":
        if plot.other is None or plot.other not in trace.signals:
            return None
        y = y - np.asarray(trace.signals[plot.other], dtype=np.float64)
    with np.errstate(over="ignore", invalid="ignore"):
        norm = np.sqrt(np.sum(y * y, axis=1))
    if plot.reduce == "log10norm":
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.log10(np.maximum(norm, LOG_FLOOR))
    return norm


def axis_range(
    values: Mapping[str, np.ndarray],
    diverged: Mapping[str, float],
    *,
    integer: bool = False,
    pad: float = 0.05,
) -> tuple[float, float] | None:
    """The y-range of a plot shared by ``values`` (run → samples): from the finished runs.

    The runs not in ``diverged`` set the range (finite min to max, padded by ``pad`` of
    the span). When every run diverged, each run's samples before the last tenth of its
    duration do (its blow-up is in that last tenth). ``integer``: the range starts at 0
    and ends half a unit above the largest value. None: no finite sample.
    """
    finished = [v for name, v in values.items() if name not in diverged]
    if not finished:
        finished = [v[: max(1, int(0.9 * v.size))] for v in values.values()]
    floor = math.log10(LOG_FLOOR)  # log10 of an exact zero (e.g. e at t = 0) is no data
    finite = [v[np.isfinite(v) & (v != floor)] for v in finished]
    finite = [v for v in finite if v.size]
    if not finite:
        return None
    lo = float(min(v.min() for v in finite))
    hi = float(max(v.max() for v in finite))
    if integer:
        return (min(0.0, lo), hi + 0.5)
    span = hi - lo if hi > lo else max(abs(hi), 1.0)
    return (lo - pad * span, hi + pad * span)


def robust_range(rows: np.ndarray, pad: float = 0.1) -> tuple[float, float] | None:
    """A y-range of a diverged run's own plot: 1st–99th percentiles of its first 95 %.

    ``rows``: (N, …) samples in time order. The blow-up of the last samples would
    otherwise flatten everything before it.
    """
    rows = np.asarray(rows, dtype=np.float64)
    v = rows[: max(1, int(0.95 * rows.shape[0]))].reshape(-1)
    v = v[np.isfinite(v)]
    if not v.size:
        return None
    lo, hi = (float(x) for x in np.percentile(v, [1.0, 99.0]))
    span = hi - lo if hi > lo else max(abs(hi), 1.0)
    return (lo - pad * span, hi + pad * span)


def shared_events(runs: Mapping[str, Trace]) -> dict[str, float]:
    """Events to mark in every overview plot: those of every run that lasted past them.

    (An event of one estimator's own memory, e.g. a kept-window switch, stays in the event
    log; a reference or payload switch, which every run sees, is marked. So do a task's
    attach and release; its phase changes, ``KIND N``, stay in the event log and the runs'
    phase lanes: a line per dwell would crowd every plot and its legend.)
    """
    out: dict[str, float] = {}
    for trace in runs.values():
        for name, t in trace.events.items():
            if name.split(" ")[0] not in PHASE_KINDS:
                out.setdefault(name, float(t))
    for name, t in list(out.items()):
        lasted = [tr for tr in runs.values() if len(tr) and float(tr.time[-1]) >= t]
        if not lasted or any(name not in tr.events for tr in lasted):
            del out[name]
    return out


def divergence_line(diverged: Mapping[str, float], failed: Sequence[str] = ()) -> str:
    """The summary line saying which runs diverged and when (or that none did)."""
    parts = [f"**{n}** diverged at t = {t:.3f} s" for n, t in diverged.items()]
    parts += [f"**{n}** failed (its process died; no trace)" for n in failed]
    if not parts:
        return "No run diverged."
    return "; ".join(parts) + " — its lines end there (marked ✕), and the axes ignore it."


def diverged_runs(metrics: Mapping[str, RunMetrics]) -> dict[str, float]:
    """Run → divergence time [s] of the runs whose status is ``"diverged"``."""
    return {
        n: float(m.divergence_time)
        for n, m in metrics.items()
        if m.status == "diverged" and m.divergence_time is not None
    }


def summary_markdown(title: str, metrics: Mapping[str, RunMetrics]) -> str:
    """The overview's text panel: who tracks best, who learns θ, who diverged, the table.

    The table is the one the command prints (:func:`arm_clac.metrics.format_table`).
    """
    ok = {n: m for n, m in metrics.items() if m.status == "ok"}
    failed = [n for n, m in metrics.items() if m.status == "failed"]
    lines = [f"### {title}", ""]
    if ok:
        track = min(ok, key=lambda n: ok[n].rms_tracking_error_last_half)
        learn = min(ok, key=lambda n: ok[n].parameter_error_final)
        lines.append(
            f"Best tracking (rms ‖e‖, second half): **{track}** "
            f"({ok[track].rms_tracking_error_last_half:.3g}).  "
        )
        lines.append(
            f"Best learning (‖θ − θ̂‖ at the end): **{learn}** "
            f"({ok[learn].parameter_error_final:.3g}).  "
        )
    lines += [
        divergence_line(diverged_runs(metrics), failed),
        "",
        "```",
        format_table(dict(metrics)),
        "```",
    ]
    return "\n".join(lines)


def parameters_markdown(
    param_names: Sequence[str], descriptions: Sequence[str] = (), symbols: str = ""
) -> str:
    """The text panel naming θ1…θp: each label's full parameter expression.

    Args:
        param_names: Each parameter's name (``metrics.json``'s ``param_names``).
        descriptions: What each parameter is, when it says more than its name (a base
            combination is its own description); shown with the name after it.
        symbols: A line saying what the descriptions' symbols are.
    """
    rows = []
    for i, name in enumerate(param_names):
        said = descriptions[i] if i < len(descriptions) else name
        rows.append(f"- θ{i + 1} = `{name}`" if said == name else f"- θ{i + 1} = {said} (`{name}`)")
    notes = ["", symbols] if symbols else []
    return "\n".join(["### Parameters θ (θ̂ estimates them)", "", *rows, *notes])


def parameter_labels(p: int, hat: bool) -> tuple[str, ...]:
    """``θ̂1…θ̂p`` (``hat``) or ``θ1…θp``."""
    return tuple(f"{'θ̂' if hat else 'θ'}{i + 1}" for i in range(p))
