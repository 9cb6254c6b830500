"""Which samples of a run a recording keeps: every k-th step, and those that must stay exact.

At a signal rate f [Hz] a recording keeps every k-th control step, with the stride

    k = max(1, round(1 / (f · dt)))        (the recorded rate is 1 / (k · dt))

and always: the first and the last sample, and the samples within :data:`HALO` steps of
each marked instant t (an event, a phase boundary, the divergence), i.e. of the steps
``round(t / dt) ± HALO``. Samples are picked, never averaged, so every recorded value is
a true sample at its exact ``step`` and ``time``. The writer, the live stream and the
overview all call :func:`kept_samples`; metrics are computed from the full trace.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from arm_clac.errors import ConfigError

HALO = 1
"""Steps kept on each side of a marked instant's step (its neighbours at full rate)."""


def stride(rate: float | None, dt: float) -> int:
    """The stride k = max(1, round(1/(rate·dt))) of a signal rate [Hz]; None: full rate (1).

    Raises:
        ConfigError: ``rate`` is not a finite number > 0.
    """
    if rate is None:
        return 1
    if not (np.isfinite(rate) and rate > 0):
        raise ConfigError(f"signal_rate must be a finite number > 0 [Hz], got {rate!r}")
    return max(1, round(1.0 / (rate * dt)))


def mark_steps(instants: Iterable[float], dt: float) -> np.ndarray:
    """(M,) control steps ``round(t / dt)`` of marked instants t [s] (events, divergence)."""
    return np.asarray([round(float(t) / dt) for t in instants], dtype=np.int64)


def kept_samples(step: np.ndarray, k: int, marks: np.ndarray | None = None) -> np.ndarray:
    """Indices into ``step`` of the samples a recording keeps, ascending.

    Args:
        step: (N,) control steps of the samples, ascending.
        k: Stride (1 keeps every sample).
        marks: Steps of marked instants (:func:`mark_steps`): the samples within
            :data:`HALO` steps of each are kept.

    Returns:
        The indices i with ``step[i] % k == 0``, i = 0, i = N − 1, or ``step[i]`` within
        :data:`HALO` of a mark.
    """
    step = np.asarray(step, dtype=np.int64)
    if k <= 1:
        return np.arange(step.shape[0])
    keep = (step % k) == 0
    if marks is not None and len(marks):
        near = (np.asarray(marks, dtype=np.int64)[:, None] + np.arange(-HALO, HALO + 1)).ravel()
        keep |= np.isin(step, near)
    if keep.size:
        keep[0] = keep[-1] = True
    return np.flatnonzero(keep)
