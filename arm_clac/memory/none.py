"""``none``: the LRE without forgetting (paper Case A.I, Pan & Yu's composite learning).

    Ż = Φ y,    Ẇ = Φ Φᵀ.

W grows without bound under persistent excitation; an explicit parameter update then
becomes unstable once ``γ k_θ λ_max(W) dt > 2``.
"""

from __future__ import annotations

import numpy as np

from arm_clac.jit import kernel
from arm_clac.memory.base import Memory, register_memory
from arm_clac.memory.lre import accumulate


@kernel
def step(state: np.ndarray, params: np.ndarray, phi: np.ndarray, dz: np.ndarray) -> None:
    """One period without forgetting: ``W += dt Φ Φᵀ``, ``Z += dz``."""
    accumulate(state, params, phi, dz)


@register_memory
class NoForgetting(Memory):
    """LRE with plain integration: ``Ż = Φ y``, ``Ẇ = Φ Φᵀ``."""

    name = "none"
    step_kernel = step
    frozen_basis = True
