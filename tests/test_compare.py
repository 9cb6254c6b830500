"""``arm-clac compare``: the Case A comparison on arms other than the paper's.

The shipped three-joint arm runs in every environment; the public 6- and 7-DoF arms of
the optional ``example-robot-data`` package (``pip install ".[robots]"``) run only where
it is installed and are skipped, with the reason, elsewhere.
"""

from __future__ import annotations

import importlib.metadata
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
from tolerances import N_STATES, SEED, TORQUE_ATOL

from arm_clac.cli import main
from arm_clac.commands.compare import default_config
from arm_clac.comparison import prepare
from arm_clac.metrics import WALL_CLOCK_FIELDS
from arm_clac.paths import asset, experiment
from arm_clac.recorder import has_blueprint, read_recording
from arm_clac.reference import ArmInfo, ReferenceConfig
from arm_clac.robot import load_robot
from arm_clac.tuning import joint_limits

ARM = "three_link_arm.urdf"
VARIANTS = ["none", "uniform", "spectral"]


def _compare(out: Path, *flags: str) -> dict:
    assert main(["compare", *flags, "--out", str(out), "--quiet"]) == 0
    return json.loads((out / "metrics.json").read_text())


def _bounded(run: dict, sigma_max: float) -> bool:
    """Spectral eigenvalues ≤ σ_max plus one step's growth.

    Theorem 1 (ii) bounds λ_max(W) by σ_max in continuous time; sampled, the forgetting uses
    the eigenvalues before the step's information ``dt Φ Φᵀ`` is added, so W may exceed
    σ_max by at most one step's ``dt λ_max(Φ Φᵀ)`` (Weyl's inequality), ``max_step_growth``.
    """
    return run["eigenvalue_max"] <= sigma_max + run["max_step_growth"]


@pytest.fixture(scope="module")
def three_link(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("three") / "run"
    return out, _compare(out, ARM, "--duration", "5")


def test_shipped_arm_engines_agree() -> None:
    robot = load_robot(asset(ARM))
    assert robot.nv == 3 and robot.joint_names == ("base_yaw", "shoulder", "elbow")
    assert robot.max_torque_mismatch <= 1e-9 * robot.torque_scale
    for q, qd, qdd in zip(*robot.sample_states(N_STATES, seed=SEED), strict=True):
        np.testing.assert_allclose(
            robot.inverse_dynamics_pinocchio(q, qd, qdd),
            robot.inverse_dynamics_mujoco(q, qd, qdd),
            rtol=0,
            atol=TORQUE_ATOL,
        )


def test_compare_outputs_match_case_a(three_link: tuple[Path, dict]) -> None:
    out, metrics = three_link
    name = "compare_three_link_arm"
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [f"{name}.rrd", f"{name}_eigenvalues.png", "config.toml", "metrics.json"]
        + [f"{name}_{v}.png" for v in VARIANTS]
    )
    assert metrics["experiment"] == name and metrics["duration"] == 5.0
    assert list(metrics["runs"]) == VARIANTS
    assert metrics["regressor"] == "base" and metrics["joints"] == ["base_yaw", "shoulder", "elbow"]
    rrd = out / f"{name}.rrd"
    assert has_blueprint(rrd)
    runs = read_recording(rrd)
    assert list(runs) == VARIANTS
    for variant, m in metrics["runs"].items():
        assert runs[variant]["q"].values.shape == (m["steps"] + 1, 3)
        assert runs[variant].arm is not None


def test_compare_findings(three_link: tuple[Path, dict]) -> None:
    _, metrics = three_link
    runs = metrics["runs"]
    sigma_max = metrics["sigma_max"]
    assert metrics["tuning"]["sigma_max"] == sigma_max
    for variant in VARIANTS:  # every variant completed (a divergence is recorded, not raised)
        assert runs[variant]["status"] in ("ok", "diverged")
        assert runs[variant]["saturated_samples"] == 0 or variant == "none"
    spectral, uniform = runs["spectral"], runs["uniform"]
    assert spectral["status"] == "ok" and uniform["status"] == "ok"
    assert spectral["steps"] == 5000
    assert _bounded(spectral, sigma_max)
    assert spectral["rms_tracking_error_last_half"] < uniform["rms_tracking_error_last_half"]


def test_resolved_config_reruns_identically(three_link: tuple[Path, dict], tmp_path: Path) -> None:
    """config.toml holds the derived gains (auto off); `run` on it reproduces the metrics."""
    out, metrics = three_link
    text = (out / "config.toml").read_text()
    assert "auto = false" in text
    again = tmp_path / "again"
    assert main(["run", str(out / "config.toml"), "--out", str(again), "--quiet"]) == 0
    rerun = json.loads((again / "metrics.json").read_text())
    for data in (metrics, rerun):
        for run in data["runs"].values():
            for key in WALL_CLOCK_FIELDS:
                run.pop(key, None)
        data.pop("tuning")
    assert rerun == metrics


