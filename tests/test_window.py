"""Window memories: ``sliding_window`` and ``interval_excitation`` against brute-force oracles.

The oracle of a window is the sum of the last ``N = τ_d/dt`` increments ``dt Φ_j Φ_jᵀ`` and
``dz_j``, recomputed from every sample kept by the test (Pan & Yu's rectangular window).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from tolerances import ROUNDOFF_RTOL

from arm_clac.comparison import load_config, prepare, run_variant, with_overrides
from arm_clac.errors import ConfigError
from arm_clac.memory import (
    MEMORIES,
    IntervalExcitation,
    IntervalExcitationConfig,
    SlidingWindow,
    SlidingWindowConfig,
    make_memory,
)
from arm_clac.memory.sliding_window import state_bytes
from arm_clac.paths import experiment

WINDOWS = ["sliding_window", "interval_excitation"]
CONFIGS = {"sliding_window": SlidingWindowConfig, "interval_excitation": IntervalExcitationConfig}
DT = 0.01
LRE_ROUNDOFF = 1e-10
"""``‖Z − W θ‖`` of a closed-loop run, relative to max(1, λ_max(W)) (as test_components)."""


def _window(name: str, p: int, m: int, n: int, dt: float = DT):
    return make_memory(name, p, dt, CONFIGS[name](window=n * dt), n_outputs=m)


def _samples(p: int, m: int, steps: int, seed: int) -> list[np.ndarray]:
    """Random regressors whose amplitude swings by 10x (windows of varying excitation)."""
    rng = np.random.default_rng(seed)
    return [rng.normal(size=(p, m)) * (1.0 + 0.9 * np.sin(k / 13.0)) for k in range(steps)]


def _brute(samples: list[np.ndarray], ys: list[np.ndarray], end: int, n: int, dt: float):
    """(W, Z) of the window of the last n samples up to sample ``end`` (exclusive)."""
    p = samples[0].shape[0]
    w, z = np.zeros((p, p)), np.zeros(p)
    for phi, y in zip(samples[max(0, end - n) : end], ys[max(0, end - n) : end], strict=True):
        w += dt * phi @ phi.T
        z += dt * phi @ y
    return w, z


def _excitation(w: np.ndarray, threshold: float) -> tuple[int, float]:
    """(rank, smallest eigenvalue ≥ threshold) of W (``(0, 0)`` for no excited direction)."""
    lam = np.linalg.eigvalsh(w)
    excited = lam[lam >= threshold]
    return (excited.size, float(excited[0])) if excited.size else (0, 0.0)


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300))


# -- sliding_window ---------------------------------------------------------------------------


@pytest.mark.parametrize(("p", "m", "n"), [(5, 3, 25), (3, 2, 1), (7, 2, 40), (2, 4, 7)])
def test_sliding_window_is_the_sum_of_the_last_n_increments(p: int, m: int, n: int) -> None:
    rng = np.random.default_rng(p * 100 + n)
    memory = _window("sliding_window", p, m, n)
    samples = _samples(p, m, 8 * n + 3, seed=n)
    ys = [rng.normal(size=m) for _ in samples]  # inexact data: Z checked on its own
    for k, (phi, y) in enumerate(zip(samples, ys, strict=True), start=1):
        memory.step(phi, y)
        w, z = _brute(samples, ys, k, n, DT)
        assert _relative(memory.W, w) <= ROUNDOFF_RTOL
        assert _relative(memory.Z, z) <= ROUNDOFF_RTOL
        np.testing.assert_array_equal(memory.W, memory.W.T)
        assert memory.filled == min(k, n) and memory.steps == k
    np.testing.assert_allclose(
        memory.eigenvalues, np.linalg.eigvalsh(memory.W), rtol=0, atol=1e-12 * memory.W.max()
    )


def test_sliding_window_drift_does_not_outlive_a_wrap() -> None:
    # A burst 10⁴ times larger enters and leaves the window: subtracting it leaves round-off
    # of its size (~1e-16·1e8) on a W of size ~1; the re-summation every N steps removes it.
    p, m, n = 3, 2, 20
    rng = np.random.default_rng(5)
    memory = _window("sliding_window", p, m, n)
    samples = [rng.normal(size=(p, m)) * (1e4 if 10 <= k < 15 else 1.0) for k in range(6 * n)]
    ys = [np.zeros(m)] * len(samples)
    for k, phi in enumerate(samples, start=1):
        memory.step(phi, np.zeros(m))
        if k >= 3 * n:  # the burst left at step 35, the ring wrapped at step 40
            assert _relative(memory.W, _brute(samples, ys, k, n, DT)[0]) <= ROUNDOFF_RTOL


# -- both: Z = W θ ------------------------------------------------------------------------------


@pytest.mark.parametrize("name", WINDOWS)
def test_exact_data_keep_z_equal_w_theta(name: str) -> None:
    p, m, n = 6, 2, 30
    rng = np.random.default_rng(11)
    theta = rng.normal(size=p) * 3.0
    memory = _window(name, p, m, n)
    for phi in _samples(p, m, 10 * n, seed=2):
        memory.step(phi, phi.T @ theta)
        scale = max(1.0, float(memory.eigenvalues[-1]))
        residual = np.linalg.norm(memory.Z - memory.W @ theta)
        assert residual <= ROUNDOFF_RTOL * scale * (1.0 + np.linalg.norm(theta))


# -- interval_excitation ------------------------------------------------------------------------


@pytest.mark.parametrize(("p", "m", "n"), [(4, 3, 12), (6, 2, 30), (3, 1, 5)])
def test_interval_keeps_the_window_of_largest_lambda_min(p: int, m: int, n: int) -> None:
    rng = np.random.default_rng(7 + p)
    memory = _window("interval_excitation", p, m, n)
    assert isinstance(memory, IntervalExcitation)
    samples = _samples(p, m, 10 * n, seed=p + m)
    ys = [rng.normal(size=m) for _ in samples]
    previous, switches, previous_rank = 0.0, 0, 0
    best_seen = (0, 0.0)
    for k, (phi, y) in enumerate(zip(samples, ys, strict=True), start=1):
        memory.step(phi, y)
        lam_min = float(np.linalg.eigvalsh(memory.W)[0])
        scale = max(1.0, float(memory.eigenvalues[-1]))
        # λ_min of the exposed W never decreases (exactly, in the kept eigenvalues); before
        # a window excites every direction it is 0 up to round-off and the rank grows.
        assert memory.rank >= previous_rank
        previous_rank = memory.rank
        if memory.rank == p:
            assert memory.eigenvalues[0] >= previous
            assert lam_min >= previous - ROUNDOFF_RTOL * scale
            previous = float(memory.eigenvalues[0])
        # The exposed (Z, W) is the brute-force window at the reported instant t_e.
        w_win, z_win = _brute(samples, ys, k, n, DT)
        assert _relative(memory.window_W, w_win) <= ROUNDOFF_RTOL
        assert _relative(memory.window_Z, z_win) <= ROUNDOFF_RTOL
        if memory.switches:
            t_e = memory.last_switch_step
            assert memory.last_switch_time == pytest.approx(t_e * DT)
            w_e, z_e = _brute(samples, ys, t_e, n, DT)
            assert _relative(memory.W, w_e) <= ROUNDOFF_RTOL
            assert _relative(memory.Z, z_e) <= ROUNDOFF_RTOL
            assert memory.best_excitation == memory.eigenvalues[p - memory.rank]
        # ... and it is the most exciting window so far: the brute-force argmax of
        # (rank, smallest excited eigenvalue), which is λ_min once the rank is p.
        best_seen = max(best_seen, _excitation(w_win, memory.rank_threshold))
        assert memory.rank == best_seen[0]
        if memory.rank:
            assert memory.best_excitation == pytest.approx(best_seen[1], rel=0, abs=1e-12 * scale)
        switches += int(memory.switched)
        assert memory.switches == switches
    assert 3 <= switches < len(samples) - n  # the choice was exercised, not always taken


def test_interval_ranks_partial_windows_by_rank_then_weakest_excited_direction() -> None:
    # Span{e1, e2} excited for 3 windows, then only e1, then all three directions weakly.
    p, m, n = 3, 1, 10
    memory = _window("interval_excitation", p, m, n)
    assert memory.rank == 0 and memory.last_switch_time is None
    e = np.eye(p)
    for k in range(30):
        memory.step(e[:, [k % 2]] * 2.0, np.zeros(1))
    assert memory.rank == 2
    kept = memory.W.copy()
    for _ in range(30):
        memory.step(e[:, [0]] * 5.0, np.zeros(1))  # rank 1: never replaces a rank-2 window
    np.testing.assert_array_equal(memory.W, kept)
    assert not memory.switched
    for k in range(30):
        memory.step(e[:, [k % 3]] * 5.0, np.zeros(1))  # rank 3 (λ = 0.75 or 1 ≥ ε)
    assert memory.rank == 3 and memory.switches >= 3
    assert memory.last_switch_time is not None and memory.last_switch_time > 0.6


def test_always_switching_would_fail_the_oracle() -> None:
    # The oracle's monotonicity is not vacuous: the plain window's λ_min does decrease.
    p, m, n = 4, 3, 12
    window = _window("sliding_window", p, m, n)
    minima = []
    for phi in _samples(p, m, 10 * n, seed=p + m):
        window.step(phi, np.zeros(m))
        minima.append(window.eigenvalues[0])
    assert np.any(np.diff(minima[n:]) < 0.0)


# -- refusals, memory ---------------------------------------------------------------------------


@pytest.mark.parametrize("name", WINDOWS)
@pytest.mark.parametrize(
    ("window", "dt", "fragment"),
    [
        (0.0105, 1e-3, "window must be a whole number (≥ 1) of periods dt = 0.001 s"),
        (0.0005, 1e-3, "window must be a whole number (≥ 1) of periods dt = 0.001 s"),
        (0.0, 1e-3, "window must be a finite number > 0"),
        (-2.0, 1e-3, "window must be a finite number > 0"),
        (float("inf"), 1e-3, "window must be a finite number > 0"),
    ],
)
def test_bad_window_is_refused_naming_the_key(
    name: str, window: float, dt: float, fragment: str
) -> None:
    with pytest.raises(ConfigError) as info:
        make_memory(name, 3, dt, CONFIGS[name](window=window))
    message = str(info.value)
    assert f"estimator.{name}.{fragment}" in message
    assert "\n" not in message


@pytest.mark.parametrize("name", WINDOWS)
def test_a_window_within_1e_9_of_whole_periods_is_accepted(name: str) -> None:
    memory = make_memory(name, 2, 1e-3, CONFIGS[name](window=2.0 * (1.0 + 5e-10)))
    assert memory.periods == 2000  # type: ignore[attr-defined]


def test_memory_of_the_state() -> None:
    # Case A: p = 7, m = 2; a 7-DoF arm: p = 50 base parameters, m = 7; τ_d = 3 s, dt = 1 ms.
    memory = make_memory("sliding_window", 7, 1e-3, n_outputs=2)
    assert isinstance(memory, SlidingWindow)
    assert memory.periods == 3000
    assert memory.state.nbytes == state_bytes(7, 2, 3000) == 8 * (121 + 3 + 3000 * 21)
    assert state_bytes(50, 7, 3000) == 8 * (5152 + 3 + 3000 * 400)
    kept = make_memory("interval_excitation", 7, 1e-3, n_outputs=2)  # + W_w, Z_w, 4 entries
    assert kept.state.nbytes == memory.state.nbytes + 8 * (49 + 7 + 4)


# -- closed loop --------------------------------------------------------------------------------


@pytest.mark.parametrize("name", WINDOWS)
def test_case_a_runs_each_window_memory_compiled(name: str) -> None:
    assert name in MEMORIES
    config = load_config(experiment("case_a.toml"))
    setup = prepare(
        with_overrides(
            config,
            **{"simulation.duration": 0.3, "variants": [name], f"estimator.{name}.window": 0.05},
        )
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the compiled path warns about nothing
        result = run_variant(setup, name)
    metrics = result.metrics
    assert metrics.extra["loop"] == "compiled"
    assert metrics.extra["loop_reason"] is None
    assert metrics.status == "ok"
    assert metrics.extra["lre_residual_final"] < LRE_ROUNDOFF * max(1.0, metrics.eigenvalue_max)
    assert setup.config.estimator.settings(name).window == 0.05


@pytest.mark.parametrize("name", WINDOWS)
def test_case_a_refuses_a_window_of_partial_periods(name: str) -> None:
    config = load_config(experiment("case_a.toml"))
    with pytest.raises(ConfigError, match=rf"estimator\.{name}\.window must be a whole number"):
        prepare(with_overrides(config, **{"variants": [name], f"estimator.{name}.window": 1e-4}))
