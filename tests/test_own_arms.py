"""Arms as MuJoCo users have them: armature, dry friction, actuator limits, position servos.

The shipped ``panda_arm.xml`` (7 DoF, Menagerie style) and ``servo_arm.xml`` (2 DoF) are
loaded, regressed, inspected and run; bad files are refused in one line with exit 2.
"""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from tolerances import TORQUE_ATOL

from arm_clac import cli
from arm_clac.commands import inspect as inspect_command
from arm_clac.commands.compare import default_config
from arm_clac.comparison import prepare, run_variant, with_overrides
from arm_clac.errors import ConfigError, ModelError
from arm_clac.paths import asset
from arm_clac.regressor import make_regressor
from arm_clac.robot import RobotModel, load_robot
from arm_clac.robot.friction import FAST_SPEED, FAST_TOLERANCE

ARMS = ("panda_arm.xml", "servo_arm.xml")


@pytest.fixture(scope="module", params=ARMS)
def robot(request: pytest.FixtureRequest) -> RobotModel:
    return load_robot(asset(request.param))


def _oracle(robot: RobotModel, q: np.ndarray, qd: np.ndarray, v: np.ndarray, vd: np.ndarray):
    """M v̇ + C(q, q̇) v + D q̇ + g + f_c tanh(q̇/v_s), M from crba (armature included)."""
    model, data = robot.pin_model, robot.pin_model.createData()
    upper = pin.crba(model, data, q)
    mass = np.triu(upper) + np.triu(upper, 1).T
    coriolis = pin.computeCoriolisMatrix(model, data, q, qd).copy()
    gravity = pin.computeGeneralizedGravity(model, data, q)
    friction = robot.frictionloss * np.tanh(qd / robot.coulomb_velocity)  # the oracle
    return mass @ vd + coriolis @ v + robot.damping * qd + gravity + friction, mass, gravity


def test_the_file_is_modelled_as_published(robot: RobotModel) -> None:
    if robot.nv == 7:
        np.testing.assert_array_equal(robot.armature, np.full(7, 0.1))
        np.testing.assert_array_equal(robot.effort_limits, [87, 87, 87, 87, 12, 12, 12])
        np.testing.assert_array_equal(robot.frictionloss, [0.3] * 4 + [0.1] * 3)
        np.testing.assert_allclose(robot.home, [0, 0, 0, -1.57079, 0, 1.57079, -0.7853])
    else:
        np.testing.assert_array_equal(robot.armature, [0.012, 0.012])
        np.testing.assert_array_equal(robot.effort_limits, [4.1, 4.1])
    np.testing.assert_array_equal(robot.pin_model.armature, robot.armature)
    assert robot.max_torque_mismatch <= robot.tolerance * robot.torque_scale
    assert len(robot.notes) == robot.nv
    assert all("servo" in n and "replaced by a unit-gear torque motor" in n for n in robot.notes)
    # MuJoCo clamps the replacing motor to the kept limit
    data = mujoco.MjData(robot.mj_model)
    data.ctrl[:] = 10 * robot.effort_limits
    mujoco.mj_forward(robot.mj_model, data)
    np.testing.assert_allclose(data.qfrc_actuator[robot.mj_dof_index], robot.effort_limits)


@pytest.mark.parametrize("kind", ["standard", "base"])
def test_regressors_reproduce_the_plant_model(robot: RobotModel, kind: str) -> None:
    reg = make_regressor(robot, kind)
    names = reg.param_names
    for joint in robot.joint_names:
        assert any(f"{joint}.armature" in n for n in names)
        assert f"{joint}.coulomb" in names
    if kind == "standard":
        theta = dict(zip(names, reg.theta_true, strict=True))
        for j, joint in enumerate(robot.joint_names):
            assert theta[f"{joint}.armature"] == robot.armature[j]
            assert theta[f"{joint}.coulomb"] == robot.frictionloss[j]
    q, qd, qdd = robot.sample_states(20, seed=5)
    _, v, vd = robot.sample_states(20, seed=6)
    for k in range(20):
        tau, mass, gravity = _oracle(robot, q[k], qd[k], qd[k], qdd[k])
        np.testing.assert_allclose(
            reg.full(q[k], qd[k], qdd[k]) @ reg.theta_true, tau, atol=TORQUE_ATOL
        )
        expected, _, _ = _oracle(robot, q[k], qd[k], v[k], vd[k])
        np.testing.assert_allclose(
            reg(q[k], qd[k], v[k], vd[k]) @ reg.theta_true, expected, atol=TORQUE_ATOL
        )
        y_p, n = reg.momentum(q[k], qd[k])
        np.testing.assert_allclose(y_p @ reg.theta_true, mass @ qd[k], atol=TORQUE_ATOL)
        model, data = robot.pin_model, robot.pin_model.createData()
        ct = pin.computeCoriolisMatrix(model, data, q[k], qd[k]).T @ qd[k]
        friction = robot.frictionloss * np.tanh(qd[k] / robot.coulomb_velocity)
        np.testing.assert_allclose(
            n @ reg.theta_true, gravity + robot.damping * qd[k] + friction - ct, atol=TORQUE_ATOL
        )


