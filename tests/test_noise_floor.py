"""Remark 7's noise floor: the composite law weighted to the directions above it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scenario_configs import scenario_config

from arm_clac.comparison import (
    prepare,
    run_variant,
)
from arm_clac.errors import ConfigError
from arm_clac.laws import AdaptiveLawConfig, CompositeAdaptiveLaw
from arm_clac.memory import make_memory


def _lre_with_data(seed: int, p: int = 5) -> tuple:
    rng = np.random.default_rng(seed)
    lre = make_memory("spectral", p, 0.001)
    scale = np.array([1e-3, 0.05, 1.0, 3.0, 10.0])[:p]
    for _ in range(3000):
        phi = (rng.standard_normal((p, 2)).T * scale).T * 30
        lre.step(phi, phi.T @ rng.standard_normal(p))
    return lre, rng


@pytest.mark.parametrize("discretisation", ["explicit", "semi-implicit"])
def test_remark7_weights_reconstruct_the_lre(discretisation: str) -> None:
    lre, rng = _lre_with_data(0)
    lam, v = np.linalg.eigh(np.array(lre.W))
    floor = float(lam[2])  # drops the two weakest directions (plus ties)
    p, dt = lre.n_params, 0.001
    cfg = AdaptiveLawConfig(discretisation=discretisation, noise_floor=floor)
    th0 = rng.standard_normal(p)
    law = CompositeAdaptiveLaw(p, dt, cfg, th0)
    tracking = rng.standard_normal(p)
    s = (lre.eigenvalues >= floor).astype(float)
    assert s.tolist() == [0.0, 0.0, 1.0, 1.0, 1.0]
    e = [np.outer(v[:, k], v[:, k]) for k in range(p)]  # spectral projectors E_k
    z_s = sum(s[k] * e[k] @ lre.Z for k in range(p))
    w_s = sum(s[k] * lam[k] * e[k] for k in range(p))
    gk = cfg.gamma * cfg.k_theta
    mu_term = cfg.mu * lre.project_unexcited(th0)
    law.step(tracking, lre)
    if discretisation == "explicit":
        expected = th0 + dt * (tracking + gk * (z_s - w_s @ th0) - mu_term)
        np.testing.assert_allclose(law.theta_hat, expected, rtol=0, atol=1e-10)
    else:
        lhs = (np.eye(p) + dt * gk * w_s) @ law.theta_hat
        rhs = th0 + dt * (tracking + gk * z_s - mu_term)
        np.testing.assert_allclose(lhs, rhs, rtol=0, atol=1e-10)


def test_remark7_floor_off_is_the_plain_law_and_floor_on_differs() -> None:
    lre, rng = _lre_with_data(1)
    th0, tracking = rng.standard_normal(5), rng.standard_normal(5)
    plain = CompositeAdaptiveLaw(5, 0.001, None, th0)
    off = CompositeAdaptiveLaw(5, 0.001, AdaptiveLawConfig(noise_floor=0.0), th0)
    top_floor = AdaptiveLawConfig(noise_floor=float(lre.eigenvalues[-1]))
    on = CompositeAdaptiveLaw(5, 0.001, top_floor, th0)
    for law in (plain, off, on):
        law.step(tracking, lre)
    np.testing.assert_array_equal(plain.theta_hat, off.theta_hat)
    # Every direction below the floor but the strongest: only it feels the composite term.
    top = lre.eigenvectors[:, -1]
    mu_term = 5.0 * lre.project_unexcited(th0)
    delta = on.theta_hat - (th0 + 0.001 * (tracking - mu_term))
    np.testing.assert_allclose(delta, top * (top @ delta), rtol=0, atol=1e-12)


def test_noise_floor_config_is_checked() -> None:
    pattern = r"adaptive_law\.noise_floor must be a finite number >= 0"
    for bad in (-1.0, math.inf, math.nan):
        with pytest.raises(ConfigError, match=pattern):
            AdaptiveLawConfig(noise_floor=bad)
    # Independent of any memory's settings now: a floor above spectral's σ_max is allowed.
    assert AdaptiveLawConfig(noise_floor=20.0).noise_floor == 20.0


def test_noise_floor_applies_to_every_variants_composite_law() -> None:
    """``adaptive_law.noise_floor`` > 0 changes every variant's run; 0 is the plain law."""
    variants = ["none", "uniform", "spectral", "periodic"]
    short = {"simulation.duration": 1.0, "variants": variants}
    plain = prepare(scenario_config("case_a_noise.toml", **short))
    zero = prepare(
        scenario_config("case_a_noise.toml", **short, **{"adaptive_law.noise_floor": 0.0})
    )
    floored = prepare(
        scenario_config("case_a_noise.toml", **short, **{"adaptive_law.noise_floor": 1.0})
    )
    assert floored.config.adaptive_law.noise_floor == 1.0
    for variant in variants:
        base = run_variant(plain, variant).result.trace
        np.testing.assert_array_equal(
            run_variant(zero, variant).result.trace["theta_hat"], base["theta_hat"]
        )
        floor = run_variant(floored, variant).result.trace
        assert not np.array_equal(floor["theta_hat"], base["theta_hat"]), variant
        # The floor weights the law only: the LRE of the first period is the same.
        np.testing.assert_array_equal(floor["eigenvalues"][:2], base["eigenvalues"][:2])
