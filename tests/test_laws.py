"""The composite adaptive law (arm_clac.laws): both discretisations, Remark 7, refusals.

Each step is checked against the paper's formula rebuilt here from the memory's W and Z
(with the test's own eigendecomposition), for every registered memory.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from tolerances import STEP_RTOL

from arm_clac.errors import ConfigError
from arm_clac.laws import (
    DEFAULT_LAW,
    DISCRETISATIONS,
    LAWS,
    AdaptiveLawConfig,
    CompositeAdaptiveLaw,
)
from arm_clac.memory import MEMORIES, Memory, SpectralConfig, SpectralForgetting, make_memory

MEMORY_NAMES = sorted(MEMORIES)
EPSILON = 0.01  # ε, the default rank threshold
DT = 0.01
THETA = np.array([1.0, 2.0, -1.0])
TRACKING = np.array([0.1, 0.2, -0.3])
THETA_HAT0 = np.array([0.3, -0.4, 0.8])
GAINS = {"gamma": 0.5, "k_theta": 2.0, "mu": 3.0}


def _excited(name: str, scale: float = 3.0, weak: float = 0.5) -> Memory:
    """A memory excited along [1, 1, 0] and, ``weak`` times as strongly, along [0, 0, 1].

    N[W] = span{[1, −1, 0]}. Noisy outputs, so Z is not W θ (the composite term is not
    zero at θ).
    """
    rng = np.random.default_rng(5)
    memory = make_memory(name, 3, DT, n_outputs=2)
    phi = np.array([[1.0, 0.0], [1.0, 0.0], [0.0, weak]]) * scale
    for _ in range(200):
        memory.step(phi, phi.T @ THETA + 0.1 * rng.normal(size=2))
    assert memory.rank == 2
    return memory


def _oracle(memory: Memory) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """W, Z, the test's own eigendecomposition of W, and W⊥ (eigenvalues < ε)."""
    w, z = np.array(memory.W), np.array(memory.Z)
    lam, vec = np.linalg.eigh(w)
    unexcited = vec[:, lam < EPSILON]
    return w, z, (lam, vec), unexcited @ unexcited.T


def _close(actual: np.ndarray, expected: np.ndarray) -> None:
    """Equal up to the round-off of one step, relative to the size of the vectors."""
    scale = max(1.0, float(np.abs(expected).max()))
    np.testing.assert_allclose(actual, expected, rtol=0, atol=STEP_RTOL * scale)


# -- registry and settings -------------------------------------------------------------------


def test_registry_and_defaults() -> None:
    assert DEFAULT_LAW == "composite"
    assert LAWS["composite"] is CompositeAdaptiveLaw
    assert DISCRETISATIONS == ("explicit", "semi-implicit")
    for name, cls in LAWS.items():
        assert cls.name == name
    law = CompositeAdaptiveLaw(3, DT)
    assert law.config == AdaptiveLawConfig()
    cfg = law.config
    assert (cfg.gamma, cfg.k_theta, cfg.mu, cfg.discretisation, cfg.noise_floor) == (
        5.0,
        10.0,
        5.0,
        "explicit",
        0.0,
    )
    np.testing.assert_array_equal(law.theta_hat, np.zeros(3))
    assert law.gamma == 5.0


def test_theta_hat_is_one_array_updated_in_place() -> None:
    memory = _excited("spectral")
    law = CompositeAdaptiveLaw(3, DT, AdaptiveLawConfig(**GAINS), THETA_HAT0)
    estimate = law.theta_hat
    assert law.step(TRACKING, memory) is estimate
    assert law.theta_hat is estimate
    assert not np.array_equal(estimate, THETA_HAT0)


# -- one step against the paper's formula ----------------------------------------------------


@pytest.mark.parametrize("name", MEMORY_NAMES)
def test_explicit_step_is_forward_euler_of_the_law(name: str) -> None:
    # θ̂' = tracking + γ k_θ (Z − W θ̂) − μ W⊥ θ̂, θ̂⁺ = θ̂ + dt θ̂'
    memory = _excited(name)
    w, z, _, w_perp = _oracle(memory)
    law = CompositeAdaptiveLaw(3, DT, AdaptiveLawConfig(**GAINS), THETA_HAT0)
    rate = TRACKING + 0.5 * 2.0 * (z - w @ THETA_HAT0) - 3.0 * w_perp @ THETA_HAT0
    law.step(TRACKING, memory)
    _close(law.theta_hat, THETA_HAT0 + DT * rate)


