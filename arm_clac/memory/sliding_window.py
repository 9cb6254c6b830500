"""``sliding_window``: the rectangular window of Pan & Yu's composite learning.

Y. Pan, H. Yu, "Composite learning from adaptive dynamic surface control", IEEE TAC 61(9),
2016, and "Composite learning robot control with guaranteed parameter convergence",
Automatica 89, 2018: the excitation collected over the last τ_d seconds only::

    W(t) = ∫_{t−τ_d}^{t} Φ_f Φ_fᵀ dτ,        Z(t) = ∫_{t−τ_d}^{t} Φ_f τ_f dτ,

with ``Z = W θ`` for exact data (the same window on both). Nothing older than τ_d is kept
and nothing inside the window is attenuated, so a direction is forgotten exactly τ_d after
it was last excited, whatever its strength.

Discretisation: the sum of the last ``N = τ_d/dt`` per-period increments ``dt Φ_k Φ_kᵀ`` and
``dz_k`` (forward Euler, as :func:`arm_clac.memory.base.accumulate`)::

    W_k = Σ_{j=k−N+1}^{k} dt Φ_j Φ_jᵀ,        Z_k = Σ_{j=k−N+1}^{k} dz_j.

**Running sums.** Each step subtracts the increment leaving the window and adds the new
one (``O(p² m)``, independent of N). The samples are kept in a ring buffer in the extra
state: ``Φ_j`` (p·m) and ``dz_j`` (p) per period, not the p×p increment, because
``p m + p < p(p+1)/2 + p`` whenever ``m < (p+1)/2`` (a regressor has far more parameters
than joints: Case A p=7, m=2 stores 21 floats per period instead of 35 (upper triangle) or
56). The leaving increment is recomputed from the stored Φ with the same loop, so the
subtracted float is bit for bit the one added.

**Drift.** Add/subtract round-off accumulates (a random walk, worst case N ulp of the
largest window). Every N steps — when the ring index wraps to 0 — W and Z are re-summed
from the buffer instead of updated (``O(N p² m)`` once per N steps: the same amortised cost
as one more increment per step), so W never carries more than N add/subtract pairs of
round-off and equals the brute-force sum to ~1e-13 relative for N ≤ 10⁴. Every update is
applied to ``W[i, j]`` and ``W[j, i]`` with the same float (``Φ_ir Φ_jr = Φ_jr Φ_ir``), so W
stays exactly symmetric (and ``accumulate`` symmetrises again).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arm_clac.config import check_positive
from arm_clac.errors import ConfigError
from arm_clac.jit import kernel
from arm_clac.memory.base import Memory, register_memory
from arm_clac.memory.lre import accumulate, add_information, base_size, extra, lre_views

RING_META = 3
"""Entries of a ring buffer before its samples: next slot, slots filled, m (columns of Φ)."""

WINDOW_RTOL = 1e-9
"""Relative tolerance of ``τ_d/dt`` to a whole number of periods."""


@dataclass(frozen=True)
class SlidingWindowConfig:
    """Settings of the ``sliding_window`` memory (``[estimator.sliding_window]``).

    Attributes:
        window: τ_d [s], the length of the window; a whole number of periods dt. Not set
            by the papers; default 3 s, about the period π s of Case A's reference after
            its switch (and half the 2π s before it), so a full window spans about one
            period of the fast reference. In Case A (semi-implicit update) 3 s gives
            λ_min(W) ≈ 1.3 at 20 s against 0.2 for 2 s, and longer windows little more
            (1.7 at 4 s) for a λ_max(W) growing with τ_d (≈ 80 τ_d). The explicit update is
            stable only while ``dt γ k_θ λ_max(W) < 2`` (``λ_max(W) < 40`` with Case A's
            gains), which needs τ_d ≲ 0.3 s there: a window that short hardly excites
            (λ_min ≈ 1e-6), so the default is for the semi-implicit update.
    """

    window: float = 3.0

    def __post_init__(self) -> None:
        check_positive("estimator.sliding_window.window", self.window)


def window_periods(window: float, dt: float, key: str) -> int:
    """``N = τ_d/dt``, refusing a window that is not a whole number (≥ 1) of periods.

    Raises:
        ConfigError: ``τ_d/dt`` differs from a whole number ≥ 1 by more than 1e-9 relative.
    """
    ratio = window / dt
    n = round(ratio)
    if n < 1 or abs(ratio - n) > WINDOW_RTOL * ratio:
        raise ConfigError(
            f"{key} must be a whole number (≥ 1) of periods dt = {dt!r} s, got {window!r} s "
            f"({ratio!r} periods)"
        )
    return int(n)


def ring_size(p: int, m: int, n: int) -> int:
    """Length of a ring buffer of ``n`` samples ``(Φ (p, m), dz (p))``."""
    return RING_META + n * (p * m + p)


def reset_ring(ring: np.ndarray, m: int) -> None:
    """An empty ring buffer (next slot 0, none filled) for regressors of ``m`` columns."""
    ring[:] = 0.0
    ring[2] = m


@kernel
def add_slot(
    w: np.ndarray, z: np.ndarray, ring: np.ndarray, slot: int, step: float, m: int, n: int
) -> None:
    """``W += step Φ_s Φ_sᵀ``, ``Z += sign(step) dz_s`` for the sample in ``slot`` of ``ring``.

    ``step = ±dt``: the float subtracted is then bit for bit the one ``accumulate`` added
    for the same sample (:func:`~arm_clac.memory.base.add_information`).
    """
    p = z.shape[0]
    offset = RING_META + slot * p * m
    offset_z = RING_META + n * p * m + slot * p
    phi = ring[offset : offset + p * m].reshape((p, m))
    add_information(w, z, phi, ring[offset_z : offset_z + p], step, 1.0 if step > 0 else -1.0)


@kernel
def slide(
    w: np.ndarray, z: np.ndarray, ring: np.ndarray, phi: np.ndarray, dz: np.ndarray, dt: float
) -> None:
    """Remove the sample leaving the window from (W, Z) and store the new one in the ring.

    The caller then adds the new sample (``accumulate`` or ``add_information``). When the
    buffer is full and its index wraps to 0 (every N steps), (W, Z) are instead re-summed
    from the N − 1 samples that stay, oldest first (drift control).

    Layout of ``ring`` (:func:`ring_size`, :func:`reset_ring`): next slot, slots filled,
    m, then N samples Φ (p·m, row-major), then N samples dz (p). A regressor with fewer
    than m columns is stored zero-padded; one with more is refused (ValueError).
    """
    p, columns = phi.shape
    m = int(ring[2])
    n = (ring.shape[0] - RING_META) // (p * m + p)
    if columns > m:
        raise ValueError("the regressor has more columns than the memory's n_outputs")
    head, filled = int(ring[0]), int(ring[1])
    if filled == n:
        if head == 0:
            for i in range(p):
                z[i] = 0.0
                for j in range(p):
                    w[i, j] = 0.0
            for slot in range(1, n):
                add_slot(w, z, ring, slot, dt, m, n)
        else:
            add_slot(w, z, ring, head, -dt, m, n)
    offset = RING_META + head * p * m
    offset_z = RING_META + n * p * m + head * p
    for i in range(p):
        for r in range(m):  # fewer columns: zero-padded (the same Φ Φᵀ, bit for bit)
            ring[offset + i * m + r] = phi[i, r] if r < columns else 0.0
        ring[offset_z + i] = dz[i]
    ring[0] = (head + 1) % n
    ring[1] = min(filled + 1, n)


@kernel
def step(state: np.ndarray, params: np.ndarray, phi: np.ndarray, dz: np.ndarray) -> None:
    """Drop the sample leaving the window, then accumulate the new one (eigh, rank)."""
    w, z = lre_views(state, params)[:2]
    slide(w, z, extra(state, params), phi, dz, params[1])
    accumulate(state, params, phi, dz)


@register_memory
class SlidingWindow(Memory):
    """LRE over a sliding rectangular window of τ_d seconds (Pan & Yu).

    Attributes:
        periods: N = τ_d/dt, the samples in a full window.
        filled: The samples currently in the window (``min(steps, N)``).
    """

    name = "sliding_window"
    Config = SlidingWindowConfig
    step_kernel = step

    @classmethod
    def check(cls, config: SlidingWindowConfig, dt: float, rank_threshold: float) -> None:
        """Refuse a window τ_d that is not a whole number of periods dt."""
        window_periods(config.window, dt, f"estimator.{cls.name}.window")

    @property
    def periods(self) -> int:
        """N = τ_d/dt."""
        return window_periods(self.config.window, self.dt, f"estimator.{self.name}.window")

    def extra_size(self, p: int, m: int) -> int:
        """The ring buffer: its next slot, fill count, N samples Φ (p·m) and dz (p)."""
        return ring_size(p, m, self.periods)

    def reset_extra(self, own: np.ndarray) -> None:
        """An empty ring buffer."""
        reset_ring(own, self.n_outputs)

    @property
    def filled(self) -> int:
        """The samples currently in the window."""
        return int(extra(self.state, self.params)[1])


def state_bytes(p: int, m: int, n: int, extra_entries: int = 0) -> int:
    """Bytes of a sliding-window state for p parameters, m outputs, N periods (float64)."""
    return 8 * (int(base_size(p)) + ring_size(p, m, n) + extra_entries)


__all__ = [
    "SlidingWindow",
    "SlidingWindowConfig",
    "reset_ring",
    "ring_size",
    "slide",
    "state_bytes",
    "window_periods",
]
