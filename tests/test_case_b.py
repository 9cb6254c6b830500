"""Case B (paper §IV-B): the derived limits, the LRE invariants in closed loop, config, CLI."""

from __future__ import annotations

import dataclasses
import json
import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest
from tolerances import (
    CASE_B_LYAPUNOV_DECAY,
    CASE_B_NULL_SPACE_TOL,
    CASE_B_THETA_ATOL,
    CASE_B_TRACKING_TOL,
    PARAM_ATOL,
    PSD_RTOL,
    ROUNDOFF_RTOL,
    STATE_ATOL,
)

from arm_clac.cases import figure_name
from arm_clac.cases.case_b import CaseBConfig, config_from_mapping, simulate_case_b
from arm_clac.cases.case_b.simulation import CaseBRun, regressor, simulate_run
from arm_clac.cli import main
from arm_clac.config import load_toml, to_mapping
from arm_clac.errors import ConfigError
from arm_clac.laws import AdaptiveLawConfig
from arm_clac.memory import MEMORIES, gram_max_eigenvalue
from arm_clac.paths import experiment

SHORT = 0.2
"""Duration [s] of the CLI smoke runs."""
SIGMA_MAX = 10.0
"""σ_max of the shipped ``[estimator.spectral]``."""

THETA = np.array([1.0, 2.0, -1.0])
THETA_B2 = np.array([1.5, 1.5, -1.0])  # paper eq. simu_eq_1
NULL_B2 = np.array([1.0, -1.0, 0.0]) / math.sqrt(2.0)
B1_STATE = (0.5, 1.5, 0.5)


def _effective(config: CaseBConfig) -> CaseBConfig:
    """``config`` with every memory's settings explicit (a missing table means its defaults)."""
    est = config.estimator
    return dataclasses.replace(
        config, estimator=est.replace(**{name: est.settings(name) for name in MEMORIES})
    )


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
    assert np.max(np.abs(run.trace["theta_hat"][-1] - THETA)) <= CASE_B_THETA_ATOL
    assert run.metrics.rank_final == 3
    assert run.null_space.shape == (3, 0)


def test_b2_estimate_converges_to_the_derived_limit(runs: dict[str, CaseBRun]) -> None:
    run = runs["B.II"]
    theta_hat = run.trace["theta_hat"][-1]
    assert np.max(np.abs(theta_hat - THETA_B2)) <= CASE_B_THETA_ATOL
    assert run.null_space.shape == (3, 1)
    n = run.null_space[:, 0]
    assert np.linalg.norm(n - (n @ NULL_B2) * NULL_B2) <= CASE_B_NULL_SPACE_TOL
    unexcited = run.null_space @ (run.null_space.T @ (THETA - theta_hat))
    assert np.max(np.abs(unexcited - np.array([-0.5, 0.5, 0.0]))) <= CASE_B_THETA_ATOL
    extra = run.metrics.extra
    np.testing.assert_allclose(extra["theta_hat_predicted"], THETA_B2, rtol=0, atol=PARAM_ATOL)
    np.testing.assert_allclose(
        extra["unexcited_parameter_error"], unexcited, rtol=0, atol=PARAM_ATOL
    )


def test_b2_states_stay_equal(runs: dict[str, CaseBRun]) -> None:
    x = runs["B.II"].trace["x"]
    np.testing.assert_allclose(x[:, 0], x[:, 1], rtol=0, atol=STATE_ATOL)


@pytest.mark.parametrize("name", ["B.I", "B.II"])
def test_tracking_error_small_over_last_10s(runs: dict[str, CaseBRun], name: str) -> None:
    e = _last_10s(runs[name])
    assert np.max(np.abs(e)) < CASE_B_TRACKING_TOL
    assert runs[name].metrics.extra["tracking_error_max_last_10s"] == np.max(np.abs(e))


@pytest.mark.parametrize("name", ["B.I", "B.II"])
def test_lre_invariants_in_closed_loop(runs: dict[str, CaseBRun], name: str) -> None:
    trace = runs[name].trace
    lam = trace["eigenvalues"]
    dt = trace.dt
    gram = np.array([gram_max_eigenvalue(regressor(x)) for x in trace["x"]])
    # λ_max(W_k) ≤ σ_max + dt · max_{j<k} λ_max(φ_j φ_jᵀ), and W PSD.
    bound = SIGMA_MAX + dt * np.maximum.accumulate(np.concatenate([[0.0], gram[:-1]]))
    assert np.all(lam[:, -1] <= bound * (1.0 + ROUNDOFF_RTOL))
    assert np.all(lam[:, 0] >= -PSD_RTOL * np.maximum(1.0, lam[:, -1]))
    assert np.all(np.diff(trace["rank"][:, 0]) >= 0)
    assert lam[:, -1].max() > 0.9 * SIGMA_MAX  # forgetting was needed and active
    w = runs[name].excitation_matrix
    np.testing.assert_array_equal(w, w.T)


