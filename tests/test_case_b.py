"""Case B (paper §IV-B): the derived limits, the LRE invariants in closed loop, config, CLI."""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from arm_clac.adaptive_law import AdaptiveLawConfig
from arm_clac.cases.case_b import (
    CaseBConfig,
    CaseBRun,
    config_from_mapping,
    figure_name,
    regressor,
    simulate_case_b,
    simulate_run,
)
from arm_clac.cli import main
from arm_clac.config import load_toml
from arm_clac.errors import ConfigError
from arm_clac.estimators import regressor_gram_max_eigenvalue
from arm_clac.paths import experiment

# Acceptance tolerances of the issue (paper's derived limits).
THETA_TOL = 0.02
"""max |θ̂(40 s) − θ̂_∞| per component."""
NULL_SPACE_TOL = 1e-3
"""sin of the angle between the final N[W] and span{[1, −1, 0]}."""
TRACKING_TOL = 1e-3
"""max |e| over the last 10 s."""
SHORT = 0.2
"""Duration [s] of the CLI smoke runs."""

THETA = np.array([1.0, 2.0, -1.0])
THETA_B2 = np.array([1.5, 1.5, -1.0])  # paper eq. simu_eq_1
NULL_B2 = np.array([1.0, -1.0, 0.0]) / math.sqrt(2.0)


@pytest.fixture(scope="module")
def runs() -> dict[str, CaseBRun]:
    return simulate_case_b(CaseBConfig())  # the paper's 40 s, both runs


def _last_10s(run: CaseBRun) -> np.ndarray:
    t = run.trace.time
    return run.trace["e"][t >= t[-1] - 10.0]


def test_runs_are_the_papers(runs: dict[str, CaseBRun]) -> None:
    assert list(runs) == ["B.I", "B.II"]
    for run in runs.values():
        assert run.metrics.status == "ok"
        assert run.trace.time[-1] == pytest.approx(40.0)
        assert len(run.trace) == 40001
    assert runs["B.I"].metrics.extra["initial_state"] == [0.5, 1.5, 0.5]
    assert runs["B.II"].metrics.extra["initial_state"] == [2.0, 2.0, 0.5]
    np.testing.assert_array_equal(runs["B.II"].trace["x"][0], [2.0, 2.0, 0.5])


def test_b1_estimate_converges_to_theta(runs: dict[str, CaseBRun]) -> None:
    run = runs["B.I"]
    assert np.max(np.abs(run.trace["theta_hat"][-1] - THETA)) <= THETA_TOL
    assert run.metrics.rank_final == 3
    assert run.null_space.shape == (3, 0)


def test_b2_estimate_converges_to_the_derived_limit(runs: dict[str, CaseBRun]) -> None:
    run = runs["B.II"]
    theta_hat = run.trace["theta_hat"][-1]
    assert np.max(np.abs(theta_hat - THETA_B2)) <= THETA_TOL
    assert run.null_space.shape == (3, 1)
    n = run.null_space[:, 0]
    assert np.linalg.norm(n - (n @ NULL_B2) * NULL_B2) <= NULL_SPACE_TOL
    unexcited = run.null_space @ (run.null_space.T @ (THETA - theta_hat))
    assert np.max(np.abs(unexcited - np.array([-0.5, 0.5, 0.0]))) <= THETA_TOL
    extra = run.metrics.extra
    np.testing.assert_allclose(extra["theta_hat_predicted"], THETA_B2, atol=1e-9)
    np.testing.assert_allclose(extra["unexcited_parameter_error"], unexcited, atol=1e-12)


def test_b2_states_stay_equal(runs: dict[str, CaseBRun]) -> None:
    x = runs["B.II"].trace["x"]
    np.testing.assert_allclose(x[:, 0], x[:, 1], atol=1e-12)


@pytest.mark.parametrize("name", ["B.I", "B.II"])
def test_tracking_error_small_over_last_10s(runs: dict[str, CaseBRun], name: str) -> None:
    e = _last_10s(runs[name])
    assert np.max(np.abs(e)) < TRACKING_TOL
    assert runs[name].metrics.extra["tracking_error_max_last_10s"] == np.max(np.abs(e))


@pytest.mark.parametrize("name", ["B.I", "B.II"])
def test_lre_invariants_in_closed_loop(runs: dict[str, CaseBRun], name: str) -> None:
    trace = runs[name].trace
    lam = trace["eigenvalues"]
    dt = trace.dt
    gram = np.array([regressor_gram_max_eigenvalue(regressor(x)) for x in trace["x"]])
    # λ_max(W_k) ≤ σ_max + dt · max_{j<k} λ_max(φ_j φ_jᵀ), and W PSD.
    bound = 10.0 + dt * np.maximum.accumulate(np.concatenate([[0.0], gram[:-1]]))
    assert np.all(lam[:, -1] <= bound * (1.0 + 1e-12))
    assert np.all(lam[:, 0] >= -1e-12 * np.maximum(1.0, lam[:, -1]))
    assert np.all(np.diff(trace["rank"][:, 0]) >= 0)
    assert lam[:, -1].max() > 9.0  # forgetting was needed and active
    w = runs[name].excitation_matrix
    np.testing.assert_array_equal(w, w.T)


