"""Case A end to end: the paper's qualitative findings, read-back, determinism.

The full 20 s comparison runs once per parameterisation (module fixtures); every check on
it reads the written ``metrics.json`` / ``case_a.rrd``, as a user would. The command line's
refusals and options are tested in ``test_case_a_cli.py``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import rerun as rr
from case_a_runs import untimed_case_a
from tolerances import LOOSE_RTOL

from arm_clac.cli import main
from arm_clac.recorder import has_blueprint, read_recording

SIGMA_MAX = 10.0
ESTIMATION_SHARE = 0.05  # A.III parameter error below 5 % of the (excited) θ
TRACKING_FACTOR = 2.0  # base/standard A.III tracking within 2x of the paper run


def _run(tmp_path_factory: pytest.TempPathFactory, name: str, *flags: str) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp(name) / "run"
    assert main(["case-a", "--out", str(out), "--quiet", *flags]) == 0
    return out, json.loads((out / "metrics.json").read_text())


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    return _run(tmp_path_factory, "paper")


@pytest.fixture(scope="module")
def base_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    return _run(tmp_path_factory, "base", "--regressor", "base")


@pytest.fixture(scope="module")
def standard_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    return _run(tmp_path_factory, "standard", "--regressor", "standard")


def _below_sigma_max(run: dict) -> bool:
    return run["eigenvalue_max"] <= SIGMA_MAX + run["max_step_growth"]


def test_outputs_are_complete(paper_run: tuple[Path, dict]) -> None:
    out, metrics = paper_run
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(
        [
            "case_a.rrd",
            "case_a_eigenvalues.png",
            "case_a_none.png",
            "case_a_spectral.png",
            "case_a_uniform.png",
            "config.toml",
            "metrics.json",
        ]
    )
    assert metrics["experiment"] == "case_a"
    assert metrics["duration"] == 20.0 and metrics["dt"] == 0.001
    assert list(metrics["runs"]) == ["none", "uniform", "spectral"]
    for run in metrics["runs"].values():
        for key in (
            "status",
            "divergence_time",
            "rms_tracking_error",
            "rms_tracking_error_last_half",
            "eigenvalue_max",
            "eigenvalue_min_final",
            "rank_final",
            "theta_true",
            "theta_hat_final",
            "parameter_error_final",
            "excited_parameter_error_final",
            "unexcited_parameter_error_final",
            "wall_time",
            "real_time_factor",
            "loop",
            "loop_reason",
            "lre_residual_final",
        ):
            assert key in run
        # The one loop of arm_clac.simulation ran its compiled period.
        assert run["loop"] == "compiled" and run["loop_reason"] is None


def test_paper_findings(paper_run: tuple[Path, dict]) -> None:
    _, metrics = paper_run
    a1, a2, a3 = (metrics["runs"][v] for v in ("none", "uniform", "spectral"))
    # A.I: the eigenvalues of W grow without bound.
    assert a1["status"] == "diverged" or a1["eigenvalue_max"] > 10 * SIGMA_MAX
    # A.II: bounded, but its weakest direction is forgotten.
    assert a2["status"] == "ok"
    assert a2["eigenvalue_max"] < 10 * SIGMA_MAX
    assert a2["eigenvalue_min_final"] < 0.1 * a3["eigenvalue_min_final"]
    # A.III: bounded by σ_max, full rank, best tracking, accurate estimate.
    assert a3["status"] == "ok"
    assert _below_sigma_max(a3)
    assert a3["rank_final"] == len(a3["theta_true"]) == 7
    assert a3["rms_tracking_error_last_half"] < a2["rms_tracking_error_last_half"]
    assert a3["rms_tracking_error_last_half"] < a1["rms_tracking_error_last_half"]
    assert a3["parameter_error_final"] < ESTIMATION_SHARE * np.linalg.norm(a3["theta_true"])


def test_paper_theta_true_is_the_papers(paper_run: tuple[Path, dict]) -> None:
    _, metrics = paper_run
    m1, m2, l1, lc1, lc2, i1, i2 = 2.0, 1.4, 0.8, 0.4, 0.4, 0.5, 0.1
    theta = [
        i1 + m1 * lc1**2 + m2 * l1**2 + i2 + m2 * lc2**2,
        m2 * lc2**2 + i2,
        m2 * l1 * lc2,
        m1 * lc1 + m2 * l1,
        m2 * lc2,
        0.8,
        1.6,
    ]
    np.testing.assert_allclose(metrics["runs"]["spectral"]["theta_true"], theta, atol=1e-12)


@pytest.mark.parametrize("fixture", ["base_run", "standard_run"])
def test_pinocchio_parameterisations(
    fixture: str, paper_run: tuple[Path, dict], request: pytest.FixtureRequest
) -> None:
    _, metrics = request.getfixturevalue(fixture)
    a3 = metrics["runs"]["spectral"]
    assert a3["status"] == "ok"
    assert _below_sigma_max(a3)
    assert a3["excited_parameter_error_final"] < ESTIMATION_SHARE * a3["excited_theta_norm"]
    paper_a3 = paper_run[1]["runs"]["spectral"]
    ratio = a3["rms_tracking_error_last_half"] / paper_a3["rms_tracking_error_last_half"]
    assert ratio < TRACKING_FACTOR
    # A.I and A.II are recorded whatever they do.
    assert set(metrics["runs"]) == {"none", "uniform", "spectral"}


def test_base_uniform_diverges_past_the_explicit_stability_limit(
    base_run: tuple[Path, dict],
) -> None:
    """With `base`, λ_max(W) of uniform forgetting passes 2/(γ k_θ dt) = 40 and θ̂ blows up."""
    out, metrics = base_run
    a2 = metrics["runs"]["uniform"]
    assert a2["status"] == "diverged"
    assert 0.5 < a2["divergence_time"] < 5.0
    runs = read_recording(out / "case_a.rrd")
    lam_max = runs["uniform"]["eigenvalues"].values[:, -1]
    stability_limit = 2.0 / (5.0 * 10.0 * 0.001)
    first_unstable = np.argmax(lam_max > stability_limit)
    assert lam_max[first_unstable] > stability_limit
    assert first_unstable * 0.001 < a2["divergence_time"]


def test_semi_implicit_update_never_diverges(tmp_path: Path) -> None:
    for regressor in ("paper", "base"):
        out = tmp_path / regressor
        flags = ["--regressor", regressor, "--update", "semi-implicit", "--duration", "10"]
        assert main(["case-a", "--out", str(out), "--quiet", *flags]) == 0
        runs = json.loads((out / "metrics.json").read_text())["runs"]
        assert {v: r["status"] for v, r in runs.items()} == dict.fromkeys(runs, "ok")


def test_recording_matches_metrics(paper_run: tuple[Path, dict]) -> None:
    out, metrics = paper_run
    rrd = out / "case_a.rrd"
    assert has_blueprint(rrd)
    runs = read_recording(rrd)
    assert list(runs) == ["none", "uniform", "spectral"]
    for variant, m in metrics["runs"].items():
        run = runs[variant]
        n = m["steps"] + 1
        for signal, width in (
            ("q", 2),
            ("q_ref", 2),
            ("error", 2),
            ("tau", 2),
            ("eigenvalues", 7),
            ("theta_hat", 7),
            ("rank", 1),
            ("param_error", 2),
            ("H_hat", 2),
            ("H", 2),
        ):
            assert run[signal].values.shape == (n, width), (variant, signal)
        np.testing.assert_array_equal(run["q"].step, np.arange(n))
        assert run["theta_hat"].values[-1].tolist() == m["theta_hat_final"]
        assert run["eigenvalues"].values.max() == m["eigenvalue_max"]
        assert run["eigenvalues"].values[-1, 0] == m["eigenvalue_min_final"]
        assert int(run["rank"].values[-1, 0]) == m["rank_final"]
        assert run.arm is not None
    assert metrics["runs"]["spectral"]["steps"] == 20000


README = Path(__file__).resolve().parents[1] / "README.md"
HEADLINE_COLUMNS = (
    "rms_tracking_error",
    "rms_tracking_error_last_half",
    "eigenvalue_max",
    "eigenvalue_min_final",
    "rank_final",
    "parameter_error_final",
    "excited_parameter_error_final",
)  # the table's columns 4–10 (RTF aside)
DIVERGENCE_ATOL = 0.01  # [s] t_div: an instability's onset, not its round-off blow-up


def _half_digit(cell: str) -> float:
    """Half a unit in the last printed place of ``cell`` (``0.0221`` → 5e-5, ``7`` → 0.5)."""
    mantissa, _, exponent = cell.partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 0.5 * 10.0 ** (int(exponent or 0) - decimals)


def test_readme_headline_is_this_run(paper_run: tuple[Path, dict]) -> None:
    """The README's Case A table is what ``arm-clac case-a`` prints, not a hand copy.

    Each ok run's cell is this machine's value rounded as printed: within half a unit of its
    last digit, plus ``LOOSE_RTOL`` for another CPU's round-off at a rounding boundary. Of the
    diverged run only its status and its divergence time are compared: past the onset its
    numbers are round-off amplified.
    """
    block = README.read_text().split("```\nrun        status", 1)[1].split("```", 1)[0]
    rows = [line.split() for line in block.splitlines()[2:] if line.strip()]
    runs = paper_run[1]["runs"]
    assert [row[0] for row in rows] == list(runs)
    for name, status, tdiv, *cells in rows:
        run = runs[name]
        assert status == run["status"], name
        if status == "diverged":
            assert abs(float(tdiv) - run["divergence_time"]) <= DIVERGENCE_ATOL, name
            continue
        assert tdiv == "-", name
        for key, cell in zip(HEADLINE_COLUMNS, cells[:-1], strict=True):
            tolerance = _half_digit(cell) + LOOSE_RTOL * abs(run[key])
            assert abs(float(cell) - run[key]) <= tolerance, (name, key, cell, run[key])


def _document(rrd: Path, name: str) -> str:
    """The text of the recording's static TextDocument ``/{name}``."""
    reader = rr.chunk.RrdReader(rrd)
    (store,) = reader.recordings()
    for chunk in reader.stream(store=store):
        if chunk.entity_path == f"/{name}":
            return str(chunk.to_record_batch().column("TextDocument:text")[0][0].as_py())
    raise AssertionError(f"{rrd} has no document /{name}")


