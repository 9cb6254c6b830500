"""The size of a recording before it is written, and the stride that keeps it under a budget.

A run's recording holds, per kept sample, every signal entity's row: its float64 values
and its two timeline stamps (``step`` and ``time``, int64 each, plus Arrow offsets), and
per kept pose one LineStrips3D row of float32 points. The estimate is

    bytes ≈ BYTES_PER_FILE + Σ_runs [ BYTES_PER_ENTITY · entities
                     + n_kept · (BYTES_PER_SCALAR · scalars + BYTES_PER_ROW · entities)
                     + n_poses · (BYTES_PER_POSE_POINT · points + BYTES_PER_POSE) ]

with n_kept = ⌈N / k⌉ + 1 of N samples at stride k, n_poses likewise at the pose stride.
The constants were measured on recordings written by
:func:`~arm_clac.recorder.writer.write_recording` (random and smooth data give the same
bytes: Rerun does not compress float values that vary; constant series take less, so the
estimate errs high).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

BYTES_PER_SCALAR = 8.0
"""Bytes per recorded component per sample (a float64)."""

BYTES_PER_ROW = 19.0
"""Bytes per signal entity per sample besides its values: the two timeline stamps."""

BYTES_PER_POSE_POINT = 12.0
"""Bytes per point of a logged arm pose (three float32)."""

BYTES_PER_POSE = 28.0
"""Bytes per logged arm pose besides its points."""

BYTES_PER_ENTITY = 20e3
"""Bytes per signal entity of a run whatever its length: its chunks' headers, its views."""

BYTES_PER_FILE = 40e3
"""Bytes of a recording without samples: the stream's headers, the blueprint's frame."""

AUTO_BUDGET = 200e6
"""Bytes an ``"auto"`` signal rate keeps the estimated recording under (200 MB).

Every shipped experiment at its own duration fits at the control rate (the largest,
``case_a_noise.toml`` at 100 s, is estimated at 196 MB).
"""


@dataclass(frozen=True)
class RunShape:
    """What one run puts in a recording, for :func:`estimate_bytes`.

    Attributes:
        samples: Samples of the full-rate trace (steps + 1).
        scalars: Components per sample, summed over its signal entities.
        entities: Signal entities (each signal and overview line is one).
        pose_points: Points per arm pose (0: no pose).
        pose_stride: Steps between logged poses.
    """

    samples: int
    scalars: int
    entities: int
    pose_points: int = 0
    pose_stride: int = 1


def kept_count(samples: int, k: int) -> int:
    """Samples kept of ``samples`` at stride ``k`` (every k-th and the last, marks aside)."""
    return samples if k <= 1 else math.ceil(samples / k) + 1


def estimate_bytes(shapes: Sequence[RunShape], k: int = 1) -> float:
    """Estimated bytes of a recording of ``shapes`` at signal stride ``k`` (module docstring)."""
    total = BYTES_PER_FILE
    for s in shapes:
        rows = kept_count(s.samples, k)
        total += BYTES_PER_ENTITY * s.entities
        total += rows * (BYTES_PER_SCALAR * s.scalars + BYTES_PER_ROW * s.entities)
        if s.pose_points:
            poses = kept_count(s.samples, s.pose_stride)
            total += poses * (BYTES_PER_POSE_POINT * s.pose_points + BYTES_PER_POSE)
    return total


def auto_stride(shapes: Sequence[RunShape], budget: float = AUTO_BUDGET) -> int:
    """The smallest stride k ≥ 1 whose estimate is at most ``budget`` bytes.

    The estimate does not grow with k, so k is found by bisection. The pose does not
    shrink with k: when it alone exceeds the budget, k is the longest run's length (the
    signals keep their first and last samples, and those around marks).
    """
    lo, hi = 1, max([1, *(s.samples for s in shapes)])
    if estimate_bytes(shapes, lo) <= budget:
        return 1
    while lo < hi:  # estimate(lo) > budget; the answer is in (lo, hi]
        mid = (lo + hi) // 2
        if estimate_bytes(shapes, mid) <= budget:
            hi = mid
        else:
            lo = mid + 1
    return hi
