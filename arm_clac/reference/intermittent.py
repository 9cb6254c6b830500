"""``intermittent``: bursts of the sinusoid excitation separated by holds of the posture.

``q_r = c + w(t) (q_s(t) − c)`` with ``q_s`` the ``sinusoids`` reference of the same seed
and table (``[reference.sinusoids]``) around its centre ``c``, and ``w`` a window that is 1
inside a burst, 0 in a hold and ramps between them over ``ramp`` seconds with the quintic
``s(u)`` (:func:`~arm_clac.reference.quintic.smoothstep`): ``w = s(u) s(v)``,
``u = (t − t₀)/r``, ``v = (t₁ − t)/r`` on a burst ``[t₀, t₁)``. C² everywhere.

Bounds by construction: with ``S, V, A`` the bounds of ``|q_s − c|``, ``|q̇_s|``, ``|q̈_s|``
and ``|w| ≤ 1``, ``|ẇ| ≤ 15/(8r)``, ``|ẅ| ≤ 10/(√3 r²)``,

    |q̇_r| ≤ 15/(8r) S + V,        |q̈_r| ≤ 10/(√3 r²) S + 2·15/(8r) V + A,

and each joint's amplitudes are scaled down (never up) until these are inside its bounds.
Burst and hold durations are ``burst`` and ``hold`` [s], each drawn in
``[d (1 − jitter), d (1 + jitter)]`` from ``[reference] seed`` when ``jitter > 0``. The run
starts with a burst. Phases: ``burst`` and ``hold``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from arm_clac.config import check_positive
from arm_clac.errors import ConfigError
from arm_clac.reference.base import ArmInfo, Phase, bounds, phase_events, register_reference
from arm_clac.reference.quintic import PEAK_ACCELERATION, PEAK_VELOCITY, smoothstep
from arm_clac.reference.sinusoids import SinusoidReference
from arm_clac.reference.sinusoids import build as build_sinusoids
from arm_clac.reference.task import Task

if TYPE_CHECKING:
    from arm_clac.reference.config import ReferenceConfig


@dataclass(frozen=True)
class IntermittentConfig:
    """``[reference.intermittent]`` (the sinusoids' own settings: ``[reference.sinusoids]``).

    Attributes:
        burst: Duration of a burst [s] (ramps included).
        hold: Duration of a hold [s].
        ramp: Duration of the window's rise and fall [s] (≤ burst/2).
        jitter: Relative spread of the drawn durations, in [0, 1).
    """

    burst: float = 4.0
    hold: float = 4.0
    ramp: float = 0.5
    jitter: float = 0.0

    def __post_init__(self) -> None:
        where = "reference.intermittent"
        for key in ("burst", "hold", "ramp"):
            check_positive(f"{where}.{key}", getattr(self, key))
        if not 0.0 <= self.jitter < 1.0:
            raise ConfigError(f"{where}.jitter must be in [0, 1), got {self.jitter!r}")
        if 2 * self.ramp > self.burst * (1 - self.jitter):
            raise ConfigError(
                f"{where}.ramp = {self.ramp:g} s must be at most half the shortest burst "
                f"({self.burst * (1 - self.jitter):g} s)"
            )


@dataclass(frozen=True)
class IntermittentPath:
    """``c + w(t)(q_s(t) − c)`` over bursts ``[start[i], stop[i])`` (module docstring)."""

    sinusoids: SinusoidReference
    start: np.ndarray
    stop: np.ndarray
    ramp: float

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.sinusoids.n

    def evaluate_many(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(T, n) q_r, q̇_r, q̈_r at each of ``times`` [s]."""
        t = np.asarray(times, dtype=float)
        i = np.clip(np.searchsorted(self.start, t, side="right") - 1, 0, len(self.start) - 1)
        r = self.ramp
        su, dsu, ddsu = smoothstep((t - self.start[i]) / r)
        sv, dsv, ddsv = smoothstep((self.stop[i] - t) / r)
        inside = (t >= self.start[i]) & (t < self.stop[i])
        w = np.where(inside, su * sv, 0.0)[:, None]
        dw = np.where(inside, (dsu * sv - su * dsv) / r, 0.0)[:, None]
        ddw = np.where(inside, (ddsu * sv - 2 * dsu * dsv + su * ddsv) / r**2, 0.0)[:, None]
        qs, qds, qdds = self.sinusoids.evaluate_many(t)
        c = self.sinusoids.centre
        x = qs - c
        return c + w * x, dw * x + w * qds, ddw * x + 2 * dw * qds + w * qdds


@register_reference("intermittent", IntermittentConfig)
def build(settings: IntermittentConfig, common: ReferenceConfig, arm: ArmInfo) -> Task:
    """Bursts and holds over the run (module docstring)."""
    if not math.isfinite(arm.duration):
        raise ConfigError("reference.kind 'intermittent' needs a run of finite duration")
    sin = build_sinusoids(common.settings("sinusoids"), common, arm).path
    assert isinstance(sin, SinusoidReference)
    a = np.abs(sin.amplitude)
    s_b, v_b, a_b = a.sum(1), (a * sin.frequency).sum(1), (a * sin.frequency**2).sum(1)
    r = settings.ramp
    b = bounds(arm.limits, common)
    vel = PEAK_VELOCITY / r * s_b + v_b
    acc = PEAK_ACCELERATION / r**2 * s_b + 2 * PEAK_VELOCITY / r * v_b + a_b
    scale = np.minimum(1.0, np.minimum(b.velocity / vel, b.acceleration / acc))
    sin = replace(sin, amplitude=sin.amplitude * scale[:, None])
    rng = np.random.default_rng([common.seed, 3])
    t, phases, starts, stops = 0.0, [], [], []
    while t < arm.duration:
        for kind, d in (("burst", settings.burst), ("hold", settings.hold)):
            length = round(d * (1 + settings.jitter * rng.uniform(-1, 1)) / arm.dt) * arm.dt
            stop = min(round(t + length, 12), arm.duration)
            if t < stop:
                phases.append(Phase(kind, t, stop))
            if kind == "burst":
                starts.append(t)
                stops.append(round(t + length, 12))
            t = round(t + length, 12)
    path = IntermittentPath(sin, np.array(starts), np.array(stops), r)
    done = tuple(phases)
    return Task(path, done, phase_events(done))