def test_lyapunov_signal(runs: dict[str, CaseBRun]) -> None:
    trace = runs["B.I"].trace
    e = trace["e"]
    np.testing.assert_allclose(
        trace["lyapunov"][:, 0], 0.5 * np.sum(e * e, axis=1), rtol=ROUNDOFF_RTOL
    )
    assert np.all(trace["lyapunov"][:, 1] >= trace["lyapunov"][:, 0])
    assert trace["lyapunov"][-1, 1] < CASE_B_LYAPUNOV_DECAY * trace["lyapunov"][0, 1]


def test_same_config_same_trajectory() -> None:
    cfg = CaseBConfig(duration=0.5)
    a = simulate_run(cfg, "B.I", B1_STATE)
    b = simulate_run(cfg, "B.I", B1_STATE)
    for name in a.trace.signals:
        np.testing.assert_array_equal(a.trace[name], b.trace[name])


def test_divergence_is_recorded_not_raised() -> None:
    # dt γ k_θ λ_max(W) ≫ 2: the explicit θ̂ update is unstable once W has grown.
    law = AdaptiveLawConfig(gamma=0.05, k_theta=1e5, mu=5.0)
    run = simulate_run(CaseBConfig(duration=2.0, adaptive_law=law), "B.I", B1_STATE)
    assert run.metrics.status == "diverged"
    assert run.metrics.divergence_time is not None and 0 < run.metrics.divergence_time < 2.0
    assert len(run.trace) == round(run.metrics.divergence_time / 1e-3)
    for name in run.trace.signals:
        assert np.all(np.isfinite(run.trace[name])), name


def test_shipped_toml_is_the_default_config() -> None:
    shipped = config_from_mapping(load_toml(experiment("case_b.toml")))
    assert _effective(shipped) == _effective(CaseBConfig())
    assert set(shipped.estimator.memories) == {"spectral", "uniform", "periodic"}


# -- Remark 7's noise floor -----------------------------------------------------------------


def _law(noise_floor: float) -> AdaptiveLawConfig:
    law = CaseBConfig().adaptive_law
    return dataclasses.replace(law, noise_floor=noise_floor)


@pytest.mark.parametrize("variant", ["spectral", "uniform"])
def test_noise_floor_acts_on_the_composite_law(variant: str) -> None:
    """``adaptive_law.noise_floor`` > 0 drops weak directions of W from the composite term."""

    def run(noise_floor: float) -> CaseBRun:
        cfg = CaseBConfig(duration=1.0, variant=variant, adaptive_law=_law(noise_floor))
        return simulate_run(cfg, "B.I", B1_STATE)

    default = simulate_run(CaseBConfig(duration=1.0, variant=variant), "B.I", B1_STATE)
    on_floor = 1.0
    off, on = run(0.0), run(on_floor)
    assert CaseBConfig().adaptive_law.noise_floor == 0.0
    np.testing.assert_array_equal(off.trace["theta_hat"], default.trace["theta_hat"])
    assert on.metrics.status == "ok"
    # The floor lies above an excited direction of W (λ ≥ ε), not only above N[W].
    lam, eps = off.trace["eigenvalues"][-1], CaseBConfig().estimator.rank_threshold
    assert np.any((lam >= eps) & (lam < on_floor))
    theta_off, theta_on = off.trace["theta_hat"], on.trace["theta_hat"]
    # Both start at θ̂(0) and take the same first step (W = 0 there, the composite term is 0).
    np.testing.assert_array_equal(theta_on[:2], theta_off[:2])
    assert np.max(np.abs(theta_on[-1] - theta_off[-1])) > CASE_B_THETA_ATOL


def test_noise_floor_in_the_resolved_config() -> None:
    from arm_clac.commands.case_b import resolve_config

    cfg = resolve_config(None, ["adaptive_law.noise_floor=0.5"])
    assert cfg.adaptive_law == _law(0.5)  # the shipped gains, the floor overridden
    assert to_mapping(cfg)["adaptive_law"]["noise_floor"] == 0.5


def test_a_partial_adaptive_law_table_keeps_the_case_defaults() -> None:
    cfg = config_from_mapping({"adaptive_law": {"noise_floor": 0.5}})
    assert cfg.adaptive_law == _law(0.5)


@pytest.mark.parametrize("value", [-1.0, math.nan, math.inf])
def test_bad_noise_floor_is_refused_naming_the_key(value: float) -> None:
    with pytest.raises(ConfigError) as info:
        config_from_mapping({"adaptive_law": {"noise_floor": value}})
    message = str(info.value)
    assert "adaptive_law.noise_floor must be a finite number >= 0" in message
    assert len(message.splitlines()) == 1


