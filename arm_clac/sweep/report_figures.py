"""The figures of ``arm-clac report``: per group, the Pareto front and the tuning curves.

- :func:`pareto_figure`: each tuned winner at (median RMS tracking error, median final
  ‖θ̃‖) over its test runs with status ``ok``, both axes log; the non-dominated points
  (no other point lower in both) joined as the front and labelled with their variant.
  Colour: the variant; marker: the objective it was tuned for.
- :func:`tuning_figure`: per variant, the best score so far against the trial (the
  tuning curve of ``tuning.csv``), log scale: flat early, the budget sufficed. Colour:
  the variant; line style: the objective.

A label is ``variant`` or ``variant (objective)``. The legends (one entry per variant, one
per objective) sit outside the axes, in the figure; the variants not drawn are named
under the axes.

Titles name the group (wrapped, never cut). Drawn with the Agg canvas and saved without
the software tag, so the same data give the same bytes with the same Matplotlib.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import FuncFormatter, MaxNLocator

from arm_clac.colors import run_colors_float

TITLE_WIDTH = 70
"""Characters per line of a figure title."""

PNG_METADATA = {"Software": None}
"""No Matplotlib version in the PNG (deterministic bytes)."""

LINE_STYLES = ("-", "--", ":", "-.")
"""Line style per objective of the tuning curves (cycled)."""

MARKERS = ("o", "s", "^", "D", "v", "P")
"""Marker per objective of the Pareto plane (cycled)."""

NOTE_WIDTH = 110
"""Characters per line of the note naming the variants not drawn."""

Point = tuple[str, float, float]
"""(label, x, y) of one tuned winner."""


def front(points: Sequence[Point]) -> list[Point]:
    """The non-dominated points (lower x and lower y are better), by increasing x."""
    ok = sorted((p for p in points if _positive(p[1], p[2])), key=lambda p: (p[1], p[2]))
    out: list[Point] = []
    for p in ok:
        if not out or p[2] < out[-1][2]:
            out.append(p)
    return out


def _positive(*values: float) -> bool:
    return all(math.isfinite(v) and v > 0 for v in values)


def _title(fig: Figure, text: str) -> None:
    fig.suptitle(textwrap.fill(text, TITLE_WIDTH), fontsize=9)


def _split(label: str) -> tuple[str, str]:
    """``(variant, objective)`` of ``variant`` or ``variant (objective)`` (objective ``""``)."""
    variant, _, rest = label.partition(" ")
    return variant, rest.removeprefix("(").removesuffix(")")


def _minor(value: float, _: object) -> str:
    """Minor ticks of a log axis: labelled at 2× and 5× a power of ten only."""
    lead = value / 10 ** math.floor(math.log10(value) + 1e-9) if value > 0 else 0.0
    return f"{value:.3g}" if round(lead) in (2, 5) and abs(lead - round(lead)) < 1e-6 else ""


def _log_axes(ax: Any, x: bool) -> None:
    """Log axes (y, and x if ``x``) labelled with plain numbers at 1×, 2× and 5× 10^k."""
    for axis in (ax.xaxis, ax.yaxis) if x else (ax.yaxis,):
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:.3g}"))
        axis.set_minor_formatter(FuncFormatter(_minor))
    ax.tick_params(which="both", labelsize=7)
    if x:
        ax.tick_params(axis="x", which="both", labelrotation=45)


def _axes(height: float) -> tuple[Figure, Any]:
    """A figure of one panel on the Agg canvas."""
    fig = Figure(figsize=(7.5, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.add_subplot()


def _legend(
    fig: Figure, colors: dict[str, Any], variants: Sequence[str], objectives: Sequence[str],
    key: tuple[str, ...], extra: Sequence[Line2D] = (),
) -> None:  # fmt: skip
    """One legend entry per variant (its colour) and, if several, per objective (``key``).

    ``key``: the objective's marker or line style, cycled; ``extra``: further entries.
    """
    marker = key is MARKERS
    handles = [Line2D([], [], color=colors[v], marker="o" if marker else None,
                      ls="none" if marker else "-", label=v) for v in variants]  # fmt: skip
    if len(objectives) > 1:
        handles += [Line2D([], [], color="black", label=f"tuned for {o}",
                           marker=key[i % len(key)] if marker else None,
                           ls="none" if marker else key[i % len(key)])
                    for i, o in enumerate(objectives)]  # fmt: skip
    fig.legend(handles=[*handles, *extra], fontsize=7, loc="outside lower center",
               ncols=3 if len(objectives) > 1 else 4)  # fmt: skip


def _save(fig: Figure, ax: Any, path: Path, title: str, missing: str) -> None:
    """Note the variants not drawn (under the axes), add the title, write the PNG."""
    if missing:
        ax.set_title(textwrap.fill(missing, NOTE_WIDTH), fontsize=7, loc="left")
    _title(fig, title)
    fig.savefig(path, dpi=110, metadata=PNG_METADATA)


def pareto_figure(path: Path, title: str, points: Sequence[Point], variants: Sequence[str]) -> bool:
    """Draw the tracking/parameter-error plane of ``points`` into ``path`` (False: no point)."""
    shown = [p for p in points if _positive(p[1], p[2])]
    if not shown:
        return False
    colors = run_colors_float(list(variants))
    objectives = list(dict.fromkeys(_split(p[0])[1] for p in points))
    fig, ax = _axes(6.0)
    for label, x, y in shown:
        v, objective = _split(label)
        ax.scatter([x], [y], color=colors[v], s=30,
                   marker=MARKERS[objectives.index(objective) % len(MARKERS)])  # fmt: skip
    best = front(shown)
    ax.plot([p[1] for p in best], [p[2] for p in best], color="black", lw=0.8, ls="--")
    for label, x, y in best:  # only the front is named: the legend tells the others
        ax.annotate(_split(label)[0], (x, y), fontsize=7, xytext=(4, 4), textcoords="offset points")
    ax.set_xscale("log")
    ax.set_yscale("log")
    _log_axes(ax, x=True)
    ax.set_xlabel("median RMS tracking error [rad]")
    ax.set_ylabel("median final parameter error ‖θ̃‖")
    drawn = list(dict.fromkeys(_split(p[0])[0] for p in shown))
    line = Line2D([], [], color="black", lw=0.8, ls="--", label="Pareto front")
    _legend(fig, colors, drawn, objectives, MARKERS, [line])
    missing = [v for v in variants if v not in drawn]
    why = f"not drawn (no ok run): {', '.join(missing)}" if missing else ""
    _save(fig, ax, path, f"Tracking against parameter error of the tuned winners — {title}", why)
    return True


def tuning_figure(path: Path, title: str, curves: dict[str, list[float]], what: str) -> bool:
    """Draw each curve (``variant`` or ``variant (objective)``) against the trial.

    Colour: the variant; line style: the objective (in order of appearance). False when
    no curve has a finite point.
    """
    finite = {v: c for v, c in curves.items() if any(_positive(x) for x in c)}
    if not finite:
        return False
    variants = list(dict.fromkeys(_split(label)[0] for label in curves))
    colors = run_colors_float(variants)
    objectives = list(dict.fromkeys(_split(label)[1] for label in curves))
    fig, ax = _axes(6.0)
    for label, curve in finite.items():
        v, objective = _split(label)
        xs = [i for i, x in enumerate(curve) if _positive(x)]
        style = LINE_STYLES[objectives.index(objective) % len(LINE_STYLES)]
        ax.step(xs, [curve[i] for i in xs], where="post", color=colors[v], marker=".", ls=style)
    drawn = list(dict.fromkeys(_split(label)[0] for label in finite))
    _legend(fig, colors, drawn, objectives, LINE_STYLES)
    ax.set_yscale("log")
    _log_axes(ax, x=False)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("trial")
    ax.set_ylabel(textwrap.fill(what, 50), fontsize=8)
    missing = [v for v in variants if v not in drawn]  # no curve at all: named once
    missing += [c for c in curves if c not in finite and _split(c)[0] in drawn]
    why = f"not drawn (no finite score): {', '.join(missing)}" if missing else ""
    _save(fig, ax, path, f"Tuning curves — {title}", why)
    return True
