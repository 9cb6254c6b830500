"""Regression inputs: the exact-ZOH low-pass filter and Remark 1's increment form.

Two ways to build the regression ``y = Φᵀ θ`` of an LRE without measuring ẋ:

* :class:`LowPassFilter`: filter both sides with the same ``a/(s+a)`` (paper eq. LPFs,
  Case A). Its zero-order-hold discretisation is exact for an input held over the period,
  and it is linear, so ``y_f = Φ_fᵀ θ`` holds at every sample up to round-off.
* :func:`substitution_increment`: Remark 1's "integration by substitution" for integrator
  plants ``ẋ = f(x) + u + φ(x)ᵀ θ`` (Case B): the Z increment over one period is
  ``φ(x_k)[(x_{k+1} − x_k) − (f(x_k) + u_k) dt]``.
"""

from __future__ import annotations

import math

import numpy as np

from arm_clac.config import check_positive
from arm_clac.jit import kernel


@kernel
def lowpass(state: np.ndarray, signal: np.ndarray, decay: float) -> None:
    """One exact-ZOH period of ``a/(s+a)``: ``x_f ← e^{−a dt} (x_f − u) + u`` in place."""
    x, u = state.reshape(-1), signal.reshape(-1)  # both C-contiguous, of one shape
    for i in range(x.shape[0]):
        x[i] = (x[i] - u[i]) * decay + u[i]


class LowPassFilter:
    """First-order low-pass ``a/(s+a)`` with its exact zero-order-hold discretisation.

    ``x_f ← e^{−a dt} x_f + (1 − e^{−a dt}) u``: for an input held constant over the period
    this is the exact solution of ``ẋ_f = a (u − x_f)``. Works on arrays of any shape
    (e.g. a (p, n) regressor), updated in place in a preallocated array.

    Args:
        bandwidth: a [rad/s], the filter's corner frequency.
        dt: Sampling period [s].
        shape: Shape of the filtered signal.
        initial: Initial state x_f(0) (broadcast to ``shape``), default 0.

    Attributes:
        bandwidth: a [rad/s].
        dt: Sampling period [s].
        decay: ``e^{−a dt}``.
        value: The filter state x_f (same array object for the filter's lifetime).
    """

    def __init__(
        self,
        bandwidth: float,
        dt: float,
        shape: int | tuple[int, ...],
        initial: float | np.ndarray = 0.0,
    ) -> None:
        check_positive("filter bandwidth", bandwidth)
        check_positive("dt", dt)
        self.bandwidth = float(bandwidth)
        self.dt = float(dt)
        self.decay = math.exp(-self.bandwidth * self.dt)
        self.value = np.empty(shape)
        self.value[...] = initial

    def update(self, signal: np.ndarray) -> np.ndarray:
        """Advance one period with ``signal`` held; returns :attr:`value` (no allocation).

        Computed as ``x_f ← e^{−a dt} (x_f − u) + u``, the same map as above.
        """
        lowpass(self.value, np.ascontiguousarray(signal, dtype=float), self.decay)
        return self.value

    def reset(self, value: float | np.ndarray = 0.0) -> None:
        """Set the filter state to ``value`` (broadcast)."""
        self.value[...] = value


def substitution_increment(
    regressor: np.ndarray,
    state: np.ndarray,
    next_state: np.ndarray,
    known_rate: np.ndarray,
    dt: float,
) -> np.ndarray:
    """Z increment of one period by "integration by substitution" (paper Remark 1, eq. remark_2).

    For ``ẋ = f(x) + u + φ(x)ᵀ θ``, ``∫ φ(x)(ẋ − f − u) dτ`` over ``[t_k, t_k + dt]`` is
    approximated with ``φ`` held at ``x_k`` (left rectangle, matching the held sample of
    ``W``'s increment ``dt φ φᵀ``)::

        ΔZ = φ(x_k) [(x_{k+1} − x_k) − (f(x_k) + u_k) dt]   ≈ dt φ(x_k) φ(x_k)ᵀ θ.

    No ẋ is needed. Exact when φ is constant over the period.

    Args:
        regressor: (p, n) φ(x_k) (rows: parameters).
        state: (n,) x_k.
        next_state: (n,) x_{k+1}.
        known_rate: (n,) ``f(x_k) + u_k``, the known part of ẋ over the period.
        dt: Sampling period [s].

    Returns:
        (p,) the increment, to pass to
        :meth:`~arm_clac.memory.Memory.step_increment`.
    """
    return regressor @ ((next_state - state) - dt * known_rate)
