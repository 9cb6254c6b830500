"""LRE variants (arm_clac.estimators) and the composite adaptive law (arm_clac.adaptive_law)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from arm_clac.adaptive_law import AdaptiveLawConfig, CompositeAdaptiveLaw
from arm_clac.errors import ConfigError
from arm_clac.estimators import (
    ESTIMATORS,
    EstimatorConfig,
    SpectralForgetting,
    forgetting_factor,
    make_estimator,
    regressor_gram_max_eigenvalue,
)

# Named tolerances (relative to the scale of W, ‖θ‖).
ROUNDOFF = 1e-10
"""Relative size of accumulated floating-point error over a few hundred steps."""
PSD_TOL = 1e-12
"""Most negative eigenvalue of W allowed, relative to max(1, λ_max(W))."""

VARIANTS = sorted(ESTIMATORS)
PROPERTY = settings(derandomize=True, deadline=None, max_examples=30)
CONFIG = EstimatorConfig()  # σ_min = 5, σ_max = 10, β = 5, η = 10, Δt = 1 s, ε = 0.01
DT = 0.05  # large enough that forgetting and attenuation happen within a few dozen steps
RAISE = {"divide": "raise", "invalid": "raise", "over": "raise"}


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


def _run(variant: str, seq: dict, dt: float = DT) -> list[dict]:
    """Step an LRE through the sequence; snapshot its state after every step."""
    lre = make_estimator(variant, seq["p"], CONFIG, dt=dt)
    out = []
    with np.errstate(**RAISE):
        for phi in seq["regressors"]:
            lre.step(phi, phi.T @ seq["theta"])
            out.append(
                {
                    "W": lre.W.copy(),
                    "Z": lre.Z.copy(),
                    "lam": lre.eigenvalues.copy(),
                    "rank": lre.rank,
                    "gram": regressor_gram_max_eigenvalue(phi),
                    "attenuated": getattr(lre, "attenuated", False),
                }
            )
    return out


def test_registry_lists_every_variant_by_name() -> None:
    assert VARIANTS == ["none", "periodic", "spectral", "uniform"]
    assert list(ESTIMATORS) == VARIANTS
    for name, cls in ESTIMATORS.items():
        assert cls.name == name
        assert type(make_estimator(name, 3, dt=1e-3)) is cls


def test_unknown_variant_names_the_choices() -> None:
    with pytest.raises(ConfigError) as info:
        make_estimator("spectal", 3, dt=1e-3)
    assert str(info.value) == (
        "unknown variant 'spectal'; choose one of: none, periodic, spectral, uniform"
    )


@pytest.mark.parametrize("variant", VARIANTS)
@PROPERTY
@given(seq=regression_sequences())
def test_w_symmetric_psd_and_exact_lre_after_every_step(variant: str, seq: dict) -> None:
    theta = seq["theta"]
    for s in _run(variant, seq):
        w = s["W"]
        np.testing.assert_array_equal(w, w.T)
        scale = max(1.0, float(s["lam"][-1]))
        assert np.linalg.eigvalsh(w)[0] >= -PSD_TOL * scale
        residual = np.linalg.norm(s["Z"] - w @ theta)
        assert residual <= ROUNDOFF * scale * (1.0 + np.linalg.norm(theta))


@PROPERTY
@given(seq=regression_sequences())
def test_spectral_eigenvalues_bounded_and_rank_nondecreasing(seq: dict) -> None:
    # λ_max(W_k) ≤ σ_max + dt · max_{j<k} λ_max(Φ_j Φ_jᵀ)   (module docstring of spectral.py)
    snaps = _run("spectral", seq)
    growth = 0.0
    previous_rank = 0
    for s in snaps:
        growth = max(growth, DT * s["gram"])
        bound = CONFIG.sigma_max + growth
        assert s["lam"][-1] <= bound * (1.0 + ROUNDOFF)
        assert s["rank"] >= previous_rank
        previous_rank = s["rank"]


@PROPERTY
@given(seq=regression_sequences())
def test_periodic_caps_eigenvalues_at_each_instant(seq: dict) -> None:
    snaps = _run("periodic", seq)
    period_steps = round(CONFIG.attenuation_period / DT)
    for k, s in enumerate(snaps, start=1):
        assert s["attenuated"] == (k % period_steps == 0)
        if s["attenuated"]:
            assert s["lam"][-1] <= CONFIG.eta
            assert np.linalg.eigvalsh(s["W"])[-1] <= CONFIG.eta * (1.0 + ROUNDOFF)


def test_periodic_leaves_weak_directions_untouched() -> None:
    dt = 0.01
    lre = make_estimator("periodic", 2, EstimatorConfig(eta=3.0, attenuation_period=0.5), dt=dt)
    phi = np.diag([np.sqrt(10.0), np.sqrt(2.0)])  # W grows at rates 10 and 2 along e1, e2
    theta = np.array([1.0, -2.0])
    for _ in range(50):
        lre.step(phi, phi.T @ theta)
    assert lre.attenuations == 1
    np.testing.assert_allclose(np.sort(np.diag(lre.W)), [1.0, 3.0], rtol=1e-12)
    np.testing.assert_allclose(lre.Z, lre.W @ theta, rtol=1e-12)


def test_uniform_converges_to_gram_over_beta() -> None:
    rng = np.random.default_rng(1)
    phi = rng.normal(size=(4, 2))
    theta = rng.normal(size=4)
    beta = CONFIG.forgetting_rate
    lre = make_estimator("uniform", 4, CONFIG, dt=0.01)
    for _ in range(3000):  # (1 − β dt)^3000 ≈ 1e-67
        lre.step(phi, phi.T @ theta)
    np.testing.assert_allclose(lre.W, phi @ phi.T / beta, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(lre.Z, phi @ phi.T @ theta / beta, rtol=1e-10, atol=1e-12)


def test_none_integrates_the_gram_matrix() -> None:
    rng = np.random.default_rng(2)
    phis = [rng.normal(size=(3, 2)) for _ in range(200)]
    lre = make_estimator("none", 3, dt=0.01)
    for phi in phis:
        lre.step(phi, np.ones(2))
    expected = 0.01 * sum(phi @ phi.T for phi in phis)
    np.testing.assert_allclose(lre.W, expected, rtol=1e-12)
    np.testing.assert_allclose(lre.Z, 0.01 * sum(phi @ np.ones(2) for phi in phis), rtol=1e-12)


def test_forgetting_factor_matches_the_paper_definition() -> None:
    lam = np.array([0.0, 4.0, 5.0, 6.0, 7.5, 9.0, 10.0, 20.0])
    beta = forgetting_factor(lam, 8.0, 5.0, 10.0)
    # 0 below σ_min; λ_max(ΦΦᵀ)/2·((λ−7.5)/2.5 + 1) between; λ_max(ΦΦᵀ) above σ_max.
    np.testing.assert_allclose(beta, [0, 0, 0, 1.6, 4.0, 6.4, 8.0, 8.0], atol=1e-15)


def test_spectral_scalar_regressor_settles_at_sigma_max() -> None:
    # p = 1, constant φ: λ̇ = φ² − β(λ) has its equilibrium where sat = 1, i.e. λ = σ_max.
    dt, phi = 1e-3, np.array([3.0])
    lre = make_estimator("spectral", 1, CONFIG, dt=dt)
    for _ in range(20000):
        lre.step(phi, 2.0 * phi[0])
    assert abs(lre.W[0, 0] - CONFIG.sigma_max) <= dt * 9.0
    assert lre.Z[0] == pytest.approx(2.0 * lre.W[0, 0], rel=1e-12)


@pytest.mark.parametrize("variant", VARIANTS)
def test_zero_eigenvalue_is_never_divided_by(variant: str) -> None:
    # W = diag(0, 0, 40): exact zero eigenvalues next to one above σ_max and η.
    dt = 0.01
    lre = make_estimator(variant, 3, EstimatorConfig(attenuation_period=dt), dt=dt)
    phi = np.array([0.0, 0.0, math.sqrt(40.0 / dt)])
    with np.errstate(**RAISE):
        for _ in range(5):
            lre.step(phi, 1.0)
    assert lre.eigenvalues[0] == 0.0
    assert lre.rank == 1


def test_subspaces_and_projections() -> None:
    lre = make_estimator("spectral", 3, CONFIG, dt=0.01)
    np.testing.assert_array_equal(lre.unexcited_projector, np.eye(3))  # W = 0
    phi = np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0]])  # N[W] = span{[1, −1, 0]}
    for _ in range(100):
        lre.step(phi, np.zeros(2))
    assert lre.rank == 2
    n = np.array([1.0, -1.0, 0.0]) / math.sqrt(2.0)
    np.testing.assert_allclose(lre.unexcited_projector, np.outer(n, n), atol=1e-14)
    v = np.array([0.3, -1.7, 2.0])
    np.testing.assert_allclose(lre.project_unexcited(v), n * (n @ v), atol=1e-14)
    np.testing.assert_allclose(lre.project_excited(v) + lre.project_unexcited(v), v, atol=1e-15)
    np.testing.assert_allclose(lre.excited_projector @ v, lre.project_excited(v), atol=1e-14)
    np.testing.assert_allclose(lre.W @ lre.unexcited_projector, 0.0, atol=1e-12)
    lre.step(np.array([1.0, -1.0, 0.0]) * 10.0, 0.0)  # now excited in every direction
    assert lre.rank == 3
    np.testing.assert_array_equal(lre.unexcited_projector, np.zeros((3, 3)))


def test_solve_shifted_matches_a_dense_solve() -> None:
    rng = np.random.default_rng(3)
    lre = make_estimator("none", 5, dt=0.01)
    for _ in range(20):
        lre.step(rng.normal(size=(5, 2)) * 5, rng.normal(size=2))
    rhs = rng.normal(size=5)
    expected = np.linalg.solve(np.eye(5) + 0.3 * lre.W, rhs)
    np.testing.assert_allclose(lre.solve_shifted(0.3, rhs), expected, rtol=1e-12)


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("discretisation", ["explicit", "semi-implicit"])
def test_one_eigendecomposition_per_step(
    variant: str, discretisation: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls = []
    eigh = np.linalg.eigh

    def counting_eigh(a: np.ndarray, *args: object, **kwargs: object) -> object:
        calls.append(a.shape)
        return eigh(a, *args, **kwargs)

    monkeypatch.setattr(np.linalg, "eigh", counting_eigh)
    rng = np.random.default_rng(4)
    lre = make_estimator(variant, 4, EstimatorConfig(attenuation_period=0.05), dt=0.01)
    law = CompositeAdaptiveLaw(4, 0.01, AdaptiveLawConfig(discretisation=discretisation))
    for _ in range(30):
        phi = rng.normal(size=(4, 2)) * 4
        law.step(phi @ rng.normal(size=2), lre)
        lre.step(phi, rng.normal(size=2))
        _ = (lre.rank, lre.unexcited_projector, lre.project_excited(law.theta_hat))
    assert calls == [(4, 4)] * 30


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        (
            {"sigma_min": 10.0, "sigma_max": 5.0},
            "estimator.sigma_min must be < estimator.sigma_max",
        ),
        ({"sigma_min": 5.0, "sigma_max": 5.0}, "estimator.sigma_min must be < estimator.sigma_max"),
        ({"sigma_min": -1.0}, "estimator.sigma_min must be a finite number > 0"),
        ({"forgetting_rate": 0.0}, "estimator.forgetting_rate must be a finite number > 0"),
        ({"eta": -2.0}, "estimator.eta must be a finite number > 0"),
        ({"attenuation_period": 0.0}, "estimator.attenuation_period must be a finite number > 0"),
        ({"rank_threshold": 0.0}, "estimator.rank_threshold must be a finite number > 0"),
        ({"rank_threshold": 6.0}, "estimator.rank_threshold must be < estimator.sigma_min"),
        ({"sigma_max": float("nan")}, "estimator.sigma_max must be a finite number > 0"),
    ],
)
def test_bad_estimator_config_names_the_field(kwargs: dict, fragment: str) -> None:
    with pytest.raises(ConfigError) as info:
        EstimatorConfig(**kwargs)
    assert fragment in str(info.value)


def test_bad_estimator_arguments() -> None:
    with pytest.raises(ConfigError, match="dt must be a finite number > 0"):
        make_estimator("spectral", 3, dt=0.0)
    with pytest.raises(ConfigError, match=r"n_params must be in \[1, ∞\]"):
        make_estimator("spectral", 0, dt=1e-3)
    with pytest.raises(ConfigError, match=r"forgetting_rate·dt must be < 1"):
        make_estimator("uniform", 3, EstimatorConfig(forgetting_rate=5.0), dt=0.2)
    with pytest.raises(ValueError, match="regressor must have shape"):
        make_estimator("none", 3, dt=1e-3).step(np.ones((2, 1)), np.ones(1))


# -- adaptive law ---------------------------------------------------------------------------


def _excited_lre(scale: float = 3.0) -> SpectralForgetting:
    rng = np.random.default_rng(5)
    lre = SpectralForgetting(3, 0.01, CONFIG)
    phi = np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0]]) * scale  # N[W] = span{[1,−1,0]}
    for _ in range(200):
        lre.step(phi, phi.T @ np.array([1.0, 2.0, -1.0]) + 0.1 * rng.normal(size=2))
    return lre


def test_explicit_step_is_forward_euler_of_the_law() -> None:
    lre = _excited_lre()
    cfg = AdaptiveLawConfig(gamma=0.5, k_theta=2.0, mu=3.0)
    th0 = np.array([0.3, -0.4, 0.8])
    law = CompositeAdaptiveLaw(3, 0.01, cfg, th0)
    tracking = np.array([0.1, 0.2, -0.3])
    expected_rate = (
        tracking + 0.5 * 2.0 * (lre.Z - lre.W @ th0) - 3.0 * lre.unexcited_projector @ th0
    )
    np.testing.assert_allclose(law.rate(tracking, lre), expected_rate, rtol=1e-13)
    law.step(tracking, lre)
    np.testing.assert_allclose(law.theta_hat, th0 + 0.01 * expected_rate, rtol=1e-13)


def test_semi_implicit_step_solves_the_shifted_system() -> None:
    lre = _excited_lre()
    cfg = AdaptiveLawConfig(gamma=0.5, k_theta=2.0, mu=3.0, discretisation="semi-implicit")
    th0 = np.array([0.3, -0.4, 0.8])
    law = CompositeAdaptiveLaw(3, 0.01, cfg, th0)
    tracking = np.array([0.1, 0.2, -0.3])
    law.step(tracking, lre)
    lhs = (np.eye(3) + 0.01 * 0.5 * 2.0 * lre.W) @ law.theta_hat
    rhs = th0 + 0.01 * (tracking + 1.0 * lre.Z - 3.0 * lre.unexcited_projector @ th0)
    np.testing.assert_allclose(lhs, rhs, rtol=1e-13)


def test_semi_implicit_is_stable_where_explicit_diverges() -> None:
    lre = _excited_lre()
    # dt γ k_θ λ_max(W) ≈ 0.01·100·10 = 10 > 2: forward Euler of the composite term diverges.
    results = {}
    for scheme in ("explicit", "semi-implicit"):
        cfg = AdaptiveLawConfig(gamma=10.0, k_theta=10.0, mu=5.0, discretisation=scheme)
        law = CompositeAdaptiveLaw(3, 0.01, cfg, np.zeros(3))
        for _ in range(300):
            law.step(np.zeros(3), lre)
        results[scheme] = law.theta_hat.copy()
    assert not np.all(np.abs(results["explicit"]) < 1e6)
    # The semi-implicit fixed point solves W θ̂ = Z with θ̂ ⟂ N[W].
    expected = np.linalg.lstsq(lre.W, lre.Z, rcond=1e-6)[0]
    np.testing.assert_allclose(results["semi-implicit"], expected, atol=1e-8)


def test_composite_term_converges_to_the_lre_solution_with_zero_unexcited_part() -> None:
    lre = _excited_lre(scale=1.0)
    law = CompositeAdaptiveLaw(3, 0.01, AdaptiveLawConfig(gamma=1.0, k_theta=1.0, mu=5.0))
    law.theta_hat[:] = [2.0, 0.0, 0.0]  # unexcited part [1, −1, 0]: pulled to zero by μ
    for _ in range(3000):
        law.step(np.zeros(3), lre)
    np.testing.assert_allclose(lre.project_unexcited(law.theta_hat), 0.0, atol=1e-10)
    np.testing.assert_allclose(lre.W @ law.theta_hat, lre.Z, atol=1e-8)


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
    ],
)
def test_bad_adaptive_law_config(kwargs: dict, fragment: str) -> None:
    with pytest.raises(ConfigError) as info:
        AdaptiveLawConfig(**kwargs)
    assert fragment in str(info.value)


def test_bad_initial_estimate() -> None:
    with pytest.raises(ConfigError, match="theta_hat0 must have 3 entries"):
        CompositeAdaptiveLaw(3, 0.01, None, np.zeros(2))


@PROPERTY
@given(
    p=st.integers(1, 7),
    m=st.integers(1, 7),
    log_scale=st.floats(-3.0, 3.0),
    rank_one=st.booleans(),
    seed=st.integers(0, 2**32 - 1),
)
def test_regressor_gram_max_eigenvalue_matches_eigvalsh(
    p: int, m: int, log_scale: float, rank_one: bool, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    phi = rng.normal(size=(p, m)) * 10.0**log_scale
    if rank_one:
        phi = np.outer(phi[:, 0], rng.normal(size=m))
    expected = np.linalg.eigvalsh(phi @ phi.T)[-1]
    assert regressor_gram_max_eigenvalue(phi) == pytest.approx(expected, rel=1e-12, abs=1e-300)
    assert regressor_gram_max_eigenvalue(phi[:, 0]) == pytest.approx(phi[:, 0] @ phi[:, 0])


def test_spectral_step_uses_the_paper_forgetting_factor() -> None:
    rng = np.random.default_rng(6)
    lre = SpectralForgetting(3, 0.01, CONFIG)
    for _ in range(300):
        phi = rng.normal(size=(3, 2)) * 4
        lam = lre.eigenvalues.copy()
        lre.step(phi, np.zeros(2))
        expected = forgetting_factor(lam, regressor_gram_max_eigenvalue(phi), 5.0, 10.0)
        np.testing.assert_allclose(lre.forgetting_rates, expected, rtol=1e-15)
    assert lre.eigenvalues[-1] > CONFIG.sigma_min  # forgetting was active


def test_spectral_step_subtracts_the_papers_forgetting_from_w_and_z() -> None:
    """Rebuild each spectral step from the paper's formulas and the previous W (independently).

    ``W⁺ = W − V diag(d) Vᵀ + dt ΦΦᵀ`` and ``Z⁺ = Z − V diag(d/λ) Vᵀ Z + dt Φ y`` with
    ``d_k = min(dt β(λ_k), λ_k − σ_min)`` for ``λ_k > σ_min`` (else 0) and
    ``β(λ) = λ_max(ΦΦᵀ) · clip((λ − σ_min)/(σ_max − σ_min), 0, 1)``.
    """
    rng = np.random.default_rng(7)
    dt, smin, smax = 0.01, CONFIG.sigma_min, CONFIG.sigma_max
    lre = SpectralForgetting(3, dt, CONFIG)
    theta = np.array([1.0, -2.0, 0.5])
    active = 0
    for _ in range(300):
        phi = rng.normal(size=(3, 2)) * 4
        y = phi.T @ theta + rng.normal(size=2)  # inexact data: Z is not tied to W
        w, z = np.array(lre.W), np.array(lre.Z)
        lam, vec = np.linalg.eigh(w)
        gram_max = np.linalg.eigvalsh(phi @ phi.T)[-1]
        beta = gram_max * np.clip((lam - smin) / (smax - smin), 0.0, 1.0)
        d = np.where(lam > smin, np.minimum(dt * beta, lam - smin), 0.0)
        ratio = np.divide(d, lam, out=np.zeros(3), where=lam > smin)
        w_next = w - (vec * d) @ vec.T + dt * phi @ phi.T
        z_next = z - vec @ (ratio * (vec.T @ z)) + dt * phi @ y
        lre.step(phi, y)
        np.testing.assert_allclose(lre.W, 0.5 * (w_next + w_next.T), rtol=0, atol=1e-12)
        np.testing.assert_allclose(lre.Z, z_next, rtol=0, atol=1e-11)
        active += int(np.any(d > 0))
    assert active > 100  # the forgetting was exercised, not just the collection
