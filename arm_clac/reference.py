"""Joint reference trajectories q_r(t) with their first two derivatives.

A reference is evaluated once per control step, so it writes into caller-provided arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal, Protocol

import numpy as np

from arm_clac.config import check_finite, check_nonnegative, check_positive
from arm_clac.errors import ConfigError


class Reference(Protocol):
    """A joint reference: ``evaluate(t, q, qd, qdd)`` fills q_r, q̇_r, q̈_r at time t [s]."""

    n: int

    def evaluate(self, t: float, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> None:
        """Write q_r(t) [rad], q̇_r(t) [rad/s], q̈_r(t) [rad/s²] into the given arrays."""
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

    def evaluate(self, t: float, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> None:
        """Write q_r(t), q̇_r(t), q̈_r(t)."""
        w = 1.0 if t < self.switch_time else 2.0
        s, c = math.sin(w * t), math.cos(w * t)
        a = self.amplitude
        q[0], q[1] = a * s, a * c
        qd[0], qd[1] = a * w * c, -a * w * s
        qdd[0], qdd[1] = -a * w * w * s, -a * w * w * c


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

    def evaluate(self, t: float, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> None:
        """Write q_r(t), q̇_r(t), q̈_r(t)."""
        arg = self.frequency * t + self.phase
        s, c = np.sin(arg), np.cos(arg)
        q[:] = self.centre + np.sum(self.amplitude * s, axis=1)
        qd[:] = np.sum(self.amplitude * self.frequency * c, axis=1)
        qdd[:] = -np.sum(self.amplitude * self.frequency**2 * s, axis=1)


@dataclass(frozen=True)
class ReferenceConfig:
    """Which reference to follow.

    Attributes:
        kind: ``"paper"`` (the paper's Case A reference, two joints only).
        amplitude: Amplitude A [rad] of the paper reference.
        switch_time: Time [s] at which the paper reference doubles its frequency.
    """

    kind: Literal["paper"] = "paper"
    amplitude: float = math.pi / 2
    switch_time: float = 2 * math.pi

    def __post_init__(self) -> None:
        check_finite("reference.amplitude", self.amplitude)
        check_nonnegative("reference.switch_time", self.switch_time)

    def build(self, n_joints: int) -> Reference:
        """The reference object for an arm with ``n_joints`` controlled joints."""
        if n_joints != 2:
            raise ConfigError(
                f"reference.kind 'paper' needs a two-joint arm; this arm has {n_joints} joints"
            )
        check_positive("reference.amplitude", abs(self.amplitude))
        return PaperCaseAReference(amplitude=self.amplitude, switch_time=self.switch_time)
