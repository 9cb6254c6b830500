"""Memories (arm_clac.memory): the LRE ``Z = W θ`` of every registered memory.

Invariants are checked over the registry (every registered memory, including ones other
test modules register), closed forms are rebuilt here as oracles; the spectral memory's
own formulas are in ``test_memory_spectral.py``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from memory_cases import (
    DT,
    EPSILON,
    MEMORY_NAMES,
    PERIODIC,
    PERIODIC_NAMES,
    PROPERTY,
    RAISE,
    RANK_PRESERVING,
    UNIFORM,
    memory_named,
    regression_sequences,
    run_memory,
)
from tolerances import ACCUMULATED_RTOL, PSD_RTOL, ROUNDOFF_RTOL

from arm_clac.errors import ConfigError
from arm_clac.memory import (
    MEMORIES,
    HistoryStack,
    NoForgetting,
    PeriodicAttenuation,
    PeriodicConfig,
    SpectralConfig,
    SpectralForgetting,
    UniformConfig,
    UniformForgetting,
    make_memory,
)

BUILT_IN = {
    "history_stack": HistoryStack,
    "none": NoForgetting,
    "periodic": PeriodicAttenuation,
    "spectral": SpectralForgetting,
    "uniform": UniformForgetting,
}
# -- registry --------------------------------------------------------------------------------


def test_registry_holds_every_built_in_memory_by_name() -> None:
    for name, cls in BUILT_IN.items():
        assert MEMORIES[name] is cls
    for name, cls in MEMORIES.items():
        assert cls.name == name
        memory = make_memory(name, 3, 1e-3)
        assert type(memory) is cls
        assert memory.config == cls.Config()
        assert (memory.n_params, memory.dt, memory.rank_threshold) == (3, 1e-3, EPSILON)


def test_unknown_memory_names_the_choices() -> None:
    with pytest.raises(ConfigError) as info:
        make_memory("spectal", 3, 1e-3)
    assert str(info.value) == (
        f"unknown memory 'spectal'; choose one of: {', '.join(sorted(MEMORIES))}"
    )


@pytest.mark.parametrize("name", MEMORY_NAMES)
def test_fresh_memory_is_empty(name: str) -> None:
    memory = make_memory(name, 4, 1e-3)
    np.testing.assert_array_equal(memory.W, np.zeros((4, 4)))
    np.testing.assert_array_equal(memory.Z, np.zeros(4))
    np.testing.assert_array_equal(memory.eigenvalues, np.zeros(4))
    np.testing.assert_array_equal(memory.eigenvectors, np.eye(4))
    np.testing.assert_array_equal(memory.unexcited_mask, np.ones(4))
    np.testing.assert_array_equal(memory.unexcited_projector, np.eye(4))
    assert (memory.rank, memory.steps) == (0, 0)


@pytest.mark.parametrize("name", MEMORY_NAMES)
def test_state_properties_are_read_only_live_views(name: str) -> None:
    memory = memory_named(name, 3)
    views = {
        "W": memory.W,
        "Z": memory.Z,
        "eigenvalues": memory.eigenvalues,
        "eigenvectors": memory.eigenvectors,
        "unexcited_mask": memory.unexcited_mask,
    }
    kept = {key: np.array(view) for key, view in views.items()}
    for view in views.values():
        with pytest.raises(ValueError, match="read-only"):
            view.flat[0] = 1.0
    phi = np.array([[2.0, 0.0], [0.0, 1.0], [0.0, 0.0]])
    memory.step(phi, np.array([1.0, -1.0]))
    for key, view in views.items():
        np.testing.assert_array_equal(view, getattr(memory, key))  # live: follows the state
    assert not np.array_equal(kept["W"], memory.W)  # a copy keeps the old state
    assert not np.array_equal(kept["eigenvalues"], memory.eigenvalues)
    assert memory.steps == 1 and memory.rank == 2


# -- invariants of every memory --------------------------------------------------------------


@pytest.mark.parametrize("name", MEMORY_NAMES)
@PROPERTY
@given(seq=regression_sequences())
def test_w_symmetric_psd_and_exact_lre_after_every_step(name: str, seq: dict) -> None:
    theta = seq["theta"]
    for s in run_memory(name, seq):
        w = s["W"]
        np.testing.assert_array_equal(w, w.T)
        scale = max(1.0, float(s["lam"][-1]))
        assert np.linalg.eigvalsh(w)[0] >= -PSD_RTOL * scale
        residual = np.linalg.norm(s["Z"] - w @ theta)
        assert residual <= ACCUMULATED_RTOL * scale * (1.0 + np.linalg.norm(theta))


@pytest.mark.parametrize("name", MEMORY_NAMES)
@PROPERTY
@given(seq=regression_sequences())
def test_eigendecomposition_rank_and_mask_describe_w(name: str, seq: dict) -> None:
    memory = memory_named(name, seq["p"])
    for k, phi in enumerate(seq["regressors"], start=1):
        memory.step(phi, np.zeros(phi.shape[1]))
        w, lam, vec = memory.W, memory.eigenvalues, memory.eigenvectors
        scale = max(1.0, float(lam[-1]))
        assert np.all(np.diff(lam) >= 0.0)
        np.testing.assert_allclose(vec.T @ vec, np.eye(seq["p"]), rtol=0, atol=ROUNDOFF_RTOL)
        np.testing.assert_allclose((vec * lam) @ vec.T, w, rtol=0, atol=ROUNDOFF_RTOL * scale)
        np.testing.assert_array_equal(memory.unexcited_mask, (lam < EPSILON).astype(float))
        assert memory.rank == int(np.sum(lam >= EPSILON))
        assert memory.steps == k


@pytest.mark.parametrize("name", RANK_PRESERVING)
@PROPERTY
@given(seq=regression_sequences())
def test_rank_never_decreases(name: str, seq: dict) -> None:
    previous = 0
    for s in run_memory(name, seq):
        assert s["rank"] >= previous
        previous = s["rank"]


@pytest.mark.parametrize("name", MEMORY_NAMES)
def test_zero_eigenvalue_is_never_divided_by(name: str) -> None:
    # W = diag(0, 0, 40): exact zero eigenvalues next to one above σ_max and η.
    dt = 0.01
    memory = memory_named(name, 3, dt, attenuation_period=dt)
    phi = np.array([0.0, 0.0, math.sqrt(40.0 / dt)])
    with np.errstate(**RAISE):
        for _ in range(5):
            memory.step(phi, 1.0)
    assert np.all(np.isfinite(memory.state))
    np.testing.assert_array_equal(memory.eigenvalues[:2], 0.0)
    assert memory.rank == 1


@pytest.mark.parametrize("name", MEMORY_NAMES)
def test_subspaces_and_projections(name: str) -> None:
    memory = memory_named(name, 3, 0.01)
    phi = np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0]])  # N[W] = span{[1, −1, 0]}
    for _ in range(100):
        memory.step(phi, np.zeros(2))
    assert memory.rank == 2
    n = np.array([1.0, -1.0, 0.0]) / math.sqrt(2.0)
    np.testing.assert_allclose(memory.unexcited_projector, np.outer(n, n), atol=1e-14)
    v = np.array([0.3, -1.7, 2.0])
    np.testing.assert_allclose(memory.project_unexcited(v), n * (n @ v), atol=1e-14)
    np.testing.assert_allclose(
        memory.project_excited(v) + memory.project_unexcited(v), v, rtol=0, atol=1e-15
    )
    np.testing.assert_allclose(
        (np.eye(3) - memory.unexcited_projector) @ v, memory.project_excited(v), atol=1e-14
    )
    np.testing.assert_allclose(memory.W @ memory.unexcited_projector, 0.0, atol=1e-12)
    memory.step(np.array([1.0, -1.0, 0.0]) * 10.0, 0.0)  # now excited in every direction
    assert memory.rank == 3
    np.testing.assert_array_equal(memory.unexcited_projector, np.zeros((3, 3)))
    np.testing.assert_array_equal(memory.project_unexcited(v), np.zeros(3))


@pytest.mark.parametrize("name", MEMORY_NAMES)
def test_step_is_step_increment_of_dt_phi_y(name: str) -> None:
    rng = np.random.default_rng(8)
    a, b = memory_named(name, 4), memory_named(name, 4)
    for _ in range(40):
        phi, y = rng.normal(size=(4, 2)) * 3, rng.normal(size=2)
        a.step(phi, y)
        b.step_increment(phi, DT * (phi @ y))
        np.testing.assert_array_equal(a.state, b.state)
    scalar, vector = memory_named(name, 3), memory_named(name, 3)
    phi = np.array([1.0, 2.0, -0.5])
    scalar.step(phi, 0.7)
    vector.step(phi[:, None], np.array([0.7]))
    np.testing.assert_array_equal(scalar.state, vector.state)


# -- none and uniform: closed forms ----------------------------------------------------------


@pytest.mark.parametrize("name", ["none", "uniform"])
def test_w_and_z_are_the_discounted_sums_of_the_samples(name: str) -> None:
    # W_k = Σ_j κ^(k−1−j) dt Φ_j Φ_jᵀ, Z_k = Σ_j κ^(k−1−j) dt Φ_j y_j, κ = 1 − β dt (1: none).
    rng = np.random.default_rng(2)
    dt = 0.01
    keep = 1.0 - UNIFORM.forgetting_rate * dt if name == "uniform" else 1.0
    memory = memory_named(name, 3, dt)
    w, z = np.zeros((3, 3)), np.zeros(3)
    for _ in range(200):
        phi, y = rng.normal(size=(3, 2)), rng.normal(size=2)  # inexact data
        memory.step(phi, y)
        w, z = keep * w + dt * phi @ phi.T, keep * z + dt * phi @ y
        scale = np.abs(w).max()  # relative to the scale of W (entries may cancel)
        np.testing.assert_allclose(memory.W, w, rtol=0, atol=ROUNDOFF_RTOL * scale)
        np.testing.assert_allclose(memory.Z, z, rtol=0, atol=ROUNDOFF_RTOL * scale * 3.0)


def test_uniform_converges_to_gram_over_beta() -> None:
    # Constant Φ: W_k = Φ Φᵀ (1 − κ^k)/β exactly, → Φ Φᵀ/β.
    rng = np.random.default_rng(1)
    phi = rng.normal(size=(4, 2))
    theta = rng.normal(size=4)
    beta, dt = UNIFORM.forgetting_rate, 0.01
    memory = make_memory("uniform", 4, dt, UNIFORM)
    for k in range(1, 3001):  # (1 − β dt)^3000 ≈ 1e-67
        memory.step(phi, phi.T @ theta)
        if k % 500 == 0:
            gain = -np.expm1(k * np.log1p(-beta * dt)) / beta
            np.testing.assert_allclose(memory.W, gain * phi @ phi.T, rtol=ACCUMULATED_RTOL)
    np.testing.assert_allclose(memory.W, phi @ phi.T / beta, rtol=ACCUMULATED_RTOL, atol=1e-12)
    np.testing.assert_allclose(
        memory.Z, phi @ phi.T @ theta / beta, rtol=ACCUMULATED_RTOL, atol=1e-12
    )


def test_uniform_forgets_the_weakest_direction_too() -> None:
    # One sample along e1, then only e2: the e1 eigenvalue decays as (1 − β dt)^k.
    dt = 0.01
    memory = make_memory("uniform", 2, dt, UNIFORM)
    memory.step(np.array([math.sqrt(1.0 / dt), 0.0]), 0.0)
    for _ in range(1000):
        memory.step(np.array([0.0, 1.0]), 0.0)
    assert memory.W[0, 0] == pytest.approx((1.0 - UNIFORM.forgetting_rate * dt) ** 1000)
    assert memory.rank == 1


# -- periodic: Remark 3's attenuation --------------------------------------------------------


@pytest.mark.parametrize("name", PERIODIC_NAMES)
@PROPERTY
@given(seq=regression_sequences())
def test_periodic_caps_eigenvalues_at_each_instant(name: str, seq: dict) -> None:
    period_steps = round(PERIODIC.attenuation_period / DT)
    memory = memory_named(name, seq["p"])
    for k, phi in enumerate(seq["regressors"], start=1):
        memory.step(phi, phi.T @ seq["theta"])
        assert memory.attenuated == (k % period_steps == 0)
        assert memory.attenuations == k // period_steps
        assert memory.next_instant == k // period_steps + 1
        if memory.attenuated:
            assert memory.eigenvalues[-1] <= PERIODIC.eta
            assert np.linalg.eigvalsh(memory.W)[-1] <= PERIODIC.eta * (1.0 + ACCUMULATED_RTOL)


def test_periodic_leaves_weak_directions_untouched() -> None:
    # W grows at rates 10 and 2 along e1, e2; at T_1 = 0.5 s, W = diag(5, 1) → diag(3, 1)
    # and Z ← diag(3/5, 1) Z (eq. LRE-descrete-2), here with inexact data.
    dt = 0.01
    memory = make_memory("periodic", 2, dt, PeriodicConfig(eta=3.0, attenuation_period=0.5))
    phi = np.diag([np.sqrt(10.0), np.sqrt(2.0)])
    y = phi.T @ np.array([1.0, -2.0]) + np.array([0.3, 0.1])
    for k in range(1, 51):
        memory.step(phi, y)
        assert memory.attenuated == (k == 50)
    assert memory.attenuations == 1 and memory.next_instant == 2
    np.testing.assert_allclose(memory.W, np.diag([3.0, 1.0]), rtol=0, atol=1e-12)
    z_before = 50 * dt * phi @ y
    np.testing.assert_allclose(memory.Z, np.array([0.6, 1.0]) * z_before, rtol=ROUNDOFF_RTOL)


def test_periodic_without_strong_directions_is_plain_integration() -> None:
    rng = np.random.default_rng(9)
    dt = 0.01
    periodic = make_memory("periodic", 3, dt, PeriodicConfig(eta=1e6, attenuation_period=0.1))
    plain = make_memory("none", 3, dt)
    for _ in range(100):
        phi, y = rng.normal(size=(3, 2)), rng.normal(size=2)
        periodic.step(phi, y)
        plain.step(phi, y)
    assert periodic.attenuations == 10
    scale = np.abs(plain.W).max()
    np.testing.assert_allclose(periodic.W, plain.W, rtol=0, atol=ROUNDOFF_RTOL * scale)
    np.testing.assert_allclose(periodic.Z, plain.Z, rtol=0, atol=ROUNDOFF_RTOL * scale)


# -- refusals --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("build", "fragment"),
    [
        (
            lambda: SpectralConfig(sigma_min=10.0, sigma_max=5.0),
            "estimator.spectral.sigma_min must be < estimator.spectral.sigma_max",
        ),
        (
            lambda: SpectralConfig(sigma_min=5.0, sigma_max=5.0),
            "estimator.spectral.sigma_min must be < estimator.spectral.sigma_max",
        ),
        (
            lambda: SpectralConfig(sigma_min=-1.0),
            "estimator.spectral.sigma_min must be a finite number > 0",
        ),
        (
            lambda: SpectralConfig(sigma_max=float("nan")),
            "estimator.spectral.sigma_max must be a finite number > 0",
        ),
        (
            lambda: UniformConfig(forgetting_rate=0.0),
            "estimator.uniform.forgetting_rate must be a finite number > 0",
        ),
        (lambda: PeriodicConfig(eta=-2.0), "estimator.periodic.eta must be a finite number > 0"),
        (
            lambda: PeriodicConfig(attenuation_period=0.0),
            "estimator.periodic.attenuation_period must be a finite number > 0",
        ),
        (
            lambda: make_memory("spectral", 3, 1e-3, rank_threshold=0.0),
            "estimator.rank_threshold must be a finite number > 0",
        ),
        (
            lambda: make_memory("spectral", 3, 1e-3, rank_threshold=6.0),
            "estimator.rank_threshold must be < estimator.spectral.sigma_min (= 5.0)",
        ),
        (
            lambda: make_memory("periodic", 3, 1e-3, rank_threshold=10.0),
            "estimator.rank_threshold must be < estimator.periodic.eta (= 10.0)",
        ),
        (
            lambda: make_memory("uniform", 3, 0.2, UniformConfig(forgetting_rate=5.0)),
            "estimator.uniform.forgetting_rate·dt must be < 1",
        ),
        (
            lambda: make_memory("spectral", 3, 1e-3, UniformConfig()),
            "the spectral memory takes a SpectralConfig, got UniformConfig",
        ),
        (lambda: make_memory("spectral", 3, 0.0), "dt must be a finite number > 0"),
        (lambda: make_memory("spectral", 0, 1e-3), "n_params must be in [1, ∞]"),
    ],
)
def test_bad_memory_settings_name_the_field(build: Any, fragment: str) -> None:
    with pytest.raises(ConfigError) as info:
        build()
    assert fragment in str(info.value)


def test_bad_samples_are_refused() -> None:
    memory = make_memory("none", 3, 1e-3)
    with pytest.raises(ValueError, match="regressor must have shape"):
        memory.step(np.ones((2, 1)), np.ones(1))
    with pytest.raises(ValueError, match=r"Z increment must have shape \(3,\)"):
        memory.step_increment(np.ones((3, 1)), np.ones(2))
    assert memory.steps == 0
