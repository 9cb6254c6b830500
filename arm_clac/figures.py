"""Paper-style PNG figures of recorded runs (matplotlib, headless).

Experiments choose what to draw with :class:`Panel` (one subplot each): signals drawn
solid, their references dashed in the same colour (``q`` vs ``q_ref``, ``θ̂`` vs ``θ``,
``Ĥ`` vs ``H``), optionally on a log scale, with every event of the trace (e.g. the
reference's frequency switch) as a vertical dashed line — the layout of the paper's
Figs. 7–9. :func:`plot_comparison` overlays one signal of several runs instead.

Figures are drawn on :class:`matplotlib.figure.Figure` with the Agg canvas directly,
never through :mod:`matplotlib.pyplot`: they render without a display and do not touch
the global backend of a session that imported arm_clac. Every line is reduced to at most
``max_points`` points by min/max decimation (the extremes of each bucket survive, so
spikes and the onset of a divergence stay visible).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from arm_clac.colors import run_colors_float
from arm_clac.errors import ConfigError, OutputError
from arm_clac.trace import Trace

RUN_COLORS = tuple(matplotlib.color_sequences["tab10"])
"""Colour of run ``i`` and of component ``i`` (tab10, as in the Rerun recording)."""

MAX_POINTS = 4000
"""Default bound on the points drawn per line."""


@dataclass(frozen=True)
class Panel:
    """One subplot of :func:`plot_run`.

    Attributes:
        signals: Signals drawn as solid lines (component ``k`` in colour ``k``).
        reference: Signals drawn dashed, component ``k`` in the colour of the signals'
            component ``k`` (e.g. ``("q_ref",)`` for ``("q",)``); same width expected.
        components: Indices of the components to draw (None: all of them).
        ylabel: Y-axis label; None: the signal names and the unit of the first signal.
        title: Subplot title.
        log_scale: Logarithmic y axis (non-positive values are left out).
        legend: Show a legend of the component labels.
    """

    signals: tuple[str, ...]
    reference: tuple[str, ...] = ()
    components: tuple[int, ...] | None = None
    ylabel: str | None = None
    title: str = ""
    log_scale: bool = False
    legend: bool = True

    def __post_init__(self) -> None:
        # A bare string is one signal name, not a sequence of one-letter names.
        for name in ("signals", "reference"):
            value = getattr(self, name)
            object.__setattr__(self, name, (value,) if isinstance(value, str) else tuple(value))
        if not self.signals:
            raise ConfigError("Panel.signals must name at least one signal")
        if self.components is not None:
            comps = tuple(int(c) for c in self.components)
            if any(c < 0 for c in comps):
                raise ConfigError(f"Panel.components must be >= 0, got {self.components}")
            object.__setattr__(self, "components", comps)


def decimate(values: np.ndarray, max_points: int = MAX_POINTS) -> np.ndarray:
    """Indices of at most ``max_points`` samples keeping each bucket's min and max.

    Args:
        values: (N,) samples of one line (NaN allowed).
        max_points: Upper bound on the returned count (≥ 4).

    Returns:
        Sorted int indices into ``values``, always including the first and last sample.
    """
    n = values.shape[0]
    if n <= max_points:
        return np.arange(n)
    buckets = max(1, (max_points - 2) // 2)
    size = math.ceil(n / buckets)
    m = (n // size) * size
    body = values[:m].reshape(-1, size)
    base = np.arange(body.shape[0]) * size
    lo = np.argmin(np.where(np.isnan(body), np.inf, body), axis=1) + base
    hi = np.argmax(np.where(np.isnan(body), -np.inf, body), axis=1) + base
    idx = np.concatenate([[0], lo, hi, [m] if m < n else [], [n - 1]]).astype(np.int64)
    return np.unique(idx)


def _signal(trace: Trace, name: str, where: str) -> np.ndarray:
    if name not in trace.signals:
        raise ConfigError(
            f"{where}: unknown signal {name!r}; choose from: {', '.join(trace.signals)}"
        )
    return np.asarray(trace.signals[name], dtype=float).reshape(len(trace), -1)


def _components(panel_components: tuple[int, ...] | None, width: int, where: str) -> list[int]:
    if panel_components is None:
        return list(range(width))
    bad = [c for c in panel_components if c >= width]
    if bad:
        raise ConfigError(f"{where}: components {bad} out of range for width {width}")
    return list(panel_components)


def _line(ax: Axes, t: np.ndarray, y: np.ndarray, max_points: int, **style: object) -> None:
    idx = decimate(y, max_points)
    ax.plot(t[idx], y[idx], **style)  # type: ignore[arg-type]


def _events(ax: Axes, events: Mapping[str, float], label: bool) -> None:
    for name, t in events.items():
        ax.axvline(t, color="0.4", linestyle="--", linewidth=0.8)
        if label:
            ax.annotate(
                name,
                (t, 1.0),
                xycoords=("data", "axes fraction"),
                xytext=(2, -2),
                textcoords="offset points",
                va="top",
                fontsize=7,
                color="0.3",
            )


def _grid(n: int, columns: int | None, title: str) -> tuple[Figure, list[Axes]]:
    """A figure of ``n`` subplots sharing x; the bottom one of each column gets the t label."""
    cols = columns if columns is not None else (1 if n <= 3 else 2)
    if cols < 1:
        raise ConfigError(f"columns must be >= 1, got {cols}")
    rows = math.ceil(n / cols)
    width, height = 6.0 * cols, 1.0 + 2.1 * rows
    # Fixed margins [in] instead of a layout engine: constrained/tight layout measure every
    # tick label and cost as much as drawing the figure.
    fig = Figure(figsize=(width, height))
    fig.subplots_adjust(
        left=0.8 / width,
        right=1.0 - 0.15 / width,
        bottom=0.5 / height,
        top=1.0 - 0.75 / height,
        hspace=0.4,
        wspace=0.9 / 6.0 * cols / max(1, cols - 1) if cols > 1 else 0.2,
    )
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, sharex=True, squeeze=False).ravel().tolist()
    for ax in axes[n:]:
        ax.remove()
    for ax in axes[:n]:
        ax.grid(True, linewidth=0.4, alpha=0.5)
    for ax in axes[max(0, n - cols) : n]:
        ax.set_xlabel("t [s]")
        ax.xaxis.set_tick_params(labelbottom=True)
    fig.suptitle(title, y=1.0 - 0.12 / height, va="top")
    return fig, axes[:n]


def _save(fig: Figure, path: Path, dpi: int) -> None:
    path = Path(path)
    if not path.parent.is_dir():
        raise OutputError(f"{path}: folder {path.parent} does not exist")
    fig.savefig(path, dpi=dpi)


def run_figure(
    trace: Trace,
    panels: Sequence[Panel],
    title: str,
    *,
    columns: int | None = None,
    max_points: int = MAX_POINTS,
) -> Figure:
    """The figure of :func:`plot_run`, not yet saved (one axes per panel, in order).

    Raises:
        ConfigError: No panels, or a panel names a signal or component the trace lacks.
    """
    if not panels:
        raise ConfigError("plot_run needs at least one panel")
    fig, axes = _grid(len(panels), columns, title)
    t = trace.time
    for i, (ax, panel) in enumerate(zip(axes, panels, strict=True)):
        where = f"panel {i + 1} ({', '.join(panel.signals)})"
        styles = [(name, "-", 1.2) for name in panel.signals]
        styles += [(name, "--", 1.0) for name in panel.reference]
        for name, linestyle, linewidth in styles:
            y = _signal(trace, name, where)
            spec = trace.specs.get(name)
            labels = spec.labels if spec is not None else ()
            for j, k in enumerate(_components(panel.components, y.shape[1], where)):
                style = {"color": RUN_COLORS[j % 10], "linestyle": linestyle}
                lab = labels[k] if k < len(labels) else f"{name}[{k}]"
                _line(ax, t, y[:, k], max_points, linewidth=linewidth, label=lab, **style)
        if panel.log_scale:
            ax.set_yscale("log")
        spec = trace.specs.get(panel.signals[0])
        unit = f" [{spec.unit}]" if spec is not None and spec.unit else ""
        ax.set_ylabel(panel.ylabel if panel.ylabel is not None else panel.signals[0] + unit)
        if panel.title:
            ax.set_title(panel.title, fontsize=10)
        _events(ax, trace.events, label=i == 0)
        if panel.legend:
            ax.legend(fontsize=7, ncols=min(4, max(1, len(ax.lines) // 4)), loc="upper right")
    return fig


def plot_run(
    path: Path,
    trace: Trace,
    panels: Sequence[Panel],
    title: str,
    *,
    columns: int | None = None,
    max_points: int = MAX_POINTS,
    dpi: int = 110,
) -> None:
    """Draw one run as a multi-panel PNG (the paper's Figs. 7–9 layout).

    Args:
        path: Output ``.png`` (its folder must exist).
        trace: The run.
        panels: One subplot each, in order (row-major when ``columns > 1``).
        title: Figure title.
        columns: Subplot columns; None: 1 for up to three panels, else 2.
        max_points: Upper bound on points drawn per line.
        dpi: Resolution of the PNG.

    Raises:
        ConfigError: No panels, or a panel names a signal or component the trace lacks.
        OutputError: ``path``'s folder does not exist.
    """
    fig = run_figure(trace, panels, title, columns=columns, max_points=max_points)
    _save(fig, path, dpi)


def comparison_figure(
    runs: Mapping[str, Trace],
    signal: str,
    *,
    components: Sequence[int] | None = None,
    reference: str | None = None,
    norm: bool = False,
    log_scale: bool = False,
    ylabel: str | None = None,
    title: str = "",
    max_points: int = MAX_POINTS,
) -> Figure:
    """The figure of :func:`plot_comparison`, not yet saved (one axes per component).

    One subplot per selected component (or a single one of ``‖signal‖`` with ``norm``).
    The events of every run are drawn as vertical dashed lines (once per distinct time).

    Args:
        runs: Run name → trace, in legend order.
        signal: Signal to compare (same width in every run).
        components: Component indices (None: all); ignored with ``norm``.
        reference: Signal drawn black dashed, taken from the longest run that has it
            (e.g. the reference ``q_ref`` shared by all runs, or the true θ).
        norm: Plot the Euclidean norm over components per sample instead.
        log_scale: Logarithmic y axis.
        ylabel: Y label; None: the component label and unit.
        title: Figure title; default: the signal name.
        max_points: Upper bound on points drawn per line.

    Raises:
        ConfigError: No runs, a run lacks ``signal`` or the components, or no run has
            ``reference``.
    """
    if not runs:
        raise ConfigError("plot_comparison needs at least one run")
    data = {name: _signal(tr, signal, f"run {name!r}") for name, tr in runs.items()}
    widths = {y.shape[1] for y in data.values()}
    if len(widths) != 1:
        raise ConfigError(f"signal {signal!r} has different widths across runs: {sorted(widths)}")
    selected = tuple(components) if components is not None else None
    comps = [-1] if norm else _components(selected, widths.pop(), f"signal {signal!r}")
    ref_trace = None
    if reference is not None:
        having = [tr for tr in runs.values() if reference in tr.signals]
        if not having:
            raise ConfigError(f"no run has the reference signal {reference!r}")
        ref_trace = max(having, key=len)  # the longest run: a diverged one stops early
    fig, axes = _grid(len(comps), 1, title or signal)
    spec = next(iter(runs.values())).specs.get(signal)
    events = {t: n for tr in runs.values() for n, t in tr.events.items()}
    colors = run_colors_float(list(data))  # fixed per variant, as in the recording
    for ax, k in zip(axes, comps, strict=True):
        for name, y in data.items():
            col = np.linalg.norm(y, axis=1) if norm else y[:, k]
            _line(ax, runs[name].time, col, max_points, color=colors[name], label=name)
        if reference is not None and ref_trace is not None:
            r = _signal(ref_trace, reference, "reference")
            col = np.linalg.norm(r, axis=1) if norm else r[:, k]
            _line(ax, ref_trace.time, col, max_points, color="k", linestyle="--", label=reference)
        if log_scale:
            ax.set_yscale("log")
        if norm:
            label = f"‖{signal}‖"
        else:
            label = spec.labels[k] if spec is not None and k < spec.width else f"{signal}[{k}]"
        unit = f" [{spec.unit}]" if spec is not None and spec.unit else ""
        ax.set_ylabel(ylabel if ylabel is not None else label + unit)
        _events(ax, {n: t for t, n in events.items()}, label=ax is axes[0])
        ax.legend(fontsize=7, loc="upper right")
    return fig


def plot_comparison(
    path: Path, runs: Mapping[str, Trace], signal: str, *, dpi: int = 110, **options: Any
) -> None:
    """Overlay one signal of several runs as a PNG, run ``i`` in colour ``i``.

    Args:
        path: Output ``.png`` (its folder must exist).
        runs: Run name → trace, in legend order.
        signal: Signal to compare (same width in every run).
        dpi: Resolution of the PNG.
        **options: The keyword arguments of :func:`comparison_figure` (``components``,
            ``reference``, ``norm``, ``log_scale``, ``ylabel``, ``title``, ``max_points``).

    Raises:
        ConfigError: As for :func:`comparison_figure`.
        OutputError: ``path``'s folder does not exist.
    """
    _save(comparison_figure(runs, signal, **options), path, dpi)
