"""Case C (paper §III, §IV-C): C.II beats C.I, boundedness, determinism, config and CLI.

The paper's 20 s comparison runs once through the CLI (module fixture, read back from the
written files); the 60 s no-divergence check simulates each law once more. The model's pieces
(RBF regressor, DSC filters and Lyapunov identity) are tested in ``test_case_c_model.py``.
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import math
import pkgutil
import re
import tomllib
from importlib import import_module
from pathlib import Path

import numpy as np
import pytest
from tolerances import (
    CASE_C_INPUT_BOUND,
    CASE_C_PSI_RATIO,
    CASE_C_STATE_BOUND,
    CASE_C_TRACKING_RATIO,
    CASE_C_WEIGHT_BOUND,
    PSD_RTOL,
    ROUNDOFF_RTOL,
)

import arm_clac.cases.case_c as case_c
from arm_clac.cases import figure_name
from arm_clac.cases.case_c import CaseCConfig, config_from_mapping, simulate_case_c
from arm_clac.cases.case_c.outputs import COMPARISON_FIGURES
from arm_clac.cases.case_c.simulation import RUNS, CaseCRun, simulate_run
from arm_clac.cases.rbf import rbf_features
from arm_clac.cli import main
from arm_clac.config import load_toml
from arm_clac.errors import ConfigError
from arm_clac.laws import AdaptiveLawConfig, Law
from arm_clac.memory import MEMORIES, Memory
from arm_clac.metrics import WALL_CLOCK_FIELDS
from arm_clac.paths import experiment
from arm_clac.recorder import has_blueprint, read_recording

SIGMA_MAX = 10.0
"""σ_max of the shipped ``[estimator.spectral]``."""
LONG = 60.0
"""Duration [s] of the no-divergence runs."""
SHORT = 0.2
"""Duration [s] of the CLI smoke runs."""


def _effective(config: CaseCConfig) -> CaseCConfig:
    """``config`` with every memory's settings explicit (a missing table means its defaults)."""
    est = config.estimator
    return dataclasses.replace(
        config, estimator=est.replace(**{name: est.settings(name) for name in MEMORIES})
    )


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("paper") / "run"
    assert main(["case-c", "--out", str(out), "--quiet"]) == 0
    return out, json.loads((out / "metrics.json").read_text())


@pytest.fixture(scope="module")
def long_runs() -> dict[str, CaseCRun]:
    return simulate_case_c(CaseCConfig(duration=LONG))


# -- the paper's comparison -----------------------------------------------------------------


def test_outputs_are_complete(paper_run: tuple[Path, dict]) -> None:
    out, metrics = paper_run
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["case_c.rrd", "config.toml", "metrics.json", *COMPARISON_FIGURES]
        + [figure_name("case_c", name) for name in RUNS]
    )
    assert metrics["experiment"] == "case_c"
    assert metrics["duration"] == 20.0 and metrics["dt"] == 0.001
    assert metrics["rbf_input"] == "own_state" and metrics["dsc_coupling"] == "lyapunov"
    assert list(metrics["runs"]) == ["C.I", "C.II"]
    for run in metrics["runs"].values():
        assert run["status"] == "ok"
        assert len(run["theta_true"]) == len(run["theta_hat_final"]) == 15
        assert len(run["psi_estimation_rms"]) == 3
        assert run["states_within_ideal_interval"] is True
        for key in (
            "rms_tracking_error_last_half",
            "eigenvalue_max",
            "parameter_error_final",
            "excited_parameter_error_final",
            "unexcited_parameter_error_final",
        ):
            assert math.isfinite(run[key]), key  # fmt: skip
    assert metrics["runs"]["C.I"]["lre_feeds_update"] is False
    assert metrics["runs"]["C.II"]["lre_feeds_update"] is True
    recorded = read_recording(out / "case_c.rrd")
    assert list(recorded) == ["C.I", "C.II"]
    for name in ("x", "z", "u", "psi_hat", "psi", "eigenvalues"):
        assert len(recorded["C.II"][name]) == 20001
    np.testing.assert_array_equal(
        recorded["C.II"]["psi_hat"].values[:, 0] - recorded["C.II"]["psi"].values[:, 0],
        recorded["C.II"]["psi_error"].values[:, 0],
    )
    assert has_blueprint(out / "case_c.rrd")
    for png in [*COMPARISON_FIGURES, *(figure_name("case_c", n) for n in RUNS)]:
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_c2_beats_c1_as_the_paper_reports(paper_run: tuple[Path, dict]) -> None:
    c1, c2 = (paper_run[1]["runs"][n] for n in ("C.I", "C.II"))
    ratio = CASE_C_TRACKING_RATIO
    assert c2["rms_tracking_error_last_half"] <= ratio * c1["rms_tracking_error_last_half"]
    for j in range(3):
        assert c2["psi_estimation_rms"][j] <= CASE_C_PSI_RATIO * c1["psi_estimation_rms"][j], j
    assert c2["excited_parameter_error_final"] < c1["excited_parameter_error_final"]


