"""``estimator.eigen_period = N``: the frozen-eigenbasis path's contract, and its refusals.

Exact data: the paper's two-link arm (Table IV's Φ, the tests' oracle) and the shipped
three-link arm (its base regressor) along a smooth trajectory with exact derivatives, so
``y = Φᵀ θ`` holds to round-off and ``Z − W θ`` may only carry round-off. At every
recomputation of the eigendecomposition (steps 1, N + 1, …): W positive semidefinite,
``Z = W θ``, and for ``spectral`` ``λ_max(W) ≤ σ_max + (N + 1) dt g`` (g = the largest
``λ_max(Φ Φᵀ)`` of the run).
"""

from __future__ import annotations

import functools
import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from paper_arm import THETA, phi_transpose
from tolerances import ACCUMULATED_RTOL, PSD_RTOL, ROUNDOFF_RTOL

from arm_clac.cli import main
from arm_clac.memory import MEMORIES, gram_max_eigenvalue
from arm_clac.paths import asset, experiment
from arm_clac.regressor import make_regressor
from arm_clac.robot import load_robot

DT = 1e-3
STEPS = 6000  # 6 s: every spectral direction reaches σ_max and is forgotten
FROZEN = ("spectral", "uniform", "directional", "bounded_gain", "none")


def _trajectory(n: int, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q, q̇, q̈ of a sum of two sinusoids per joint (exact derivatives)."""
    k = np.arange(1, n + 1)
    w1, w2 = 1.3 * k, 2.9 + 0.7 * k
    q = 0.8 * np.sin(w1 * t) + 0.3 * np.sin(w2 * t + k)
    qd = 0.8 * w1 * np.cos(w1 * t) + 0.3 * w2 * np.cos(w2 * t + k)
    qdd = -0.8 * w1**2 * np.sin(w1 * t) - 0.3 * w2**2 * np.sin(w2 * t + k)
    return q, qd, qdd


def _paper_arm() -> tuple[Callable[[float], np.ndarray], np.ndarray]:
    def phi(t: float) -> np.ndarray:
        q, qd, qdd = _trajectory(2, t)
        return np.ascontiguousarray(phi_transpose(q, qd, qd, qdd).T)

    return phi, THETA


def _three_link() -> tuple[Callable[[float], np.ndarray], np.ndarray]:
    regressor = make_regressor(load_robot(asset("three_link_arm.urdf")), "base")

    def phi(t: float) -> np.ndarray:
        q, qd, qdd = _trajectory(3, t)
        return np.ascontiguousarray(np.asarray(regressor(q, qd, qd, qdd)).T)

    return phi, np.asarray(regressor.theta_true)


ARMS = {"paper_arm": _paper_arm, "three_link": _three_link}


@functools.cache
def _run(name: str, arm: str, period: int) -> dict[str, float]:
    """Step ``name`` with exact data; the worst contract figures over the recomputations."""
    phi_of, theta = ARMS[arm]()
    p, m = phi_of(0.0).shape
    memory = MEMORIES[name](p, DT, None, 0.01, m, period)
    worst = {"psd": 0.0, "lre": 0.0, "bound": -np.inf, "quotients": 0.0, "lam_max": 0.0}
    gram = 0.0
    basis = memory.eigenvectors.copy()
    for k in range(STEPS):
        phi = phi_of(k * DT)
        gram = max(gram, gram_max_eigenvalue(phi))
        memory.step(phi, phi.T @ theta)
        lam, w = memory.eigenvalues, memory.W
        scale = max(1.0, float(np.abs(w).max()))
        if (memory.steps - 1) % period == 0:  # just recomputed: λ are W's eigenvalues
            basis = memory.eigenvectors.copy()
            worst["psd"] = min(worst["psd"], lam.min() / max(1.0, lam.max()))
            lre = np.linalg.norm(memory.Z - w @ theta) / (scale * np.linalg.norm(theta))
            worst["lre"] = max(worst["lre"], lre)
            worst["lam_max"] = max(worst["lam_max"], lam.max())
            if name == "spectral":
                sigma_max = memory.config.sigma_max
                bound = sigma_max + (period + 1) * DT * gram
                worst["bound"] = max(worst["bound"], lam.max() - bound)
        elif k % 7 == 0:  # frozen (checked every 7th step): V kept, λ the quotients v_kᵀ W v_k
            assert np.array_equal(memory.eigenvectors, basis)
            quotients = np.einsum("ik,ij,jk->k", basis, w, basis)
            worst["quotients"] = max(worst["quotients"], np.abs(quotients - lam).max() / scale)
    return worst


@pytest.mark.parametrize("arm", sorted(ARMS))
@pytest.mark.parametrize("period", [5, 20])
@pytest.mark.parametrize("name", FROZEN)
def test_frozen_basis_keeps_w_psd_z_exact_and_tracks_the_quotients(
    name: str, arm: str, period: int
) -> None:
    worst = _run(name, arm, period)
    # PSD_RTOL: an eigh of a PSD matrix returns eigenvalues ≥ −(a few ulp)·λ_max.
    assert worst["psd"] >= -PSD_RTOL
    # ACCUMULATED_RTOL: Z − W θ carries only the round-off of 6000 steps (N = 1's, below).
    assert worst["lre"] <= ACCUMULATED_RTOL
    # ACCUMULATED_RTOL: the quotients are updated over up to N − 1 steps, not recomputed.
    assert worst["quotients"] <= ACCUMULATED_RTOL
    assert worst["lam_max"] > 1.0  # the data excited W (the checks are not vacuous)


@pytest.mark.parametrize("arm", sorted(ARMS))
@pytest.mark.parametrize("period", [1, 5, 20])
def test_spectral_bound_holds_at_each_recomputation(arm: str, period: int) -> None:
    worst = _run("spectral", arm, period)
    # ROUNDOFF_RTOL·σ_max: the bound is an inequality of exact arithmetic.
    assert worst["bound"] <= ROUNDOFF_RTOL * 10.0
    assert worst["lam_max"] > 9.0  # forgetting was active (σ_max = 10 reached)


def test_n_equal_1_ignores_the_frozen_path() -> None:
    """N = 1 decomposes every step: λ ascending eigenvalues of W after each one."""
    phi_of, theta = _paper_arm()
    exact = MEMORIES["spectral"](7, DT, None, 0.01, 2, 1)
    frozen = MEMORIES["spectral"](7, DT, None, 0.01, 2, 5)
    for k in range(2000):
        phi = phi_of(k * DT)
        exact.step(phi, phi.T @ theta)
        frozen.step(phi, phi.T @ theta)
        np.testing.assert_allclose(
            exact.eigenvalues, np.linalg.eigvalsh(exact.W), atol=ROUNDOFF_RTOL * 10
        )
    # the frozen run differs (it is a different discretisation), but not by much
    assert not np.array_equal(exact.W, frozen.W)
    np.testing.assert_allclose(frozen.W, exact.W, rtol=0, atol=1e-2 * np.abs(exact.W).max())


def _config(tmp_path: Path, line: str) -> Path:
    text = experiment("case_a.toml").read_text()
    path = tmp_path / "case.toml"
    path.write_text(text.replace("[estimator]\n", f"[estimator]\n{line}\n", 1))
    return path


@pytest.mark.parametrize(
    ("line", "variant", "fragment"),
    [
        ("eigen_period = 0", "spectral", "estimator.eigen_period must be a whole number >= 1"),
        ("eigen_period = 1.5", "spectral", "estimator.eigen_period must be a whole number >= 1"),
        ('eigen_period = "x"', "spectral", "estimator.eigen_period must be a whole number >= 1"),
        ("eigen_period = 5", "periodic", "must be 1 for the periodic memory"),
        ("eigen_period = 5", "history_stack", "must be 1 for the history_stack memory"),
        ("eigen_period = 5", "drem", "must be 1 for the drem law"),
    ],
)
def test_bad_eigen_period_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], line: str, variant: str, fragment: str
) -> None:
    out = tmp_path / "out"
    argv = ["case-a", "--config", str(_config(tmp_path, line)), "--out", str(out)]
    assert main([*argv, "--variants", variant, "--duration", "0.01", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1
    assert not out.exists()


@pytest.mark.parametrize("value", ["0", "1.5", "x", "1,-2"])
def test_bench_refuses_a_bad_eigen_period(capsys: pytest.CaptureFixture[str], value: str) -> None:
    assert main(["bench", "--eigen-period", value, "--duration", "0.01", "--repeat", "1"]) == 2
    err = capsys.readouterr().err
    assert "--eigen-period must be whole numbers >= 1" in err and err.count("\n") == 1


def test_memory_refuses_frozen_basis_it_cannot_run() -> None:
    from arm_clac.errors import ConfigError

    for cls in MEMORIES.values():
        if not cls.frozen_basis:
            with pytest.raises(ConfigError, match="must be 1 for the"):
                cls(3, DT, None, 0.01, 1, 2)
    assert {n for n, c in MEMORIES.items() if c.frozen_basis} == set(FROZEN)


def test_bench_runs_each_eigen_period(capsys: pytest.CaptureFixture[str]) -> None:
    args = ["bench", "--duration", "0.05", "--repeat", "1", "--variants", "spectral"]
    assert main([*args, "--eigen-period", "1,5", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [d["eigen_period"] for d in data] == [1, 5]
    assert all(d["runs"]["spectral"]["status"] == "ok" for d in data)


def test_semi_implicit_solve_is_refined_against_w_itself() -> None:
    """With a frozen basis V diag(λ) Vᵀ ≠ W; the refined θ̂⁺ solves (I + dt γ k_θ W) θ̂⁺ = rhs."""
    from arm_clac.laws import AdaptiveLawConfig, CompositeAdaptiveLaw

    phi_of, theta = _paper_arm()
    memory = MEMORIES["spectral"](7, DT, None, 0.01, 2, 20)
    for k in range(3010):  # step 3010: 9 steps after the decomposition of step 3001
        phi = phi_of(k * DT)
        memory.step(phi, 1.1 * (phi.T @ theta))  # θ·1.1: Z ≠ W θ̂ for θ̂ = θ
    w = memory.W
    assert not np.allclose(
        memory.eigenvectors.T @ w @ memory.eigenvectors, np.diag(memory.eigenvalues), atol=1e-6
    )
    config = AdaptiveLawConfig(gamma=50.0, k_theta=10.0, mu=1.0, discretisation="semi-implicit")
    law = CompositeAdaptiveLaw(7, DT, config, theta)
    new = law.step(np.zeros(7), memory).copy()
    gain = DT * 50.0 * 10.0
    rhs = theta + gain * memory.Z  # at full rank W⊥ = 0
    assert memory.rank == 7
    exact = np.linalg.solve(np.eye(7) + gain * w, rhs)
    # ROUNDOFF_RTOL·10: conjugate gradients stop at ‖r‖ ≤ 1e-14 ‖rhs‖, and I + dt γ k_θ W
    # is well conditioned here (cond ≈ 6), so θ̂⁺ is exact to ~1e-13 relative.
    np.testing.assert_allclose(new, exact, rtol=0, atol=ROUNDOFF_RTOL * 10 * np.abs(exact).max())