@pytest.mark.parametrize("name", MEMORY_NAMES)
def test_semi_implicit_step_solves_the_shifted_system(name: str) -> None:
    # (I + dt γ k_θ W) θ̂⁺ = θ̂ + dt (tracking + γ k_θ Z − μ W⊥ θ̂)
    memory = _excited(name)
    w, z, _, w_perp = _oracle(memory)
    cfg = AdaptiveLawConfig(**GAINS, discretisation="semi-implicit")
    law = CompositeAdaptiveLaw(3, DT, cfg, THETA_HAT0)
    rhs = THETA_HAT0 + DT * (TRACKING + 1.0 * z - 3.0 * w_perp @ THETA_HAT0)
    law.step(TRACKING, memory)
    _close(law.theta_hat, np.linalg.solve(np.eye(3) + DT * 1.0 * w, rhs))


@pytest.mark.parametrize("discretisation", DISCRETISATIONS)
def test_mu_modification_is_off_at_full_rank(discretisation: str) -> None:
    rng = np.random.default_rng(11)
    memory = make_memory("none", 3, DT)
    for _ in range(50):
        memory.step(rng.normal(size=(3, 3)), rng.normal(size=3))
    assert memory.rank == 3
    a = CompositeAdaptiveLaw(3, DT, AdaptiveLawConfig(mu=1.0, discretisation=discretisation))
    b = CompositeAdaptiveLaw(3, DT, AdaptiveLawConfig(mu=100.0, discretisation=discretisation))
    for law in (a, b):
        law.theta_hat[:] = THETA_HAT0
        law.step(TRACKING, memory)
    np.testing.assert_array_equal(a.theta_hat, b.theta_hat)


# -- Remark 7: per-direction weights ---------------------------------------------------------


def _floor_between_the_two_strongest(memory: Memory) -> float:
    """A noise floor between the two excited eigenvalues (far from both)."""
    lam = np.linalg.eigvalsh(memory.W)
    assert lam[2] > 2.0 * lam[1] > 4.0 * EPSILON  # a clear gap for the floor
    return float(np.sqrt(lam[1] * lam[2]))


@pytest.mark.parametrize("name", MEMORY_NAMES)
def test_remark_7_explicit_keeps_the_directions_above_the_floor(name: str) -> None:
    # θ̂' = tracking + γ k_θ V diag(s) Vᵀ (Z − W θ̂) − μ W⊥ θ̂,  s_k = [λ_k ≥ floor]
    memory = _excited(name)
    floor = _floor_between_the_two_strongest(memory)
    w, z, (lam, vec), w_perp = _oracle(memory)
    weights = vec @ np.diag((lam >= floor).astype(float)) @ vec.T
    law = CompositeAdaptiveLaw(3, DT, AdaptiveLawConfig(**GAINS, noise_floor=floor), THETA_HAT0)
    rate = TRACKING + 1.0 * weights @ (z - w @ THETA_HAT0) - 3.0 * w_perp @ THETA_HAT0
    law.step(TRACKING, memory)
    _close(law.theta_hat, THETA_HAT0 + DT * rate)


@pytest.mark.parametrize("name", MEMORY_NAMES)
def test_remark_7_semi_implicit_uses_the_reconstructed_lre(name: str) -> None:
    # (I + dt γ k_θ W_s) θ̂⁺ = θ̂ + dt (tracking + γ k_θ Z_s − μ W⊥ θ̂),
    # Z_s = Σ s_k E_k Z, W_s = Σ s_k λ_k E_k
    memory = _excited(name)
    floor = _floor_between_the_two_strongest(memory)
    _, z, (lam, vec), w_perp = _oracle(memory)
    s = (lam >= floor).astype(float)
    z_s, w_s = vec @ (s * (vec.T @ z)), (vec * (s * lam)) @ vec.T
    cfg = AdaptiveLawConfig(**GAINS, discretisation="semi-implicit", noise_floor=floor)
    law = CompositeAdaptiveLaw(3, DT, cfg, THETA_HAT0)
    rhs = THETA_HAT0 + DT * (TRACKING + 1.0 * z_s - 3.0 * w_perp @ THETA_HAT0)
    law.step(TRACKING, memory)
    _close(law.theta_hat, np.linalg.solve(np.eye(3) + DT * 1.0 * w_s, rhs))


