"""``paper``: the paper's Case A reference (§IV-A), for a two-joint arm.

``q_r = A [sin ωt, cos ωt]``, ``ω`` doubling at ``switch_time`` (the event ``reference
switch``). One ``move`` phase over the run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from arm_clac.config import check_finite, check_nonnegative, check_positive
from arm_clac.errors import ConfigError
from arm_clac.reference.base import ArmInfo, register_reference, single_phase
from arm_clac.reference.task import Task

if TYPE_CHECKING:
    from arm_clac.reference.config import ReferenceConfig

REFERENCE_SWITCH = "reference switch"
"""Event name of the paper reference's frequency switch."""


@dataclass(frozen=True)
class PaperConfig:
    """``[reference.paper]``.

    Attributes:
        amplitude: Amplitude A [rad].
        switch_time: Time [s] at which the frequency doubles.
    """

    amplitude: float = math.pi / 2
    switch_time: float = 2 * math.pi

    def __post_init__(self) -> None:
        check_finite("reference.paper.amplitude", self.amplitude)
        check_nonnegative("reference.paper.switch_time", self.switch_time)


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


@register_reference("paper", PaperConfig, seeded=False)
def build(settings: PaperConfig, common: ReferenceConfig, arm: ArmInfo) -> Task:
    """The paper's reference on a two-joint arm (refused on any other)."""
    if arm.n != 2:
        raise ConfigError(
            f"reference.kind 'paper' needs a two-joint arm; this arm has {arm.n} joints "
            "(use reference.kind = 'sinusoids')"
        )
    check_positive("reference.paper.amplitude", abs(settings.amplitude))
    path = PaperCaseAReference(amplitude=settings.amplitude, switch_time=settings.switch_time)
    return Task(path, single_phase(arm.duration), {REFERENCE_SWITCH: settings.switch_time})
