"""The Rerun blueprint (viewer layout) of a comparison, and the entity names of its runs.

Every run lives under ``/{run}``, where ``{run}`` is :func:`entity_name` of the run name
(``"B.I"`` → ``"B_I"``): only letters, digits, ``_`` and ``-`` survive, so the name is a
single entity-path part that needs no escaping anywhere (blueprint queries included).

The default blueprint (:func:`build_blueprint`) is stored in the file: one time-series
view per quantity overlaying every run, a 3-D view of the arms, and the event log; when
the traces carry events (e.g. a payload switch) the time panel's selection spans from the
first event to the end, so every plot shades the time after it.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence

import rerun.blueprint as rrb

from arm_clac.errors import ConfigError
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


def build_blueprint(
    run_names: Sequence[str],
    signal_specs: Mapping[str, SignalSpec],
    overlay: Sequence[str | Sequence[str]] | None = None,
    *,
    arm: bool = False,
    events: bool = False,
    columns: int = 3,
    mark: tuple[float, float] | None = None,
) -> rrb.Blueprint:
    """The default viewer layout of a comparison.

    One :class:`~rerun.blueprint.TimeSeriesView` per quantity, each overlaying that
    quantity under every run (``/{run}/{signal}`` for all runs), laid out in a grid;
    left of it a :class:`~rerun.blueprint.Spatial3DView` of the arms (when ``arm``); below
    it a text-log view of the events (when ``events``). The time panel starts on the
    ``time`` timeline.

    Args:
        run_names: Run names (original, unsanitised), in display order.
        signal_specs: Signal name → spec of every signal that may be shown.
        overlay: Views in order; each item is a signal name, or a sequence of names drawn
            in the same plot (e.g. ``("q", "q_ref")``). None: one view per signal.
        arm: Add the 3-D view of ``/{run}/arm``.
        events: Add the event log view of ``/{run}/events``.
        columns: Number of grid columns of the time-series views.
        mark: ``(start, end)`` [s]: a time selection of the time panel, shaded in every
            time-series view (the recording marks from its first event to its end).

    Raises:
        ConfigError: ``overlay`` names a signal not in ``signal_specs``, or two run names
            collide after sanitising.
    """
    ents = list(entity_names(run_names).values())
    plots: list[rrb.View] = []
    for group in _views(signal_specs, overlay):
        units = sorted({signal_specs[s].unit for s in group if signal_specs[s].unit})
        title = ", ".join(group) + (f" [{', '.join(units)}]" if units else "")
        contents = [f"+ /{e}/{s}" for s in group for e in ents]
        plots.append(rrb.TimeSeriesView(origin="/", contents=contents, name=title))
    main: rrb.Container | rrb.View = rrb.Grid(
        *plots, grid_columns=max(1, min(columns, len(plots))), name="signals"
    )
    if events:
        log = rrb.TextLogView(origin="/", contents=[f"+ /{e}/events" for e in ents], name="events")
        main = rrb.Vertical(main, log, row_shares=[6, 1])
    if arm:
        space = rrb.Spatial3DView(
            origin="/", contents=["+ /"] + [f"+ /{e}/arm/**" for e in ents], name="arm"
        )
        main = rrb.Horizontal(space, main, column_shares=[1, 2])
    selection = None
    if mark is not None:
        start_ns, end_ns = (round(t * 1e9) for t in mark)
        selection = rrb.components.AbsoluteTimeRange(min=start_ns, max=max(start_ns, end_ns))
    panel = rrb.TimePanel(timeline="time", time_selection=selection)
    return rrb.Blueprint(main, panel, collapse_panels=False)