@pytest.mark.parametrize("discretisation", DISCRETISATIONS)
def test_remark_7_floor_above_every_eigenvalue_turns_the_composite_term_off(
    discretisation: str,
) -> None:
    memory = _excited("spectral")
    _, _, _, w_perp = _oracle(memory)
    floor = 10.0 * float(memory.eigenvalues[-1])
    cfg = AdaptiveLawConfig(**GAINS, discretisation=discretisation, noise_floor=floor)
    law = CompositeAdaptiveLaw(3, DT, cfg, THETA_HAT0)
    law.step(TRACKING, memory)
    _close(law.theta_hat, THETA_HAT0 + DT * (TRACKING - 3.0 * w_perp @ THETA_HAT0))


@pytest.mark.parametrize("discretisation", DISCRETISATIONS)
def test_remark_7_floor_below_every_excited_eigenvalue_changes_nothing(
    discretisation: str,
) -> None:
    # Only the unexcited direction (λ ≈ 0) gets s = 0, and there Z − W θ̂ has no component.
    memory = _excited("spectral")
    plain = CompositeAdaptiveLaw(
        3, DT, AdaptiveLawConfig(**GAINS, discretisation=discretisation), THETA_HAT0
    )
    floored = CompositeAdaptiveLaw(
        3,
        DT,
        AdaptiveLawConfig(**GAINS, discretisation=discretisation, noise_floor=EPSILON),
        THETA_HAT0,
    )
    plain.step(TRACKING, memory)
    floored.step(TRACKING, memory)
    _close(floored.theta_hat, plain.theta_hat)


# -- behaviour over many steps ---------------------------------------------------------------


def test_semi_implicit_is_stable_where_explicit_diverges() -> None:
    memory = _excited("spectral")
    # dt γ k_θ λ_max(W) ≈ 0.01·100·10 = 10 > 2: forward Euler of the composite term diverges.
    assert DT * 100.0 * memory.eigenvalues[-1] > 2.0
    results = {}
    for scheme in DISCRETISATIONS:
        cfg = AdaptiveLawConfig(gamma=10.0, k_theta=10.0, mu=5.0, discretisation=scheme)
        law = CompositeAdaptiveLaw(3, DT, cfg, np.zeros(3))
        with np.errstate(over="ignore", invalid="ignore"):
            for _ in range(300):
                law.step(np.zeros(3), memory)
        results[scheme] = law.theta_hat.copy()
    assert not np.all(np.abs(results["explicit"]) < 1e6)
    # The semi-implicit fixed point solves W θ̂ = Z with θ̂ ⟂ N[W].
    expected = np.linalg.lstsq(memory.W, memory.Z, rcond=1e-6)[0]
    np.testing.assert_allclose(results["semi-implicit"], expected, atol=1e-8)


@pytest.mark.parametrize("discretisation", DISCRETISATIONS)
def test_composite_term_converges_to_the_lre_solution_with_zero_unexcited_part(
    discretisation: str,
) -> None:
    memory = _excited("spectral", scale=1.0, weak=1.0)
    cfg = AdaptiveLawConfig(gamma=1.0, k_theta=1.0, mu=5.0, discretisation=discretisation)
    law = CompositeAdaptiveLaw(3, DT, cfg)
    law.theta_hat[:] = [2.0, 0.0, 0.0]  # unexcited part [1, −1, 0]: pulled to zero by μ
    for _ in range(3000):
        law.step(np.zeros(3), memory)
    np.testing.assert_allclose(memory.project_unexcited(law.theta_hat), 0.0, atol=1e-10)
    np.testing.assert_allclose(memory.W @ law.theta_hat, memory.Z, atol=1e-8)


# -- one eigendecomposition per period -------------------------------------------------------

