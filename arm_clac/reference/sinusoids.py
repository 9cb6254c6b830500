"""``sinusoids``: a seeded sum of sinusoids per joint that stays inside the arm's bounds.

Around a centre posture (the table's ``centre``, else the file's home keyframe, else
mid-range), amplitudes are scaled so that the position, velocity and acceleration bounds
hold *by construction* (``|Σ aᵢ sin(·)| ≤ Σ |aᵢ|``, and likewise with ``aᵢωᵢ`` and
``aᵢωᵢ²``), with frequencies and phases drawn from a generator seeded with
``[reference] seed`` (:func:`sinusoid_excitation`). Persistently exciting: one ``move``
phase over the run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from arm_clac.config import check_finite, check_int_range, check_positive
from arm_clac.errors import ConfigError
from arm_clac.reference.base import ArmInfo, JointLimits, register_reference, single_phase
from arm_clac.reference.task import Task

if TYPE_CHECKING:
    from arm_clac.reference.config import ReferenceConfig


@dataclass(frozen=True)
class SinusoidsConfig:
    """``[reference.sinusoids]``.

    Attributes:
        harmonics: Sinusoids per joint.
        base_frequency: Lowest angular frequency ω_0 [rad/s].
        frequency_ratio: Highest/lowest frequency (≥ 1).
        max_amplitude: Largest excursion of a revolute joint [rad].
        centre: Centre posture; None: the file's home keyframe, else mid-range.
    """

    harmonics: int = 3
    base_frequency: float = 0.6
    frequency_ratio: float = 4.0
    max_amplitude: float = 0.8
    centre: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        where = "reference.sinusoids"
        check_int_range(f"{where}.harmonics", self.harmonics, 1, 20)
        check_positive(f"{where}.base_frequency", self.base_frequency)
        check_positive(f"{where}.max_amplitude", self.max_amplitude)
        if not (math.isfinite(self.frequency_ratio) and self.frequency_ratio >= 1.0):
            raise ConfigError(f"{where}.frequency_ratio must be >= 1, got {self.frequency_ratio!r}")
        for i, value in enumerate(self.centre or ()):
            check_finite(f"{where}.centre[{i}]", value)


@register_reference("sinusoids", SinusoidsConfig)
def build(settings: SinusoidsConfig, common: ReferenceConfig, arm: ArmInfo) -> Task:
    """The seeded sinusoids of ``settings`` on ``arm`` (one ``move`` phase)."""
    centre = settings.centre
    if centre is None and arm.home is not None:  # the file's home keyframe is the centre
        centre = tuple(float(x) for x in arm.home)
    path = sinusoid_excitation(
        arm.limits,
        harmonics=settings.harmonics,
        base_frequency=settings.base_frequency,
        frequency_ratio=settings.frequency_ratio,
        margin=common.margin,
        max_amplitude=settings.max_amplitude,
        velocity_fraction=common.velocity_fraction,
        default_velocity=common.default_velocity,
        max_acceleration=common.max_acceleration,
        seed=common.seed,
        centre=centre,
    )
    return Task(path, single_phase(arm.duration))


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
    c, position = excursion(limits, centre, margin, max_amplitude, "reference.sinusoids.centre")
    rng = np.random.default_rng(seed)
    ratio = rng.uniform(1.0, frequency_ratio, size=(n, harmonics))
    ratio[:, 0] = 1.0  # the lowest harmonic of every joint at ω_0
    phase = rng.uniform(0.0, 2.0 * math.pi, size=(n, harmonics))
    omega = base_frequency * ratio
    weight = 1.0 / ratio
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


def excursion(
    limits: JointLimits,
    centre: tuple[float, ...] | np.ndarray | None,
    margin: float,
    max_amplitude: float,
    where: str,
) -> tuple[np.ndarray, np.ndarray]:
    """The centre posture ``c`` (n,) and the largest excursion ``|q − c|`` (n,) about it.

    ``c``: ``centre``, else the middle of ``[low, high]``; the excursion
    ``(1 − margin)·min(c − low, high − c)``, at most ``max_amplitude`` on revolute joints
    [rad or m].

    Raises:
        ConfigError: ``centre`` (the key ``where``) of the wrong length, or leaving a joint
            no room inside its range.
    """
    n = len(limits.low)
    low, high = np.asarray(limits.low, float), np.asarray(limits.high, float)
    c = 0.5 * (low + high) if centre is None else np.asarray(centre, dtype=float)
    if c.shape != (n,):
        raise ConfigError(f"{where} must have {n} entries, got {c.size}")
    room = np.minimum(c - low, high - c)
    if np.any(room <= 0):
        j = int(np.argmax(room <= 0))
        raise ConfigError(
            f"{where}[{j}] = {c[j]:g} leaves no room inside [{low[j]:g}, {high[j]:g}]"
        )
    position = (1.0 - margin) * room
    return c, np.where(limits.prismatic, position, np.minimum(position, max_amplitude))