def test_no_divergence_over_60s(long_runs: dict[str, CaseCRun]) -> None:
    for name, run in long_runs.items():
        assert run.metrics.status == "ok", name
        assert len(run.trace) == round(LONG / 1e-3) + 1
        for signal in run.trace.signals:
            assert np.all(np.isfinite(run.trace[signal])), (name, signal)
        assert np.abs(run.trace["x"]).max() <= CASE_C_STATE_BOUND
        assert np.abs(run.trace["u"]).max() <= CASE_C_INPUT_BOUND
        assert np.abs(run.trace["theta_hat"]).max() <= CASE_C_WEIGHT_BOUND
        assert np.abs(run.trace["alpha_bar"]).max() <= CASE_C_INPUT_BOUND
        # bounded *and* not drifting: the last 20 s are no larger than the first 40 s
        t = run.trace.time
        z = np.abs(run.trace["z"])
        assert z[t >= 40.0].max() <= z[t < 40.0].max()
    c1, c2 = long_runs["C.I"].metrics, long_runs["C.II"].metrics
    ratio = CASE_C_TRACKING_RATIO
    assert c2.rms_tracking_error_last_half <= ratio * c1.rms_tracking_error_last_half
    for j in range(3):
        psi1, psi2 = c1.extra["psi_estimation_rms"][j], c2.extra["psi_estimation_rms"][j]
        assert psi2 <= CASE_C_PSI_RATIO * psi1, j


def test_c2_eigenvalues_stay_below_sigma_max(long_runs: dict[str, CaseCRun]) -> None:
    run = long_runs["C.II"]
    lam = run.trace["eigenvalues"]
    assert run.metrics.eigenvalue_max <= SIGMA_MAX + run.max_step_growth
    # per sample: λ_max(W_k) ≤ σ_max + dt · max_{i<k} λ_max(Φ_i Φ_iᵀ), Φᵀ Φ = diag(‖φ_j‖²)
    cfg = CaseCConfig()
    feats = rbf_features(run.trace["x"], np.array(cfg.rbf_centres), cfg.rbf_width)
    gram = np.sum(feats * feats, axis=-1).max(axis=1)
    bound = SIGMA_MAX + 1e-3 * np.maximum.accumulate(np.concatenate([[0.0], gram[:-1]]))
    assert np.all(lam[:, -1] <= bound * (1.0 + ROUNDOFF_RTOL))
    assert lam[:, -1].max() > 0.9 * SIGMA_MAX  # forgetting was needed and active
    assert np.all(lam[:, 0] >= -PSD_RTOL * SIGMA_MAX)
    assert np.all(np.diff(run.trace["rank"][:, 0]) >= 0)
    assert run.metrics.rank_final < 15  # partial excitation: part of the 15 weights unexcited


def test_the_estimator_is_the_registered_spectral_class(long_runs: dict[str, CaseCRun]) -> None:
    for run in long_runs.values():
        assert type(run.estimator) is MEMORIES["spectral"]
        np.testing.assert_array_equal(run.estimator.W, run.excitation_matrix)
    # No memory or law of its own anywhere in the case_c package: C.II uses the shared ones.
    modules = [case_c] + [
        import_module(f"{case_c.__name__}.{info.name}")
        for info in pkgutil.iter_modules(case_c.__path__)
    ]
    assert {m.__name__.rsplit(".", 1)[-1] for m in modules} >= {"config", "simulation", "outputs"}
    local = [
        obj
        for module in modules
        for _, obj in inspect.getmembers(module, inspect.isclass)
        if issubclass(obj, Memory | Law) and obj.__module__.startswith(case_c.__name__)
    ]
    assert local == []


# -- runs: determinism, divergence ----------------------------------------------------------


def test_same_config_same_trajectory() -> None:
    cfg = CaseCConfig(duration=0.5)
    for name in RUNS:
        a, b = simulate_run(cfg, name), simulate_run(cfg, name)
        for signal in a.trace.signals:
            np.testing.assert_array_equal(a.trace[signal], b.trace[signal])
        ma, mb = a.metrics.to_dict(), b.metrics.to_dict()
        for key in WALL_CLOCK_FIELDS:
            ma.pop(key), mb.pop(key)
        assert ma == mb


def test_divergence_is_recorded_not_raised() -> None:
    # dt γ k_θ λ_max(W) ≫ 2: the explicit θ̂ update is unstable once W has grown.
    law = AdaptiveLawConfig(gamma=0.5, k_theta=1e5, mu=0.01)
    run = simulate_run(CaseCConfig(duration=5.0, adaptive_law=law), "C.II")
    assert run.metrics.status == "diverged"
    assert run.metrics.divergence_time is not None and 0 < run.metrics.divergence_time < 5.0
    assert len(run.trace) == round(run.metrics.divergence_time / 1e-3)
    for name in run.trace.signals:
        assert np.all(np.isfinite(run.trace[name])), name


