"""The spectral memory (the paper's forgetting): its factor β(λ) and what it does to W and Z.

The paper's formulas are rebuilt here as oracles; the invariants every memory keeps are in
``test_memory.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from memory_cases import (
    DT,
    PROPERTY,
    SPECTRAL,
    SPECTRAL_NAMES,
    regression_sequences,
    run_memory,
)
from tolerances import ACCUMULATED_RTOL, ROUNDOFF_RTOL, STEP_RTOL

from arm_clac.memory import (
    forgetting_factor,
    gram_max_eigenvalue,
    make_memory,
)

# -- spectral: the paper's forgetting --------------------------------------------------------


def test_forgetting_factor_matches_the_paper_definition() -> None:
    lam = np.array([0.0, 4.0, 5.0, 6.0, 7.5, 9.0, 10.0, 20.0])
    beta = forgetting_factor(lam, 8.0, 5.0, 10.0)
    # 0 below σ_min; λ_max(ΦΦᵀ)/2·((λ−7.5)/2.5 + 1) between; λ_max(ΦΦᵀ) above σ_max.
    np.testing.assert_allclose(beta, [0, 0, 0, 1.6, 4.0, 6.4, 8.0, 8.0], rtol=0, atol=1e-15)


@PROPERTY
@given(
    p=st.integers(1, 7),
    m=st.integers(1, 7),
    log_scale=st.floats(-3.0, 3.0),
    rank_one=st.booleans(),
    seed=st.integers(0, 2**32 - 1),
)
def test_gram_max_eigenvalue_matches_eigvalsh(
    p: int, m: int, log_scale: float, rank_one: bool, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    phi = rng.normal(size=(p, m)) * 10.0**log_scale
    if rank_one:
        phi = np.outer(phi[:, 0], rng.normal(size=m))
    expected = np.linalg.eigvalsh(phi @ phi.T)[-1]
    assert gram_max_eigenvalue(phi) == pytest.approx(expected, rel=ROUNDOFF_RTOL, abs=1e-300)
    column = np.ascontiguousarray(phi[:, :1])
    assert gram_max_eigenvalue(column) == pytest.approx(
        float(column[:, 0] @ column[:, 0]), rel=ROUNDOFF_RTOL
    )


@pytest.mark.parametrize("name", SPECTRAL_NAMES)
@PROPERTY
@given(seq=regression_sequences())
def test_spectral_eigenvalues_bounded_by_sigma_max_plus_one_step(name: str, seq: dict) -> None:
    # λ_max(W_k) ≤ σ_max + dt · max_{j<k} λ_max(Φ_j Φ_jᵀ)   (Weyl; spectral.py's docstring)
    growth = 0.0
    for s in run_memory(name, seq):
        growth = max(growth, DT * s["gram"])
        assert s["lam"][-1] <= (SPECTRAL.sigma_max + growth) * (1.0 + ACCUMULATED_RTOL)


def test_spectral_scalar_regressor_settles_at_sigma_max() -> None:
    # p = 1, constant φ: λ̇ = φ² − β(λ) has its equilibrium where sat = 1, i.e. λ = σ_max.
    dt, phi = 1e-3, np.array([3.0])
    memory = make_memory("spectral", 1, dt, SPECTRAL)
    for _ in range(20000):
        memory.step(phi, 2.0 * phi[0])
    assert abs(memory.W[0, 0] - SPECTRAL.sigma_max) <= dt * 9.0
    assert memory.Z[0] == pytest.approx(2.0 * memory.W[0, 0], rel=ROUNDOFF_RTOL)


def test_spectral_never_forgets_below_sigma_min() -> None:
    # e1 excited once to 4 < σ_min, then e2 driven far above σ_max: e1 is never touched.
    dt = 0.01
    memory = make_memory("spectral", 2, dt, SPECTRAL)
    memory.step(np.array([math.sqrt(4.0 / dt), 0.0]), 0.0)
    weak = memory.W[0].copy()
    assert weak[0] == pytest.approx(4.0, rel=ROUNDOFF_RTOL) and weak[1] == 0.0
    for _ in range(500):
        memory.step(np.array([0.0, 6.0]), 0.0)
    np.testing.assert_array_equal(memory.W[0], weak)
    assert SPECTRAL.sigma_min < memory.W[1, 1] <= SPECTRAL.sigma_max + dt * 36.0


def test_spectral_forgetting_rates_are_the_papers_beta() -> None:
    rng = np.random.default_rng(6)
    smin, smax = SPECTRAL.sigma_min, SPECTRAL.sigma_max
    c, half = (smax + smin) / 2, (smax - smin) / 2
    memory = make_memory("spectral", 3, 0.01, SPECTRAL)
    active = 0
    for _ in range(300):
        phi = rng.normal(size=(3, 2)) * 4
        lam = memory.eigenvalues.copy()
        memory.step(phi, np.zeros(2))
        gram = np.linalg.eigvalsh(phi @ phi.T)[-1]
        # eq. forgetting: β(λ) = λ_max(ΦΦᵀ)/2 (sat((λ − c)/w) + 1) above σ_min, else 0
        expected = np.where(lam > smin, gram / 2 * (np.clip((lam - c) / half, -1, 1) + 1), 0.0)
        np.testing.assert_allclose(
            memory.forgetting_rates, expected, rtol=0, atol=ROUNDOFF_RTOL * gram
        )
        active += int(np.any(expected > 0))
    assert active > 100  # forgetting was active


def test_spectral_step_subtracts_the_papers_forgetting_from_w_and_z() -> None:
    """Rebuild each spectral step from the paper's formulas and the previous W (independently).

    ``W⁺ = W − V diag(d) Vᵀ + dt ΦΦᵀ`` and ``Z⁺ = Z − V diag(d/λ) Vᵀ Z + dt Φ y`` with
    ``d_k = min(dt β(λ_k), λ_k − σ_min)`` for ``λ_k > σ_min`` (else 0) and
    ``β(λ) = λ_max(ΦΦᵀ) · clip((λ − σ_min)/(σ_max − σ_min), 0, 1)``.
    """
    rng = np.random.default_rng(7)
    dt, smin, smax = 0.01, SPECTRAL.sigma_min, SPECTRAL.sigma_max
    memory = make_memory("spectral", 3, dt, SPECTRAL)
    theta = np.array([1.0, -2.0, 0.5])
    active = 0
    for _ in range(300):
        phi = rng.normal(size=(3, 2)) * 4
        y = phi.T @ theta + rng.normal(size=2)  # inexact data: Z is not tied to W
        w, z = np.array(memory.W), np.array(memory.Z)
        lam, vec = np.linalg.eigh(w)
        gram_max = np.linalg.eigvalsh(phi @ phi.T)[-1]
        beta = gram_max * np.clip((lam - smin) / (smax - smin), 0.0, 1.0)
        d = np.where(lam > smin, np.minimum(dt * beta, lam - smin), 0.0)
        ratio = np.divide(d, lam, out=np.zeros(3), where=lam > smin)
        w_next = w - (vec * d) @ vec.T + dt * phi @ phi.T
        z_next = z - vec @ (ratio * (vec.T @ z)) + dt * phi @ y
        memory.step(phi, y)
        np.testing.assert_allclose(memory.W, 0.5 * (w_next + w_next.T), rtol=0, atol=1e-12)
        np.testing.assert_allclose(memory.Z, z_next, rtol=0, atol=1e-11)
        active += int(np.any(d > 0))
    assert active > 100  # the forgetting was exercised, not just the collection


def test_spectral_large_step_stops_forgetting_at_sigma_min() -> None:
    # dt λ_max(ΦΦᵀ) = 40 > σ_max − σ_min: a plain Euler step would overshoot below σ_min.
    dt = 0.01
    memory = make_memory("spectral", 1, dt, SPECTRAL)
    phi = np.array([math.sqrt(40.0 / dt)])
    memory.step(phi, 0.0)  # λ = 40
    memory.step(phi, 0.0)  # d = min(40, 40 − σ_min) = 35, then + 40
    assert memory.W[0, 0] == pytest.approx(SPECTRAL.sigma_min + 40.0, rel=STEP_RTOL)
