"""The sensor-noise scenario: white Gaussian noise on the measured joint state.

:class:`NoiseConfig`: standard deviations σ_q, σ_q̇, σ_q̈ on the measured ``q``, ``q̇`` (what
the controller sees) and ``q̈`` (what the regression uses) — never on MuJoCo's state.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from arm_clac.config import check_int_range, check_nonnegative
from arm_clac.trace import Trace

BLOCK_STEPS = 10_000
"""Noise and disturbance samples are drawn in blocks of this many control steps (bounded
memory for any run length; the sequences do not depend on the block size)."""


@dataclass(frozen=True)
class NoiseConfig:
    """White Gaussian sensor noise on the measured joint state (never on the plant's).

    Attributes:
        sigma_q: Standard deviation on q [rad] (≥ 0).
        sigma_qd: Standard deviation on q̇ [rad/s] (≥ 0).
        sigma_qdd: Standard deviation on the measured q̈ the regression uses [rad/s²] (≥ 0).
        seed: Seed of the noise; every variant of a comparison sees the same sequence.
    """

    sigma_q: float = 0.0
    sigma_qd: float = 0.0
    sigma_qdd: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("sigma_q", "sigma_qd", "sigma_qdd"):
            check_nonnegative(f"scenario.noise.{name}", getattr(self, name))
        check_int_range("scenario.noise.seed", self.seed, 0)


class SensorNoise:
    """Seeded white noise on the measured q, q̇, q̈, drawn in blocks of :data:`BLOCK_STEPS`.

    Each channel has its own generator (spawned from ``seed``), so its sequence is the
    same for any block size and any other channel's σ.

    Args:
        config: Standard deviations and seed.
        n: Number of joints.
        block: Block length in steps.
    """

    def __init__(self, config: NoiseConfig, n: int, block: int = BLOCK_STEPS) -> None:
        check_int_range("block", block, 1)
        seeds = np.random.SeedSequence(config.seed).spawn(3)
        self._rngs = [np.random.default_rng(s) for s in seeds]
        self._sigmas = (config.sigma_q, config.sigma_qd, config.sigma_qdd)
        self._bufs = [np.zeros((block, n)) for _ in range(3)]
        self._block = block
        self._start = 0
        self._end = 0

    def _fill(self, k: int) -> None:
        self._start, self._end = k, k + self._block
        for rng, sigma, buf in zip(self._rngs, self._sigmas, self._bufs, strict=True):
            if sigma > 0:
                rng.standard_normal(out=buf)
                buf *= sigma

    def measure(self, k: int, q: np.ndarray, qd: np.ndarray) -> None:
        """Add the noise of step ``k`` to ``q`` [rad] and ``q̇`` [rad/s] in place.

        Steps must be visited in increasing order (as the loop does).
        """
        if k >= self._end:
            self._fill(k)
        i = k - self._start
        q += self._bufs[0][i]
        qd += self._bufs[1][i]

    def measure_acceleration(self, k: int, qdd: np.ndarray) -> None:
        """Add the noise of step ``k`` to the measured ``q̈`` [rad/s²] in place."""
        qdd += self._bufs[2][k - self._start]


def noise_summary(trace: Trace) -> dict[str, Any]:
    """Measured noise of a run: RMS of (measured − true) q per joint [rad]."""
    diff = trace["q_measured"] - trace["q"]
    return {"rms_measurement_error_q": [float(x) for x in np.sqrt(np.mean(diff**2, axis=0))]}