def test_same_seed_same_results_other_seed_other_reference(tmp_path: Path) -> None:
    a = _compare(tmp_path / "a", ARM, "--duration", "0.5", "--seed", "3")
    b = _compare(tmp_path / "b", ARM, "--duration", "0.5", "--seed", "3")
    c = _compare(tmp_path / "c", ARM, "--duration", "0.5", "--seed", "4")
    ra = read_recording(tmp_path / "a" / "compare_three_link_arm.rrd")
    rb = read_recording(tmp_path / "b" / "compare_three_link_arm.rrd")
    rc = read_recording(tmp_path / "c" / "compare_three_link_arm.rrd")
    for v in VARIANTS:
        np.testing.assert_array_equal(ra[v]["q"].values, rb[v]["q"].values)
        np.testing.assert_array_equal(ra[v]["theta_hat"].values, rb[v]["theta_hat"].values)
        assert not np.array_equal(ra[v]["q_ref"].values, rc[v]["q_ref"].values)
    assert a["runs"]["spectral"]["theta_hat_final"] == b["runs"]["spectral"]["theta_hat_final"]
    assert c["runs"]["spectral"]["theta_hat_final"] != a["runs"]["spectral"]["theta_hat_final"]


def test_sinusoid_reference_respects_the_bounds() -> None:
    robot = load_robot(asset(ARM))
    limits = joint_limits(robot)
    cfg = ReferenceConfig(kind="sinusoids", seed=7, margin=0.2, max_acceleration=3.0)
    ref = cfg.build(ArmInfo(tuple(robot.joint_names), limits))
    qs, qds, qdds = ref.evaluate_many(np.arange(0.0, 60.0, 0.005))
    centre = 0.5 * (limits.low + limits.high)
    half = 0.5 * (limits.high - limits.low)
    assert np.all(
        np.abs(qs - centre) <= np.minimum(0.8 * half, cfg.settings().max_amplitude) + 1e-12
    )
    assert np.all(np.abs(qds) <= cfg.velocity_fraction * limits.velocity + 1e-12)
    assert np.all(np.abs(qdds) <= 3.0 + 1e-12)
    assert np.all(np.ptp(qs, axis=0) > 0.1)  # every joint is excited


def test_tuning_rules_hold() -> None:
    setup = prepare(default_config(ARM))
    t, cfg = setup.tuning, setup.config
    assert t is not None and not cfg.tuning.auto
    dt, gamma = cfg.simulation.dt, cfg.adaptive_law.gamma
    spectral = cfg.estimator.settings("spectral")
    assert dt * gamma * cfg.adaptive_law.k_theta * spectral.sigma_max == pytest.approx(0.5)
    assert spectral.sigma_min == pytest.approx(0.5 * spectral.sigma_max)
    assert spectral.sigma_max == pytest.approx(t.gram_max * 1.0)
    # ε and the periodic memory's η are derived too; the other memories keep their tables.
    assert cfg.estimator.rank_threshold == pytest.approx(t.rank_threshold)
    assert cfg.estimator.rank_threshold < spectral.sigma_min
    assert cfg.estimator.settings("periodic").eta == pytest.approx(spectral.sigma_max)
    assert cfg.estimator.settings("uniform") == default_config(ARM).estimator.settings("uniform")
    # k_q,i = ω_c M_ii, floored by max_t |τ_r,i| / filtered_error, times the per-joint
    # plant-step factor (1 on the joints whose mode is within the margin).
    requested = np.maximum(10.0 * np.array(t.mass_diagonal), np.array(t.peak_torque) / 0.1)
    np.testing.assert_allclose(cfg.controller.k_q, np.array(t.plant_scale) * requested)
    assert all(0.0 < f <= 1.0 for f in t.plant_scale)
    assert t.fastest_mode <= 0.2 * (1 + 1e-9)
    assert np.all(np.array(t.peak_torque) < setup.robot.effort_limits)


