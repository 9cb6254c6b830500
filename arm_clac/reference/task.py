"""A built reference: the path q_r(t), its phases and events, and the joints it moves.

:class:`Task` is what every reference kind builds. ``evaluate_many`` is the path's own
(bit for bit) unless some joints are held: a joint outside ``moving_joints`` holds
``q_r,j(0)`` with ``q̇_r,j = q̈_r,j = 0`` for the whole run (partial excitation by design).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from arm_clac.reference.base import Phase, Reference


@dataclass(frozen=True)
class Task:
    """A reference path with its phases (:class:`~arm_clac.reference.base.Phase`).

    Attributes:
        path: The joint path (an object with ``n`` and ``evaluate_many``).
        phases: The phases, in time order, covering the run.
        events: Named instants [s] to mark (phase changes, payload attach and release).
        carry: ``[start, stop)`` intervals [s] during which a payload is attached.
        moving: (n,) True for the joints that follow the path; None: all of them.
    """

    path: Reference
    phases: tuple[Phase, ...]
    events: Mapping[str, float] = field(default_factory=dict)
    carry: tuple[tuple[float, float], ...] = ()
    moving: np.ndarray | None = None

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.path.n

    def evaluate_many(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(T, n) q_r, q̇_r, q̈_r at each of ``times`` [s] (held joints at q_r(0), at rest)."""
        q, qd, qdd = self.path.evaluate_many(times)
        if self.moving is not None:
            still = ~self.moving
            q[:, still] = self.path.evaluate_many(np.zeros(1))[0][0, still]
            qd[:, still] = 0.0
            qdd[:, still] = 0.0
        return q, qd, qdd
