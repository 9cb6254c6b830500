"""Recorded signals of one run: preallocated during the loop, sliced to the reached length.

A :class:`TraceBuffer` is allocated once before a run (no per-step allocation); the loop
writes row ``k`` of each signal with ``buffer[name][k] = ...``; :meth:`TraceBuffer.finish`
returns an immutable :class:`Trace` holding only the samples actually reached (a run that
diverged keeps everything up to the divergence).

Every consumer (metrics, Rerun recorder, figures) reads a :class:`Trace`; none of them sees
the simulator.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class SignalSpec:
    """Shape and meaning of one recorded signal.

    Attributes:
        name: Signal name, also its entity path below the run (e.g. ``"q"``, ``"eigenvalues"``).
        labels: One label per component (e.g. ``("q1", "q2")``); its length is the width.
        unit: Unit for plot axes (e.g. ``"rad"``, ``"N·m"``, ``""``).
        description: One line for the viewer and the docs.
    """

    name: str
    labels: tuple[str, ...]
    unit: str = ""
    description: str = ""

    @property
    def width(self) -> int:
        """Number of components per sample."""
        return len(self.labels)


@dataclass(frozen=True)
class Trace:
    """The recorded history of one run.

    Attributes:
        dt: Sampling period [s] of the recording (the control period).
        step: (N,) integer control-step indices of the samples (time = step · dt).
        signals: Name → (N, width) float64 array.
        specs: Name → :class:`SignalSpec`, in recording order.
        events: Named instants [s] worth marking in plots (e.g. a payload switch).
    """

    dt: float
    step: np.ndarray
    signals: Mapping[str, np.ndarray]
    specs: Mapping[str, SignalSpec]
    events: Mapping[str, float] = field(default_factory=dict)

    @property
    def time(self) -> np.ndarray:
        """(N,) sample times [s]."""
        return self.step * self.dt

    def __len__(self) -> int:
        return int(self.step.shape[0])

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signals[name]


class TraceBuffer:
    """Preallocated storage for ``capacity`` samples of the given signals.

    Args:
        dt: Sampling period [s].
        capacity: Maximum number of samples (steps + 1 for the initial sample).
        specs: The signals to record.
    """

    def __init__(self, dt: float, capacity: int, specs: Sequence[SignalSpec]) -> None:
        self.dt = float(dt)
        self.specs = {s.name: s for s in specs}
        self.step = np.arange(capacity, dtype=np.int64)
        # One (capacity, Σ widths) block, one column range per signal: the compiled loop
        # writes a sample's row in one call (arm_clac.period.record_sample).
        self.block = np.full((capacity, sum(s.width for s in specs)), np.nan)
        self.columns: dict[str, int] = {}
        self.arrays: dict[str, np.ndarray] = {}
        column = 0
        for s in specs:
            self.columns[s.name] = column
            self.arrays[s.name] = self.block[:, column : column + s.width]
            column += s.width

    def __getitem__(self, name: str) -> np.ndarray:
        return self.arrays[name]

    def finish(self, n_samples: int, events: Mapping[str, float] | None = None) -> Trace:
        """Freeze the first ``n_samples`` rows into a :class:`Trace`."""
        signals = {k: v[:n_samples].copy() for k, v in self.arrays.items()}
        for v in signals.values():
            v.flags.writeable = False
        return Trace(
            dt=self.dt,
            step=self.step[:n_samples].copy(),
            signals=signals,
            specs=dict(self.specs),
            events=dict(events or {}),
        )