def test_example_config_runs(tmp_path: Path) -> None:
    text = experiment("compare_three_link.toml").read_text()
    cfg = tmp_path / "short.toml"
    cfg.write_text(text.replace("duration = 20.0", "duration = 0.3"))
    out = tmp_path / "out"
    assert main(["run", str(cfg), "--out", str(out), "--quiet"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["experiment"] == "compare_three_link" and list(metrics["runs"]) == VARIANTS


FLOATING = """<robot name="flyer"><link name="world"/>
  <joint name="free" type="floating"><parent link="world"/><child link="b"/></joint>
  <link name="b"><inertial><mass value="1"/>
    <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <joint name="j" type="revolute"><parent link="b"/><child link="c"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="c"><inertial><origin xyz="0.1 0 0"/><mass value="1"/>
    <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link></robot>"""

GHOST = """<robot name="ghost"><link name="world"/><link name="a"/>
  <joint name="fix" type="fixed"><parent link="world"/><child link="a"/></joint>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint><link name="b"/></robot>"""


@pytest.mark.parametrize(
    ("file", "text", "flags", "fragment"),
    [
        ("flyer.urdf", FLOATING, [], "is a JointModelFreeFlyer"),
        (ARM, None, ["--joints", "shoulder,wrist"], "movable joints: base_yaw, shoulder, elbow"),
        ("ghost.urdf", GHOST, [], "mass matrix is singular"),
        ("arm.sdf", "<sdf version='1.6'><model name='m'/></sdf>", [], "neither URDF"),
        ("notxml.urdf", "solid cube\nendsolid\n", [], "malformed XML"),
        (ARM, None, ["--set", "tuning.nope=1"], "unknown key 'tuning.nope'; allowed keys:"),
        (ARM, None, ["--set", "tuning"], "--set expects KEY=VALUE with a dotted KEY"),
        (ARM, None, ["--set", "tuning.parameter_scale=big"], "choose one of: none, probe"),
        (ARM, None, ["--set", "simulation.duration=-1"], "simulation.duration"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(
    file: str,
    text: str | None,
    flags: list[str],
    fragment: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    model = file
    if text is not None:
        (tmp_path / file).write_text(text)
        model = str(tmp_path / file)
    out = tmp_path / "out"
    assert main(["compare", model, *flags, "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0], err
    assert not out.exists()


def test_set_reaches_the_resolved_config_after_the_other_flags(tmp_path: Path) -> None:
    """``--set`` takes any key; it is applied after ``--duration``, and ``run`` takes it too."""
    out = tmp_path / "c"
    flags = ["--variants", "spectral", "--duration", "5", "--set", "simulation.duration=0.2"]
    flags += ["--set", "tuning.rank_ratio=2e-5", "--set", "tuning.parameter_scale=probe"]
    metrics = _compare(out, ARM, *flags)
    resolved = tomllib.loads((out / "config.toml").read_text())
    assert resolved["simulation"]["duration"] == 0.2
    assert resolved["tuning"]["parameter_scale"] == "probe"
    assert resolved["tuning"]["rank_ratio"] == 2e-5
    sigma_min = resolved["estimator"]["spectral"]["sigma_min"]
    assert resolved["estimator"]["rank_threshold"] == pytest.approx(2e-5 * sigma_min, rel=1e-9)
    assert metrics["runs"]["spectral"]["status"] == "ok"
    again = tmp_path / "r"
    rerun = ["run", str(out / "config.toml"), "--out", str(again), "--quiet"]
    assert main([*rerun, "--set", "simulation.duration=0.1"]) == 0
    changed = tomllib.loads((again / "config.toml").read_text())
    assert changed["simulation"].pop("duration") == 0.1
    assert resolved["simulation"].pop("duration") == 0.2 and changed == resolved


def test_effort_limit_too_low_for_the_reference_scales_it(tmp_path: Path) -> None:
    """A shoulder limited to 1 N·m (the default sinusoids need 15.5): the centre moves to
    where gravity needs less and the motion is scaled; the run says so and saturates less
    than the limit allows (the feed-forward keeps 10 % of it for the feedback)."""
    text = (
        asset(ARM)
        .read_text()
        .replace(
            'effort="80" velocity="2.0"/>\n    <dynamics damping="0.8"',
            'effort="1" velocity="2.0"/>\n    <dynamics damping="0.8"',
        )
    )
    path = tmp_path / "weak.urdf"
    path.write_text(text)
    metrics = _compare(tmp_path / "o", str(path), "--variants", "spectral", "--duration", "2")
    notes = metrics["reference_notes"]
    assert len(notes) == 2 and "centre moved" in notes[0] and "scaled by" in notes[1]
    assert metrics["runs"]["spectral"]["status"] == "ok"


# -- public arms (optional extra) ---------------------------------------------------------


def _public_robots() -> Path:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed (optional extra: pip install '.[robots]')")
    root = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
    if not root.is_dir():
        pytest.skip(f"example-robot-data installed but its robots folder is missing: {root}")
    return root


PANDA_ARM = ",".join(f"panda_joint{i}" for i in range(1, 8))
PUBLIC = [
    pytest.param("ur_description/urdf/ur5_robot.urdf", [], 6, id="ur5"),
    pytest.param("panda_description/urdf/panda.urdf", ["--joints", PANDA_ARM], 7, id="panda"),
]


@pytest.mark.parametrize(("rel", "flags", "nv"), PUBLIC)
def test_public_arm_inspect_and_compare(
    rel: str, flags: list[str], nv: int, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model = _public_robots() / rel
    assert main(["inspect", str(model), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["max_torque_mismatch"] <= report["allowed_mismatch"]
    metrics = _compare(tmp_path / "out", str(model), *flags, "--duration", "5")
    assert len(metrics["joints"]) == nv
    spectral = metrics["runs"]["spectral"]
    assert spectral["status"] == "ok" and spectral["steps"] == 5000
    assert _bounded(spectral, metrics["sigma_max"])
