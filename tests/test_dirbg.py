"""The ``directional`` and ``bounded_gain`` memories (GitHub issue #14, items 1 and 2).

Oracles: directional forgetting leaves the information the data do not touch exactly as it
was; bounded-gain forgetting stops once ``λ_min(W) ≤ 1/k₀``. Both keep ``Z = W θ`` exact.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from tolerances import ROUNDOFF_RTOL, STEP_RTOL

from arm_clac.comparison import load_config, prepare, run_variant, with_overrides
from arm_clac.errors import ConfigError
from arm_clac.memory import (
    MEMORIES,
    BoundedGainConfig,
    BoundedGainForgetting,
    DirectionalConfig,
    DirectionalForgetting,
    UniformConfig,
    make_memory,
)
from arm_clac.paths import experiment

NEW = ["directional", "bounded_gain"]


def _subspaces(rng: np.random.Generator, p: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal bases (p, k) of a random S and (p, p − k) of S⊥."""
    q = np.linalg.qr(rng.normal(size=(p, p)))[0]
    return q[:, :k], q[:, k:]


def test_both_are_registered_by_name() -> None:
    assert MEMORIES["directional"] is DirectionalForgetting
    assert MEMORIES["bounded_gain"] is BoundedGainForgetting


# -- directional: forgets only inside the data's span ------------------------------------


@pytest.mark.parametrize("name", ["directional", "uniform"])
def test_directional_keeps_the_information_the_data_do_not_touch(name: str) -> None:
    rng = np.random.default_rng(14)
    p, dt = 5, 0.01
    s, perp = _subspaces(rng, p, 2)
    config = DirectionalConfig() if name == "directional" else UniformConfig()
    memory = make_memory(name, p, dt, config)
    # Build W up on all of R^p, block-diagonal over S ⊕ S⊥ (each sample in S or in S⊥).
    for k in range(300):
        basis = s if k % 2 else perp
        phi = 4.0 * basis @ rng.normal(size=(basis.shape[1], 2))
        memory.step(phi, np.zeros(2))
    assert memory.rank == p
    kept = perp.T @ memory.W @ perp
    along_s, received = s.T @ memory.W @ s, np.zeros((2, 2))
    # Now the data stay in S for 2 s (β dt · 200 = 10 time constants of uniform's β).
    for _ in range(200):
        phi = 4.0 * s @ rng.normal(size=(2, 2))
        memory.step(phi, np.zeros(2))
        received += dt * s.T @ phi @ phi.T @ s
    scale = float(memory.eigenvalues[-1])
    after = perp.T @ memory.W @ perp
    if name == "directional":
        np.testing.assert_allclose(after, kept, rtol=0, atol=ROUNDOFF_RTOL * scale)
        np.testing.assert_allclose(s.T @ memory.W @ perp, 0.0, atol=ROUNDOFF_RTOL * scale)
    else:  # uniform forgets S⊥ too: the oracle tells the two apart
        assert np.linalg.eigvalsh(kept - after)[0] > 0.9 * np.linalg.eigvalsh(kept)[0]
    # Along S it forgets: far less than the plain sum of what it held and received.
    lost = along_s + received - s.T @ memory.W @ s
    assert np.linalg.eigvalsh(lost)[0] > 0.5 * np.linalg.eigvalsh(along_s)[0]


def test_directional_step_is_the_regularised_kulhavy_zarrop_formula() -> None:
    rng = np.random.default_rng(5)
    p, m, dt = 6, 2, 0.01
    config = DirectionalConfig(forgetting_rate=5.0, regularisation=0.7)
    memory = make_memory("directional", p, dt, config)
    for _ in range(50):  # a generic, coupled W
        memory.step(rng.normal(size=(p, m)) * 3.0, rng.normal(size=m))
    for _ in range(20):
        w, z = memory.W.copy(), memory.Z.copy()
        phi, y = rng.normal(size=(p, m)) * 3.0, rng.normal(size=m)
        gain = np.linalg.inv(phi.T @ w @ phi + config.regularisation * np.eye(m))
        operator = config.forgetting_rate * dt * w @ phi @ gain @ phi.T  # L, on W and Z
        memory.step(phi, y)
        w_new, z_new = w - operator @ w + dt * phi @ phi.T, z - operator @ z + dt * phi @ y
        scale = np.abs(w_new).max()
        np.testing.assert_allclose(memory.W, w_new, rtol=0, atol=1e2 * STEP_RTOL * scale)
        np.testing.assert_allclose(memory.Z, z_new, rtol=0, atol=1e2 * STEP_RTOL * scale)


