"""Regressor: every parameterisation against MuJoCo, Pinocchio and the paper's Table IV."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from paper_arm import THETA, auxiliary_torque, phi_transpose
from tolerances import N_STATES, PARAM_ATOL, REGRESSOR_ATOL, ROUNDOFF_RTOL, SEED, TORQUE_ATOL

from arm_clac.errors import ConfigError
from arm_clac.paths import asset
from arm_clac.regressor import (
    KINDS,
    REGRESSORS,
    BaseRegressor,
    PaperRegressor,
    Regressor,
    StandardRegressor,
    make_regressor,
)
from arm_clac.regressor.paper import PAPER_PARAMETERS
from arm_clac.robot import RobotModel, load_robot

ASSETS = ("two_link_arm.xml", "two_link_arm.urdf")


@pytest.fixture(scope="module", params=ASSETS)
def robot(request: pytest.FixtureRequest) -> RobotModel:
    return load_robot(asset(request.param))


@pytest.fixture(scope="module")
def regressors(robot: RobotModel) -> dict[str, Regressor]:
    return {kind: make_regressor(robot, kind) for kind in KINDS}


def _states(robot: RobotModel) -> tuple[np.ndarray, ...]:
    """(q, q̇, v, v̇, q̈) rows with v ≠ q̇."""
    q, qd, qdd = robot.sample_states(N_STATES, seed=SEED)
    _, v, vd = robot.sample_states(N_STATES, seed=SEED + 1)
    return q, qd, v, vd, qdd


def _pinocchio_auxiliary(robot: RobotModel, q, qd, v, vd) -> np.ndarray:
    """Independent oracle: M v̇ + C(q, q̇) v + D q̇ + g from crba / Coriolis / gravity."""
    model, data = robot.pin_model, robot.pin_model.createData()
    pq = robot.pin_configuration(q)
    upper = pin.crba(model, data, pq)  # fills the upper triangle only
    mass = np.triu(upper) + np.triu(upper, 1).T
    coriolis = pin.computeCoriolisMatrix(model, data, pq, qd).copy()
    gravity = pin.computeGeneralizedGravity(model, data, pq)
    return mass @ vd + coriolis @ v + robot.damping * qd + gravity


def test_registry_of_parameterisations(robot: RobotModel, regressors: dict[str, Regressor]) -> None:
    assert KINDS == ("base", "paper", "standard")
    assert REGRESSORS == {
        "base": BaseRegressor,
        "paper": PaperRegressor,
        "standard": StandardRegressor,
    }
    n_standard = 10 * robot.nv + robot.nv
    for kind, reg in regressors.items():
        assert type(reg) is REGRESSORS[kind]
        assert reg.kind == kind and reg.robot is robot
        assert len(reg.param_names) == reg.n_params == reg.theta_true.shape[0]
        assert reg.standard_map.shape == (reg.n_params, n_standard)
    standard = regressors["standard"]
    np.testing.assert_array_equal(standard.standard_map, np.eye(n_standard))
    assert standard.param_names[:3] == ("shoulder.m", "shoulder.mx", "shoulder.my")
    assert standard.param_names[-2:] == ("shoulder.kv", "elbow.kv")


@pytest.mark.parametrize("kind", KINDS)
def test_regression_reproduces_mj_inverse(
    robot: RobotModel, regressors: dict[str, Regressor], kind: str
) -> None:
    reg = regressors[kind]
    q, qd, _, _, qdd = _states(robot)
    for k in range(N_STATES):
        tau = robot.inverse_dynamics_mujoco(q[k], qd[k], qdd[k])
        full = reg.full(q[k], qd[k], qdd[k])
        assert full.shape == (robot.nv, reg.n_params)
        np.testing.assert_allclose(full @ reg.theta_true, tau, rtol=0, atol=TORQUE_ATOL)
        slotine_li = reg(q[k], qd[k], qd[k], qdd[k])
        np.testing.assert_allclose(slotine_li @ reg.theta_true, tau, rtol=0, atol=TORQUE_ATOL)
        np.testing.assert_allclose(slotine_li, full, rtol=0, atol=REGRESSOR_ATOL)


@pytest.mark.parametrize("kind", KINDS)
def test_slotine_li_regressor_matches_pinocchio_oracle(
    robot: RobotModel, regressors: dict[str, Regressor], kind: str
) -> None:
    reg = regressors[kind]
    for q, qd, v, vd, _ in zip(*_states(robot), strict=True):
        expected = _pinocchio_auxiliary(robot, q, qd, v, vd)
        np.testing.assert_allclose(reg(q, qd, v, vd) @ reg.theta_true, expected, atol=TORQUE_ATOL)


@pytest.mark.parametrize("kind", KINDS)
def test_learn_terms_may_reuse_the_command_terms_of_the_same_q(
    robot: RobotModel, regressors: dict[str, Regressor], kind: str
) -> None:
    """The controller computes Y(q, q̇, v, v̇) first; Y(q, q̇, q̇, q̈) may share its terms."""
    reg = regressors[kind]
    for q, qd, v, vd, qdd in list(zip(*_states(robot), strict=True))[:20]:
        w1 = (qd + v) * 0.5
        command = reg.command_terms(q, vd, w1, w1 - v)
        out = np.zeros((robot.nv, reg.n_params))
        type(reg).assemble_full(reg.consts, reg.learn_terms(q, qd, qdd, command), qd, out)
        tau = robot.inverse_dynamics_mujoco(q, qd, qdd)
        np.testing.assert_allclose(out @ reg.theta_true, tau, rtol=0, atol=TORQUE_ATOL)
        np.testing.assert_allclose(out, reg.full(q, qd, qdd), rtol=0, atol=REGRESSOR_ATOL)


@pytest.mark.parametrize("kind", KINDS)
def test_gravity_appears_once(regressors: dict[str, Regressor], kind: str) -> None:
    """At rest (q̇ = v = v̇ = 0) the regressor gives exactly the gravity torque."""
    reg = regressors[kind]
    q, zero = np.array([0.0, 0.0]), np.zeros(2)
    g = 9.8 * np.array([2 * 0.4 + 1.4 * 0.8 + 1.4 * 0.4, 1.4 * 0.4])
    np.testing.assert_allclose(reg(q, zero, zero, zero) @ reg.theta_true, g, atol=TORQUE_ATOL)
    # the polarised velocity terms carry no gravity: C(q, 0) v = 0 and C(q, q̇) 0 = 0
    qd, v = np.array([0.7, -1.3]), np.array([-0.4, 2.1])
    np.testing.assert_allclose(reg(q, zero, v, zero) @ reg.theta_true, g, atol=TORQUE_ATOL)
    np.testing.assert_allclose(
        reg(q, qd, zero, zero) @ reg.theta_true, g + np.array([0.8, 1.6]) * qd, atol=TORQUE_ATOL
    )


def test_paper_regressor_is_table_iv(robot: RobotModel, regressors: dict[str, Regressor]) -> None:
    reg = regressors["paper"]
    assert reg.n_params == 7
    assert reg.param_names == ("theta1", "theta2", "theta3", "theta4", "theta5", "kv1", "kv2")
    np.testing.assert_allclose(reg.theta_true, THETA, rtol=0, atol=PARAM_ATOL)
    for q, qd, v, vd, _ in zip(*_states(robot), strict=True):
        np.testing.assert_allclose(
            reg(q, qd, v, vd), phi_transpose(q, qd, v, vd), rtol=0, atol=TORQUE_ATOL
        )
        np.testing.assert_allclose(
            reg(q, qd, v, vd) @ reg.theta_true, auxiliary_torque(q, qd, v, vd), atol=TORQUE_ATOL
        )


def test_base_parameters_of_the_two_link_arm(regressors: dict[str, Regressor]) -> None:
    base, standard = regressors["base"], regressors["standard"]
    assert standard.n_params == 22
    assert base.n_params == 8  # 6 inertial + 2 friction
    assert base.param_names[-2:] == ("shoulder.kv", "elbow.kv")
    assert base.standard_map.shape == (8, 22)
    np.testing.assert_allclose(base.theta_true, base.standard_map @ standard.theta_true)
    np.testing.assert_array_equal(base.theta_true[-2:], [0.8, 1.6])


def test_base_reproduces_standard_for_any_parameters(
    robot: RobotModel, regressors: dict[str, Regressor]
) -> None:
    """Y_base (B θ) = Y_standard θ for every θ, not just the true one."""
    base, standard = regressors["base"], regressors["standard"]
    thetas = np.random.default_rng(SEED).standard_normal((standard.n_params, 5))
    for q, qd, v, vd, _ in zip(*_states(robot), strict=True):
        np.testing.assert_allclose(
            base(q, qd, v, vd) @ (base.standard_map @ thetas),
            standard(q, qd, v, vd) @ thetas,
            rtol=0,
            atol=TORQUE_ATOL,
        )


def test_standard_regressor_has_rank_of_base(
    robot: RobotModel, regressors: dict[str, Regressor]
) -> None:
    standard = regressors["standard"]
    q, qd, _, _, qdd = _states(robot)
    stacked = np.vstack([standard.full(*s) for s in zip(q, qd, qdd, strict=True)])
    scale = np.linalg.norm(stacked, axis=0)
    live = scale > 0
    assert np.linalg.matrix_rank(stacked[:, live] / scale[live], tol=1e-9) == 8


def test_mjcf_and_urdf_regressors_agree() -> None:
    xml, urdf = (make_regressor(load_robot(asset(a)), "paper") for a in ASSETS)
    np.testing.assert_allclose(xml.theta_true, urdf.theta_true, rtol=0, atol=PARAM_ATOL)
    for q, qd, v, vd, _ in zip(*_states(xml.robot), strict=True):
        np.testing.assert_allclose(xml(q, qd, v, vd), urdf(q, qd, v, vd), atol=TORQUE_ATOL)


def test_regressor_is_deterministic(robot: RobotModel) -> None:
    a, b = make_regressor(robot, "base"), make_regressor(robot, "base")
    np.testing.assert_array_equal(a.standard_map, b.standard_map)
    assert a.param_names == b.param_names
    q, qd, v, vd = np.array([0.1, 0.2]), np.array([0.3, 0.4]), np.array([0.5, 0.6]), np.ones(2)
    np.testing.assert_array_equal(a(q, qd, v, vd), b(q, qd, v, vd))


def test_outputs_are_fresh_and_parameters_read_only(regressors: dict[str, Regressor]) -> None:
    reg = regressors["paper"]
    q, qd = np.array([0.1, 0.2]), np.array([0.3, 0.4])
    first = reg.full(q, qd, qd)
    reg.full(q + 1.0, qd, qd)
    np.testing.assert_array_equal(first, reg.full(q, qd, qd))
    with pytest.raises(ValueError, match="read-only"):
        reg.theta_true[0] = 0.0


def test_unknown_kind(robot: RobotModel) -> None:
    with pytest.raises(ConfigError, match="unknown regressor kind 'papper'; choose one of: base"):
        make_regressor(robot, "papper")


# -- arms that are not the paper's ------------------------------------------------------


def _urdf_variant(tmp_path: Path, old: str, new: str) -> RobotModel:
    text = asset("two_link_arm.urdf").read_text()
    assert old in text
    path = tmp_path / "variant.urdf"
    path.write_text(text.replace(old, new))
    return load_robot(path)


def test_paper_refuses_off_axis_centre_of_mass(tmp_path: Path) -> None:
    robot = _urdf_variant(
        tmp_path,
        '<origin xyz="0.4 0 0" rpy="0 0 0"/>\n      <mass value="1.4"/>',
        '<origin xyz="0.4 0 0.05" rpy="0 0 0"/>\n      <mass value="1.4"/>',
    )
    with pytest.raises(ConfigError, match=r"'paper' does not fit .*use kind 'base'"):
        make_regressor(robot, "paper")
    base = make_regressor(robot, "base")  # still fine: an extra first moment, same count
    assert base.n_params == 8


def test_paper_refuses_q_not_from_the_horizontal(tmp_path: Path) -> None:
    robot = _urdf_variant(tmp_path, '<axis xyz="0 -1 0"/>', '<axis xyz="0 1 0"/>')
    with pytest.raises(ConfigError, match="q = 0 is not link 1 horizontal with q > 0 raising it"):
        make_regressor(robot, "paper")


def test_paper_refuses_other_arms(tmp_path: Path) -> None:
    one = load_robot(asset("two_link_arm.xml"), joints=["elbow"])
    with pytest.raises(ConfigError, match="planar two-link arm"):
        make_regressor(one, "paper")


# -- continuous joints (nq ≠ nv) ---------------------------------------------------------

CONTINUOUS_URDF = """<?xml version="1.0"?>
<robot name="spinner">
  <link name="base"/>
  <joint name="yaw" type="continuous">
    <parent link="base"/><child link="l1"/><axis xyz="0 0 1"/><dynamics damping="0.2"/>
  </joint>
  <link name="l1">
    <inertial><origin xyz="0.05 0.01 0.1"/><mass value="1.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="pitch" type="continuous">
    <parent link="l1"/><child link="l2"/><origin xyz="0 0 0.2" rpy="0.1 0 0"/>
    <axis xyz="0 1 0"/><dynamics damping="0.05"/>
  </joint>
  <link name="l2">
    <inertial><origin xyz="0.3 0 0"/><mass value="0.5"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
  </link>
