"""Loading real-world descriptions: meshes, world roots, mimic grippers, friction, refusals.

Every model is a tiny URDF/MJCF written to ``tmp_path``; each accepted one is checked
against MuJoCo's ``mj_inverse`` on states the load-time check did not use.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from tolerances import N_STATES, SEED, TORQUE_ATOL

from arm_clac.errors import ModelError
from arm_clac.robot import RobotModel, load_robot

INERTIAL = (
    '<inertial><origin xyz="{x} 0 0"/><mass value="{m}"/>'
    '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>'
)

GRIPPER_ARM = f"""<?xml version="1.0"?>
<robot name="gripper_arm">
  <link name="world"/>
  <joint name="fix" type="fixed"><parent link="world"/><child link="base"/></joint>
  <link name="base">{INERTIAL.format(x=0, m=2)}
    <visual><geometry><mesh filename="package://gripper_arm/meshes/base.dae"/></geometry></visual>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="upper"/><origin xyz="0 0 0.2"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="50" velocity="1.5"/>
    <dynamics damping="0.4" friction="0.7"/>
  </joint>
  <link name="upper">{INERTIAL.format(x=0.2, m=1.5)}
    <visual><geometry><mesh filename="package://gripper_arm/meshes/upper.dae"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/upper_collision.stl"/></geometry></collision>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="upper"/><child link="fore"/><origin xyz="0.4 0 0" rpy="0.2 0 0"/>
    <axis xyz="0 1 0"/><limit lower="0.3" upper="2.5" effort="20" velocity="2"/>
    <dynamics damping="0.2"/>
  </joint>
  <link name="fore">{INERTIAL.format(x=0.15, m=0.8)}</link>
  <joint name="finger_left" type="prismatic">
    <parent link="fore"/><child link="left"/><origin xyz="0.3 0.02 0"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="10" velocity="0.2"/>
  </joint>
  <link name="left">{INERTIAL.format(x=0.01, m=0.05)}</link>
  <joint name="finger_right" type="prismatic">
    <parent link="fore"/><child link="right"/><origin xyz="0.3 -0.02 0"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" effort="10" velocity="0.2"/>
    <mimic joint="finger_left"/>
  </joint>
  <link name="right">{INERTIAL.format(x=0.01, m=0.05)}</link>
</robot>
"""


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _agrees_on_fresh_states(robot: RobotModel) -> None:
    assert robot.max_torque_mismatch <= robot.tolerance * robot.torque_scale
    for q, qd, qdd in zip(*robot.sample_states(N_STATES, seed=SEED), strict=True):
        np.testing.assert_allclose(
            robot.inverse_dynamics_pinocchio(q, qd, qdd),
            robot.inverse_dynamics_mujoco(q, qd, qdd),
            rtol=0,
            atol=TORQUE_ATOL,
        )


@pytest.fixture(scope="module")
def gripper_arm(tmp_path_factory: pytest.TempPathFactory) -> RobotModel:
    return load_robot(_write(tmp_path_factory.mktemp("g"), "gripper_arm.urdf", GRIPPER_ARM))


def test_public_style_urdf_loads(gripper_arm: RobotModel) -> None:
    """package:// DAE meshes, a `world` root, friction, effort limits, a mimic finger."""
    r = gripper_arm
    assert r.joint_names == ("shoulder", "elbow", "finger_left")
    assert r.joint_types == ("revolute", "revolute", "prismatic")
    assert r.locked_joints == ("finger_right",) and r.locked_posture == (0.0,)
    assert r.mj_model.neq == 0  # the mimic equality went with the locked joint
    np.testing.assert_array_equal(r.damping, [0.4, 0.2, 0.0])
    np.testing.assert_array_equal(r.effort_limits, [50.0, 20.0, 10.0])
    np.testing.assert_array_equal(r.velocity_limits, [1.5, 2.0, 0.2])
    assert np.all(r.mj_model.dof_frictionloss == 0)
    assert len(r.notes) == 1 and "'shoulder': dry friction 0.7" in r.notes[0]
    _agrees_on_fresh_states(r)


def test_mimic_joint_cannot_be_controlled(tmp_path: Path) -> None:
    path = _write(tmp_path, "g.urdf", GRIPPER_ARM)
    with pytest.raises(ModelError, match="'finger_right' mimics 'finger_left'"):
        load_robot(path, joints=["shoulder", "finger_right"])


def test_unknown_joint_lists_the_valid_ones(tmp_path: Path) -> None:
    path = _write(tmp_path, "g.urdf", GRIPPER_ARM)
    with pytest.raises(ModelError) as exc:
        load_robot(path, joints=["wrist"])
    assert "unknown joint 'wrist'; movable joints: shoulder, elbow, finger_left, finger_right" in (
        str(exc.value)
    )