def test_directional_keeps_w_psd_and_its_null_space_at_the_largest_step() -> None:
    # β dt just below 1 and data almost inside N[W]: forgetting never crosses zero.
    rng = np.random.default_rng(9)
    p, dt = 4, 0.01
    memory = make_memory("directional", p, dt, DirectionalConfig(forgetting_rate=99.9))
    s, perp = _subspaces(rng, p, 2)
    for _ in range(50):
        memory.step(5.0 * s @ rng.normal(size=(2, 2)), np.zeros(2))
    for _ in range(200):
        phi = 5.0 * s @ rng.normal(size=(2, 1)) + 1e-3 * perp @ rng.normal(size=(2, 1))
        memory.step(phi, np.zeros(1))
        scale = float(memory.eigenvalues[-1])
        assert memory.eigenvalues[0] >= -ROUNDOFF_RTOL * scale
    assert memory.rank == 2


# -- bounded_gain: forgetting stops at λ_min = 1/k₀ --------------------------------------


def test_bounded_gain_stops_forgetting_once_lambda_min_reaches_one_over_k0() -> None:
    rng = np.random.default_rng(7)
    p, dt = 3, 0.01
    config = BoundedGainConfig(forgetting_rate=5.0, max_gain=0.5)  # floor 1/k₀ = 2
    floor = 1.0 / config.max_gain
    memory = make_memory("bounded_gain", p, dt, config)
    memory.step(np.zeros((p, 2)), np.zeros(2))
    assert memory.forgetting_rate == 0.0  # nothing excited: no forgetting
    # Weak excitation (λ_min < 1/k₀): β = 0, W is the plain sum of the samples.
    plain = np.zeros((p, p))
    for _ in range(10_000):  # ~300 steps without forgetting
        lam_min = float(memory.eigenvalues[0])
        if lam_min >= floor:
            break
        phi = rng.normal(size=(p, 2))
        memory.step(phi, np.zeros(2))
        plain += dt * phi @ phi.T
        if lam_min >= memory.rank_threshold:
            assert memory.forgetting_rate == 0.0
    assert memory.eigenvalues[0] >= floor  # reached by plain integration
    np.testing.assert_allclose(memory.W, plain, rtol=0, atol=ROUNDOFF_RTOL * np.abs(plain).max())
    # Strong excitation drives λ_min far above the floor, where β → β₀.
    for _ in range(300):
        memory.step(rng.normal(size=(p, 2)) * 20.0, np.zeros(2))
    assert memory.eigenvalues[0] > 5.0 * floor
    # No input: λ_min decays to 1/k₀ and stays there; β as in the book, 0 at the floor.
    shape = memory.eigenvalues / memory.eigenvalues[0]
    for _ in range(3000):
        lam = memory.eigenvalues.copy()
        memory.step(np.zeros((p, 2)), np.zeros(2))
        expected = config.forgetting_rate * max(0.0, 1.0 - 1.0 / (config.max_gain * lam[0]))
        assert memory.forgetting_rate == pytest.approx(expected, rel=1e-12, abs=1e-300)
        if lam[0] <= floor:
            assert memory.forgetting_rate == 0.0
        assert memory.eigenvalues[0] >= floor * (1.0 - ROUNDOFF_RTOL)
    assert memory.eigenvalues[0] == pytest.approx(floor, rel=1e-9)
    assert memory.forgetting_rate < 1e-8
    # Uniform forgetting: the shape of W is kept, only its scale shrinks.
    np.testing.assert_allclose(memory.eigenvalues / memory.eigenvalues[0], shape, rtol=1e-10)


