"""Robot model: both shipped assets, cross-engine agreement, refusals, continuous joints."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from paper_arm import auxiliary_torque
from tolerances import N_STATES, SEED, TORQUE_ATOL

from arm_clac.errors import ModelError
from arm_clac.paths import asset
from arm_clac.robot import RobotModel, load_robot

ASSETS = ("two_link_arm.xml", "two_link_arm.urdf")


@pytest.fixture(scope="module", params=ASSETS)
def robot(request: pytest.FixtureRequest) -> RobotModel:
    return load_robot(asset(request.param))


@pytest.fixture(scope="module")
def both() -> tuple[RobotModel, RobotModel]:
    return load_robot(asset(ASSETS[0])), load_robot(asset(ASSETS[1]))


def _states(robot: RobotModel, n: int = N_STATES) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return robot.sample_states(n, seed=SEED)


# -- the shipped arm ---------------------------------------------------------------------


def test_assets_are_the_papers_arm(robot: RobotModel) -> None:
    assert robot.joint_names == ("shoulder", "elbow")
    assert robot.joint_types == ("revolute", "revolute")
    assert (robot.nq, robot.nv) == (2, 2)
    np.testing.assert_array_equal(robot.gravity, [0.0, 0.0, -9.8])
    np.testing.assert_array_equal(robot.pin_model.gravity.linear, [0.0, 0.0, -9.8])
    np.testing.assert_array_equal(robot.damping, [0.8, 1.6])
    np.testing.assert_array_equal(robot.armature, [0.0, 0.0])
    np.testing.assert_array_equal(robot.effort_limits, [np.inf, np.inf])
    assert robot.mj_model.opt.timestep == 0.001
    assert robot.max_torque_mismatch <= TORQUE_ATOL
    assert robot.max_torque_mismatch <= robot.tolerance * robot.torque_scale


def test_mujoco_plant_matches_the_papers_equations(robot: RobotModel) -> None:
    """mj_inverse on the assets equals the paper's M q̈ + C q̇ + D q̇ + G (Section IV-A)."""
    for q, qd, qdd in zip(*_states(robot), strict=True):
        tau = robot.inverse_dynamics_mujoco(q, qd, qdd)
        np.testing.assert_allclose(tau, auxiliary_torque(q, qd, qd, qdd), rtol=0, atol=TORQUE_ATOL)


def test_plant_has_one_unit_motor_per_joint_and_no_contacts(robot: RobotModel) -> None:
    m = robot.mj_model
    assert m.nu == robot.nv
    for i, name in enumerate(robot.joint_names):
        assert m.actuator(i).name == name
        assert m.actuator_trnid[i, 0] == m.joint(name).id
        assert m.actuator_gear[i, 0] == 1.0
        assert not m.actuator_ctrllimited[i] and not m.actuator_forcelimited[i]
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT


def test_motor_torque_is_applied_unclamped(robot: RobotModel) -> None:
    """ctrl = mj_inverse torque reproduces the commanded acceleration in mj_forward."""
    m = robot.mj_model
    data = mujoco.MjData(m)
    q, qd, qdd = np.array([0.3, -0.7]), np.array([0.4, -1.1]), np.array([50.0, -80.0])
    tau = robot.inverse_dynamics_mujoco(q, qd, qdd)
    robot.write_state(data, q, qd)
    data.ctrl[:] = tau
    mujoco.mj_forward(m, data)
    np.testing.assert_allclose(data.qacc[robot.mj_dof_index], qdd, rtol=0, atol=1e-9)
    q_read, qd_read = robot.read_state(data)
    np.testing.assert_array_equal(q_read, q)
    np.testing.assert_array_equal(qd_read, qd)


def test_mjcf_and_urdf_have_the_same_dynamics(both: tuple[RobotModel, RobotModel]) -> None:
    xml, urdf = both
    for q, qd, qdd in zip(*_states(xml), strict=True):
        tau = xml.inverse_dynamics_mujoco(q, qd, qdd)
        for r in (xml, urdf):
            np.testing.assert_allclose(
                r.inverse_dynamics_mujoco(q, qd, qdd), tau, rtol=0, atol=TORQUE_ATOL
            )
            np.testing.assert_allclose(
                r.inverse_dynamics_pinocchio(q, qd, qdd), tau, rtol=0, atol=TORQUE_ATOL
            )


