"""A sweep's figures: box plots per variant and setting, tracking vs parameter error.

- ``figures/box_<metric>.png`` for the RMS tracking error and the final parameter error:
  one panel per setting (at most :data:`MAX_PANELS`; a setting: the values of the swept
  keys that are neither seeds nor tuned), titled with the whole setting (wrapped) and
  naming the variants, one box per variant over its runs with status ``ok`` (in a tuning
  study the test runs only); log scale.
- ``figures/scatter.png``: every such run at (RMS tracking error, final ‖θ̃‖), one
  colour per variant (fixed per variant, :mod:`arm_clac.colors`), one marker per setting
  (markers repeat after ten settings).

Drawn with the Agg canvas directly, as :mod:`arm_clac.figures` does (no display needed).
"""

from __future__ import annotations

import math
import textwrap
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

LABEL_LENGTH = 100
"""Characters of a setting's label (longer ones are cut)."""


def setting_label(row: Row, keys: Sequence[str], cut: bool = True) -> str:
    """``last.part=value, ...`` of a row's setting (``all`` when nothing is swept).

    Arrays show as ``[…]``; with ``cut`` (legends), keys are their last part and long
    values and labels are cut: labels name a setting, the tables hold the values. Panel
    titles (``cut=False``) have the whole keys and values (they are wrapped instead).
    """
    parts = []
    for key in keys:
        value = row.get(key)
        text = "[…]" if isinstance(value, list) or str(value).startswith("[") else str(value)
        if cut and len(text) > LABEL_VALUE:
            text = text[: LABEL_VALUE - 1] + "…"
        parts.append(f"{key.rsplit('.', 1)[-1] if cut else key}={text}")
    label = ", ".join(parts) or "all"
    return label if not cut or len(label) <= LABEL_LENGTH else label[: LABEL_LENGTH - 1] + "…"


TITLE_WIDTH = 110
"""Characters per line of a panel's title (wrapped, never cut)."""

MAX_PANELS = 24
"""Most settings drawn as box-plot panels (the tables hold them all)."""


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
    by_setting = {s: [r for r in ok if setting_label(r, keys) == s] for s in settings}
    written = []
    panels = settings[:MAX_PANELS]
    for metric in BOX_METRICS:
        fig = Figure(
            figsize=(max(6.0, 0.7 * len(variants)), 1.0 + 3.0 * len(panels)), layout="constrained"
        )
        FigureCanvasAgg(fig)
        axes = fig.subplots(len(panels), 1, squeeze=False, sharex=True)[:, 0]
        for ax, setting in zip(axes, panels, strict=True):
            for position, v in enumerate(variants):
                values = [number(r.get(metric)) for r in by_setting[setting] if r["variant"] == v]
                values = [x for x in values if math.isfinite(x) and x > 0]
                if values:
                    box = ax.boxplot(values, positions=[position], widths=0.7, patch_artist=True)
                    for patch in box["boxes"]:
                        patch.set_facecolor(colors[v])
            ax.set_yscale("log")
            title = setting_label(by_setting[setting][0], keys, cut=False)
            ax.set_title(textwrap.fill(title, TITLE_WIDTH), fontsize=7)
            # Every panel names its variants (not only the bottom one of the shared axis).
            ax.set_xticks(range(len(variants)), variants, rotation=45, ha="right", fontsize=6)
            ax.tick_params(axis="x", labelbottom=True)
        more = (
            f"; first {MAX_PANELS} of {len(settings)} settings"
            if len(settings) > MAX_PANELS
            else ""
        )
        fig.suptitle(f"{metric} per variant (runs with status ok{more})", fontsize=9)
        path = folder / f"box_{metric}.png"
        fig.savefig(path, dpi=110)
        written.append(path)
    fig = Figure(figsize=(13.0, 6.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for v in variants:
        for i, setting in enumerate(settings):
            pts = [
                (number(r.get("rms_tracking_error")), number(r.get("parameter_error_final")))
                for r in by_setting[setting] if r["variant"] == v
            ]  # fmt: skip
            pts = [(x, y) for x, y in pts if x > 0 and y > 0]
            if pts:
                xs, ys = zip(*pts, strict=True)
                ax.scatter(xs, ys, color=colors[v], marker=MARKERS[i % len(MARKERS)], alpha=0.8,
                           s=22)  # fmt: skip
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("RMS tracking error [rad]")
    ax.set_ylabel("final parameter error ‖θ̃‖")
    from matplotlib.lines import Line2D

    by_variant = [
        Line2D([], [], color=colors[v], marker="o", linestyle="", label=v) for v in variants
    ]
    by_marker = [
        Line2D([], [], color="grey", marker=MARKERS[i % len(MARKERS)], linestyle="", label=s)
        for i, s in enumerate(settings[: len(MARKERS)])
    ]
    first = ax.legend(handles=by_variant, fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.add_artist(first)
    if len(settings) > 1:
        ax.legend(handles=by_marker, fontsize=5, loc="lower left", bbox_to_anchor=(1.01, 0.0))
    path = folder / "scatter.png"
    fig.savefig(path, dpi=110)
    written.append(path)
    return written