COUNT_EIGH = textwrap.dedent(
    """
    import json
    import numpy as np
    from arm_clac.laws import AdaptiveLawConfig, CompositeAdaptiveLaw
    from arm_clac.memory import MEMORIES, PeriodicConfig, make_memory

    eigh, calls = np.linalg.eigh, []

    def counting_eigh(a, *args, **kwargs):
        calls.append(list(a.shape))
        return eigh(a, *args, **kwargs)

    def refuse(*args, **kwargs):
        raise AssertionError("a factorisation besides the period's eigh")

    np.linalg.eigh = counting_eigh
    for other in ("eig", "eigvalsh", "solve", "inv", "svd", "lstsq", "cholesky"):
        setattr(np.linalg, other, refuse)
    out = {}
    for name in sorted(set(MEMORIES) - set(EXTRA_EIGH)):
        for discretisation in ("explicit", "semi-implicit"):
            for floor in (0.0, 1.0):
                calls.clear()
                rng = np.random.default_rng(4)
                config = PeriodicConfig(attenuation_period=0.05) if name == "periodic" else None
                memory = make_memory(name, 4, 0.01, config, n_outputs=2)
                cfg = AdaptiveLawConfig(discretisation=discretisation, noise_floor=floor)
                law = CompositeAdaptiveLaw(4, 0.01, cfg)
                for _ in range(30):
                    phi = rng.normal(size=(4, 2)) * 4
                    law.step(phi @ rng.normal(size=2), memory)
                    memory.step(phi, rng.normal(size=2))
                    _ = (memory.rank, memory.unexcited_projector)
                    _ = (memory.project_excited(law.theta_hat), memory.eigenvalues)
                out[f"{name} {discretisation} {floor}"] = calls[:]
    print(json.dumps(out))
    """
)


EXTRA_EIGH = {
    "history_stack": "scores each candidate slot with an eigh of the replaced W",
    "interval_excitation": "decomposes its running window as well as the kept W",
}
"""Memories that document more than one eigendecomposition per period, and why."""


def test_one_eigendecomposition_per_step() -> None:
    """Memory and law together call ``eigh`` once per period and factorise nothing else.

    Counted on the Python path (``NUMBA_DISABLE_JIT=1``: the same kernels run as Python, so
    ``np.linalg`` can be instrumented), in a fresh interpreter.
    """
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    script = f"EXTRA_EIGH = {sorted(EXTRA_EIGH)!r}\n" + COUNT_EIGH
    proc = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, env=env, check=False
    )
    assert proc.returncode == 0, proc.stderr
    counts = json.loads(proc.stdout)
    assert {key.split()[0] for key in counts} == set(MEMORIES) - set(EXTRA_EIGH)
    for key, calls in counts.items():
        assert calls == [[4, 4]] * 30, key


# -- refusals --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"gamma": -1.0}, "adaptive_law.gamma must be a finite number > 0"),
        ({"k_theta": 0.0}, "adaptive_law.k_theta must be a finite number > 0"),
        ({"mu": float("inf")}, "adaptive_law.mu must be a finite number > 0"),
        (
            {"discretisation": "implicit"},
            "unknown adaptive_law.discretisation 'implicit'; choose one of: explicit, "
            "semi-implicit",
        ),
        ({"noise_floor": -1.0}, "adaptive_law.noise_floor must be a finite number >= 0"),
        ({"noise_floor": float("nan")}, "adaptive_law.noise_floor must be a finite number >= 0"),
    ],
)
def test_bad_adaptive_law_config(kwargs: dict, fragment: str) -> None:
    with pytest.raises(ConfigError) as info:
        AdaptiveLawConfig(**kwargs)
    assert fragment in str(info.value)


def test_bad_law_arguments() -> None:
    with pytest.raises(ConfigError, match="theta_hat0 must have 3 entries"):
        CompositeAdaptiveLaw(3, DT, None, np.zeros(2))
    with pytest.raises(ConfigError, match="theta_hat0 must be finite"):
        CompositeAdaptiveLaw(3, DT, None, np.array([0.0, np.nan, 1.0]))
    with pytest.raises(ConfigError, match="the composite law takes a AdaptiveLawConfig"):
        CompositeAdaptiveLaw(3, DT, SpectralConfig())
    with pytest.raises(ConfigError, match="dt must be a finite number > 0"):
        CompositeAdaptiveLaw(3, 0.0)
    with pytest.raises(ConfigError, match=r"n_params must be in \[1, ∞\]"):
        CompositeAdaptiveLaw(0, DT)


def test_initial_estimate_is_copied() -> None:
    theta0 = THETA_HAT0.copy()
    law = CompositeAdaptiveLaw(3, DT, None, theta0)
    law.step(TRACKING, SpectralForgetting(3, DT))
    np.testing.assert_array_equal(theta0, THETA_HAT0)
