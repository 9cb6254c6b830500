"""What the memory tests share: the registry's names, default settings, random regressions."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from hypothesis import settings
from hypothesis import strategies as st

from arm_clac.memory import (
    MEMORIES,
    HistoryStack,
    Memory,
    NoForgetting,
    PeriodicAttenuation,
    PeriodicConfig,
    SpectralConfig,
    SpectralForgetting,
    UniformConfig,
    make_memory,
)

MEMORY_NAMES = sorted(MEMORIES)
SPECTRAL_NAMES = sorted(n for n, c in MEMORIES.items() if issubclass(c, SpectralForgetting))
PERIODIC_NAMES = sorted(n for n, c in MEMORIES.items() if issubclass(c, PeriodicAttenuation))
RANK_PRESERVING = sorted(
    n
    for n, c in MEMORIES.items()
    if issubclass(c, NoForgetting | SpectralForgetting | PeriodicAttenuation | HistoryStack)
)
"""Memories whose forgetting never lowers an eigenvalue below ε (rank W never decreases; the
history stack keeps a replacement only if it does not lower the rank)."""

PROPERTY = settings(derandomize=True, deadline=None, max_examples=30)
SPECTRAL = SpectralConfig()  # σ_min = 5, σ_max = 10
UNIFORM = UniformConfig()  # β = 5
PERIODIC = PeriodicConfig()  # η = 10, Δt = 1 s
EPSILON = 0.01  # ε, the default rank threshold
DT = 0.05  # large enough that forgetting and attenuation happen within a few dozen steps
MAX_OUTPUTS = 3
"""m the memories of these tests are built for (a memory that stores samples needs it)."""
RAISE = {"divide": "raise", "invalid": "raise", "over": "raise"}


def memory_named(
    name: str, p: int, dt: float = DT, n_outputs: int = MAX_OUTPUTS, **changes: Any
) -> Memory:
    """The memory ``name`` with its default settings, ``changes`` applied where they exist.

    ``n_outputs``: the most columns of Φ it is stepped with (3, the most the sequences draw;
    a memory that stores samples pads fewer).
    """
    cls = MEMORIES[name]
    config = cls.Config()
    fields = {f.name for f in dataclasses.fields(config)}
    config = dataclasses.replace(config, **{k: v for k, v in changes.items() if k in fields})
    return make_memory(name, p, dt, config, n_outputs=n_outputs)


@st.composite
def regression_sequences(draw: st.DrawFn) -> dict:
    """A random regressor sequence, possibly confined to a subspace (partial excitation)."""
    p = draw(st.integers(1, 6))
    m = draw(st.integers(1, 3))
    n_steps = draw(st.integers(1, 80))
    rank = draw(st.integers(1, p))
    scale = draw(st.floats(0.05, 12.0))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    basis = np.linalg.qr(rng.normal(size=(p, p)))[0][:, :rank]
    # Each sample lives in the span of a random subset of the basis, so the rank grows.
    regressors = []
    for _ in range(n_steps):
        k = int(rng.integers(1, rank + 1))
        regressors.append(scale * basis[:, :k] @ rng.normal(size=(k, m)))
    theta = rng.normal(size=p) * 3
    return {"p": p, "regressors": regressors, "theta": theta}


def run_memory(name: str, seq: dict, dt: float = DT) -> list[dict]:
    """Step a memory through the sequence with exact data; snapshot it after every step."""
    memory = memory_named(name, seq["p"], dt)
    out = []
    with np.errstate(**RAISE):
        for phi in seq["regressors"]:
            memory.step(phi, phi.T @ seq["theta"])
            out.append(
                {
                    "W": memory.W.copy(),
                    "Z": memory.Z.copy(),
                    "lam": memory.eigenvalues.copy(),
                    "rank": memory.rank,
                    "gram": np.linalg.eigvalsh(phi @ phi.T)[-1],
                    "attenuated": getattr(memory, "attenuated", False),
                }
            )
    return out
