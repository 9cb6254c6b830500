"""Reading a recording's stored viewer layout back: its tabs, their views, axis ranges.

:func:`read_layout` walks the blueprint store of a ``.rrd`` from the viewport's root
container, so a test can check that the layout written by
:func:`~arm_clac.recorder.blueprint.build_blueprint` is the one designed. It reads
Rerun 0.41's blueprint entities (``/viewport``, ``/container/{id}``, ``/view/{id}`` and
their ``ViewContents``/``ScalarAxis``/``PlotLegend`` children), which are not a stable
API: pyproject.toml pins ``rerun-sdk>=0.41,<0.42``.
"""

from __future__ import annotations

import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import rerun as rr

from arm_clac.errors import ConfigError


@dataclass
class StoredView:
    """One view of the stored layout.

    Attributes:
        name: Its title.
        kind: Rerun's view class (``"TimeSeries"``, ``"3D"``, ``"TextDocument"``, …).
        contents: Its entity queries (``"+ /spectral/overview/e_norm/**"``, …).
        y_range: The y-axis range of a time-series view, if set.
        legend_visible: Whether its plot legend is shown, if set.
    """

    name: str
    kind: str
    contents: list[str] = field(default_factory=list)
    y_range: tuple[float, float] | None = None
    legend_visible: bool | None = None


@dataclass
class StoredTab:
    """A tab of the root container: its name and every view below it, in order."""

    name: str
    views: list[StoredView]

    def view(self, name: str) -> StoredView:
        """The view titled ``name`` (KeyError if none)."""
        for v in self.views:
            if v.name == name:
                return v
        raise KeyError(name)


QUERY = "ViewContents:query"


def _last(batch: Any, column: str) -> Any:
    values = batch.column(column).to_pylist()
    return values[-1] if values else None


def read_layout(path: Path) -> list[StoredTab]:
    """The tabs of the root container of ``path``'s stored blueprint, with their views.

    Raises:
        ConfigError: The file has no blueprint, or its root is not a tab container.
    """
    reader = rr.chunk.RrdReader(Path(path))
    stores = reader.blueprints()
    if not stores:
        raise ConfigError(f"{path}: no stored blueprint")
    props: dict[str, dict[str, Any]] = {}
    for chunk in reader.stream(store=stores[0]):
        batch = chunk.to_record_batch()
        ent = chunk.entity_path.strip("/")
        for name in batch.schema.names:
            if ":" in name:
                props.setdefault(ent, {})[name] = _last(batch, name)
    root_bytes = props.get("viewport", {}).get("ViewportBlueprint:root_container")
    if root_bytes is None:
        raise ConfigError(f"{path}: the blueprint has no viewport")
    raw = root_bytes[0] if isinstance(root_bytes[0], list) else root_bytes
    root = f"container/{uuid.UUID(bytes=bytes(raw))}"

    def views_below(ent: str) -> list[StoredView]:
        p = props.get(ent, {})
        if ent.startswith("view/"):
            axis = props.get(f"{ent}/ScalarAxis", {}).get("ScalarAxis:range")
            legend = props.get(f"{ent}/PlotLegend", {}).get("PlotLegend:visible")
            return [
                StoredView(
                    name=(p.get("ViewBlueprint:display_name") or [""])[0],
                    kind=(p.get("ViewBlueprint:class_identifier") or [""])[0],
                    contents=list(props.get(f"{ent}/ViewContents", {}).get(QUERY) or []),
                    y_range=None if not axis else (float(axis[0][0]), float(axis[0][1])),
                    legend_visible=None if not legend else bool(legend[0]),
                )
            ]  # fmt: skip
        children = p.get("ContainerBlueprint:contents") or []
        return [v for child in children for v in views_below(child)]

    top = props.get(root, {})
    if (top.get("ContainerBlueprint:container_kind") or [None])[0] != 1:  # 1: Tabs
        raise ConfigError(f"{path}: the layout's root is not a tab container")
    return [
        StoredTab(
            name=(props.get(tab, {}).get("ContainerBlueprint:display_name") or [""])[0],
            views=views_below(tab),
        )
        for tab in top.get("ContainerBlueprint:contents") or []
    ]
