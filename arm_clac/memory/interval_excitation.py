"""``interval_excitation``: keep the most exciting window seen so far (Pan & Yu, Roy et al.).

Y. Pan, H. Yu, "Composite learning from adaptive dynamic surface control", IEEE TAC 61(9),
2016, and "Composite learning robot control with guaranteed parameter convergence",
Automatica 89, 2018 (interval excitation); S. B. Roy, S. Bhasin, I. N. Kar, "Combined MRAC
for unknown MIMO LTI systems with parameter convergence", IEEE TAC 63(1), 2018. The sliding
window of :mod:`arm_clac.memory.sliding_window` is maintained::

    W_w(t) = ∫_{t−τ_d}^{t} Φ_f Φ_fᵀ dτ,        Z_w(t) = ∫_{t−τ_d}^{t} Φ_f τ_f dτ,

and the memory exposes the window at the most exciting instant so far::

    (Z, W)(t) = (Z_w, W_w)(t_e),        t_e = argmax_{s ≤ t} λ_min(W_w(s)),

so ``λ_min(W)`` never decreases and ``Z = W θ`` holds for exact data (one window on both).
Discretely, at the end of each step the kept pair becomes the current window when the
window is more exciting than the kept one.

**Partial excitation.** While no window excites every direction, ``λ_min(W_w)`` is 0 up
to round-off and the argmax would follow the noise. The measure is therefore taken in
order (rank, smallest excited eigenvalue): the rank counts eigenvalues ``≥ ε`` (the
common rank threshold) and the smallest excited eigenvalue is ``λ_{p−r+1}``. A window
replaces the kept pair when its rank is larger, or equal (> 0) with a larger smallest
excited eigenvalue. With full rank this is exactly Pan & Yu's ``λ_min`` criterion.

**Eigendecompositions.** The law reads W, Z, λ, V of the common state: they are the kept
pair's. Its λ and V are copied from the eigendecomposition of the window made when it was
kept, so the kept pair never needs one of its own. The window needs its λ_min each step:
while the kept pair has rank < p that is one ``eigh`` of W_w per period (the same count as
every memory). Once it has full rank only ``λ_min(W_w) > λ_min(W)`` can make a switch, and
that is tested by a Cholesky factorisation of ``W_w − λ_min(W) I`` (``p³/6``
multiply-adds, about 1/50 of an ``eigh``); the ``eigh`` runs only when it succeeds (and a
switch happens only if the ``eigh`` confirms ``λ_min > λ_min(W)``, so the kept ``λ_min`` is
non-decreasing in floating point too). A Cholesky failure on a window whose λ_min exceeds
the kept one by round-off (~p u λ_max) can miss that switch.

Extra state: best measure, step of the last switch, number of switches, switched this
step; W_w (p²), Z_w (p); the ring buffer of the window's samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from arm_clac.config import check_positive
from arm_clac.jit import kernel
from arm_clac.memory.base import Memory, register_memory
from arm_clac.memory.lre import add_information, decompose, extra, lre_views, update_rank
from arm_clac.memory.sliding_window import (
    reset_ring,
    ring_size,
    slide,
    window_periods,
)
from arm_clac.trace import SignalSpec

META = 4
"""Own entries before the window: best measure, last switch step, switches, switched."""


@dataclass(frozen=True)
class IntervalExcitationConfig:
    """Settings of the ``interval_excitation`` memory (``[estimator.interval_excitation]``).

    Attributes:
        window: τ_d [s] of the sliding window whose most exciting instant is kept; a
            whole number of periods dt. Default 3 s, as ``sliding_window`` (and for the
            same reasons).
    """

    window: float = 3.0

    def __post_init__(self) -> None:
        check_positive("estimator.interval_excitation.window", self.window)


@kernel
def exceeds(w: np.ndarray, floor: float) -> bool:
    """``λ_min(W) > floor``, tested by a Cholesky factorisation of ``W − floor I``."""
    p = w.shape[0]
    low = np.zeros((p, p))
    for j in range(p):
        d = w[j, j] - floor
        for k in range(j):
            d -= low[j, k] * low[j, k]
        if not d > 0.0:
            return False
        low[j, j] = math.sqrt(d)
        for i in range(j + 1, p):
            s = w[i, j]
            for k in range(j):
                s -= low[i, k] * low[j, k]
            low[i, j] = s / low[j, j]
    return True


@kernel
def step(state: np.ndarray, params: np.ndarray, phi: np.ndarray, dz: np.ndarray) -> None:
    """Slide the window; keep it as (Z, W) when it is more exciting than the kept pair."""
    w, z, lam, v, mask, counters = lre_views(state, params)
    p, dt, threshold = int(params[0]), params[1], params[2]
    own = extra(state, params)
    meta = own[:META]
    w_win = own[META : META + p * p].reshape((p, p))
    z_win = own[META + p * p : META + p * p + p]
    slide(w_win, z_win, own[META + p * p + p :], phi, dz, dt)
    add_information(w_win, z_win, phi, dz, dt, 1.0)
    counters[1] += 1.0
    meta[3] = 0.0
    kept_rank = int(counters[0])
    if kept_rank == p and not exceeds(w_win, meta[0]):
        return
    lam_win = np.empty(p)
    v_win = np.empty((p, p))
    decompose(w_win, lam_win, v_win)
    rank = 0
    while rank < p and lam_win[p - 1 - rank] >= threshold:
        rank += 1
    if rank == 0 or rank < kept_rank:
        return
    measure = lam_win[p - rank]
    if rank == kept_rank and not measure > meta[0]:
        return
    for i in range(p):
        z[i] = z_win[i]
        lam[i] = lam_win[i]
        for j in range(p):
            w[i, j] = w_win[i, j]
            v[i, j] = v_win[i, j]
    update_rank(lam, mask, counters, threshold)
    meta[0] = measure
    meta[1] = counters[1]
    meta[2] += 1.0
    meta[3] = 1.0


@register_memory
class IntervalExcitation(Memory):
    """LRE holding the sliding window of largest excitation so far (interval excitation).

    Attributes:
        periods: N = τ_d/dt, the samples in a full window.
    """

    name = "interval_excitation"
    Config = IntervalExcitationConfig
    step_kernel = step

    @classmethod
    def check(cls, config: IntervalExcitationConfig, dt: float, rank_threshold: float) -> None:
        """Refuse a window τ_d that is not a whole number of periods dt."""
        window_periods(config.window, dt, f"estimator.{cls.name}.window")

    @property
    def periods(self) -> int:
        """N = τ_d/dt."""
        return window_periods(self.config.window, self.dt, f"estimator.{self.name}.window")

    def extra_size(self, p: int, m: int) -> int:
        """Switch record (4), W_w (p²), Z_w (p) and the window's ring buffer."""
        return META + p * p + p + ring_size(p, m, self.periods)

    def reset_extra(self, own: np.ndarray) -> None:
        """No switch yet, an empty window and ring buffer."""
        own[:] = 0.0
        reset_ring(own[META + self.n_params * (self.n_params + 1) :], self.n_outputs)

    def _own(self) -> np.ndarray:
        return extra(self.state, self.params)

    @property
    def best_excitation(self) -> float:
        """The kept pair's smallest excited eigenvalue (λ_min(W) at full rank; 0: none)."""
        return float(self._own()[0])

    @property
    def last_switch_step(self) -> int:
        """The step (1, 2, …) at whose end the kept pair was last replaced (0: never)."""
        return int(self._own()[1])

    @property
    def last_switch_time(self) -> float | None:
        """End time [s] of the step of the last switch, ``t_e`` (None: never switched)."""
        step_index = self.last_switch_step
        return step_index * self.dt if step_index else None

    def signals(self) -> list[tuple[SignalSpec, np.ndarray]]:
        """The kept excitation and the number of switches, recorded at every sample."""
        own = self._own()
        return [
            (SignalSpec("best_excitation", ("λ_min kept",), "", "kept window's λ_min"), own[:1]),
            (SignalSpec("switches", ("switches",), "", "times the kept window changed"), own[2:3]),
        ]

    def events(self) -> dict[str, float]:
        """The kept window ``[t_e − τ_d, t_e]`` (its start clipped at 0)."""
        t_e = self.last_switch_time
        if t_e is None:
            return {}
        start = max(t_e - self.config.window, 0.0)
        return {"kept window starts": round(start, 12), "kept window ends": round(t_e, 12)}

    @property
    def switches(self) -> int:
        """Number of times the kept pair was replaced."""
        return int(self._own()[2])

    @property
    def switched(self) -> bool:
        """True when the last step replaced the kept pair."""
        return bool(self._own()[3])

    @property
    def window_W(self) -> np.ndarray:
        """(p, p) read-only view of the current window W_w."""
        p = self.n_params
        view = self._own()[META : META + p * p].reshape((p, p)).view()
        view.flags.writeable = False
        return view

    @property
    def window_Z(self) -> np.ndarray:
        """(p,) read-only view of the current window Z_w."""
        p = self.n_params
        view = self._own()[META + p * p : META + p * p + p].view()
        view.flags.writeable = False
        return view
