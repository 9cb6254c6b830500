"""Quintic rest-to-rest segments through joint-space waypoints, with dwells.

A segment from ``a`` to ``b`` over ``T`` seconds is ``q = a + (b − a) s(τ)``, ``τ = (t − t₀)/T``
clipped to [0, 1], with the quintic ``s = 10τ³ − 15τ⁴ + 6τ⁵``: zero velocity and acceleration
at both ends, so consecutive segments (and dwells, ``a = b``) join C². Its peaks are

    max |q̇| = 15/8 · |Δ|/T,        max |q̈| = 10/√3 · |Δ|/T²,

so the shortest duration inside speed V and acceleration A is
``T = max(15/8 · |Δ|/V, √(10/√3 · |Δ|/A))`` (:func:`segment_duration`). Evaluation is
vectorised over a chunk of times (one ``searchsorted``).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from arm_clac.errors import ConfigError
from arm_clac.reference.base import Bounds, Phase

PEAK_VELOCITY = 15.0 / 8.0
"""max s'(τ) of the quintic (at τ = 1/2)."""
PEAK_ACCELERATION = 10.0 / math.sqrt(3.0)
"""max |s''(τ)| of the quintic (at τ = (3 ∓ √3)/6)."""


def smoothstep(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``s(u)``, ``s'(u)``, ``s''(u)`` of the quintic, ``u`` clipped to [0, 1]."""
    u = np.clip(u, 0.0, 1.0)
    u2 = u * u
    s = u2 * u * (10.0 - 15.0 * u + 6.0 * u2)
    ds = 30.0 * u2 * (1.0 - 2.0 * u + u2)
    dds = 60.0 * u * (1.0 - 3.0 * u + 2.0 * u2)
    return s, ds, dds


def segment_duration(delta: np.ndarray, limits: Bounds, dt: float) -> float:
    """The shortest duration [s] of a rest-to-rest quintic of ``delta`` (n,) in the bounds.

    Rounded up to a whole number of periods ``dt``.
    """
    d = np.abs(delta)
    t = np.maximum(
        PEAK_VELOCITY * d / limits.velocity, np.sqrt(PEAK_ACCELERATION * d / limits.acceleration)
    )
    return max(1, math.ceil(float(np.max(t)) / dt - 1e-9)) * dt


def check_segment(delta: np.ndarray, duration: float, limits: Bounds, where: str) -> None:
    """Refuse a segment of ``duration`` [s] whose peak speed or acceleration exceeds a bound."""
    v = PEAK_VELOCITY * np.abs(delta) / duration
    a = PEAK_ACCELERATION * np.abs(delta) / duration**2
    for name, peak, bound in (
        ("velocity", v, limits.velocity),
        ("acceleration", a, limits.acceleration),
    ):
        over = np.flatnonzero(peak > bound * (1 + 1e-12))
        if over.size:
            j = int(over[0])
            raise ConfigError(
                f"{where} = {duration:g} s is too short: joint {j}'s peak {name} "
                f"{peak[j]:.4g} exceeds its bound {bound[j]:.4g}"
            )


@dataclass(frozen=True)
class WaypointPath:
    """Piecewise quintic path; after the last segment, it rests at ``end[-1]``.

    Segment ``i`` goes from ``start[i]`` to ``end[i]`` over ``[t0[i], t0[i] + length[i])``.

    Attributes:
        t0: (S,) start times [s], increasing.
        length: (S,) durations [s] (> 0).
        start: (S, n) positions at the segment starts.
        end: (S, n) positions at the segment ends (``= start`` for a dwell).
    """

    t0: np.ndarray
    length: np.ndarray
    start: np.ndarray
    end: np.ndarray

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.start.shape[1])

    def evaluate_many(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(T, n) q_r, q̇_r, q̈_r at each of ``times`` [s]."""
        t = np.asarray(times, dtype=float)
        i = np.clip(np.searchsorted(self.t0, t, side="right") - 1, 0, len(self.t0) - 1)
        length = self.length[i]
        s, ds, dds = smoothstep((t - self.t0[i]) / length)
        delta = self.end[i] - self.start[i]
        q = self.start[i] + delta * s[:, None]
        qd = delta * (ds / length)[:, None]
        qdd = delta * (dds / length**2)[:, None]
        return q, qd, qdd


def waypoint_path(
    points: np.ndarray,
    visits: list[tuple[int, str]],
    dwell: float,
    duration: float | None,
    limits: Bounds,
    dt: float,
    where: str,
) -> tuple[WaypointPath, list[Phase]]:
    """The path from ``points[visits[0]]`` to each following visit, dwelling at each.

    The visits' labels name the phase kind of the dwell there.

    Args:
        points: (K, n) waypoints.
        visits: ``(index into points, phase kind of the dwell there)`` in order; the first
            is the start (no dwell).
        dwell: Dwell at each visited waypoint [s] (0: none).
        duration: Every segment's duration [s]; None: the shortest within the bounds.
        limits: The speed and acceleration bounds.
        dt: Control period [s] (durations are whole periods).
        where: Key named in refusals.

    Returns:
        The path and its phases (``move`` or the visit's kind per interval).
    """
    t, t0, length, start, end, phases = 0.0, [], [], [], [], []
    for (a, _), (b, kind) in itertools.pairwise(visits):
        delta = points[b] - points[a]
        if duration is None:
            seg = segment_duration(delta, limits, dt)
        else:
            check_segment(delta, duration, limits, where)
            seg = duration
        for length_i, p, q, label in ((seg, a, b, "move"), (dwell, b, b, kind)):
            if length_i <= 0:
                continue
            t0.append(t)
            length.append(length_i)
            start.append(points[p])
            end.append(points[q])
            phases.append(Phase(label, round(t, 12), round(t + length_i, 12)))
            t += length_i
    path = WaypointPath(np.array(t0), np.array(length), np.array(start), np.array(end))
    return path, phases
