"""A sweep's figures: box plots per variant and setting, tracking vs parameter error.

- ``figures/box_<metric>.png`` for the RMS tracking error and the final parameter error:
  one box per variant and setting (a setting: the values of the swept keys that are
  neither seeds nor tuned), over the runs with status ``ok`` (in a tuning study the test
  runs only); log scale.
- ``figures/scatter.png``: every such run at (RMS tracking error, final ‖θ̃‖), one
  colour per variant (fixed per variant, :mod:`arm_clac.colors`), one marker per setting.

Drawn with the Agg canvas directly, as :mod:`arm_clac.figures` does (no display needed).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from arm_clac.colors import run_colors_float
from arm_clac.sweep.summary import group_keys
from arm_clac.sweep.table import Row, number

BOX_METRICS = ("rms_tracking_error", "parameter_error_final")
"""The metrics drawn as box plots."""

MARKERS = "osD^v<>ph*"
"""Scatter markers, one per setting (cycled)."""


LABEL_VALUE = 14
"""Characters of a value shown in a setting's label (longer ones are cut)."""


def setting_label(row: Row, keys: Sequence[str]) -> str:
    """``last.part=value, ...`` of a row's setting (``all`` when nothing is swept).

    Arrays show as ``[…]`` and long values are cut: labels name a setting, the tables
    hold the values.
    """
    parts = []
    for key in keys:
        value = row.get(key)
        text = "[…]" if isinstance(value, list) or str(value).startswith("[") else str(value)
        text = text if len(text) <= LABEL_VALUE else text[: LABEL_VALUE - 1] + "…"
        parts.append(f"{key.rsplit('.', 1)[-1]}={text}")
    return ", ".join(parts) or "all"


def write_figures(
    folder: Path, rows: Sequence[Row], swept: Sequence[str], tuned: Sequence[str], tuning: bool
) -> list[Path]:
    """Draw the figures into ``folder``; returns the files written."""
    keys = [k for k in group_keys(swept) if k not in tuned]
    ok = [r for r in rows if r["status"] == "ok" and (not tuning or r.get("phase") == "test")]
    if not ok:
        return []
    folder.mkdir(parents=True, exist_ok=True)
    variants = list(dict.fromkeys(r["variant"] for r in rows))
    settings = list(dict.fromkeys(setting_label(r, keys) for r in ok))
    colors = run_colors_float(variants)
    written = []
    for metric in BOX_METRICS:
        fig = Figure(
            figsize=(min(40.0, max(6.0, 0.35 * len(variants) * len(settings))), 6.0),
            layout="constrained",
        )
        FigureCanvasAgg(fig)
        ax = fig.add_subplot()
        position, ticks, labels = 0, [], []
        for setting in settings:
            for v in variants:
                values = [
                    number(r.get(metric)) for r in ok
                    if r["variant"] == v and setting_label(r, keys) == setting
                ]  # fmt: skip
                values = [x for x in values if math.isfinite(x) and x > 0]
                if values:
                    box = ax.boxplot(values, positions=[position], widths=0.7, patch_artist=True)
                    for patch in box["boxes"]:
                        patch.set_facecolor(colors[v])
                    ticks.append(position)
                    labels.append(v if len(settings) == 1 else f"{v}\n{setting}")
                position += 1
            position += 1
        ax.set_yscale("log")
        ax.set_xticks(ticks, labels, rotation=90 if len(ticks) > 6 else 0, fontsize=7)
        ax.set_ylabel(metric)
        ax.set_title(f"{metric} (runs with status ok)", fontsize=10)
        path = folder / f"box_{metric}.png"
        fig.savefig(path, dpi=110)
        written.append(path)
    fig = Figure(figsize=(11.0, 6.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for v in variants:
        for i, setting in enumerate(settings):
            pts = [
                (number(r.get("rms_tracking_error")), number(r.get("parameter_error_final")))
                for r in ok if r["variant"] == v and setting_label(r, keys) == setting
            ]  # fmt: skip
            pts = [(x, y) for x, y in pts if x > 0 and y > 0]
            if pts:
                xs, ys = zip(*pts, strict=True)
                label = v if len(settings) == 1 else f"{v}, {setting}"
                ax.scatter(xs, ys, color=colors[v], marker=MARKERS[i % len(MARKERS)], label=label,
                           alpha=0.8, s=22)  # fmt: skip
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("RMS tracking error [rad]")
    ax.set_ylabel("final parameter error ‖θ̃‖")
    ax.legend(fontsize=6, ncol=1 + len(variants) * len(settings) // 30, loc="upper left",
              bbox_to_anchor=(1.01, 1.0))  # fmt: skip
    path = folder / "scatter.png"
    fig.savefig(path, dpi=110)
    written.append(path)
    return written