</robot>
"""


def test_continuous_joint_regressor(tmp_path: Path) -> None:
    path = tmp_path / "spinner.urdf"
    path.write_text(CONTINUOUS_URDF)
    robot = load_robot(path)
    assert (robot.nq, robot.nv) == (4, 2)
    regs = [make_regressor(robot, kind) for kind in ("standard", "base")]
    q, qd, v, vd, qdd = _states(robot)
    q = q + 4 * np.pi  # angles beyond one turn map to the same configuration
    for k in range(N_STATES):
        tau = robot.inverse_dynamics_mujoco(q[k], qd[k], qdd[k])
        oracle = _pinocchio_auxiliary(robot, q[k], qd[k], v[k], vd[k])
        for reg in regs:
            np.testing.assert_allclose(
                reg.full(q[k], qd[k], qdd[k]) @ reg.theta_true, tau, atol=TORQUE_ATOL
            )
            np.testing.assert_allclose(
                reg(q[k], qd[k], v[k], vd[k]) @ reg.theta_true, oracle, atol=TORQUE_ATOL
            )
    with pytest.raises(ConfigError, match="paper"):
        make_regressor(robot, "paper")


def test_single_joint_regressor() -> None:
    """nv = 1: Pinocchio hands back its (1, 10) regressor as a 1-D array."""
    robot = load_robot(asset("two_link_arm.xml"), joints=["elbow"])
    q, qd, qdd = robot.sample_states(N_STATES, seed=SEED)
    for kind in ("standard", "base"):
        reg = make_regressor(robot, kind)
        for k in range(N_STATES):
            tau = robot.inverse_dynamics_mujoco(q[k], qd[k], qdd[k])
            y = reg(q[k], qd[k], qd[k], qdd[k])
            assert y.shape == (1, reg.n_params)
            np.testing.assert_allclose(y @ reg.theta_true, tau, rtol=0, atol=TORQUE_ATOL)
            np.testing.assert_allclose(reg.full(q[k], qd[k], qdd[k]), y, atol=REGRESSOR_ATOL)


def _link_quantities(robot: RobotModel) -> dict[str, float]:
    """The paper's m_j, l_j, l_cj, I_j, k_vj of a planar two-link arm, read from MuJoCo.

    An oracle independent of the regressor (which reads Pinocchio's inertias about each
    joint): MuJoCo's compiled bodies at q = 0, each link's centre of mass and its inertia
    about that centre rotated onto the joint axis.
    """
    model = robot.mj_model
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    values: dict[str, float] = {}
    anchors = []
    for j, name in enumerate(robot.joint_names, start=1):
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        body = model.jnt_bodyid[jid]
        axis, anchor = data.xaxis[jid], data.xanchor[jid]
        r = data.xipos[body] - anchor
        rotation = data.ximat[body].reshape(3, 3)
        inertia = rotation @ np.diag(model.body_inertia[body]) @ rotation.T
        values[f"m{j}"] = float(model.body_mass[body])
        values[f"lc{j}"] = float(np.linalg.norm(r - (r @ axis) * axis))
        values[f"I{j}"] = float(axis @ inertia @ axis)
        values[f"kv{j}"] = float(model.dof_damping[model.jnt_dofadr[jid]])
        anchors.append(anchor.copy())
    values["l1"] = float(np.linalg.norm(anchors[1] - anchors[0]))
    return values


def test_paper_descriptions_are_the_parameters_theta_true_holds(
    regressors: dict[str, Regressor],
) -> None:
    # The expressions the viewer shows, evaluated at the file's own inertials, are the θ the
    # regressor computes (from Pinocchio's inertias about the joints, another route):
    # ROUNDOFF_RTOL, a handful of products and sums each way.
    reg = regressors["paper"]
    symbols = _link_quantities(reg.robot)
    expected = [p.value(symbols) for p in PAPER_PARAMETERS]
    np.testing.assert_allclose(reg.theta_true, expected, rtol=ROUNDOFF_RTOL, atol=0.0)
    assert reg.param_names == tuple(p.name for p in PAPER_PARAMETERS)
    assert reg.param_descriptions[0] == "I1 + m1 l_c1² + m2 l1² + I2 + m2 l_c2² [kg·m²]"
    assert reg.param_descriptions[5] == "k_v1 [N·m·s/rad]"
    assert "viscous friction" in reg.symbols
    # The base regressor's names are their own descriptions.
    assert regressors["base"].param_descriptions == regressors["base"].param_names
