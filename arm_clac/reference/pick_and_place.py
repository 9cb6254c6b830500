"""``pick_and_place``: home → pick → place → home, a payload carried from pick to place.

A :mod:`~arm_clac.reference.point_to_point` tour of three waypoints (home, pick, place:
given, keyframes, or drawn from the seed). Every cycle, the payload is attached at the
middle of the pick dwell and released at the middle of the place dwell (the events
``attach N`` and ``release N``). The payload (mass, centre-of-mass offset, inertia, on
``body``) is composed onto the MJCF with :mod:`dm_control.mjcf` as the payload scenario
composes it (:func:`~arm_clac.scenarios.payload.load_composed_robot`); the loop switches
the plant to the composed model at each attach and back at each release. MJCF arms only.
Phases: ``move``, ``dwell``, ``carry`` (attached: half the pick dwell, the move to place,
half the place dwell) and a final ``hold``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

from arm_clac.config import check_finite, check_nonnegative
from arm_clac.errors import ConfigError
from arm_clac.reference.base import (
    ArmInfo,
    Phase,
    finish_phases,
    phase_events,
    register_reference,
)
from arm_clac.reference.point_to_point import PointToPointConfig, cycle_task, merge, waypoints
from arm_clac.reference.task import Task

if TYPE_CHECKING:
    from arm_clac.reference.config import ReferenceConfig


@dataclass(frozen=True)
class PickAndPlaceConfig(PointToPointConfig):
    """``[reference.pick_and_place]``: the point_to_point keys and the payload.

    Three waypoints: home, pick, place.

    Attributes:
        mass: Payload mass [kg].
        offset: Payload centre of mass in the body's frame [m].
        inertia: Principal moments about its centre of mass [kg·m²].
        body: MJCF body that carries it; ``""``: the body of the last joint.
    """

    count: int = 3
    mass: float = 1.0
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[float, float, float] = (0.0, 0.0, 0.0)
    body: str = ""

    def __post_init__(self) -> None:
        super().__post_init__()
        where = "reference.pick_and_place"
        for key in ("waypoints", "keyframes"):
            value = getattr(self, key)
            if value is not None and len(value) != 3:
                raise ConfigError(f"{where}.{key} must be 3 (home, pick, place), got {len(value)}")
        if self.count != 3:
            raise ConfigError(f"{where}.count must be 3 (home, pick, place), got {self.count}")
        if self.dwell <= 0:
            raise ConfigError(f"{where}.dwell must be > 0 (the payload is attached in it)")
        check_nonnegative(f"{where}.mass", self.mass)
        for i, x in enumerate(self.offset):
            check_finite(f"{where}.offset[{i}]", x)
        for i, x in enumerate(self.inertia):
            check_nonnegative(f"{where}.inertia[{i}]", x)


def _carry(phases: tuple[Phase, ...]) -> tuple[list[Phase], list[tuple[float, float]]]:
    """Split the ``pick``/``place`` dwells at their middles into dwell and carry."""
    out: list[Phase] = []
    carry: list[tuple[float, float]] = []
    attached = False
    for kind, a, b in phases:
        mid = round(0.5 * (a + b), 12)
        if kind == "pick":
            out += [Phase("dwell", a, mid), Phase("carry", mid, b)]
            carry.append((mid, math.inf))
            attached = True
        elif kind == "place":
            out += [Phase("carry", a, mid), Phase("dwell", mid, b)]
            carry[-1] = (carry[-1][0], mid)
            attached = False
        else:
            out.append(Phase("carry" if attached and kind == "move" else kind, a, b))
    return out, carry


@register_reference("pick_and_place", PickAndPlaceConfig, mjcf_only=True)
def build(settings: PickAndPlaceConfig, common: ReferenceConfig, arm: ArmInfo) -> Task:
    """Pick-and-place cycles (module docstring); the carry intervals are ``Task.carry``."""
    where = "reference.pick_and_place"
    points = waypoints(settings.waypoints, settings.keyframes, 3, common, arm, where)
    tour = [(1, "pick"), (2, "place"), (0, "dwell")]
    task, _ = cycle_task(points, tour, settings, common, arm, where)
    phases, carry = _carry(task.phases)
    carry = [(a, b) for a, b in carry if a < arm.duration]
    done = finish_phases(merge(phases), arm.duration)
    events = phase_events(tuple(p for p in done if p.kind != "carry"))
    for i, (a, b) in enumerate(carry, start=1):
        events[f"attach {i}"] = a
        if b < arm.duration:
            events[f"release {i}"] = b
    return replace(task, phases=done, events=events, carry=tuple(carry))
