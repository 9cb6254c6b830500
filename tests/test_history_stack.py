"""The ``history_stack`` memory: oracles of Chowdhary & Johnson's singular-value-maximising stack.

W and Z are rebuilt here from the stored samples, each replacement from a brute-force search
over the slots; the closed loop of Case A runs it on the compiled path.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from tolerances import ACCUMULATED_RTOL, ROUNDOFF_RTOL

from arm_clac.comparison import load_config, prepare, run_variant, with_overrides
from arm_clac.errors import ConfigError
from arm_clac.memory import HistoryStack, HistoryStackConfig, make_memory
from arm_clac.paths import experiment

P, M, N, DT = 5, 2, 8, 0.01
WINDOW = HistoryStackConfig().window


def _stack(size: int = N, **changes: object) -> HistoryStack:
    config = HistoryStackConfig(size=size, **{"record_interval": 0.0, **changes})  # type: ignore[arg-type]
    memory = make_memory("history_stack", P, DT, config, n_outputs=M)
    assert isinstance(memory, HistoryStack)
    return memory


def _sums(memory: HistoryStack) -> tuple[np.ndarray, np.ndarray]:
    """Brute-force ``c Σ_j Φ_j Φ_jᵀ`` and ``c Σ_j Φ_j y_j`` over the stored entries."""
    scale = memory.config.window / memory.capacity
    phis = memory.stack_regressors
    return scale * np.einsum("kia,kja->ij", phis, phis), scale * memory.stack_outputs.sum(0)


def _random_run(memory: HistoryStack, steps: int, seed: int = 4):
    """Step with exact random samples; yield (memory, θ) after every step."""
    rng = np.random.default_rng(seed)
    theta = rng.normal(size=P) * 2
    for _ in range(steps):
        phi = rng.normal(size=(P, M)) * rng.uniform(0.2, 3.0)
        memory.step(phi, phi.T @ theta)
        yield memory, theta


def test_lambda_min_never_decreases_once_the_stack_is_full() -> None:
    memory = _stack()
    previous, full_at = -np.inf, None
    for k, (mem, _) in enumerate(_random_run(memory, 600), start=1):
        assert mem.stack_size <= N
        lam_min = float(mem.eigenvalues[0])
        if mem.stack_size == N:
            full_at = full_at or k
            assert lam_min >= previous - ROUNDOFF_RTOL * max(1.0, float(mem.eigenvalues[-1]))
            previous = lam_min
    assert full_at == N  # every random sample is different enough: appended until full
    assert memory.replacements > 10  # the oracle saw replacements, not a frozen stack
    assert memory.rank == P


def test_w_and_z_are_the_sums_over_the_stored_entries_and_z_is_w_theta() -> None:
    memory = _stack()
    for mem, theta in _random_run(memory, 300, seed=11):
        w, z = _sums(mem)
        scale = max(1.0, float(np.abs(w).max()))
        np.testing.assert_allclose(mem.W, w, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(mem.Z, z, rtol=0, atol=1e-12 * scale)
        np.testing.assert_array_equal(mem.W, mem.W.T)
        residual = np.linalg.norm(mem.Z - mem.W @ theta)
        assert residual <= ACCUMULATED_RTOL * scale * (1.0 + np.linalg.norm(theta))
        np.testing.assert_allclose(mem.eigenvalues, np.linalg.eigvalsh(w), atol=1e-12 * scale)


def test_a_replacement_takes_the_slot_that_maximises_lambda_min() -> None:
    memory = _stack()
    rng = np.random.default_rng(5)
    theta = rng.normal(size=P)
    checked = 0
    for _ in range(400):
        phi = rng.normal(size=(P, M)) * rng.uniform(0.2, 3.0)
        before = memory.stack_regressors
        lam_min = float(memory.eigenvalues[0])
        full = memory.stack_size == N
        memory.step(phi, phi.T @ theta)
        if not full:
            continue
        scale = WINDOW / N
        trials = [
            np.linalg.eigvalsh(
                scale * (np.einsum("kia,kja->ij", before, before) - b @ b.T + phi @ phi.T)
            )[0]
            for b in before
        ]
        best = int(np.argmax(trials))
        after = memory.stack_regressors
        if trials[best] > lam_min * (1 + 1e-9):
            np.testing.assert_array_equal(after[best], phi)  # that slot, and only it
            assert sum(not np.array_equal(a, b) for a, b in zip(after, before, strict=True)) == 1
            assert memory.last_recorded == best
            checked += 1
        elif trials[best] < lam_min * (1 - 1e-9):
            np.testing.assert_array_equal(after, before)  # kept: no slot improves λ_min
    assert checked > 10


def test_only_sufficiently_different_samples_are_recorded() -> None:
    memory = _stack(difference=0.1)
    phi = np.arange(1.0, P * M + 1).reshape(P, M)
    for _ in range(5):
        memory.step(phi, np.ones(M))
    assert memory.stack_size == 1 and memory.steps == 5
    close = phi * 1.2  # ‖ΔΦ‖²/‖Φ‖² = 0.04/1.44 < 0.1
    memory.step(close, np.ones(M))
    assert memory.stack_size == 1
    far = phi.copy()
    far[0, 0] += 0.5 * np.linalg.norm(phi)  # ‖ΔΦ‖²/‖Φ‖² ≈ 0.25/1.25 > 0.1
    memory.step(far, np.ones(M))
    assert memory.stack_size == 2 and memory.last_recorded == 1
    memory.step(np.zeros((P, M)), np.zeros(M))  # a zero regressor is never recorded
    assert memory.stack_size == 2


def test_candidates_are_taken_every_record_interval() -> None:
    memory = _stack(size=20, record_interval=5 * DT)
    rng = np.random.default_rng(0)
    for k in range(1, 23):
        memory.step(rng.normal(size=(P, M)), np.zeros(M))
        assert memory.stack_size == (k - 1) // 5 + 1  # steps 1, 6, 11, 16, 21


def test_default_size_is_three_p() -> None:
    assert make_memory("history_stack", 7, 1e-3).capacity == 21


@pytest.mark.parametrize(
    ("build", "fragment"),
    [
        (lambda: _stack(size=P - 1), "estimator.history_stack.size must be >= p = 5"),
        (lambda: HistoryStackConfig(size=-1), "estimator.history_stack.size must be in [0, ∞]"),
        (
            lambda: HistoryStackConfig(size=2.5),  # type: ignore[arg-type]
            "estimator.history_stack.size must be an integer",
        ),
        (
            lambda: HistoryStackConfig(difference=-0.1),
            "estimator.history_stack.difference must be a finite number >= 0",
        ),
        (
            lambda: HistoryStackConfig(record_interval=-1.0),
            "estimator.history_stack.record_interval must be a finite number >= 0",
        ),
        (
            lambda: HistoryStackConfig(window=0.0),
            "estimator.history_stack.window must be a finite number > 0",
        ),
    ],
)
def test_bad_settings_are_refused_in_one_line_naming_the_key(build, fragment: str) -> None:
    with pytest.raises(ConfigError) as info:
        build()
    assert fragment in str(info.value)
    assert "\n" not in str(info.value)


def test_case_a_runs_the_history_stack_compiled() -> None:
    config = load_config(experiment("case_a.toml"))
    setup = prepare(with_overrides(config, **{"simulation.duration": 2.0}))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the compiled path warns about nothing
        result = run_variant(setup, "history_stack")
    metrics = result.metrics
    assert metrics.extra["loop"] == "compiled"
    assert metrics.extra["loop_reason"] is None
    assert metrics.status == "ok"
    assert metrics.extra["lre_residual_final"] < 1e-10 * max(1.0, metrics.eigenvalue_max)
    assert metrics.eigenvalue_min_final > 0.0


def test_a_regressor_wider_than_m_is_refused_a_narrower_one_is_zero_padded() -> None:
    memory = _stack()
    with pytest.raises(ValueError, match="more columns than n_outputs"):
        memory.step(np.ones((P, M + 1)), np.ones(M + 1))
    assert memory.steps == 0
    phi = np.arange(1.0, P + 1)
    memory.step(phi, 2.0)
    np.testing.assert_array_equal(memory.stack_regressors[0], np.c_[phi, np.zeros(P)])
    np.testing.assert_allclose(memory.W, WINDOW / N * np.outer(phi, phi), rtol=1e-15)