def test_parameters_panel_shows_what_each_parameter_is(
    paper_run: tuple[Path, dict], base_run: tuple[Path, dict]
) -> None:
    text = _document(paper_run[0] / "case_a.rrd", "parameters")
    assert "- θ1 = I1 + m1 l_c1² + m2 l1² + I2 + m2 l_c2² [kg·m²] (`theta1`)" in text
    assert "- θ3 = m2 l1 l_c2 [kg·m²] (`theta3`)" in text
    assert "- θ7 = k_v2 [N·m·s/rad] (`kv2`)" in text
    assert "θ1 = `theta1`" not in text
    assert "viscous friction" in text
    # A base combination is its own description, shown once.
    base = _document(base_run[0] / "case_a.rrd", "parameters")
    first = base_run[1]["param_names"][0]
    assert f"- θ1 = `{first}`\n" in base and " (`" not in base


def test_same_command_twice_gives_identical_metrics(tmp_path: Path) -> None:
    results = []
    for i in range(2):
        results.append(untimed_case_a(tmp_path / f"r{i}", "--duration", "2"))
    assert results[0] == results[1]


def test_memory_tables_reach_their_memory(tmp_path: Path) -> None:
    """``[estimator.NAME]`` settings are used by that memory only; ``MEMORY+LAW`` names work."""
    from arm_clac.comparison import load_config, prepare, run_variant, with_overrides
    from arm_clac.paths import experiment

    base = with_overrides(
        load_config(experiment("case_a.toml")),
        **{"simulation.duration": 0.5, "variants": ["uniform", "spectral", "spectral+composite"]},
    )
    assert base.estimator.settings("uniform").forgetting_rate == 5.0
    assert base.estimator.settings("spectral").sigma_max == 10.0
    setup = prepare(base)
    runs = {v: run_variant(setup, v).result.trace for v in base.variants}
    # The default law is the composite law: the two names are one variant.
    for signal in runs["spectral"].signals:
        np.testing.assert_array_equal(runs["spectral+composite"][signal], runs["spectral"][signal])
    faster = prepare(with_overrides(base, **{"estimator.uniform.forgetting_rate": 20.0}))
    assert faster.config.estimator.settings("spectral") == base.estimator.settings("spectral")
    uniform = run_variant(faster, "uniform").result.trace
    spectral = run_variant(faster, "spectral").result.trace
    assert uniform["eigenvalues"][-1, -1] < runs["uniform"]["eigenvalues"][-1, -1]
    np.testing.assert_array_equal(spectral["theta_hat"], runs["spectral"]["theta_hat"])


def test_clamped_torques_feed_the_regression_what_was_applied(tmp_path: Path) -> None:
    """With an effort limit that clamps τ, the LRE must still satisfy Z = W θ."""
    from arm_clac.comparison import load_config, prepare, run_variant, with_overrides
    from arm_clac.paths import asset, experiment

    text = asset("two_link_arm.xml").read_text()
    clamped = text.replace('name="shoulder"', 'name="shoulder" actuatorfrcrange="-20 20"', 1)
    assert clamped != text
    model = tmp_path / "clamped_arm.xml"
    model.write_text(clamped)
    cfg = with_overrides(
        load_config(experiment("case_a.toml")),
        **{"robot.model": str(model), "simulation.duration": 2.0, "variants": ["spectral"]},
    )
    for path in (str(model), "two_link_arm.xml"):
        setup = prepare(with_overrides(cfg, **{"robot.model": path}))
        m = run_variant(setup, "spectral").metrics.extra
        if path == str(model):
            assert m["saturated_samples"] > 100  # the clamp is really active
        assert m["lre_residual_final"] < 1e-9
