"""A finite Fourier series per joint (Swevers et al. 1997) and the scaling that bounds it.

Joint ``j`` follows, with ``ω_f = 2π/T`` the fundamental of the period ``T``,

    q_j(t) = c_j + d_j + Σ_{k=1..H} a_jk sin(k ω_f t) + b_jk cos(k ω_f t),

    q̇_j(t) = Σ_k k ω_f (a_jk cos(k ω_f t) − b_jk sin(k ω_f t)),

    q̈_j(t) = −Σ_k (k ω_f)² (a_jk sin(k ω_f t) + b_jk cos(k ω_f t)),

analytic (C^∞) and T-periodic, so one period sampled at dt covers the whole run.
:func:`bounded_series` turns any coefficients into a series inside the bounds *by
construction*: per joint, the offset ``d_j`` centres the excursion on ``c_j`` and one factor
scales ``(a, b)`` to the largest size whose position excursion, speed and acceleration,
sampled on a grid over one period, stay within their bounds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from arm_clac.errors import ConfigError


@dataclass(frozen=True)
class FourierSeries:
    """``q_r(t)`` as above (module docstring).

    Attributes:
        centre: (n,) ``c`` [rad or m].
        offset: (n,) ``d`` [rad or m].
        sine: (n, H) ``a`` [rad or m].
        cosine: (n, H) ``b`` [rad or m].
        period: ``T`` [s].
    """

    centre: np.ndarray
    offset: np.ndarray
    sine: np.ndarray
    cosine: np.ndarray
    period: float
    n: int = field(init=False)

    def __post_init__(self) -> None:
        if np.shape(self.sine) != np.shape(self.cosine) or np.ndim(self.sine) != 2:
            raise ConfigError("Fourier sine and cosine coefficients must be (n, H) arrays")
        object.__setattr__(self, "n", int(np.shape(self.sine)[0]))

    @property
    def harmonics(self) -> int:
        """H, the harmonics per joint."""
        return int(np.shape(self.sine)[1])

    def evaluate_many(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(T, n) q_r, q̇_r, q̈_r at each of ``times`` [s].

        Element-wise products and sums over the harmonic axis, so a row does not depend on
        how many times are evaluated together.
        """
        w = 2.0 * math.pi / self.period * np.arange(1, self.harmonics + 1)  # (H,) k ω_f
        arg = np.asarray(times, dtype=float)[:, None, None] * w  # (T, 1, H)
        s, c = np.sin(arg), np.cos(arg)
        a, b = self.sine, self.cosine
        q = self.centre + self.offset + np.sum(a * s + b * c, axis=2)
        qd = np.sum(w * (a * c - b * s), axis=2)
        qdd = -np.sum(w**2 * (a * s + b * c), axis=2)
        return q, qd, qdd


@dataclass(frozen=True)
class Room:
    """How far each joint may go (all (n,) arrays).

    ``position``: the largest ``|q − c|`` [rad or m]; ``velocity``: the largest ``|q̇|``;
    ``acceleration``: the largest ``|q̈|``.
    """

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


def bounded_series(
    centre: np.ndarray,
    sine: np.ndarray,
    cosine: np.ndarray,
    period: float,
    room: Room,
    grid: np.ndarray,
) -> FourierSeries:
    """The series of ``(sine, cosine)`` offset and scaled to fit ``room`` on ``grid``.

    With ``f_j`` the raw series (no centre, no offset) sampled at ``grid`` (times over one
    period), ``m_j = (max f_j + min f_j)/2`` and ``h_j = (max f_j − min f_j)/2``, the factor
    is ``s_j = min(P_j/h_j, V_j/max|ḟ_j|, A_j/max|f̈_j|)`` and the result has
    ``a ← s a``, ``b ← s b``, ``d = −s m``: on the grid ``|q − c| ≤ P``, ``|q̇| ≤ V``,
    ``|q̈| ≤ A``, each bound reached by at least one of the three. A joint whose raw series is
    constant stays at rest (``s = 0``).
    """
    zero = np.zeros(len(centre))
    raw = FourierSeries(zero, zero, sine, cosine, period)
    f, fd, fdd = raw.evaluate_many(grid)
    high, low = f.max(axis=0), f.min(axis=0)
    half = 0.5 * (high - low)
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.minimum.reduce(
            [
                room.position / half,
                room.velocity / np.abs(fd).max(axis=0),
                room.acceleration / np.abs(fdd).max(axis=0),
            ]
        )
    scale = np.where(np.isfinite(scale), scale, 0.0)
    return FourierSeries(
        centre=np.asarray(centre, dtype=float),
        offset=-scale * 0.5 * (high + low),
        sine=scale[:, None] * sine,
        cosine=scale[:, None] * cosine,
        period=period,
    )


def period_grid(period: float, count: int) -> np.ndarray:
    """``count`` equally spaced times over one period, ``[0, T)`` [s]."""
    return np.arange(count) * (period / count)
