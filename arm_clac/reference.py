"""Joint reference trajectories q_r(t) with their first two derivatives.

A reference is evaluated once per control step, so it writes into caller-provided arrays.

Two kinds (:class:`ReferenceConfig`): the paper's Case A reference (two joints) and, for
any arm, a sum of sinusoids per joint (:func:`sinusoid_excitation`) around a mid-range
posture whose amplitudes are scaled so that the position, velocity and acceleration
bounds hold *by construction* (``|Σ aᵢ sin(·)| ≤ Σ |aᵢ|``, and likewise with ``aᵢωᵢ`` and
``aᵢωᵢ²``), with frequencies and phases drawn from a seeded generator.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Literal, NamedTuple, Protocol

import numpy as np

from arm_clac.config import check_finite, check_int_range, check_nonnegative, check_positive
from arm_clac.errors import ConfigError

ReferenceKind = Literal["paper", "sinusoids"]


class Reference(Protocol):
    """A joint reference q_r(t), evaluated at many times at once."""

    @property
    def n(self) -> int:
        """Number of joints."""
        ...

    def evaluate_many(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(T, n) q_r, q̇_r, q̈_r at each of ``times`` [s]."""
        ...


@dataclass(frozen=True)
class PaperCaseAReference:
    """The paper's Case A reference (§IV-A), for a two-joint arm.

    ``q_r = A [sin ωt, cos ωt]`` with ``A = amplitude`` [rad], ``ω = 1`` rad/s for
    ``t < switch_time`` and ``ω = 2`` rad/s after it (the velocity jumps at the switch; the
    paper uses ``A = π/2`` and ``switch_time = 2π``).
    """

    amplitude: float = math.pi / 2
    switch_time: float = 2 * math.pi
    n: int = 2

    def evaluate_many(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(T, 2) q_r, q̇_r, q̈_r at each of ``times`` [s]."""
        t = np.asarray(times, dtype=float)
        w = np.where(t < self.switch_time, 1.0, 2.0)
        s, c = np.sin(w * t), np.cos(w * t)
        a = self.amplitude
        q = np.stack([a * s, a * c], axis=1)
        qd = np.stack([a * w * c, -a * w * s], axis=1)
        qdd = np.stack([-a * w * w * s, -a * w * w * c], axis=1)
        return q, qd, qdd


@dataclass(frozen=True)
class SinusoidReference:
    """A sum of sinusoids per joint around a centre posture.

    ``q_r,j(t) = c_j + Σ_i a_ji sin(ω_ji t + φ_ji)``.

    Attributes:
        centre: (n,) centre posture [rad or m].
        amplitude: (n, m) amplitudes.
        frequency: (n, m) angular frequencies [rad/s].
        phase: (n, m) phases [rad].
    """

    centre: np.ndarray
    amplitude: np.ndarray
    frequency: np.ndarray
    phase: np.ndarray
    n: int = field(init=False)

    def __post_init__(self) -> None:
        shape = np.shape(self.amplitude)
        if np.shape(self.frequency) != shape or np.shape(self.phase) != shape:
            raise ConfigError("reference amplitude, frequency and phase must have one shape")
        if np.shape(self.centre) != (shape[0],):
            raise ConfigError("reference centre must have one entry per joint")
        object.__setattr__(self, "n", int(shape[0]))

    def evaluate_many(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(T, n) q_r, q̇_r, q̈_r at each of ``times`` [s].

        Element-wise operations and sums over contiguous rows, so a row does not depend on
        how many times are evaluated together (the compiled loop evaluates 1000 at once).
        """
        arg = self.frequency * np.asarray(times, dtype=float)[:, None, None] + self.phase
        s, c = np.sin(arg), np.cos(arg)
        q = self.centre + np.sum(self.amplitude * s, axis=2)
        qd = np.sum(self.amplitude * self.frequency * c, axis=2)
        qdd = -np.sum(self.amplitude * self.frequency**2 * s, axis=2)
        return q, qd, qdd


class JointLimits(NamedTuple):
    """What a generic reference must respect, per controlled joint (all (n,) arrays).

    Attributes:
        low: Lower position bound [rad or m] (the joint limit, or a sampling range).
        high: Upper position bound [rad or m].
        velocity: Largest speed [rad/s or m/s] (``inf``: none stated).
        prismatic: True where the joint is prismatic (lengths, not angles).
        limited: True where ``low``/``high`` are joint limits of the file.
    """

    low: np.ndarray
    high: np.ndarray
    velocity: np.ndarray
    prismatic: np.ndarray
    limited: np.ndarray


def sinusoid_excitation(
    limits: JointLimits,
    *,
    harmonics: int,
    base_frequency: float,
    frequency_ratio: float,
    margin: float,
    max_amplitude: float,
    velocity_fraction: float,
    default_velocity: float,
    max_acceleration: float,
    seed: int,
    centre: tuple[float, ...] | None = None,
) -> SinusoidReference:
    """A seeded sum of sinusoids per joint that stays inside the joint's bounds.

    Joint ``j`` follows ``q_r,j = c_j + s_j Σ_i (1/r_ji) sin(ω_ji t + φ_ji)`` with
    ``ω_ji = base_frequency · r_ji``, ``r_ji`` uniform in ``[1, frequency_ratio]`` and
    ``φ_ji`` uniform in ``[0, 2π)`` (one ``numpy`` generator seeded with ``seed``). The
    ``1/r`` weights give every harmonic the same velocity amplitude. The scale is the
    largest that keeps, for all t,

    * ``|q_r − c| ≤ A_j = (1 − margin)·min(c − low, high − c)``, and ``≤ max_amplitude``
      for revolute joints [rad];
    * ``|q̇_r| ≤ velocity_fraction · v_max,j`` (``default_velocity`` where the file states
      no limit) [rad/s or m/s];
    * ``|q̈_r| ≤ max_acceleration`` [rad/s² or m/s²],

    i.e. ``s_j = min(A_j / Σ a, V_j / Σ a ω, a_max / Σ a ω²)`` with ``a = 1/r``.

    Args:
        limits: Bounds of the controlled joints.
        harmonics: Sinusoids per joint (m ≥ 1).
        base_frequency: Lowest angular frequency ω_0 [rad/s].
        frequency_ratio: Highest/lowest frequency (≥ 1).
        margin: Fraction of the half-range kept free at each end, in [0, 1).
        max_amplitude: Cap on Σ|a| of a revolute joint [rad].
        velocity_fraction: Fraction of the velocity limit used, in (0, 1].
        default_velocity: Velocity bound where the file has none [rad/s or m/s].
        max_acceleration: Acceleration bound [rad/s² or m/s²].
        seed: Seed of frequencies and phases.
        centre: Centre posture (n,); ``None``: the middle of ``[low, high]``.

    Returns:
        The reference.

    Raises:
        ConfigError: a centre outside the bounds, or a joint with no room to move.
    """
    n = len(limits.low)
    low, high = np.asarray(limits.low, float), np.asarray(limits.high, float)
    c = 0.5 * (low + high) if centre is None else np.asarray(centre, dtype=float)
    if c.shape != (n,):
        raise ConfigError(f"reference.centre must have {n} entries, got {c.size}")
    room = np.minimum(c - low, high - c)
    if np.any(room <= 0):
        j = int(np.argmax(room <= 0))
        raise ConfigError(
            f"reference.centre[{j}] = {c[j]:g} leaves no room inside [{low[j]:g}, {high[j]:g}]"
        )
    rng = np.random.default_rng(seed)
    ratio = rng.uniform(1.0, frequency_ratio, size=(n, harmonics))
    ratio[:, 0] = 1.0  # the lowest harmonic of every joint at ω_0
    phase = rng.uniform(0.0, 2.0 * math.pi, size=(n, harmonics))
    omega = base_frequency * ratio
    weight = 1.0 / ratio
    position = (1.0 - margin) * room
    position = np.where(limits.prismatic, position, np.minimum(position, max_amplitude))
    vel = np.asarray(limits.velocity, float)
    vel = velocity_fraction * np.where(np.isfinite(vel) & (vel > 0), vel, default_velocity)
    scale = np.minimum.reduce(
        [
            position / weight.sum(axis=1),
            vel / (weight * omega).sum(axis=1),
            max_acceleration / (weight * omega**2).sum(axis=1),
        ]
    )
    return SinusoidReference(
        centre=c, amplitude=scale[:, None] * weight, frequency=omega, phase=phase
    )


@dataclass(frozen=True)
class ReferenceConfig:
    """Which reference to follow.

    Attributes:
        kind: ``"paper"`` (the paper's Case A reference, two joints only) or
            ``"sinusoids"`` (:func:`sinusoid_excitation`, any arm).
        amplitude: Amplitude A [rad] of the paper reference.
        switch_time: Time [s] at which the paper reference doubles its frequency.
        seed: ``sinusoids``: seed of the frequencies and phases.
        harmonics: ``sinusoids``: sinusoids per joint.
        base_frequency: ``sinusoids``: lowest angular frequency [rad/s].
        frequency_ratio: ``sinusoids``: highest/lowest frequency.
        margin: ``sinusoids``: fraction of the half-range kept free at each end.
        max_amplitude: ``sinusoids``: largest excursion of a revolute joint [rad].
        velocity_fraction: ``sinusoids``: fraction of the file's velocity limit used.
        default_velocity: ``sinusoids``: speed bound where the file has none [rad/s].
        max_acceleration: ``sinusoids``: acceleration bound [rad/s²].
        centre: ``sinusoids``: centre posture; None: mid-range.
    """

    kind: ReferenceKind = "paper"
    amplitude: float = math.pi / 2
    switch_time: float = 2 * math.pi
    seed: int = 0
    harmonics: int = 3
    base_frequency: float = 0.6
    frequency_ratio: float = 4.0
    margin: float = 0.2
    max_amplitude: float = 0.8
    velocity_fraction: float = 0.5
    default_velocity: float = 2.0
    max_acceleration: float = 4.0
    centre: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if self.kind not in ("paper", "sinusoids"):
            raise ConfigError(
                f"unknown reference.kind {self.kind!r}; choose one of: paper, sinusoids"
            )
        other = "sinusoids" if self.kind == "paper" else "paper"
        for f in dataclasses.fields(self):
            if f.name in _KEYS_OF[other] and getattr(self, f.name) != f.default:
                raise ConfigError(
                    f"reference.{f.name} applies to reference.kind '{other}' only "
                    f"(kind is '{self.kind}'): remove it"
                )
        check_finite("reference.amplitude", self.amplitude)
        check_nonnegative("reference.switch_time", self.switch_time)
        check_int_range("reference.seed", self.seed, 0)
        check_int_range("reference.harmonics", self.harmonics, 1, 20)
        for name in ("base_frequency", "max_amplitude", "default_velocity", "max_acceleration"):
            check_positive(f"reference.{name}", getattr(self, name))
        if not (_number(self.frequency_ratio) and self.frequency_ratio >= 1.0):
            raise ConfigError(
                f"reference.frequency_ratio must be >= 1, got {self.frequency_ratio!r}"
            )
        if not (_number(self.margin) and 0.0 <= self.margin < 1.0):
            raise ConfigError(f"reference.margin must be in [0, 1), got {self.margin!r}")
        if not (_number(self.velocity_fraction) and 0.0 < self.velocity_fraction <= 1.0):
            raise ConfigError(
                f"reference.velocity_fraction must be in (0, 1], got {self.velocity_fraction!r}"
            )
        if self.centre is not None:
            for i, value in enumerate(self.centre):
                check_finite(f"reference.centre[{i}]", value)

    @property
    def events(self) -> dict[str, float]:
        """Named instants [s] of the reference (the paper reference's frequency switch)."""
        return {"reference switch": self.switch_time} if self.kind == "paper" else {}

    def build(self, n_joints: int, limits: JointLimits | None = None) -> Reference:
        """The reference object for an arm with ``n_joints`` controlled joints.

        Args:
            n_joints: Number of controlled joints.
            limits: Their bounds; required by ``sinusoids``.

        Raises:
            ConfigError: the kind does not fit the arm.
        """
        if self.kind == "sinusoids":
            if limits is None or len(limits.low) != n_joints:
                raise ConfigError("reference.kind 'sinusoids' needs the joint limits of the arm")
            return sinusoid_excitation(
                limits,
                harmonics=self.harmonics,
                base_frequency=self.base_frequency,
                frequency_ratio=self.frequency_ratio,
                margin=self.margin,
                max_amplitude=self.max_amplitude,
                velocity_fraction=self.velocity_fraction,
                default_velocity=self.default_velocity,
                max_acceleration=self.max_acceleration,
                seed=self.seed,
                centre=self.centre,
            )
        if n_joints != 2:
            raise ConfigError(
                f"reference.kind 'paper' needs a two-joint arm; this arm has {n_joints} joints "
                "(use reference.kind = 'sinusoids')"
            )
        check_positive("reference.amplitude", abs(self.amplitude))
        return PaperCaseAReference(amplitude=self.amplitude, switch_time=self.switch_time)


_KEYS_OF = {
    "paper": ("amplitude", "switch_time"),
    "sinusoids": (
        "seed", "harmonics", "base_frequency", "frequency_ratio", "margin", "max_amplitude",
        "velocity_fraction", "default_velocity", "max_acceleration", "centre",
    ),
}  # fmt: skip
"""The settings each reference kind uses (the other kind's are refused)."""


def _number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