def test_paper_kind_is_refused_on_the_servo_arm() -> None:
    with pytest.raises(ConfigError, match="no armature or dry-friction parameter"):
        make_regressor(load_robot(asset("servo_arm.xml")), "paper")


def test_friction_mismatch_is_measured(robot: RobotModel) -> None:
    """MuJoCo's soft friction is the saturated column when fast, far from it when slow."""
    friction = robot.friction
    assert friction is not None
    for (low, _), rel in zip(friction.bands, friction.relative, strict=True):
        if low >= FAST_SPEED:
            assert rel <= FAST_TOLERANCE
    assert max(friction.relative) > 1.0  # the mismatch is real, not hidden


def test_a_column_far_from_the_saturated_friction_is_refused() -> None:
    """v_s = 10 rad/s: tanh(1/10) ≈ 0.1, so at |q̇| ≥ 1 the column misses ~0.9 f_c."""
    with pytest.raises(ModelError, match=r"frictionloss differs from f_c·tanh\(q̇/v_s\) by 0\.9"):
        load_robot(asset("servo_arm.xml"), coulomb_velocity=10.0)


@pytest.mark.parametrize(("form", "bound"), [("acceleration", 1e-11), ("momentum", 1e-6)])
def test_lre_is_exact_with_armature_in_the_loop(form: str, bound: float) -> None:
    """Friction ignored, armature kept: Z = Wθ to round-off (acceleration form) or to the
    O(dt²) trapezoid of the momentum form (RK4; measured 6e-16 and 1.1e-7)."""
    changes = {
        "robot.friction": "ignore",
        "variants": ["uniform"],
        "simulation.duration": 1.0,
        "simulation.integrator": "RK4",
        "controller.regression": form,
        "output.recording": False,
        "output.figures": False,
    }
    cfg = with_overrides(default_config("servo_arm.xml"), **changes)
    run = run_variant(prepare(cfg), cfg.variants[0])
    assert run.metrics.status == "ok"
    assert run.metrics.extra["lre_residual_final"] < bound


def test_friction_ignore_drops_the_column() -> None:
    robot = load_robot(asset("servo_arm.xml"), friction="ignore")
    assert not robot.frictionloss.any() and robot.friction is None
    assert sum("dropped from the plant (--friction ignore)" in n for n in robot.notes) == 2
    names = make_regressor(robot, "base").param_names
    assert not any("coulomb" in n for n in names) and any("armature" in n for n in names)


