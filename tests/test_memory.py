"""Memories (arm_clac.memory): the LRE ``Z = W θ`` of every registered memory.

Invariants are checked over the registry (every registered memory, including ones other
test modules register), closed forms and the paper's formulas are rebuilt here as oracles.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tolerances import ACCUMULATED_RTOL, PSD_RTOL, ROUNDOFF_RTOL, STEP_RTOL

from arm_clac.errors import ConfigError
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
    UniformForgetting,
    forgetting_factor,
    gram_max_eigenvalue,
    make_memory,
)

BUILT_IN = {
    "history_stack": HistoryStack,
    "none": NoForgetting,
    "periodic": PeriodicAttenuation,
    "spectral": SpectralForgetting,
    "uniform": UniformForgetting,
}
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


def _memory(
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


def _run(name: str, seq: dict, dt: float = DT) -> list[dict]:
    """Step a memory through the sequence with exact data; snapshot it after every step."""
    memory = _memory(name, seq["p"], dt)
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
    memory = _memory(name, 3)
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
    for s in _run(name, seq):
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
    memory = _memory(name, seq["p"])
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
    for s in _run(name, seq):
        assert s["rank"] >= previous
        previous = s["rank"]


@pytest.mark.parametrize("name", MEMORY_NAMES)
def test_zero_eigenvalue_is_never_divided_by(name: str) -> None:
    # W = diag(0, 0, 40): exact zero eigenvalues next to one above σ_max and η.
    dt = 0.01
    memory = _memory(name, 3, dt, attenuation_period=dt)
    phi = np.array([0.0, 0.0, math.sqrt(40.0 / dt)])
    with np.errstate(**RAISE):
        for _ in range(5):
            memory.step(phi, 1.0)
    assert np.all(np.isfinite(memory.state))
    np.testing.assert_array_equal(memory.eigenvalues[:2], 0.0)
    assert memory.rank == 1


@pytest.mark.parametrize("name", MEMORY_NAMES)
def test_subspaces_and_projections(name: str) -> None:
    memory = _memory(name, 3, 0.01)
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
    a, b = _memory(name, 4), _memory(name, 4)
    for _ in range(40):
        phi, y = rng.normal(size=(4, 2)) * 3, rng.normal(size=2)
        a.step(phi, y)
        b.step_increment(phi, DT * (phi @ y))
        np.testing.assert_array_equal(a.state, b.state)
    scalar, vector = _memory(name, 3), _memory(name, 3)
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
    memory = _memory(name, 3, dt)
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
    for s in _run(name, seq):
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


# -- periodic: Remark 3's attenuation --------------------------------------------------------


@pytest.mark.parametrize("name", PERIODIC_NAMES)
@PROPERTY
@given(seq=regression_sequences())
def test_periodic_caps_eigenvalues_at_each_instant(name: str, seq: dict) -> None:
    period_steps = round(PERIODIC.attenuation_period / DT)
    memory = _memory(name, seq["p"])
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
