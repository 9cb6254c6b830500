"""Regression inputs (arm_clac.filters): exact-ZOH low-pass filter and Remark 1's increment."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal
from tolerances import CANCELLATION_RTOL, LOOSE_RTOL, ROUNDOFF_RTOL, ULP_RTOL

from arm_clac.errors import ConfigError
from arm_clac.filters import LowPassFilter, lowpass, substitution_increment
from arm_clac.memory import MEMORIES, make_memory

PROPERTY = settings(derandomize=True, deadline=None, max_examples=30)


@pytest.mark.parametrize(("a", "dt"), [(5.0, 1e-3), (5.0, 0.05), (40.0, 0.01)])
def test_zoh_matches_continuous_response_to_held_input(a: float, dt: float) -> None:
    rng = np.random.default_rng(0)
    n = 400
    u = rng.normal(size=n)
    t = dt * np.arange(n)
    # Oracle: scipy's continuous-time simulation of a/(s+a) with the input held (interp=False).
    _, y_cont, _ = signal.lsim(([a], [1.0, a]), u, t, X0=[0.0], interp=False)
    filt = LowPassFilter(a, dt, ())
    y = np.empty(n)
    for k in range(n):
        y[k] = filt.value  # the sample at t_k, before the held input u_k acts
        filt.update(u[k])
    np.testing.assert_allclose(y, y_cont, rtol=LOOSE_RTOL, atol=1e-12)


def test_step_response_is_one_minus_exponential() -> None:
    a, dt = 5.0, 1e-3
    filt = LowPassFilter(a, dt, 2)
    for _ in range(1000):
        filt.update(np.array([1.0, -2.0]))
    np.testing.assert_allclose(
        filt.value, np.array([1.0, -2.0]) * -np.expm1(-a * 1.0), rtol=ROUNDOFF_RTOL
    )


def test_filter_works_in_place_on_any_shape() -> None:
    filt = LowPassFilter(5.0, 1e-3, (3, 4, 2), initial=1.5)
    value = filt.value
    assert value.shape == (3, 4, 2)
    np.testing.assert_array_equal(value, 1.5)
    out = filt.update(np.zeros((3, 4, 2)))
    assert out is value and filt.value is value
    np.testing.assert_allclose(value, 1.5 * np.exp(-5.0 * 1e-3), rtol=ULP_RTOL)
    filt.reset()
    np.testing.assert_array_equal(value, 0.0)


@PROPERTY
@given(
    p=st.integers(1, 8),
    n=st.integers(1, 3),
    a=st.floats(0.5, 50.0),
    seed=st.integers(0, 2**32 - 1),
)
def test_filtered_regression_identity_survives_sampling(
    p: int, n: int, a: float, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    dt = 1e-3
    theta = rng.normal(size=p) * 2
    phi_f = LowPassFilter(a, dt, (p, n))
    y_f = LowPassFilter(a, dt, n)
    for _ in range(200):
        phi = rng.normal(size=(p, n)) * 5
        phi_f.update(phi)
        y_f.update(phi.T @ theta)
        scale = 1.0 + np.abs(phi_f.value).sum() * np.abs(theta).max()
        assert np.max(np.abs(phi_f.value.T @ theta - y_f.value)) <= ROUNDOFF_RTOL * scale


def test_bad_filter_arguments() -> None:
    with pytest.raises(ConfigError, match="filter bandwidth must be a finite number > 0"):
        LowPassFilter(0.0, 1e-3, 2)
    with pytest.raises(ConfigError, match="dt must be a finite number > 0"):
        LowPassFilter(5.0, -1e-3, 2)


@pytest.mark.parametrize("name", sorted(MEMORIES))
def test_increment_is_exact_for_a_constant_regressor(name: str) -> None:
    # ẋ = b + φᵀθ with constant φ and b: x_{k+1} − x_k = dt (b + φᵀθ) exactly, so the
    # increment equals dt φ φᵀ θ and the LRE built from it is exact.
    rng = np.random.default_rng(1)
    p, n, dt = 4, 3, 1e-3
    phi = rng.normal(size=(p, n))
    theta = rng.normal(size=p)
    b = rng.normal(size=n)
    lre = make_memory(name, p, dt, n_outputs=n)
    x = np.zeros(n)
    for _ in range(2000):
        x_next = x + dt * (b + phi.T @ theta)
        dz = substitution_increment(phi, x, x_next, b, dt)
        np.testing.assert_allclose(dz, dt * phi @ phi.T @ theta, rtol=CANCELLATION_RTOL, atol=1e-15)
        lre.step_increment(phi, dz)
        x = x_next
    scale = max(1.0, lre.eigenvalues[-1]) * (1.0 + np.linalg.norm(theta))
    assert np.linalg.norm(lre.Z - lre.W @ theta) <= LOOSE_RTOL * scale


def test_increment_error_is_second_order_in_dt() -> None:
    # Scalar plant ẋ = −x + θ sin x (φ(x) = sin x, f = −x, u = 0), integrated exactly enough
    # by many RK4 substeps; the one-step error of the increment vs dt φ φᵀ θ is O(dt²).
    theta = 1.3

    def rate(x: float) -> float:
        return -x + theta * np.sin(x)

    def exact_step(x: float, dt: float) -> float:
        h = dt / 100
        for _ in range(100):
            k1 = rate(x)
            k2 = rate(x + 0.5 * h * k1)
            k3 = rate(x + 0.5 * h * k2)
            k4 = rate(x + h * k3)
            x += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return x

    errors = []
    x0 = 0.8
    for dt in (1e-2, 5e-3, 2.5e-3):
        phi = np.array([[np.sin(x0)]])
        dz = substitution_increment(
            phi, np.array([x0]), np.array([exact_step(x0, dt)]), np.array([-x0]), dt
        )
        errors.append(abs(dz[0] - dt * np.sin(x0) ** 2 * theta))
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert all(3.5 < r < 4.5 for r in ratios), ratios


def test_lowpass_kernel_is_the_exact_zoh_map_in_place() -> None:
    # x_f ← e^{−a dt} x_f + (1 − e^{−a dt}) u, on a C-contiguous array of any shape
    rng = np.random.default_rng(2)
    state, u = rng.normal(size=(3, 4)), rng.normal(size=(3, 4))
    decay = np.exp(-5.0 * 1e-2)
    expected = decay * state + (1.0 - decay) * u
    buffer = state
    lowpass(state, u, decay)
    assert state is buffer
    np.testing.assert_allclose(state, expected, rtol=0, atol=ROUNDOFF_RTOL * np.abs(u).max())


def test_update_accepts_any_layout_and_dtype() -> None:
    filt = LowPassFilter(5.0, 1e-3, (2, 3))
    signal_f = np.asfortranarray(np.arange(6.0).reshape(2, 3))
    filt.update(signal_f)
    filt_c = LowPassFilter(5.0, 1e-3, (2, 3))
    filt_c.update(np.arange(6).reshape(2, 3))  # integers, C order
    np.testing.assert_array_equal(filt.value, filt_c.value)
    np.testing.assert_allclose(
        filt.value, -np.expm1(-5e-3) * np.arange(6.0).reshape(2, 3), rtol=ROUNDOFF_RTOL
    )