def test_inspect_reports_armature_limits_and_friction(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(inspect_command, "TIMING_BATCHES", 1)
    monkeypatch.setattr(inspect_command, "TIMING_CALLS", 5)
    assert cli.main(["inspect", "servo_arm.xml", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["armature"] == [0.012, 0.012] and report["effort_limits"] == [4.1, 4.1]
    assert report["n_params_paper"] is None and len(report["model_notes"]) == 2
    mismatch = report["friction_mismatch"]
    assert mismatch["bands"][-1] == [1.0, None] and mismatch["relative"][-1] <= FAST_TOLERANCE
    assert cli.main(["inspect", "panda_arm.xml"]) == 0
    out = capsys.readouterr().out
    assert "joint1.armature + 1·joint1.Izz" in out and "base: joint7.armature" in out
    assert "friction MuJoCo frictionloss vs f_c·tanh(q̇/0.01)" in out and "±87" in out


@pytest.mark.parametrize("model", ARMS)
def test_compare_runs_the_arm(model: str, tmp_path: Path) -> None:
    out = tmp_path / "out"
    flags = ["--duration", "0.5", "--out", str(out), "--quiet"]
    assert cli.main(["compare", model, *flags]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert any(n.endswith(".armature") for n in metrics["param_names"])
    assert any(n.endswith(".coulomb") for n in metrics["param_names"])
    assert metrics["friction_mismatch"]["relative"][-1] <= FAST_TOLERANCE
    assert len(metrics["effort_limits"]) == len(metrics["joints"])
    assert any("servo" in n for n in metrics["model_notes"])
    spectral = metrics["runs"]["spectral"]
    assert spectral["status"] == "ok" and spectral["steps"] == 500
    assert spectral["eigenvalue_max"] <= metrics["sigma_max"] + spectral["max_step_growth"]
    assert "saturated_samples" in spectral
    home = "[0.5, -1.0]" if model == "servo_arm.xml" else "[0.0, 0.0, 0.0, -1.57079, 0.0,"
    assert f"centre = {home}" in (out / "config.toml").read_text()  # the home keyframe


# -- files as Menagerie ships them, and bad ones -------------------------------------------

SERVO = asset("servo_arm.xml").read_text()


def _file(tmp_path: Path, text: str, name: str = "arm.xml") -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_missing_meshes_are_dropped_and_home_locks(tmp_path: Path) -> None:
    text = SERVO.replace(
        '<geom fromto="0 0 0 0.15 0 0" rgba="0.9 0.5 0.2 1"/>',
        '<geom type="mesh" mesh="link2"/>',
    ).replace("<worldbody>", '<asset><mesh name="link2" file="link2.stl"/></asset><worldbody>')
    robot = load_robot(_file(tmp_path, text), joints=["elbow"])
    assert robot.notes[0].startswith("1 mesh geom(s) dropped: their mesh files are missing")
    assert robot.locked_joints == ("shoulder",) and robot.locked_posture == (0.5,)
    np.testing.assert_array_equal(robot.home, [-1.0])


TENDON = SERVO.replace(
    '<position class="servo" name="elbow" joint="elbow"/>',
    '<motor name="pull" tendon="t"/>',
).replace(
    "<actuator>",
    '<tendon><fixed name="t"><joint joint="elbow" coef="1"/></fixed></tendon><actuator>',
)
MUSCLE = SERVO.replace(
    '<position class="servo" name="elbow" joint="elbow"/>',
    '<muscle name="m" joint="elbow"/>',
)
BALL = SERVO.replace('<joint name="elbow"/>', '<joint name="elbow" type="ball"/>')
FREE = SERVO.replace(
    '<joint name="shoulder"/>', '<freejoint name="float"/><joint name="shoulder"/>'
)
NEGATIVE = SERVO.replace('armature="0.012"', 'armature="-0.012"')


def test_tendon_of_a_locked_joint_is_dropped(tmp_path: Path) -> None:
    robot = load_robot(_file(tmp_path, TENDON), joints=["shoulder"])
    assert robot.joint_names == ("shoulder",) and robot.locked_posture == (-1.0,)
    assert "tendon 't' of locked joints dropped" in robot.notes


LIMITS = SERVO.replace(
    '<position class="servo" name="elbow" joint="elbow"/>',
    '<motor name="elbow" joint="elbow" gear="2" ctrlrange="-3 3"/>',
).replace('<joint name="shoulder"/>', '<joint name="shoulder" actuatorfrcrange="-2 2"/>')


def test_effort_limits_from_motor_ranges_and_joint_ranges(tmp_path: Path) -> None:
    """Elbow: a motor's ctrlrange × gear (±6); shoulder: ±4.1 forcerange ∩ ±2 joint range."""
    robot = load_robot(_file(tmp_path, LIMITS))
    np.testing.assert_array_equal(robot.effort_limits, [2.0, 6.0])
    assert robot.notes[1] == (
        "actuator 'elbow' (motor, gear 2) on joint 'elbow' replaced by a unit-gear torque "
        "motor; effort limit [-6, 6] kept"
    )


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        (TENDON, "actuator 'pull' drives controlled joint 'elbow' through a tendon transmission"),
        (MUSCLE, "actuator 'm' on controlled joint 'elbow' is a muscle"),
        (BALL, "joint 'elbow' is a JointModelSpherical"),
        (FREE, "a floating base"),
        (NEGATIVE, "joint 'shoulder' has armature (rotor inertia) -0.012; it must be >= 0"),
    ],
    ids=["tendon", "muscle", "ball", "floating", "negative-armature"],
)
def test_bad_files_are_refused_in_one_line(
    text: str, fragment: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _file(tmp_path, text)
    out = tmp_path / "out"
    assert cli.main(["inspect", path]) == 2
    assert cli.main(["compare", path, "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(fragment in line for line in err), err
    assert not out.exists()