def test_robot_model_is_frozen(robot: RobotModel) -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        robot.nv = 3  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        robot.damping[0] = 0.0


def test_load_is_deterministic() -> None:
    a, b = load_robot(asset(ASSETS[0])), load_robot(asset(ASSETS[0]))
    assert a.max_torque_mismatch == b.max_torque_mismatch
    assert a.torque_scale == b.torque_scale


def test_joint_selection_locks_the_others() -> None:
    robot = load_robot(asset(ASSETS[1]), joints=["elbow"])
    assert robot.joint_names == ("elbow",)
    assert robot.nv == 1 and robot.mj_model.nv == 1 and robot.mj_model.nu == 1
    assert robot.max_torque_mismatch <= TORQUE_ATOL
    with pytest.raises(ModelError, match="unknown joint 'wrist'; movable joints: shoulder, elbow"):
        load_robot(asset(ASSETS[1]), joints=["wrist"])


# -- continuous joints, missing meshes, effort limits ------------------------------------

CONTINUOUS_URDF = """<?xml version="1.0"?>
<robot name="mixed">
  <link name="base"/>
  <joint name="spin" type="continuous">
    <parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <dynamics damping="0.3"/>
  </joint>
  <link name="l1">
    <inertial><origin xyz="0.1 0.02 0.05"/><mass value="1.2"/>
      <inertia ixx="0.01" ixy="0.001" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
    <visual><geometry><mesh filename="package://nowhere/meshes/l1.dae"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/missing.stl"/></geometry></collision>
  </link>
  <joint name="lift" type="revolute">
    <parent link="l1"/><child link="l2"/><origin xyz="0.3 0 0.1" rpy="0.3 0.2 0.1"/>
    <axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="7" velocity="1"/>
    <dynamics damping="0.1"/>
  </joint>
  <link name="l2">
    <inertial><origin xyz="0.2 0 0.01"/><mass value="0.7"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><geometry><mesh filename="package://nowhere/meshes/l2.stl"/></geometry></visual>
  </link>
  <joint name="slide" type="prismatic">
    <parent link="l2"/><child link="l3"/><origin xyz="0.4 0 0"/>
    <axis xyz="1 0 0"/><limit lower="-0.1" upper="0.2" effort="20" velocity="1"/>
  </joint>
  <link name="l3">
    <inertial><origin xyz="0.05 0 0"/><mass value="0.3"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
</robot>
"""


@pytest.fixture(scope="module")
def mixed(tmp_path_factory: pytest.TempPathFactory) -> RobotModel:
    path = tmp_path_factory.mktemp("mixed") / "mixed.urdf"
    path.write_text(CONTINUOUS_URDF)
    return load_robot(path)


def test_continuous_joint_urdf_with_missing_meshes_loads(mixed: RobotModel) -> None:
    assert mixed.joint_names == ("spin", "lift", "slide")
    assert mixed.joint_types == ("continuous", "revolute", "prismatic")
    assert (mixed.nq, mixed.nv) == (4, 3)
    assert mixed.has_continuous_joints
    np.testing.assert_array_equal(mixed.joint_ranges[0], [-np.pi, np.pi])
    np.testing.assert_array_equal(mixed.joint_ranges[1:], [[-1.5, 1.5], [-0.1, 0.2]])
    np.testing.assert_array_equal(mixed.effort_limits, [np.inf, 7.0, 20.0])
    np.testing.assert_array_equal(mixed.gravity, [0.0, 0.0, -9.81])
    assert mixed.max_torque_mismatch <= TORQUE_ATOL


def test_pin_configuration_of_continuous_joints(mixed: RobotModel) -> None:
    q = np.array([2.5, -0.4, 0.1])
    pq = mixed.pin_configuration(q)
    np.testing.assert_allclose(pq, [np.cos(2.5), np.sin(2.5), -0.4, 0.1], rtol=0, atol=1e-15)
    np.testing.assert_allclose(mixed.joint_positions(pq), q, rtol=0, atol=1e-15)
    wrapped = mixed.joint_positions(mixed.pin_configuration(np.array([2.5 + 2 * np.pi, 0, 0])))
    assert wrapped[0] == pytest.approx(2.5, abs=1e-12)
    # Pinocchio's own integrate agrees with our conversion for a velocity step
    dq = np.array([0.7, 0.2, -0.05])
    stepped = pin.integrate(mixed.pin_model, pq, dq)
    wrap = np.angle(np.exp(1j * (mixed.joint_positions(stepped) - (q + dq))))
    np.testing.assert_allclose(wrap, 0.0, rtol=0, atol=1e-12)