def test_lyapunov_signal(runs: dict[str, CaseBRun]) -> None:
    trace = runs["B.I"].trace
    e = trace["e"]
    np.testing.assert_allclose(trace["lyapunov"][:, 0], 0.5 * np.sum(e * e, axis=1), rtol=1e-12)
    assert np.all(trace["lyapunov"][:, 1] >= trace["lyapunov"][:, 0])
    assert trace["lyapunov"][-1, 1] < 1e-3 * trace["lyapunov"][0, 1]


def test_same_config_same_trajectory() -> None:
    cfg = CaseBConfig(duration=0.5)
    a = simulate_run(cfg, "B.I", (0.5, 1.5, 0.5))
    b = simulate_run(cfg, "B.I", (0.5, 1.5, 0.5))
    for name in a.trace.signals:
        np.testing.assert_array_equal(a.trace[name], b.trace[name])


def test_divergence_is_recorded_not_raised() -> None:
    # dt γ k_θ λ_max(W) ≫ 2: the explicit θ̂ update is unstable once W has grown.
    law = AdaptiveLawConfig(gamma=0.05, k_theta=1e5, mu=5.0)
    run = simulate_run(CaseBConfig(duration=2.0, adaptive_law=law), "B.I", (0.5, 1.5, 0.5))
    assert run.metrics.status == "diverged"
    assert run.metrics.divergence_time is not None and 0 < run.metrics.divergence_time < 2.0
    assert len(run.trace) == round(run.metrics.divergence_time / 1e-3)
    for name in run.trace.signals:
        assert np.all(np.isfinite(run.trace[name])), name


def test_shipped_toml_is_the_default_config() -> None:
    assert config_from_mapping(load_toml(experiment("case_b.toml"))) == CaseBConfig()


@pytest.mark.parametrize(
    ("data", "fragment"),
    [
        ({"estimator": {"sigma_min": 10.0, "sigma_max": 5.0}}, "estimator.sigma_min must be <"),
        ({"adaptive_law": {"gamma": -0.05}}, "adaptive_law.gamma must be a finite number > 0"),
        ({"k_e": -5.0}, "k_e must be a finite number > 0"),
        (
            {"variant": "spectal"},
            "unknown variant 'spectal'; choose one of: none, periodic, spectral, uniform",
        ),
        ({"dt": 0.0}, "dt must be a finite number > 0"),
        ({"estimator": {"rank_threshold": 0}}, "estimator.rank_threshold must be"),
        ({"initial_states": [[0.5, 1.5, 0.5]]}, "initial_states must have one entry per run"),
        ({"variant": "uniform", "dt": 0.5, "duration": 1.0}, "forgetting_rate·dt must be < 1"),
        ({"sigma_min": 5.0}, "unknown key 'sigma_min'"),
    ],
)
def test_bad_config_is_refused_naming_the_field(data: dict, fragment: str) -> None:
    with pytest.raises(ConfigError) as info:
        config_from_mapping(data)
    assert fragment in str(info.value)


# -- CLI ------------------------------------------------------------------------------------


def test_cli_writes_every_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from arm_clac.recorder import read_recording

    out = tmp_path / "run"
    assert main(["case-b", "--out", str(out), "--duration", str(SHORT)]) == 0
    stdout = capsys.readouterr().out
    assert "B.I" in stdout and "B.II" in stdout and f"wrote {out}" in stdout
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["metrics.json", "case_b.rrd", "config.toml", figure_name("B.I"), figure_name("B.II")]
    )
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["experiment"] == "case_b"
    assert metrics["duration"] == pytest.approx(SHORT)
    assert list(metrics["runs"]) == ["B.I", "B.II"]
    assert tomllib.loads((out / "config.toml").read_text())["duration"] == SHORT
    resolved = config_from_mapping(tomllib.loads((out / "config.toml").read_text()))
    assert resolved == CaseBConfig(duration=SHORT)
    recorded = read_recording(out / "case_b.rrd")
    assert list(recorded) == ["B.I", "B.II"]
    for name in ("x", "e", "theta_hat", "eigenvalues", "rank", "lyapunov"):
        assert len(recorded["B.II"][name]) == round(SHORT / 1e-3) + 1
    for png in (figure_name("B.I"), figure_name("B.II")):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    "argv",
    [
        ["--set", "estimator.sigma_min=20"],
        ["--set", "adaptive_law.k_theta=-1"],
        ["--set", "variant=spectal"],
        ["--set", "dt=0"],
        ["--duration", "0"],
        ["--set", "nonsense"],
    ],
)
def test_cli_bad_config_exits_2_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    out = tmp_path / "run"
    assert main(["case-b", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith("arm-clac case-b: error: ")
    assert list(tmp_path.iterdir()) == []


def test_cli_bad_config_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[estimator]\nsigma_min = 12.0\nsigma_max = 10.0\n")
    out = tmp_path / "run"
    assert main(["case-b", "--config", str(cfg), "--out", str(out)]) == 2
    assert "estimator.sigma_min must be < estimator.sigma_max" in capsys.readouterr().err
    assert not out.exists()


def test_cli_refuses_a_non_empty_out_unless_overwrite(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert main(["case-b", "--out", str(out), "--duration", str(SHORT)]) == 2
    assert "not empty" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]
    assert (
        main(["case-b", "--out", str(out), "--duration", str(SHORT), "--overwrite", "--quiet"]) == 0
    )
    assert capsys.readouterr().out.strip() == f"wrote {out}"
    assert (out / "metrics.json").is_file() and not (out / "keep.txt").exists()
