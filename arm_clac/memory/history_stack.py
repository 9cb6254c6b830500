"""``history_stack``: concurrent learning's singular-value-maximising history stack.

The memory keeps N recorded samples ``(Φ_j, Φ_j y_j)`` (``Φ_j``: (p, m), ``y_j = τ_f``) and
builds the LRE from them alone (Chowdhary & Johnson 2010, the concurrent-learning sum)::

    W = c Σ_j Φ_j Φ_jᵀ,     Z = c Σ_j Φ_j y_j,     c = T_w / N   [s],

so ``Z = W θ`` holds exactly for exact samples, and W is full rank as soon as the stack spans
R^p, however long ago it was excited (no forgetting: a sample stays until a better one
replaces it).

**Scale c.** The integral memories hold ``W ≈ ∫ Φ Φᵀ`` over their memory time (uniform:
``W → mean(Φ Φᵀ)/β`` for a stationary regressor). With ``c = T_w/N`` the stack's W is
``T_w ·`` (the mean of the stored Φ_j Φ_jᵀ): a uniform memory with ``β = 1/T_w`` fed with the
stored samples. Default ``T_w = 0.2 s = 1/β`` of Case A's uniform memory (β = 5), so the
same law gains (explicit Euler stable while ``dt γ k_θ λ_max(W) < 2``) see a W of the same
magnitude (units of W: [Φ]²·s, like the other memories).

**Recording** (Chowdhary & Johnson, ACC 2011, the singular value maximising algorithm).
A candidate is the current sample ``(Φ_f, dz/dt)``, taken at the first step and then every
``record_interval`` (``every = max(1, round(record_interval/dt))`` periods). It is
*sufficiently different* when ``‖Φ − Φ_last‖_F² ≥ ε_diff ‖Φ‖_F²`` (Φ_last: the last
recorded sample; a zero Φ is never recorded). While ``count < N`` it is appended. Once the
stack is full it replaces the slot ``j*`` whose replacement maximises the score of::

    W_j = W − c Φ_j Φ_jᵀ + c Φ Φᵀ,     score(W) = (rank W, λ_min(W))   (lexicographic),

and only if ``score(W_j*) > score(W)``. At full rank this is exactly Chowdhary's rule
(largest λ_min, kept only if it exceeds the current λ_min), so λ_min(W) never decreases
once the stack is full. Ranking by rank first (eigenvalues ``≥ ε``) is an addition: while W
is singular every λ_min is round-off, and a swap that excites a new direction wins.

**Cost.** A sample that is not recorded costs a Frobenius norm (no eigh: W, λ, V are
unchanged). An accepted candidate on a full stack costs N ``eigh`` of p×p (the trials), an
O(N p² m) rebuild of W and Z from the stack (no drift from incremental updates) and the
``eigh`` of the new W. A rejected candidate leaves Φ_last as it was, so a trajectory away
from Φ_last stays "different": the trials are bounded by the schedule, at most N eigh per
``record_interval`` (Case A: p = 7, N = 21, 0.02 s: 1050 eigh of 7×7 per simulated second).

This memory does not accumulate every sample, so it never calls
:func:`~arm_clac.memory.base.accumulate`; it counts every step, and after every change of
W it symmetrises, decomposes and updates the rank itself (:func:`rebuild`).

Sources: G. Chowdhary, E. Johnson, "Concurrent learning for convergence in adaptive control
without persistency of excitation", IEEE CDC 2010; G. Chowdhary, E. Johnson, "A singular
value maximizing data recording algorithm for concurrent learning", ACC 2011.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from arm_clac.config import check_int_range, check_nonnegative, check_positive
from arm_clac.errors import ConfigError
from arm_clac.jit import inlined, kernel
from arm_clac.memory.base import Memory, register_memory
from arm_clac.memory.lre import BASE_PARAMS, decompose, extra, lre_views, symmetrise, update_rank
from arm_clac.trace import SignalSpec

PER_PARAMETER = 3
"""Default stack size per parameter: ``size = 0`` means ``N = 3 p``."""


@dataclass(frozen=True)
class HistoryStackConfig:
    """Settings of the ``history_stack`` memory (``[estimator.history_stack]``).

    Attributes:
        size: N, the samples kept; 0 (default): ``3 p``, chosen when the memory is built.
            Must be ≥ p (fewer samples cannot span R^p).
        difference: ε_diff, a candidate is recorded only if
            ``‖Φ − Φ_last‖_F² / ‖Φ‖_F² ≥ ε_diff`` (Chowdhary & Johnson's criterion). ≥ 0.
        record_interval: [s] time between candidates (0: every period); bounds the cost.
        window: T_w [s], the scale ``c = T_w / N`` of W and Z (W = T_w · mean Φ_j Φ_jᵀ).
    """

    size: int = 0
    difference: float = 0.1
    record_interval: float = 0.02
    window: float = 0.2

    def __post_init__(self) -> None:
        check_int_range("estimator.history_stack.size", self.size, 0)
        check_nonnegative("estimator.history_stack.difference", self.difference)
        check_nonnegative("estimator.history_stack.record_interval", self.record_interval)
        check_positive("estimator.history_stack.window", self.window)


@inlined
def stack_views(state: np.ndarray, params: np.ndarray) -> tuple[np.ndarray, ...]:
    """Views ``(Φ_j (N, p, m), Φ_j y_j (N, p), meta)`` of the memory's own state.

    ``meta = [count, index of the last recorded sample (−1: none), replacements]``.
    """
    p, n, m = int(params[0]), int(params[BASE_PARAMS]), int(params[BASE_PARAMS + 1])
    own = extra(state, params)
    phis = own[: n * p * m].reshape((n, p, m))
    outputs = own[n * p * m : n * p * m + n * p].reshape((n, p))
    meta = own[n * p * m + n * p : n * p * m + n * p + 3]
    return phis, outputs, meta


@kernel
def rebuild(state: np.ndarray, params: np.ndarray) -> None:
    """``W = c Σ_j Φ_j Φ_jᵀ``, ``Z = c Σ_j Φ_j y_j`` over the stack, then eigh and rank."""
    w, z, lam, v, mask, counters = lre_views(state, params)
    phis, outputs, meta = stack_views(state, params)
    scale = params[BASE_PARAMS + 2]
    p, m = phis.shape[1], phis.shape[2]
    for i in range(p):
        z[i] = 0.0
        for j in range(p):
            w[i, j] = 0.0
    for s in range(int(meta[0])):
        for i in range(p):
            z[i] += scale * outputs[s, i]
            for j in range(i, p):
                total = 0.0
                for r in range(m):
                    total += phis[s, i, r] * phis[s, j, r]
                w[i, j] += scale * total
    for i in range(p):
        for j in range(i):
            w[i, j] = w[j, i]
    symmetrise(w)
    decompose(w, lam, v)
    update_rank(lam, mask, counters, params[2])


@kernel
def score(w: np.ndarray, threshold: float) -> tuple[int, float]:
    """``(rank, λ_min)`` of a symmetric W (eigenvalues ``≥ ε`` count), one ``eigh``."""
    lam = np.linalg.eigh(w)[0]
    rank = 0
    for k in range(lam.shape[0]):
        if lam[k] >= threshold:
            rank += 1
    return rank, lam[0]


@kernel
def best_slot(state: np.ndarray, params: np.ndarray, phi: np.ndarray) -> int:
    """The slot whose replacement by Φ most increases ``(rank, λ_min)`` of W, else −1."""
    w, _, lam, _, _, counters = lre_views(state, params)
    phis = stack_views(state, params)[0]
    scale, threshold = params[BASE_PARAMS + 2], params[2]
    n, p, m = phis.shape
    best, best_rank, best_min = -1, int(counters[0]), lam[0]
    trial = np.empty((p, p))
    for s in range(n):
        for i in range(p):
            for j in range(i, p):
                change = 0.0
                for r in range(m):
                    change += phi[i, r] * phi[j, r] - phis[s, i, r] * phis[s, j, r]
                trial[i, j] = w[i, j] + scale * change
                trial[j, i] = trial[i, j]
        rank, low = score(trial, threshold)
        if rank > best_rank or (rank == best_rank and low > best_min):
            best, best_rank, best_min = s, rank, low
    return best


@kernel
def step(state: np.ndarray, params: np.ndarray, phi: np.ndarray, dz: np.ndarray) -> None:
    """Count the step; on a candidate step record Φ, ``dz/dt`` if it is different enough.

    Φ may have fewer than m columns (zero-padded, the same W and criterion); more is refused.
    """
    counters = lre_views(state, params)[5]
    phis, outputs, meta = stack_views(state, params)
    dt, difference, every = params[1], params[BASE_PARAMS + 3], params[BASE_PARAMS + 4]
    n, p, m = phis.shape
    if phi.shape[1] > m:
        raise ValueError("history_stack: the regressor has more columns than n_outputs (m)")
    counters[1] += 1.0
    if (counters[1] - 1.0) % every != 0.0:
        return
    sample = np.zeros((p, m))  # fewer columns than m: the missing ones are zero
    for i in range(p):
        for r in range(phi.shape[1]):
            sample[i, r] = phi[i, r]
    norm, change = 0.0, 0.0
    last = int(meta[1])
    for i in range(p):
        for r in range(m):
            norm += sample[i, r] * sample[i, r]
            if last >= 0:
                gap = sample[i, r] - phis[last, i, r]
                change += gap * gap
    if last < 0:
        change = norm
    if not (norm > 0.0 and change >= difference * norm):  # also False for NaN
        return
    count = int(meta[0])
    if count < n:
        slot = count
        meta[0] = count + 1
    else:
        slot = best_slot(state, params, sample)
        if slot < 0:
            return
        meta[2] += 1.0
    for i in range(p):
        outputs[slot, i] = dz[i] / dt
        for r in range(m):
            phis[slot, i, r] = sample[i, r]
    meta[1] = slot
    rebuild(state, params)


def stack_capacity(config: HistoryStackConfig, n_params: int) -> int:
    """N for p parameters (``3 p`` when ``size = 0``); refuse ``N < p``."""
    size = config.size if config.size > 0 else PER_PARAMETER * n_params
    if size < n_params:
        raise ConfigError(
            f"estimator.history_stack.size must be >= p = {n_params} (the parameters) or 0 "
            f"(3 p), got {config.size}"
        )
    return size


@register_memory
class HistoryStack(Memory):
    """Concurrent learning's LRE over a history stack of N samples (no forgetting).

    Attributes:
        capacity: N, the samples the stack can hold.
    """

    name = "history_stack"
    Config = HistoryStackConfig
    step_kernel = step

    @functools.cached_property
    def capacity(self) -> int:
        """N, the samples the stack can hold (refused below p when first read, in ``__init__``)."""
        return stack_capacity(self.config, self.n_params)

    @classmethod
    def check(cls, config: HistoryStackConfig, dt: float, rank_threshold: float) -> None:
        """Nothing depends on ``dt`` or ε but the schedule (rounded to whole periods)."""

    def own_params(self) -> tuple[float, ...]:
        """``N, m, c = T_w/N, ε_diff, periods between candidates``."""
        every = max(1, round(self.config.record_interval / self.dt))
        return (
            self.capacity,
            self.n_outputs,
            self.config.window / self.capacity,
            self.config.difference,
            every,
        )

    def extra_size(self, p: int, m: int) -> int:
        """The stack ``N (p m + p)`` and ``count, last, replacements``."""
        return self.capacity * (p * m + p) + 3

    def reset_extra(self, own: np.ndarray) -> None:
        """An empty stack: no last sample (index −1)."""
        own[:] = 0.0
        own[-2] = -1.0

    @property
    def stack_size(self) -> int:
        """Number of samples in the stack (≤ N)."""
        return int(stack_views(self.state, self.params)[2][0])

    def signals(self) -> list[tuple[SignalSpec, np.ndarray]]:
        """The number of stored samples, recorded at every sample."""
        spec = SignalSpec("stack_size", ("N",), "", "samples in the history stack")
        return [(spec, stack_views(self.state, self.params)[2][:1])]

    @property
    def last_recorded(self) -> int:
        """Slot of the last recorded sample (−1: none yet)."""
        return int(stack_views(self.state, self.params)[2][1])

    @property
    def replacements(self) -> int:
        """Number of samples replaced since the stack was full."""
        return int(stack_views(self.state, self.params)[2][2])

    @property
    def stack_regressors(self) -> np.ndarray:
        """(count, p, m) copy of the stored Φ_j."""
        return np.array(stack_views(self.state, self.params)[0][: self.stack_size])

    @property
    def stack_outputs(self) -> np.ndarray:
        """(count, p) copy of the stored ``Φ_j y_j``."""
        return np.array(stack_views(self.state, self.params)[1][: self.stack_size])