def test_continuous_joint_dynamics_agree(mixed: RobotModel) -> None:
    for q, qd, qdd in zip(*_states(mixed), strict=True):
        np.testing.assert_allclose(
            mixed.inverse_dynamics_pinocchio(q, qd, qdd),
            mixed.inverse_dynamics_mujoco(q, qd, qdd),
            rtol=0,
            atol=TORQUE_ATOL,
        )


# -- refusals ----------------------------------------------------------------------------


def _one_line(exc: pytest.ExceptionInfo[ModelError]) -> str:
    message = str(exc.value)
    assert "\n" not in message
    return message


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ModelError) as exc:
        load_robot(tmp_path / "nope.urdf")
    assert "nope.urdf: no such robot description file" in _one_line(exc)


def test_malformed_xml(tmp_path: Path) -> None:
    path = tmp_path / "broken.xml"
    path.write_text("<mujoco>\n  <worldbody>\n    <body>\n</mujoco>\n")
    with pytest.raises(ModelError) as exc:
        load_robot(path)
    message = _one_line(exc)
    assert str(path) in message and "malformed XML" in message and "line 4" in message


def test_neither_urdf_nor_mjcf(tmp_path: Path) -> None:
    path = tmp_path / "world.sdf"
    path.write_text("<sdf version='1.6'><model name='m'/></sdf>")
    with pytest.raises(ModelError, match=r"neither URDF .* nor MJCF .*root element is <sdf>"):
        load_robot(path)


@pytest.mark.parametrize(
    ("name", "text"),
    [
        (
            "fixed.urdf",
            '<robot name="r"><link name="a"/><link name="b"><inertial><mass value="1"/>'
            '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'
            '<joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint></robot>',
        ),
        (
            "static.xml",
            '<mujoco><worldbody><body name="b"><geom size="0.1"/></body></worldbody></mujoco>',
        ),
    ],
)
def test_no_movable_joint(tmp_path: Path, name: str, text: str) -> None:
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(ModelError) as exc:
        load_robot(path)
    assert "has no movable joint" in _one_line(exc)


def _variant(tmp_path: Path, old: str, new: str) -> Path:
    text = asset("two_link_arm.xml").read_text()
    assert old in text
    path = tmp_path / "variant.xml"
    path.write_text(text.replace(old, new, 1))
    return path


def test_negative_armature_is_refused(tmp_path: Path) -> None:
    """MuJoCo compiles a negative armature (with a warning); arm_clac refuses it."""
    path = _variant(tmp_path, 'damping="1.6"', 'damping="1.6" armature="-0.01"')
    with pytest.raises(ModelError) as exc:
        load_robot(path)
    assert _one_line(exc).endswith(
        "joint 'elbow' has armature (rotor inertia) -0.01; it must be >= 0"
    )


def test_armature_is_modelled_in_both_engines(tmp_path: Path) -> None:
    path = _variant(tmp_path, 'damping="1.6"', 'damping="1.6" armature="0.01"')
    robot = load_robot(path)
    np.testing.assert_array_equal(robot.armature, [0.0, 0.01])
    np.testing.assert_array_equal(robot.pin_model.armature, [0.0, 0.01])
    assert robot.max_torque_mismatch <= robot.tolerance * robot.torque_scale
    q, qd, qdd = np.zeros(2), np.zeros(2), np.array([0.0, 1.0])
    plain = load_robot(asset("two_link_arm.xml"))
    delta = robot.inverse_dynamics_mujoco(q, qd, qdd) - plain.inverse_dynamics_mujoco(q, qd, qdd)
    np.testing.assert_allclose(delta, [0.0, 0.01], atol=1e-12)


def test_armature_mismatch_is_named(tmp_path: Path) -> None:
    robot = load_robot(_variant(tmp_path, 'damping="1.6"', 'damping="1.6" armature="0.01"'))
    mj_model, pin_model = _pair(robot)
    pin_model.armature = np.zeros(2)
    with pytest.raises(ModelError) as exc:
        RobotModel.from_models(mj_model, pin_model, path="arm.xml")
    message = _one_line(exc)
    assert "armature differs at joint 'elbow': MuJoCo 0.01 vs Pinocchio 0 kg·m²" in message


