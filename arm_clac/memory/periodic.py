"""``periodic``: plain integration with periodic attenuation (paper Remark 3).

Between attenuation instants ``T_i = i Δt`` (i ≥ 1): ``Ż = Φ y``, ``Ẇ = Φ Φᵀ``
(eq. LRE-descrete-1). At each instant, with ``W = Σ_k λ_k E_k`` (eq. LRE-descrete-2)::

    W ← Σ_k min(λ_k, η) E_k,        Z ← Σ_k min(λ_k, η)/λ_k E_k Z,

so strong directions are cut back to η and weak ones (λ_k ≤ η) are left untouched. The
attenuation acts at the end of the first step whose end time reaches ``T_i``, on that
step's eigendecomposition (no second ``eigh``: the capped W has the same eigenvectors).
Only eigenvalues ``> η > 0`` are divided by.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from arm_clac.config import check_positive
from arm_clac.jit import kernel
from arm_clac.linalg import matmul_into, matvec
from arm_clac.memory.base import Memory, register_memory
from arm_clac.memory.lre import BASE_PARAMS, accumulate, extra, lre_views, symmetrise, update_rank


@dataclass(frozen=True)
class PeriodicConfig:
    """Settings of the ``periodic`` memory (``[estimator.periodic]``; Remark 3).

    Attributes:
        eta: η, the cap on every eigenvalue at each attenuation instant (units of W). Not
            set by the paper; default 10 (Case A's σ_max).
        attenuation_period: Δt [s], attenuation instants ``T_i = i Δt``. Not set by the
            paper; default 1 s.
    """

    eta: float = 10.0
    attenuation_period: float = 1.0

    def __post_init__(self) -> None:
        check_positive("estimator.periodic.eta", self.eta)
        check_positive("estimator.periodic.attenuation_period", self.attenuation_period)


@kernel
def step(state: np.ndarray, params: np.ndarray, phi: np.ndarray, dz: np.ndarray) -> None:
    """Accumulate; at an attenuation instant cap the eigenvalues at η.

    The schedule (own state): index of the next instant, instants passed, whether this step
    ended at one. A relative slack of 1e-9 steps absorbs the round-off of ``steps·dt``.
    """
    accumulate(state, params, phi, dz)
    w, z, lam, v, mask, counters = lre_views(state, params)
    schedule = extra(state, params)
    dt, eta, period = params[1], params[BASE_PARAMS], params[BASE_PARAMS + 1]
    t_end = counters[1] * dt + 1e-9 * dt
    attenuated = t_end >= schedule[0] * period
    schedule[2] = 1.0 if attenuated else 0.0
    if not attenuated:
        return
    schedule[1] += 1.0
    schedule[0] = math.floor(t_end / period) + 1
    if not np.any(lam > eta):
        return
    ratio = np.where(lam > eta, eta / np.maximum(lam, eta), 1.0)
    capped = np.minimum(lam, eta)
    z_new = matvec(v, ratio * matvec(v.T, z))
    matmul_into(w, v * capped, v.T)
    symmetrise(w)
    for i in range(lam.shape[0]):
        z[i], lam[i] = z_new[i], capped[i]
    update_rank(lam, mask, counters, params[2])


@register_memory
class PeriodicAttenuation(Memory):
    """LRE with eigenvalues capped at η every Δt."""

    name = "periodic"
    Config = PeriodicConfig
    step_kernel = step

    @classmethod
    def check(cls, config: PeriodicConfig, dt: float, rank_threshold: float) -> None:
        """Refuse ``ε ≥ η`` (attenuation could then lower the rank)."""
        cls.check_rank_kept(rank_threshold, config.eta, "periodic.eta", "attenuation")

    def own_params(self) -> tuple[float, ...]:
        """``η, Δt``."""
        return (self.config.eta, self.config.attenuation_period)

    def extra_size(self, p: int, m: int) -> int:
        """The schedule: next instant, instants passed, attenuated this step."""
        return 3

    def reset_extra(self, own: np.ndarray) -> None:
        """The first instant is ``T_1 = Δt``."""
        own[:] = (1.0, 0.0, 0.0)

    @property
    def attenuated(self) -> bool:
        """True when the last step ended at an attenuation instant (all λ ≤ η then)."""
        return bool(extra(self.state, self.params)[2])

    @property
    def attenuations(self) -> int:
        """Number of attenuation instants passed so far."""
        return int(extra(self.state, self.params)[1])

    @property
    def next_instant(self) -> int:
        """Index i of the next attenuation instant ``T_i = i Δt``."""
        return int(extra(self.state, self.params)[0])
