"""Case C's model pieces against independent formulas.

The RBF regressor, the ideal weights, the DSC Lyapunov identity, Table III's printed terms
and the filters' start.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from tolerances import (
    CASE_C_FIT_RMS_BOUND,
    LOOSE_RTOL,
    LYAPUNOV_IDENTITY_RTOL,
    RBF_RTOL,
    ULP_RTOL,
)

from arm_clac.cases.case_c import CaseCConfig
from arm_clac.cases.case_c.simulation import plant_rate
from arm_clac.cases.dsc import (
    COUPLINGS,
    DscCoupling,
    initial_filter_state,
    reference_derivatives,
    surface_control,
)
from arm_clac.cases.rbf import block_regressor, rbf_features, unknown_function


def test_rbf_regressor_matches_the_formulas() -> None:
    rng = np.random.default_rng(3)
    centres = np.array([-4.0, -2.0, 0.0, 2.0, 4.0])
    x = rng.uniform(-3.0, 3.0, 3)
    own = rbf_features(x, centres, 4.0)
    lead = rbf_features(x, centres, 4.0, "leading_states")
    for j in range(3):
        for m, mu in enumerate(centres):
            expected_own = math.exp(-((x[j] - mu) ** 2) / 16.0)
            assert own[j, m] == pytest.approx(expected_own, rel=RBF_RTOL)
            dist = sum((x[i] - mu) ** 2 for i in range(j + 1))
            assert lead[j, m] == pytest.approx(math.exp(-dist / 16.0), rel=RBF_RTOL)
    phi = block_regressor(own)
    theta, z = rng.normal(size=15), rng.normal(size=3)
    expected = np.zeros((15, 3))
    for j in range(3):
        expected[5 * j : 5 * j + 5, j] = own[j]
    np.testing.assert_array_equal(phi, expected)
    np.testing.assert_allclose(phi.T @ theta, [own[j] @ theta[5 * j : 5 * j + 5] for j in range(3)])
    np.testing.assert_allclose(phi @ z, np.concatenate([own[j] * z[j] for j in range(3)]))


def test_ideal_weights_fit_psi_on_omega() -> None:
    cfg = CaseCConfig()
    ideal = cfg.ideal_weights()
    s = np.linspace(-3.0, 3.0, 7)
    feats = rbf_features(s[:, None].repeat(3, axis=1), np.array(cfg.rbf_centres), cfg.rbf_width)
    for j in range(3):
        fit = feats[:, j] @ ideal.theta[5 * j : 5 * j + 5]
        assert np.max(np.abs(fit - unknown_function(j, s))) <= ideal.fit_max[j] * (1 + LOOSE_RTOL)
    assert np.all(ideal.fit_rms < CASE_C_FIT_RMS_BOUND)  # well below the disturbances' 0.05


@pytest.mark.parametrize("coupling", sorted(COUPLINGS))
def test_dsc_lyapunov_identity(coupling: DscCoupling) -> None:
    """V = ½Σz² + ½Σα̃² + ½γ⁻¹θ̃ᵀθ̃ along the C.I tracking term (σ = 0), at random states.

    ``Σ z_j ż_j + Σ α̃_j ᾱ̇_j − γ⁻¹θ̃ᵀ(γΦz) = −Σk_j z_j² − ιΣα̃_j² + Σz_j(δ_j + d_j)
    + (1 − a − c)Σz_{j−1}z_j + (1 + c)Σz_jα̃_j`` (= V̇ + Σα̃_jα̇_j), with ż from the plant.
    """
    a, c = COUPLINGS[coupling]
    rng = np.random.default_rng(7)
    cfg = CaseCConfig()
    centres, k, iota, gamma = np.array(cfg.rbf_centres), cfg.gains, cfg.filter_gain, 0.5
    amp = cfg.disturbance_amplitudes
    for _ in range(50):
        t = float(rng.uniform(0.0, 20.0))
        x, alpha_bar = rng.uniform(-2.0, 2.0, 3), rng.uniform(-2.0, 2.0, 2)
        theta_hat, theta_star = rng.normal(size=15), rng.normal(size=15)
        feats = rbf_features(x, centres, cfg.rbf_width)
        psi_hat = np.array([feats[j] @ theta_hat[5 * j : 5 * j + 5] for j in range(3)])
        sc = surface_control(t, x, alpha_bar, psi_hat, k, iota, coupling)
        s, co = math.sin(t), math.cos(t)
        z = np.array([x[0] - s, x[1] - alpha_bar[0] - co, x[2] - alpha_bar[1] + s])
        np.testing.assert_allclose(sc.z, z, rtol=0, atol=ULP_RTOL)
        assert sc.u == pytest.approx(sc.alpha[2] - co, abs=ULP_RTOL)
        tilde = alpha_bar - np.array(sc.alpha[:2])
        xdot = plant_rate(x, sc.u, t, amp)
        bar_rate = np.array(sc.alpha_bar_rate)
        np.testing.assert_allclose(
            bar_rate, iota * (np.array(sc.alpha[:2]) - alpha_bar) + c * z[:2]
        )
        zdot = np.array([xdot[0] - co, xdot[1] - bar_rate[0] + s, xdot[2] - bar_rate[1] + co])
        theta_tilde = theta_star - theta_hat
        tracking = gamma * block_regressor(feats) @ z
        lhs = z @ zdot + tilde @ bar_rate - theta_tilde @ tracking / gamma
        delta = [unknown_function(j, x[j]) - feats[j] @ theta_star[5 * j : 5 * j + 5]
                 for j in range(3)]  # fmt: skip
        dist = np.array(
            [amp[0] * math.sin(2 * t), amp[1] * math.cos(3 * t), amp[2] * math.sin(4 * t)]
        )
        paper = -np.dot(k, z * z) - iota * tilde @ tilde + z @ (np.array(delta) + dist)
        cross = (1 - a - c) * (z[0] * z[1] + z[1] * z[2]) + (1 + c) * (z[:2] @ tilde)
        scale = np.abs(z).max() * (np.abs(zdot).max() + np.abs(tracking).max() + 1.0) + 1.0
        assert abs(lhs - (paper + cross)) <= LYAPUNOV_IDENTITY_RTOL * scale
        if coupling == "lyapunov":  # exactly the paper's eq. dot-V-h-1: no cross terms
            assert abs(lhs - paper) <= LYAPUNOV_IDENTITY_RTOL * scale


def test_printed_table_iii_leaves_cross_terms() -> None:
    a, c = COUPLINGS["printed"]
    assert (1 - a - c, 1 + c) == (-1.0, 2.0)
    assert COUPLINGS["lyapunov"] == (2.0, -1.0)


def test_filters_start_at_the_virtual_controls() -> None:
    cfg = CaseCConfig()
    x0, psi0 = np.array(cfg.initial_state), np.zeros(3)
    for coupling in COUPLINGS:
        ab = initial_filter_state(0.0, x0, psi0, cfg.gains, cfg.filter_gain, coupling)
        sc = surface_control(0.0, x0, ab, psi0, cfg.gains, cfg.filter_gain, coupling)
        np.testing.assert_array_equal(sc.alpha_tilde, [0.0, 0.0])
        np.testing.assert_array_equal(ab, sc.alpha[:2])
    assert reference_derivatives(0.3, 4) == pytest.approx(
        (math.sin(0.3), math.cos(0.3), -math.sin(0.3), -math.cos(0.3), math.sin(0.3))
    )
