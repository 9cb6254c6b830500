"""The two timelines every sample of a recording is indexed by: ``step`` and ``time``.

``step`` is a sequence, the integer control step (exact); ``time`` is a duration,
``step · round(dt·1e9)`` nanoseconds computed in integers, so exact whenever ``dt`` is a
whole number of nanoseconds (a float ``duration=`` column would truncate and put some
stamps 1 ns early). The recording file (:mod:`~arm_clac.recorder.writer`), its arms
(:mod:`~arm_clac.recorder.arm`) and the live stream (:mod:`~arm_clac.recorder.live`) all
send their columns on these.
"""

from __future__ import annotations

import numpy as np
import rerun as rr

from arm_clac.errors import ConfigError


def period_ns(dt: float, run: str) -> int:
    """The control period ``dt`` [s] in whole nanoseconds, ``round(dt·1e9)``.

    Raises:
        ConfigError: ``dt`` is not a finite number > 0 (the message names ``run``).
    """
    if not (np.isfinite(dt) and dt > 0):
        raise ConfigError(f"run {run!r}: dt must be a finite number > 0, got {dt!r}")
    return round(dt * 1e9)


def time_indexes(step: np.ndarray, dt_ns: int) -> list[rr.TimeColumn]:
    """The ``step`` and ``time`` columns of the samples at control steps ``step`` (N,)."""
    step = np.asarray(step, dtype=np.int64)
    return [
        rr.TimeColumn("step", sequence=step),
        rr.TimeColumn("time", duration=(step * np.int64(dt_ns)).astype("timedelta64[ns]")),
    ]
