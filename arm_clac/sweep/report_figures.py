"""The figures of ``arm-clac report``: per group, the Pareto front and the tuning curves.

- :func:`pareto_figure`: each tuned winner at (median RMS tracking error, median final
  ‖θ̃‖) over its test runs with status ``ok``, both axes log; the non-dominated points
  (no other point lower in both) joined as the front. Each point is labelled with its
  variant, and the legend names every variant.
- :func:`tuning_figure`: per variant, the best score so far against the trial (the
  tuning curve of ``tuning.csv``), log scale: flat early, the budget sufficed.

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
from matplotlib.ticker import FuncFormatter, MaxNLocator

from arm_clac.colors import run_colors_float

TITLE_WIDTH = 70
"""Characters per line of a figure title."""

PNG_METADATA = {"Software": None}
"""No Matplotlib version in the PNG (deterministic bytes)."""

LINE_STYLES = ("-", "--", ":", "-.")
"""Line style per objective of the tuning curves (cycled)."""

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


def _log_axes(ax: Any, x: bool) -> None:
    """Log axes (y, and x if ``x``) labelled with plain numbers, major and minor ticks."""
    label = FuncFormatter(lambda v, _: f"{v:.3g}")
    for axis in (ax.xaxis, ax.yaxis) if x else (ax.yaxis,):
        axis.set_major_formatter(label)
        axis.set_minor_formatter(label)
    ax.tick_params(which="both", labelsize=7)
    if x:
        ax.tick_params(axis="x", which="both", labelrotation=45)


def _axes(height: float) -> tuple[Figure, Any]:
    """A figure of one panel on the Agg canvas."""
    fig = Figure(figsize=(7.5, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.add_subplot()


def _save(fig: Figure, ax: Any, path: Path, title: str, missing: str) -> None:
    """Note the variants not drawn, add the legend and the title, write the PNG."""
    if missing:
        ax.text(0.01, 0.01, missing, fontsize=7, transform=ax.transAxes)
    ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    _title(fig, title)
    fig.savefig(path, dpi=110, metadata=PNG_METADATA)


def pareto_figure(path: Path, title: str, points: Sequence[Point], variants: Sequence[str]) -> bool:
    """Draw the tracking/parameter-error plane of ``points`` into ``path`` (False: no point)."""
    shown = [p for p in points if _positive(p[1], p[2])]
    if not shown:
        return False
    colors = run_colors_float(list(variants))
    fig, ax = _axes(5.0)
    for v in variants:
        mine = [p for p in shown if p[0].split(" ", 1)[0] == v]
        if mine:
            ax.scatter([p[1] for p in mine], [p[2] for p in mine], color=colors[v], label=v, s=30)
    for label, x, y in shown:
        ax.annotate(label, (x, y), fontsize=6, xytext=(3, 3), textcoords="offset points")
    best = front(shown)
    ax.plot([p[1] for p in best], [p[2] for p in best], color="black", lw=0.8, ls="--",
            label="Pareto front")  # fmt: skip
    ax.set_xscale("log")
    ax.set_yscale("log")
    _log_axes(ax, x=True)
    ax.set_xlabel("median RMS tracking error [rad]")
    ax.set_ylabel("median final parameter error ‖θ̃‖")
    missing = [v for v in variants if not any(p[0].split(" ", 1)[0] == v for p in shown)]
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
    variants = list(dict.fromkeys(label.split(" ", 1)[0] for label in curves))
    colors = run_colors_float(variants)
    suffixes = list(dict.fromkeys(label.partition(" ")[2] for label in curves))
    fig, ax = _axes(4.5)
    for v, curve in finite.items():
        xs = [i for i, x in enumerate(curve) if _positive(x)]
        style = LINE_STYLES[suffixes.index(v.partition(" ")[2]) % len(LINE_STYLES)]
        ax.step(xs, [curve[i] for i in xs], where="post", color=colors[v.split(" ", 1)[0]],
                label=v, marker=".", ls=style)  # fmt: skip
    ax.set_yscale("log")
    _log_axes(ax, x=False)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("trial")
    ax.set_ylabel(textwrap.fill(what, 50), fontsize=8)
    missing = [v for v in curves if v not in finite]
    why = f"not drawn (no finite score): {', '.join(missing)}" if missing else ""
    _save(fig, ax, path, f"Tuning curves — {title}", why)
    return True