# -- configuration and CLI ------------------------------------------------------------------


def test_shipped_toml_is_the_default_config() -> None:
    shipped = config_from_mapping(load_toml(experiment("case_c.toml")))
    assert _effective(shipped) == _effective(CaseCConfig())
    assert set(shipped.estimator.memories) == {"spectral", "uniform", "periodic"}


@pytest.mark.parametrize(
    ("data", "fragment"),
    [
        (
            {"estimator": {"spectral": {"sigma_min": 10.0, "sigma_max": 10.0}}},
            "estimator.spectral.sigma_min must be < estimator.spectral.sigma_max",
        ),
        ({"estimator": {"sigma_min": 10.0}}, "unknown key 'estimator.sigma_min'"),
        ({"gains": [1.0, -1.0, 1.0]}, "gains[1] must be a finite number > 0"),
        ({"filter_gain": -8.0}, "filter_gain must be a finite number > 0"),
        ({"adaptive_law": {"gamma": -0.5}}, "adaptive_law.gamma must be a finite number > 0"),
        ({"sigma_modification": 0.0}, "sigma_modification must be a finite number > 0"),
        ({"theta_hat0": [0.0] * 14}, "theta_hat0 must have 15 entries"),
        ({"rbf_centres": [0.0, -2.0]}, "rbf_centres must be strictly increasing"),
        ({"dsc_coupling": "paper"}, "unknown dsc_coupling 'paper'; choose one of:"),
        ({"rbf_input": "x"}, "unknown rbf_input 'x'"),
        ({"ideal_weight_interval": [3.0, -3.0]}, "ideal_weight_interval must have lo < hi"),
        ({"variant": "spectal"}, "unknown variant 'spectal'"),
        ({"k1": 1.0}, "unknown key 'k1'"),
        ({"estimator": {"sigmamax": 1.0}}, "unknown key 'estimator.sigmamax'"),
        (
            {"estimator": {"spectral": {"sigmamax": 1.0}}},
            "unknown key 'estimator.spectral.sigmamax'",
        ),
        ({"adaptive_law": {"noise_floor": -1.0}}, "adaptive_law.noise_floor must be"),
    ],
)
def test_bad_config_is_refused_naming_the_field(data: dict, fragment: str) -> None:
    with pytest.raises(ConfigError) as info:
        config_from_mapping(data)
    assert fragment in str(info.value)
    assert len(str(info.value).splitlines()) == 1


def test_cli_short_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    assert main(["case-c", "--out", str(out), "--duration", str(SHORT)]) == 0
    stdout = capsys.readouterr().out
    assert "C.I" in stdout and "C.II" in stdout and "RMS(ψ̂_j − ψ_j)" in stdout
    assert stdout.strip().endswith(f"wrote {out}")
    resolved = config_from_mapping(tomllib.loads((out / "config.toml").read_text()))
    assert _effective(resolved) == _effective(CaseCConfig(duration=SHORT))
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["duration"] == pytest.approx(SHORT)


@pytest.mark.parametrize(
    "argv",
    [
        ["--set", "estimator.spectral.sigma_min=10"],
        ["--set", "estimator.sigma_min=2"],
        ["--set", "gains=[1.0, -1.0, 1.0]"],
        ["--set", "filter_gain=-8"],
        ["--set", "bogus=1"],
        ["--set", "nonsense"],
        ["--duration", "0"],
    ],
)
def test_cli_bad_config_exits_2_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    out = tmp_path / "run"
    assert main(["case-c", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith("arm-clac case-c: error: ")
    assert list(tmp_path.iterdir()) == []


def test_cli_bad_config_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text('experiment = "case_c"\nk_1 = 1.0\n')
    out = tmp_path / "run"
    assert main(["case-c", "--config", str(cfg), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "bad.toml: unknown key 'k_1'" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_cli_refuses_a_non_empty_out_unless_overwrite(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert main(["case-c", "--out", str(out), "--duration", str(SHORT)]) == 2
    assert "not empty" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]
    argv = ["case-c", "--out", str(out), "--duration", str(SHORT), "--overwrite", "--quiet"]
    assert main(argv) == 0
    assert capsys.readouterr().out.strip() == f"wrote {out}"
    assert (out / "metrics.json").is_file() and not (out / "keep.txt").exists()


def test_the_help_example_of_set_is_accepted(capsys: pytest.CaptureFixture[str]) -> None:
    from arm_clac.commands.case_c import resolve_config

    with pytest.raises(SystemExit):
        main(["case-c", "--help"])
    example = re.search(r"e\.g\.\s+--set\s+(\S+)", capsys.readouterr().out)
    assert example is not None
    resolve_config(None, [example.group(1)], SHORT)