# -- both: the same operator on Z and W, the refusals, the closed loop -------------------


@pytest.mark.parametrize("name", NEW)
def test_lre_is_exact_on_noise_free_data(name: str) -> None:
    rng = np.random.default_rng(21)
    p, m, dt = 6, 2, 0.01
    memory = make_memory(name, p, dt)
    theta = rng.normal(size=p) * 3.0
    for k in range(1000):
        scale = 10.0 if k < 300 else 0.5  # rich, then weak data (bounded gain stops)
        phi = rng.normal(size=(p, m)) * scale
        memory.step(phi, phi.T @ theta)
        residual = np.linalg.norm(memory.Z - memory.W @ theta)
        norm = max(1.0, float(memory.eigenvalues[-1])) * np.linalg.norm(theta)
        assert residual <= ROUNDOFF_RTOL * norm
    assert memory.rank == p


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (
            lambda: DirectionalConfig(forgetting_rate=0.0),
            "estimator.directional.forgetting_rate must be a finite number > 0",
        ),
        (
            lambda: DirectionalConfig(regularisation=-1.0),
            "estimator.directional.regularisation must be a finite number > 0",
        ),
        (
            lambda: make_memory("directional", 3, 0.1, DirectionalConfig(forgetting_rate=10.0)),
            "estimator.directional.forgetting_rate·dt must be < 1",
        ),
        (
            lambda: BoundedGainConfig(max_gain=0.0),
            "estimator.bounded_gain.max_gain must be a finite number > 0",
        ),
        (
            lambda: BoundedGainConfig(max_gain=-2.0),
            "estimator.bounded_gain.max_gain must be a finite number > 0",
        ),
        (
            lambda: BoundedGainConfig(forgetting_rate=float("nan")),
            "estimator.bounded_gain.forgetting_rate must be a finite number > 0",
        ),
        (
            lambda: make_memory("bounded_gain", 3, 0.2, BoundedGainConfig(forgetting_rate=5.0)),
            "estimator.bounded_gain.forgetting_rate·dt must be < 1",
        ),
        (
            lambda: make_memory("bounded_gain", 3, 1e-3, BoundedGainConfig(max_gain=200.0)),
            "estimator.rank_threshold must be < 1/estimator.bounded_gain.max_gain",
        ),
    ],
)
def test_bad_settings_are_refused_in_one_line_naming_the_key(build, message: str) -> None:
    with pytest.raises(ConfigError) as info:
        build()
    assert message in str(info.value)
    assert "\n" not in str(info.value)


def _setup(duration: float = 0.3, **changes: object):
    config = load_config(experiment("case_a.toml"))
    return prepare(with_overrides(config, **{"simulation.duration": duration, **changes}))


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("estimator.directional.forgetting_rate", 2000.0),
        ("estimator.bounded_gain.max_gain", -1.0),
    ],
)
def test_bad_settings_in_the_case_config_name_the_key(key: str, value: float) -> None:
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")) as info:
        _setup(**{"variants": [key.split(".")[1]], key: value})
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("name", "key", "value"),
    [
        ("directional", "estimator.directional.regularisation", 0.5),
        ("bounded_gain", "estimator.bounded_gain.max_gain", 0.25),
    ],
)
def test_case_a_runs_each_on_the_compiled_path(name: str, key: str, value: float) -> None:
    setup = _setup(**{"variants": [name], key: value})
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the compiled path warns about nothing
        result = run_variant(setup, name)
    metrics = result.metrics
    assert metrics.extra["loop"] == "compiled"
    assert metrics.extra["loop_reason"] is None
    assert metrics.status == "ok"
    assert metrics.extra["lre_residual_final"] < 1e-10 * max(1.0, metrics.eigenvalue_max)
    assert getattr(setup.config.estimator.settings(name), key.split(".")[-1]) == value
