"""The Rerun blueprint (viewer layout) of a comparison, and the entity names of its runs.

Every run lives under ``/{run}``, where ``{run}`` is :func:`entity_name` of the run name
(``"B.I"`` → ``"B_I"``): only letters, digits, ``_`` and ``-`` survive, so the name is a
single entity-path part that needs no escaping anywhere (blueprint queries included).

The default blueprint (:func:`build_blueprint`) is stored in the file, as tabs:

* **overview** — one time-series view per :class:`~arm_clac.recorder.overview.OverviewPlot`
  (one line per run, the y-range from the runs that finished), the arms side by side in
  3-D, the text documents (metrics table, who diverged, the parameters θ1…θp) and the
  event log. Without overview plots: one view per quantity overlaying every run.
* **one tab per run** — its quantities (q and q_r, τ, Ĥ vs H, θ̂ vs θ, every eigenvalue,
  …), one view per group of ``overlay``; a diverged run's views get a robust y-range.

The side panels start collapsed, so the views get the whole window; when the traces
carry events (e.g. a payload switch) the time panel's selection spans from the first
event to the end.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import rerun.blueprint as rrb

from arm_clac.errors import ConfigError
from arm_clac.recorder.overview import OverviewPlot
from arm_clac.trace import SignalSpec


def entity_name(run_name: str) -> str:
    """The entity-path part of a run: every character but ``[A-Za-z0-9_-]`` becomes ``_``.

    ``"B.I"`` → ``"B_I"``, ``"spectral"`` → ``"spectral"``.
    """
    return re.sub(r"[^A-Za-z0-9_\-]", "_", run_name) or "_"


def entity_names(run_names: Sequence[str]) -> dict[str, str]:
    """Run name → entity-path part, refusing names that collide after sanitising.

    Raises:
        ConfigError: Two run names map to the same entity name.
    """
    out: dict[str, str] = {}
    seen: dict[str, str] = {}
    for name in run_names:
        ent = entity_name(name)
        if ent in seen:
            raise ConfigError(
                f"run names {seen[ent]!r} and {name!r} both become entity {ent!r}; rename one"
            )
        seen[ent] = name
        out[name] = ent
    return out


def _views(
    signal_specs: Mapping[str, SignalSpec], overlay: Sequence[str | Sequence[str]] | None
) -> list[tuple[str, ...]]:
    """The groups of signals shown together, one group per time-series view."""
    if overlay is None:
        return [(name,) for name in signal_specs]
    groups = [(item,) if isinstance(item, str) else tuple(item) for item in overlay]
    for group in groups:
        for name in group:
            if name not in signal_specs:
                raise ConfigError(
                    f"overlay names unknown signal {name!r}; choose from: "
                    + ", ".join(signal_specs)
                )
    return groups


@dataclass(frozen=True)
class Layout:
    """What the viewer layout shows beyond the signals: overview, ranges, texts, camera.

    Attributes:
        overview: The overview's plots, in order (empty: the overview overlays the runs'
            signals instead).
        ranges: Overview plot name → its y-range (from the runs that finished).
        run_ranges: Run name → view index (in ``overlay`` order) → y-range, for the views
            of a diverged run's tab.
        marks: Overview plot names that carry event marks (``/marks/{plot}/…``).
        documents: Entity paths (one part) of the text documents, in display order.
        camera: ``(eye, target)`` of the 3-D view [m], or None (Rerun's default).
    """

    overview: tuple[OverviewPlot, ...] = ()
    ranges: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    run_ranges: Mapping[str, Mapping[int, tuple[float, float]]] = field(default_factory=dict)
    marks: frozenset[str] = frozenset()
    documents: tuple[str, ...] = ()
    camera: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None


MAX_LEGEND_SERIES = 6
"""A run's view shows its legend (top right) only up to this many series."""


def _axis(y_range: tuple[float, float] | None) -> rrb.ScalarAxis | None:
    return None if y_range is None else rrb.ScalarAxis(range=y_range, zoom_lock=False)


def _title(group: tuple[str, ...], signal_specs: Mapping[str, SignalSpec]) -> str:
    units = sorted({signal_specs[s].unit for s in group if signal_specs[s].unit})
    return " vs ".join(group) + (f" [{', '.join(units)}]" if units else "")


def _overview_view(plot: OverviewPlot, ents: Sequence[str], layout: Layout) -> rrb.View:
    contents = [f"+ /{e}/overview/{plot.name}/**" for e in ents]
    if plot.name in layout.marks:
        contents.append(f"+ /marks/{plot.name}/**")
    return rrb.TimeSeriesView(
        origin="/",
        contents=contents,
        name=plot.title,
        axis_y=_axis(layout.ranges.get(plot.name)),
        plot_legend=rrb.PlotLegend(corner=rrb.Corner2D.RightTop, visible=plot.legend),
    )


def _run_views(
    ent: str,
    groups: Sequence[tuple[str, ...]],
    signal_specs: Mapping[str, SignalSpec],
    ranges: Mapping[int, tuple[float, float]],
) -> list[rrb.View]:
    views: list[rrb.View] = []
    for k, group in enumerate(groups):
        n_series = sum(len(signal_specs[s].labels) for s in group)
        views.append(
            rrb.TimeSeriesView(
                origin="/",
                contents=[f"+ /{ent}/{s}" for s in group],
                name=_title(group, signal_specs),
                axis_y=_axis(ranges.get(k)),
                plot_legend=rrb.PlotLegend(
                    corner=rrb.Corner2D.RightTop, visible=n_series <= MAX_LEGEND_SERIES
                ),
            )
        )
    return views


def build_blueprint(
    run_names: Sequence[str],
    signal_specs: Mapping[str, SignalSpec],
    overlay: Sequence[str | Sequence[str]] | None = None,
    *,
    arm: bool = False,
    events: bool = False,
    columns: int = 3,
    mark: tuple[float, float] | None = None,
    layout: Layout | None = None,
) -> rrb.Blueprint:
    """The default viewer layout of a comparison: an overview tab, then one tab per run.

    Args:
        run_names: Run names (original, unsanitised), in display order.
        signal_specs: Signal name → spec of every signal that may be shown.
        overlay: Views in order; each item is a signal name, or a sequence of names drawn
            in the same plot (e.g. ``("q", "q_ref")``). None: one view per signal.
        arm: Add the 3-D view of ``/{run}/arm`` to the overview.
        events: Add the event log view of ``/{run}/events`` to the overview.
        columns: Number of grid columns of the views of a run's tab.
        mark: ``(start, end)`` [s]: a time selection of the time panel (the recording
            marks from its first event to its end).
        layout: Overview plots, axis ranges, text documents and camera (see
            :class:`Layout`); None: an overview that overlays every run's signals.

    Raises:
        ConfigError: ``overlay`` names a signal not in ``signal_specs``, or two run names
            collide after sanitising.
    """
    layout = layout or Layout()
    names = entity_names(run_names)
    ents = list(names.values())
    groups = _views(signal_specs, overlay)
    cells: list[rrb.View] = [_overview_view(p, ents, layout) for p in layout.overview]
    if not cells:
        cells = [
            rrb.TimeSeriesView(
                origin="/",
                contents=[f"+ /{e}/{s}" for s in group for e in ents],
                name=_title(group, signal_specs),
                plot_legend=rrb.PlotLegend(corner=rrb.Corner2D.RightTop, visible=False),
            )
            for group in groups
        ]
    if arm:
        eye = None
        if layout.camera is not None:
            position, target = layout.camera
            eye = rrb.EyeControls3D(
                kind=rrb.Eye3DKind.Orbital, position=position, look_target=target,
                eye_up=(0.0, 0.0, 1.0),
            )  # fmt: skip
        cells.append(
            rrb.Spatial3DView(
                origin="/",
                contents=["+ /"] + [f"+ /{e}/arm/**" for e in ents],
                name="arms (each run in its colour)",
                eye_controls=eye,
            )
        )
    grid_columns = max(1, min(4, len(cells)))
    below: list[rrb.View] = [
        rrb.TextDocumentView(origin=f"/{doc}", contents="$origin", name=doc)
        for doc in layout.documents
    ]
    if events:
        below.append(
            rrb.TextLogView(origin="/", contents=[f"+ /{e}/events" for e in ents], name="events")
        )
    overview: rrb.Container
    if below:
        shares = [3.0] + [1.5] * (len(below) - 1) if layout.documents else [1.0] * len(below)
        overview = rrb.Vertical(
            rrb.Grid(*cells, grid_columns=grid_columns),
            rrb.Horizontal(*below, column_shares=shares),
            row_shares=[5, 2],
            name="overview",
        )
    else:
        overview = rrb.Grid(*cells, grid_columns=grid_columns, name="overview")
    tabs: list[rrb.Container] = [overview]
    for run, ent in names.items():
        views = _run_views(ent, groups, signal_specs, layout.run_ranges.get(run, {}))
        tabs.append(rrb.Grid(*views, grid_columns=max(1, min(columns, len(views))), name=run))
    selection = None
    if mark is not None:
        start_ns, end_ns = (round(t * 1e9) for t in mark)
        selection = rrb.components.AbsoluteTimeRange(min=start_ns, max=max(start_ns, end_ns))
    return rrb.Blueprint(
        rrb.Tabs(*tabs, active_tab=0),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline="time", time_selection=selection, state="collapsed"),
        collapse_panels=False,
    )