def test_cli_refuses_a_negative_noise_floor(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert main(["case-b", "--out", str(out), "--set", "adaptive_law.noise_floor=-1"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith("arm-clac case-b: error: ")
    assert "adaptive_law.noise_floor" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("data", "fragment"),
    [
        (
            {"estimator": {"spectral": {"sigma_min": 10.0, "sigma_max": 5.0}}},
            "estimator.spectral.sigma_min must be < estimator.spectral.sigma_max",
        ),
        (
            {"estimator": {"sigma_min": 10.0}},  # the old flat layout
            "unknown key 'estimator.sigma_min'",
        ),
        (
            {"estimator": {"spectral": {"sigmamax": 1.0}}},
            "unknown key 'estimator.spectral.sigmamax'",
        ),
        ({"adaptive_law": {"gamma": -0.05}}, "adaptive_law.gamma must be a finite number > 0"),
        ({"k_e": -5.0}, "k_e must be a finite number > 0"),
        (
            {"variant": "spectal"},
            "unknown variant 'spectal'; choose one of: ",
        ),
        ({"dt": 0.0}, "dt must be a finite number > 0"),
        ({"estimator": {"rank_threshold": 0}}, "estimator.rank_threshold must be"),
        ({"initial_states": [[0.5, 1.5, 0.5]]}, "initial_states must have one entry per run"),
        (
            {"variant": "uniform", "dt": 0.5, "duration": 1.0},
            "estimator.uniform.forgetting_rate·dt must be < 1",
        ),
        ({"variant": "spectral+bogus"}, "unknown law 'bogus'"),
        ({"adaptive_law": {"noise_floor": -1.0}}, "adaptive_law.noise_floor must be"),
        ({"sigma_min": 5.0}, "unknown key 'sigma_min'"),
    ],
)
def test_bad_config_is_refused_naming_the_field(data: dict, fragment: str) -> None:
    with pytest.raises(ConfigError) as info:
        config_from_mapping(data)
    assert fragment in str(info.value)
    assert len(str(info.value).splitlines()) == 1


# -- CLI ------------------------------------------------------------------------------------


def test_cli_writes_every_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from arm_clac.recorder import read_recording

    out = tmp_path / "run"
    assert main(["case-b", "--out", str(out), "--duration", str(SHORT)]) == 0
    stdout = capsys.readouterr().out
    assert "B.I" in stdout and "B.II" in stdout and f"wrote {out}" in stdout
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [
            "metrics.json",
            "case_b.rrd",
            "config.toml",
            figure_name("case_b", "B.I"),
            figure_name("case_b", "B.II"),
        ]
    )
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["experiment"] == "case_b"
    assert metrics["duration"] == pytest.approx(SHORT)
    assert list(metrics["runs"]) == ["B.I", "B.II"]
    assert tomllib.loads((out / "config.toml").read_text())["duration"] == SHORT
    resolved = config_from_mapping(tomllib.loads((out / "config.toml").read_text()))
    assert _effective(resolved) == _effective(CaseBConfig(duration=SHORT))
    recorded = read_recording(out / "case_b.rrd")
    assert list(recorded) == ["B.I", "B.II"]
    for name in ("x", "e", "theta_hat", "eigenvalues", "rank", "lyapunov"):
        assert len(recorded["B.II"][name]) == round(SHORT / 1e-3) + 1
    for png in (figure_name("case_b", "B.I"), figure_name("case_b", "B.II")):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    "argv",
    [
        ["--set", "estimator.spectral.sigma_min=20"],
        ["--set", "estimator.sigma_min=2"],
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
    cfg.write_text("[estimator.spectral]\nsigma_min = 12.0\nsigma_max = 10.0\n")
    out = tmp_path / "run"
    assert main(["case-b", "--config", str(cfg), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "estimator.spectral.sigma_min must be < estimator.spectral.sigma_max" in err
    assert len(err.strip().splitlines()) == 1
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


def test_the_help_example_of_set_is_accepted(capsys: pytest.CaptureFixture[str]) -> None:
    from arm_clac.commands.case_b import resolve_config

    with pytest.raises(SystemExit):
        main(["case-b", "--help"])
    example = re.search(r"e\.g\.\s+--set\s+(\S+)", capsys.readouterr().out)
    assert example is not None
    resolve_config(None, [example.group(1)], SHORT)


def test_run_takes_set_as_case_b_does(tmp_path: Path) -> None:
    """``arm-clac run case_b.toml --set KEY=VALUE`` resolves as ``case-b --set`` does."""
    from arm_clac.paths import experiment

    out = tmp_path / "run"
    flags = ["--set", f"duration={SHORT}", "--set", "estimator.spectral.sigma_min=2"]
    assert main(["run", str(experiment("case_b.toml")), "--out", str(out), "--quiet", *flags]) == 0
    resolved = tomllib.loads((out / "config.toml").read_text())
    assert resolved["duration"] == SHORT and resolved["estimator"]["spectral"]["sigma_min"] == 2