def test_locked_joint_posture_matches_the_full_model(tmp_path: Path) -> None:
    """Torque at the shoulder with the elbow locked at 1.1 = the full arm's at q_elbow = 1.1."""
    path = _write(tmp_path, "g.urdf", GRIPPER_ARM)
    full = load_robot(path)
    reduced = load_robot(path, joints=["shoulder"], locked_posture={"elbow": 1.1})
    assert reduced.locked_joints == ("elbow", "finger_left", "finger_right")
    assert reduced.locked_posture == (1.1, 0.0, 0.0)
    _agrees_on_fresh_states(reduced)
    for q, qd, qdd in zip(*reduced.sample_states(20, seed=SEED), strict=True):
        tau = full.inverse_dynamics_mujoco(
            np.array([q[0], 1.1, 0.0]), np.array([qd[0], 0, 0]), np.array([qdd[0], 0, 0])
        )
        np.testing.assert_allclose(
            reduced.inverse_dynamics_mujoco(q, qd, qdd), tau[:1], rtol=0, atol=TORQUE_ATOL
        )


def test_default_lock_is_mid_range_when_zero_is_outside(tmp_path: Path) -> None:
    path = _write(tmp_path, "g.urdf", GRIPPER_ARM)
    robot = load_robot(path, joints=["shoulder"])
    assert robot.locked_posture[0] == pytest.approx(1.4)  # elbow range [0.3, 2.5]
    _agrees_on_fresh_states(robot)


def test_locked_posture_outside_range_is_refused(tmp_path: Path) -> None:
    path = _write(tmp_path, "g.urdf", GRIPPER_ARM)
    with pytest.raises(ModelError, match=r"locked_posture of joint 'elbow' is 3\.0, outside"):
        load_robot(path, joints=["shoulder"], locked_posture={"elbow": 3.0})


FLOATING = f"""<robot name="flyer"><link name="world"/>
  <joint name="base_free" type="floating"><parent link="world"/><child link="b"/></joint>
  <link name="b">{INERTIAL.format(x=0, m=1)}</link>
  <joint name="j" type="revolute"><parent link="b"/><child link="c"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="c">{INERTIAL.format(x=0.1, m=1)}</link></robot>"""

NO_INERTIA = """<robot name="ghost"><link name="world"/><link name="a"/>
  <joint name="fix" type="fixed"><parent link="world"/><child link="a"/></joint>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="b"><visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual></link>
</robot>"""

CLOSED_CHAIN = """<mujoco><worldbody>
  <body name="a"><joint name="ja" axis="0 1 0"/>
    <geom type="capsule" size="0.05" fromto="0 0 0 0.5 0 0"/>
    <body name="b" pos="0.5 0 0"><joint name="jb" axis="0 1 0"/>
      <geom type="capsule" size="0.05" fromto="0 0 0 0.5 0 0"/></body></body>
  <body name="c" pos="1 0 0"><joint name="jc" axis="0 1 0"/>
    <geom type="capsule" size="0.05" fromto="0 0 0 0 0 0.5"/></body>
</worldbody>
<equality><connect name="loop" body1="b" body2="c" anchor="0.5 0 0"/></equality>
</mujoco>"""

PLANAR = FLOATING.replace('type="floating"', 'type="planar"')


@pytest.mark.parametrize(
    ("name", "text", "fragment"),
    [
        ("flyer.urdf", FLOATING, "joint 'base_free' is a JointModelFreeFlyer"),
        ("flyer.urdf", FLOATING, "a floating base"),
        ("planar.urdf", PLANAR, "a planar joint (3 DoF)"),
        ("ghost.urdf", NO_INERTIA, "mass matrix is singular"),
        ("ghost.urdf", NO_INERTIA, "joint 'j1' moves no mass or inertia (link 'b'"),
        ("loop.xml", CLOSED_CHAIN, "equality 'loop' (connect, between 'b' and 'c') closes a"),
    ],
)
def test_unusable_models_are_refused_in_one_line(
    tmp_path: Path,
    name: str,
    text: str,
    fragment: str,
) -> None:
    with pytest.raises(ModelError) as exc:
        load_robot(_write(tmp_path, name, text))
    message = str(exc.value)
    assert "\n" not in message and fragment in message, message


COUPLED = """<mujoco><worldbody>
  <body name="a"><joint name="ja" axis="0 1 0"/>
    <geom type="capsule" size="0.05" fromto="0 0 0 0.5 0 0"/>
    <body name="b" pos="0.5 0 0"><joint name="jb" axis="0 1 0"/>
      <geom type="capsule" size="0.05" fromto="0 0 0 0.5 0 0"/>
      <body name="c" pos="0.5 0 0"><joint name="jc" axis="0 1 0"/>
        <geom type="capsule" size="0.02" fromto="0 0 0 0.1 0 0"/></body></body></body>
</worldbody>
<equality><joint name="couple" joint1="jc" joint2="jb"/></equality>
</mujoco>"""


def test_mjcf_joint_equality_is_a_mimic_joint(tmp_path: Path) -> None:
    robot = load_robot(_write(tmp_path, "coupled.xml", COUPLED))
    assert robot.joint_names == ("ja", "jb") and robot.locked_joints == ("jc",)
    assert robot.mj_model.neq == 0
    _agrees_on_fresh_states(robot)
