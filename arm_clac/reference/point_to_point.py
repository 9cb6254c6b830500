"""``point_to_point``: quintic rest-to-rest moves through joint-space waypoints, with dwells.

The waypoints are given (``waypoints``), named MJCF keyframes (``keyframes``) or ``count``
drawn uniformly inside the bounds (the joint range shrunk by ``[reference] margin``) from
``[reference] seed``. A cycle leaves waypoint 0, visits the others in order and returns to
waypoint 0, dwelling ``dwell`` seconds at each; ``cycles`` of them (0: as many as the run
holds), then the arm holds waypoint 0. Segment durations are ``segment_duration``, or the
shortest within the speed and acceleration bounds (:mod:`arm_clac.reference.quintic`).
Phases: ``move``, ``dwell``, and a final ``hold``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from arm_clac.config import check_int_range, check_nonnegative
from arm_clac.errors import ConfigError
from arm_clac.reference.base import (
    ArmInfo,
    Phase,
    bounds,
    finish_phases,
    phase_events,
    register_reference,
)
from arm_clac.reference.quintic import waypoint_path
from arm_clac.reference.task import Task

if TYPE_CHECKING:
    from arm_clac.reference.config import ReferenceConfig


@dataclass(frozen=True)
class PointToPointConfig:
    """``[reference.point_to_point]`` (at most one of waypoints, keyframes, count).

    Attributes:
        waypoints: Joint positions, one array per waypoint [rad or m].
        keyframes: Names of the MJCF's keyframes to use as waypoints.
        count: Waypoints drawn from the seed when neither of the above is given (≥ 2).
        segment_duration: Duration of every move [s]; 0: the shortest within the bounds.
        dwell: Rest at each waypoint [s].
        cycles: Tours of the waypoints; 0: as many as the run holds.
    """

    waypoints: tuple[tuple[float, ...], ...] | None = None
    keyframes: tuple[str, ...] | None = None
    count: int = 3
    segment_duration: float = 0.0
    dwell: float = 1.0
    cycles: int = 0

    def __post_init__(self) -> None:
        where = "reference.point_to_point"
        if self.waypoints is not None and self.keyframes is not None:
            raise ConfigError(f"{where}: give waypoints or keyframes, not both")
        check_int_range(f"{where}.count", self.count, 2, 1000)
        check_nonnegative(f"{where}.segment_duration", self.segment_duration)
        check_nonnegative(f"{where}.dwell", self.dwell)
        check_int_range(f"{where}.cycles", self.cycles, 0)
        for key in ("waypoints", "keyframes"):
            value = getattr(self, key)
            if value is not None and len(value) < 2:
                raise ConfigError(f"{where}.{key} must have at least 2 entries, got {len(value)}")


def waypoints(
    given: tuple[tuple[float, ...], ...] | None,
    keyframes: tuple[str, ...] | None,
    count: int,
    common: ReferenceConfig,
    arm: ArmInfo,
    where: str,
) -> np.ndarray:
    """(K, n) waypoints: given (checked inside the joint ranges), keyframes, or drawn."""
    if keyframes is not None:
        missing = [k for k in keyframes if k not in arm.keyframes]
        if missing:
            known = ", ".join(sorted(arm.keyframes)) or "none"
            raise ConfigError(f"{where}.keyframes: no keyframe {missing[0]!r}; keyframes: {known}")
        points = np.array([arm.keyframes[k] for k in keyframes], dtype=float)
    elif given is not None:
        points = np.zeros((len(given), arm.n))
        for i, row in enumerate(given):
            if len(row) != arm.n:
                raise ConfigError(
                    f"{where}.waypoints[{i}] must have {arm.n} entries, got {len(row)}"
                )
            points[i] = row
    else:
        b = bounds(arm.limits, common)
        rng = np.random.default_rng([common.seed, 2])
        return rng.uniform(b.low, b.high, size=(count, arm.n))
    low, high = arm.limits.low, arm.limits.high
    for i, row in enumerate(points):
        out = np.flatnonzero(~((row >= low) & (row <= high)))
        if out.size:
            j = int(out[0])
            raise ConfigError(
                f"{where}: waypoint {i} puts joint {arm.joint_names[j]} at {row[j]:g}, outside "
                f"its range [{low[j]:g}, {high[j]:g}]"
            )
    return points


def cycle_task(
    points: np.ndarray,
    tour: list[tuple[int, str]],
    settings: PointToPointConfig,
    common: ReferenceConfig,
    arm: ArmInfo,
    where: str,
) -> tuple[Task, float]:
    """The task that repeats ``tour`` ``settings.cycles`` times, and one cycle's length [s].

    ``tour``: the visits after waypoint 0 with their dwell kinds; 0 cycles: as many as the
    run holds.
    """
    b = bounds(arm.limits, common, margin=0.0)
    duration = settings.segment_duration or None
    one, _ = waypoint_path(points, [(0, "dwell"), *tour], settings.dwell, duration, b, arm.dt,
                           f"{where}.segment_duration")  # fmt: skip
    period = float(one.t0[-1] + one.length[-1])
    cycles = settings.cycles
    if cycles == 0:
        if not math.isfinite(arm.duration):
            raise ConfigError(f"{where}.cycles = 0 needs a run of finite duration")
        cycles = max(1, math.ceil(arm.duration / period - 1e-9))
    path, phases = waypoint_path(points, [(0, "dwell"), *tour * cycles], settings.dwell,
                                 duration, b, arm.dt, f"{where}.segment_duration")  # fmt: skip
    done = finish_phases(merge(phases), arm.duration)
    return Task(path, done, phase_events(done)), period


def merge(phases: list[Phase]) -> list[Phase]:
    """Consecutive phases of one kind joined into one."""
    out: list[Phase] = []
    for p in phases:
        if out and out[-1].kind == p.kind and abs(out[-1].stop - p.start) < 1e-12:
            out[-1] = Phase(p.kind, out[-1].start, p.stop)
        else:
            out.append(p)
    return out


@register_reference("point_to_point", PointToPointConfig)
def build(settings: PointToPointConfig, common: ReferenceConfig, arm: ArmInfo) -> Task:
    """Tours of the waypoints (module docstring)."""
    where = "reference.point_to_point"
    points = waypoints(settings.waypoints, settings.keyframes, settings.count, common, arm, where)
    tour = [(i, "dwell") for i in range(1, len(points))] + [(0, "dwell")]
    return cycle_task(points, tour, settings, common, arm, where)[0]
