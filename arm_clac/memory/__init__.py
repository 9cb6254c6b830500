"""Memories: how the LRE ``Z = W θ`` accumulates and forgets (one module each, a registry).

:data:`MEMORIES` maps a name to its class; :func:`make_memory` builds one by name. A new
memory is one module: its settings dataclass, its ``step`` kernel and a class registered
with :func:`register_memory` (``docs/ARCHITECTURE.md``).
"""

from __future__ import annotations

from typing import Any

from arm_clac.memory.base import MEMORIES, Memory, check_memory, register_memory
from arm_clac.memory.bounded_gain import BoundedGainConfig, BoundedGainForgetting
from arm_clac.memory.directional import DirectionalConfig, DirectionalForgetting
from arm_clac.memory.history_stack import HistoryStack, HistoryStackConfig
from arm_clac.memory.interval_excitation import IntervalExcitation, IntervalExcitationConfig
from arm_clac.memory.lre import lre_views, project_unexcited
from arm_clac.memory.none import NoForgetting
from arm_clac.memory.periodic import PeriodicAttenuation, PeriodicConfig
from arm_clac.memory.sliding_window import SlidingWindow, SlidingWindowConfig
from arm_clac.memory.spectral import (
    SpectralConfig,
    SpectralForgetting,
    forgetting_factor,
    gram_max_eigenvalue,
)
from arm_clac.memory.uniform import UniformConfig, UniformForgetting


def make_memory(
    name: str,
    n_params: int,
    dt: float,
    config: Any = None,
    rank_threshold: float = 0.01,
    n_outputs: int = 1,
) -> Memory:
    """Build the memory ``name`` for ``n_params`` parameters.

    Args:
        name: A key of :data:`MEMORIES`.
        n_params: p, the number of parameters.
        dt: Sampling period [s].
        config: The memory's own settings (default: its defaults).
        rank_threshold: ε (eigenvalues below it are unexcited).
        n_outputs: m, the columns of the regressor Φ (p, m).

    Raises:
        ConfigError: unknown ``name`` or invalid settings.
    """
    check_memory(name, "memory")
    return MEMORIES[name](n_params, dt, config, rank_threshold, n_outputs)


__all__ = [
    "MEMORIES",
    "BoundedGainConfig",
    "BoundedGainForgetting",
    "DirectionalConfig",
    "DirectionalForgetting",
    "HistoryStack",
    "HistoryStackConfig",
    "IntervalExcitation",
    "IntervalExcitationConfig",
    "Memory",
    "NoForgetting",
    "PeriodicAttenuation",
    "PeriodicConfig",
    "SlidingWindow",
    "SlidingWindowConfig",
    "SpectralConfig",
    "SpectralForgetting",
    "UniformConfig",
    "UniformForgetting",
    "check_memory",
    "forgetting_factor",
    "gram_max_eigenvalue",
    "lre_views",
    "make_memory",
    "project_unexcited",
    "register_memory",
]