def test_frictionloss_is_modelled_and_measured(tmp_path: Path) -> None:
    path = _variant(tmp_path, 'damping="0.8"', 'damping="0.8" frictionloss="0.2"')
    robot = load_robot(path)
    np.testing.assert_array_equal(robot.frictionloss, [0.2, 0.0])
    assert robot.friction is not None and robot.notes == ()
    ignored = load_robot(path, friction="ignore")
    np.testing.assert_array_equal(ignored.frictionloss, [0.0, 0.0])
    assert ignored.friction is None
    assert ignored.notes == (
        "joint 'shoulder': dry friction 0.2 (frictionloss) dropped from the plant "
        "(--friction ignore)",
    )


def test_floating_base_is_refused(tmp_path: Path) -> None:
    path = _variant(
        tmp_path,
        '<body name="link1" pos="0 0 0">',
        '<body name="float"><freejoint name="float"/>'
        '<inertial pos="0 0 0" mass="1" diaginertia="0.1 0.1 0.1"/>'
        '<body name="link1" pos="0 0 0">',
    )
    path.write_text(path.read_text().replace("</worldbody>", "</body></worldbody>"))
    with pytest.raises(ModelError, match=r"joint 'float' is a JointModelFreeFlyer; supported:"):
        load_robot(path)


def test_damping_mismatch_is_named(tmp_path: Path) -> None:
    """MuJoCo's damper flag off: MuJoCo has no damping, Pinocchio still reads it."""
    path = _variant(
        tmp_path, '<flag contact="disable"/>', '<flag contact="disable" damper="disable"/>'
    )
    with pytest.raises(ModelError) as exc:
        load_robot(path)
    message = _one_line(exc)
    assert "disagree" in message and "damping differs at joint 'shoulder'" in message
    assert "MuJoCo 0 vs Pinocchio 0.8" in message


def _pair(robot: RobotModel) -> tuple[mujoco.MjModel, pin.Model]:
    return robot.mj_model.__copy__(), pin.Model(robot.pin_model)


def test_from_models_refuses_different_gravity(robot: RobotModel) -> None:
    mj_model, pin_model = _pair(robot)
    pin_model.gravity = pin.Motion(np.array([0.0, 0.0, -9.81, 0.0, 0.0, 0.0]))
    with pytest.raises(ModelError) as exc:
        RobotModel.from_models(mj_model, pin_model)
    message = _one_line(exc)
    assert "gravity differs: MuJoCo (0, 0, -9.8) vs Pinocchio (0, 0, -9.81)" in message
    assert "damping" not in message


def test_from_models_refuses_different_damping(robot: RobotModel) -> None:
    mj_model, pin_model = _pair(robot)
    pin_model.damping = np.array([0.8, 1.5])
    with pytest.raises(ModelError) as exc:
        RobotModel.from_models(mj_model, pin_model)
    message = _one_line(exc)
    assert "damping differs at joint 'elbow': MuJoCo 1.6 vs Pinocchio 1.5" in message
    assert "gravity" not in message


def test_from_models_refuses_different_inertia_and_names_the_joint(robot: RobotModel) -> None:
    mj_model, pin_model = _pair(robot)
    inertia = pin_model.inertias[2]
    pin_model.inertias[2] = pin.Inertia(inertia.mass, inertia.lever, 1.1 * inertia.inertia)
    with pytest.raises(ModelError, match=r"largest at joint 'elbow'.*inertial parameters"):
        RobotModel.from_models(mj_model, pin_model)


def test_from_models_accepts_the_matched_pair(robot: RobotModel) -> None:
    again = RobotModel.from_models(*_pair(robot), path=robot.path)
    assert again.max_torque_mismatch == robot.max_torque_mismatch


def test_from_models_refuses_a_plant_without_motors(robot: RobotModel) -> None:
    spec = mujoco.MjSpec.from_file(str(asset("two_link_arm.xml")))
    for actuator in list(spec.actuators):
        spec.delete(actuator)
    with pytest.raises(ModelError, match="one motor per joint"):
        RobotModel.from_models(spec.compile(), pin.Model(robot.pin_model))
