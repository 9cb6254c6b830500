"""The disturbance scenario: an additive joint torque the controller does not know.

:class:`DisturbanceConfig`: ``d(t) = Σ_s A_s sin(2π f_s t + φ_s) + x(t)``, with ``x`` a
band-limited (first-order Gauss–Markov) noise; applied as MuJoCo's ``qfrc_applied``, so
``ctrl`` stays the controller's τ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from arm_clac.config import check_finite, check_int_range, check_nonnegative, check_positive
from arm_clac.errors import ConfigError
from arm_clac.scenarios.noise import BLOCK_STEPS
from arm_clac.trace import Trace


@dataclass(frozen=True)
class SinusoidConfig:
    """One sinusoidal disturbance torque ``A_i sin(2π f t + φ_i)`` per joint i.

    Attributes:
        amplitude: A_i per joint [N·m] (≥ 0).
        frequency: f [Hz] (> 0).
        phase: φ_i per joint [rad]; empty: all zero.
    """

    amplitude: tuple[float, ...]
    frequency: float
    phase: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        for i, a in enumerate(self.amplitude):
            check_nonnegative(f"scenario.disturbance.sinusoids.amplitude[{i}]", a)
        check_positive("scenario.disturbance.sinusoids.frequency", self.frequency)
        for i, p in enumerate(self.phase):
            check_finite(f"scenario.disturbance.sinusoids.phase[{i}]", p)
        if self.phase and len(self.phase) != len(self.amplitude):
            raise ConfigError(
                "scenario.disturbance.sinusoids.phase must have as many entries as amplitude "
                f"({len(self.amplitude)}), got {len(self.phase)}"
            )


@dataclass(frozen=True)
class DisturbanceConfig:
    """Additive joint torque ``d(t)`` unknown to the controller.

    ``d_k = Σ_s A_s sin(2π f_s t_k + φ_s) + x_k`` with the band-limited noise
    ``x_{k+1} = a x_k + σ √(1 − a²) w_k``, ``a = exp(−2π f_c dt)``, ``w_k ~ N(0, I)``,
    ``x_0 ~ N(0, σ² I)``: the exact sampling of a first-order low-pass (corner ``f_c``)
    driven by white noise, stationary with standard deviation σ on every joint.

    Attributes:
        sinusoids: The sinusoidal components (array of tables in TOML).
        noise_sigma: σ of the band-limited noise [N·m] (≥ 0; 0: none).
        noise_bandwidth: Its corner frequency f_c [Hz] (> 0).
        seed: Seed of the band-limited noise (same sequence for every variant).
    """

    sinusoids: tuple[SinusoidConfig, ...] = ()
    noise_sigma: float = 0.0
    noise_bandwidth: float = 2.0
    seed: int = 0

    def __post_init__(self) -> None:
        check_nonnegative("scenario.disturbance.noise_sigma", self.noise_sigma)
        check_positive("scenario.disturbance.noise_bandwidth", self.noise_bandwidth)
        check_int_range("scenario.disturbance.seed", self.seed, 0)


class TorqueDisturbance:
    """The disturbance torque ``d_k`` of :class:`DisturbanceConfig`, in blocks.

    Args:
        config: Sinusoids and band-limited noise.
        n: Number of joints (every sinusoid's amplitude must have n entries).
        dt: Control period [s].
        block: Block length in steps.

    Raises:
        ConfigError: a sinusoid's amplitude or phase does not have ``n`` entries.
    """

    def __init__(self, config: DisturbanceConfig, n: int, dt: float, block: int = BLOCK_STEPS):
        check_disturbance(config, n)
        self.dt = float(dt)
        s = len(config.sinusoids)
        self._amp = np.array([c.amplitude for c in config.sinusoids], dtype=float).reshape(s, n)
        self._omega = np.array([2.0 * math.pi * c.frequency for c in config.sinusoids])
        self._phase = np.array(
            [c.phase if c.phase else (0.0,) * n for c in config.sinusoids], dtype=float
        ).reshape(s, n)
        self._sigma = config.noise_sigma
        self._a = math.exp(-2.0 * math.pi * config.noise_bandwidth * dt)
        self._b = config.noise_sigma * math.sqrt(1.0 - self._a**2)
        self._rng = np.random.default_rng(config.seed)
        self._x = self._rng.standard_normal(n) * self._sigma if self._sigma > 0 else np.zeros(n)
        self._buf = np.zeros((block, n))
        self._block = block
        self._start = 0
        self._end = 0

    def _fill(self, k: int) -> None:
        self._start, self._end = k, k + self._block
        t = (k + np.arange(self._block)) * self.dt
        buf = self._buf
        buf[:] = 0.0
        for amp, omega, phase in zip(self._amp, self._omega, self._phase, strict=True):
            buf += amp * np.sin(omega * t[:, None] + phase)
        if self._sigma > 0:
            # x_k for the block: x_k = a x_{k−1} + b w_{k−1}, starting from the carried x.
            w = self._rng.standard_normal(buf.shape)
            drive = np.vstack([self._x[None, :], self._b * w[:-1]])
            import scipy.signal  # here: scipy.signal costs ~0.7 s to import

            x = scipy.signal.lfilter([1.0], [1.0, -self._a], drive, axis=0)
            buf += x
            self._x = self._a * x[-1] + self._b * w[-1]

    def at(self, k: int) -> np.ndarray:
        """(n,) d_k [N·m] of step ``k`` (a view; steps in increasing order)."""
        if k >= self._end:
            self._fill(k)
        return self._buf[k - self._start]


def check_disturbance(config: DisturbanceConfig, n: int) -> None:
    """Refuse sinusoids whose amplitude (or phase) does not have one entry per joint."""
    for i, s in enumerate(config.sinusoids):
        if len(s.amplitude) != n:
            raise ConfigError(
                f"scenario.disturbance.sinusoids[{i}].amplitude must have {n} entries "
                f"(one per joint), got {len(s.amplitude)}"
            )


def disturbance_summary(trace: Trace) -> dict[str, Any]:
    """RMS and peak of the applied disturbance per joint [N·m]."""
    d = trace["disturbance"]
    return {
        "rms_disturbance": [float(x) for x in np.sqrt(np.mean(d**2, axis=0))],
        "max_abs_disturbance": [float(x) for x in np.max(np.abs(d), axis=0)],
    }
