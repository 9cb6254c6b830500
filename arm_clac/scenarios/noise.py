"""The sensor-noise scenario: white Gaussian noise on the measured joint state.

:class:`NoiseConfig`: standard deviations σ_q, σ_q̇, σ_q̈ on the measured ``q``, ``q̇`` (what
the controller sees) and ``q̈`` (what the regression uses) — never on MuJoCo's state.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from arm_clac.config import check_choice, check_int_range, check_nonnegative, check_positive
from arm_clac.trace import Trace

BLOCK_STEPS = 10_000
"""Noise and disturbance samples are drawn in blocks of this many control steps (bounded
memory for any run length; the sequences do not depend on the block size)."""

ACCELERATIONS = ("exact", "differenced")
"""How the acceleration-form regression measures q̈ (see :class:`NoiseConfig`)."""


@dataclass(frozen=True)
class NoiseConfig:
    """White Gaussian sensor noise on the measured joint state (never on the plant's).

    Attributes:
        sigma_q: Standard deviation on q [rad] (≥ 0).
        sigma_qd: Standard deviation on q̇ [rad/s] (≥ 0).
        sigma_qdd: Standard deviation of white noise on the measured q̈ the regression uses
            [rad/s²] (≥ 0), added on top of the differencing noise if any.
        acceleration: ``"exact"``: MuJoCo's q̈ (plus ``sigma_qdd``); ``"differenced"``: q̈
            from differencing the measured q̇ over one period, i.e. plus ``(n_{k+1} − n_k)/dt``.
        seed: Seed of the noise; every variant of a comparison sees the same sequence.
    """

    sigma_q: float = 0.0
    sigma_qd: float = 0.0
    sigma_qdd: float = 0.0
    acceleration: str = "exact"
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("sigma_q", "sigma_qd", "sigma_qdd"):
            check_nonnegative(f"scenario.noise.{name}", getattr(self, name))
        check_choice("scenario.noise.acceleration", self.acceleration, ACCELERATIONS)
        check_int_range("scenario.noise.seed", self.seed, 0)


class SensorNoise:
    """Seeded white noise on the measured q, q̇, q̈, drawn in blocks of :data:`BLOCK_STEPS`.

    Each channel has its own generator (spawned from ``seed``), so its sequence is the
    same for any block size and any other channel's σ. Each buffer holds one sample more
    than the block (sample ``k + block``, the next block's first), which the differenced q̈
    of the block's last step needs.

    Args:
        config: Standard deviations, q̈ measurement and seed.
        n: Number of joints.
        dt: Control period [s] (the differencing interval).
        block: Block length in steps.
    """

    def __init__(self, config: NoiseConfig, n: int, dt: float, block: int = BLOCK_STEPS) -> None:
        check_int_range("block", block, 1)
        check_positive("dt", dt)
        seeds = np.random.SeedSequence(config.seed).spawn(3)
        self._rngs = [np.random.default_rng(s) for s in seeds]
        self._sigmas = (config.sigma_q, config.sigma_qd, config.sigma_qdd)
        self._bufs = [np.zeros((block + 1, n)) for _ in range(3)]
        self._differenced = config.acceleration == "differenced" and config.sigma_qd > 0
        self._dt = dt
        self._block = block
        self._start = 0
        self._end = 0

    def _fill(self, k: int) -> None:
        first = self._end == 0
        self._start, self._end = k, k + self._block
        for rng, sigma, buf in zip(self._rngs, self._sigmas, self._bufs, strict=True):
            if sigma > 0:
                if first:
                    rng.standard_normal(out=buf)
                else:  # the previous block's look-ahead sample is this block's first
                    buf[0] = buf[-1]
                    rng.standard_normal(out=buf[1:])
                buf[int(not first) :] *= sigma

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
        """Add the noise of step ``k`` to the measured ``q̈`` [rad/s²] in place.

        ``n_q̈,k + (n_{k+1} − n_k)/dt`` with ``"differenced"``, ``n_q̈,k`` otherwise.
        Call after :meth:`measure` of the same step.
        """
        i = k - self._start
        qdd += self._bufs[2][i]
        if self._differenced:
            qd_noise = self._bufs[1]
            qdd += (qd_noise[i + 1] - qd_noise[i]) / self._dt


def noise_summary(trace: Trace) -> dict[str, Any]:
    """Measured noise of a run: RMS of (measured − true) q per joint [rad]."""
    diff = trace["q_measured"] - trace["q"]
    return {"rms_measurement_error_q": [float(x) for x in np.sqrt(np.mean(diff**2, axis=0))]}
