"""The q̈-free momentum form: the Cᵀq̇ regressor, Y_p and N, and the closed loop (issue 17)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from test_regressor import CONTINUOUS_URDF
from tolerances import TORQUE_ATOL

from arm_clac.cli import main
from arm_clac.comparison import load_config, prepare, run_variant, with_overrides
from arm_clac.controller import ControllerConfig
from arm_clac.errors import ConfigError
from arm_clac.paths import asset, experiment
from arm_clac.regressor import make_regressor
from arm_clac.regressor.momentum import coriolis_transpose_into, kinematics
from arm_clac.robot import RobotModel, load_robot

ROBOTS = (
    next((p for p in Path(pin.__file__).parents if p.name == "cmeel.prefix"), Path("/nonexistent"))
    / "share/example-robot-data/robots"
)
SHIPPED = (
    "two_link_arm.xml",
    "two_link_arm.urdf",
    "three_link_arm.urdf",
    "panda_arm.xml",
    "servo_arm.xml",
)
PUBLIC = {
    "ur5": ROBOTS / "ur_description/urdf/ur5_robot.urdf",
    "panda": ROBOTS / "panda_description/urdf/panda.urdf",  # 7 revolute + 1 prismatic
}
ACCEPTANCE_STATES = 1000
"""Random states per shipped arm (issue 17's acceptance)."""
PUBLIC_STATES = 300
CT_RTOL = 1e-10
"""Relative agreement of ``Y_CT θ`` with Pinocchio's ``C(q, q̇)ᵀ q̇``."""
CT_ATOL = 1e-13
"""[N·m] Absolute floor of that comparison (states where Cᵀq̇ is nearly 0)."""
QUIET = {"output.recording": False, "output.figures": False}


def _pin_coriolis_transpose(robot: RobotModel, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    model, data = robot.pin_model, robot.pin_model.createData()
    c = pin.computeCoriolisMatrix(model, data, robot.pin_configuration(q), qd)
    return np.asarray(c.T @ qd)


def _worst_relative(robot: RobotModel, ct: Any, n: int, seed: int = 7) -> float:
    """Largest ``‖ct(q, q̇) θ_std − Cᵀq̇‖ / (‖Cᵀq̇‖ + CT_ATOL/CT_RTOL)`` over n random states."""
    reg = make_regressor(robot, "standard")
    inertial = reg.theta_standard[: reg.n_inertial]
    q, qd, _ = robot.sample_states(n, seed=seed)
    worst = 0.0
    for k in range(n):
        oracle = _pin_coriolis_transpose(robot, q[k], qd[k])
        err = np.linalg.norm(ct(reg, q[k], qd[k]) @ inertial - oracle)
        worst = max(worst, float(err / (np.linalg.norm(oracle) + CT_ATOL / CT_RTOL)))
    return worst


def _ct(reg: Any, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    return np.asarray(reg.coriolis_transpose(q, qd))


@pytest.mark.parametrize("name", SHIPPED)
def test_coriolis_transpose_matches_pinocchio_on_shipped_arms(name: str) -> None:
    """Acceptance: 1000 random states of each shipped arm, to 1e-10 relative."""
    robot = load_robot(asset(name))
    assert _worst_relative(robot, _ct, ACCEPTANCE_STATES) < CT_RTOL


@pytest.mark.parametrize("name", sorted(PUBLIC))
def test_coriolis_transpose_matches_pinocchio_on_public_arms(name: str) -> None:
    if not PUBLIC[name].is_file():
        pytest.skip("example-robot-data not installed")
    robot = load_robot(PUBLIC[name])
    assert _worst_relative(robot, _ct, PUBLIC_STATES) < CT_RTOL


def test_coriolis_transpose_of_continuous_joints(tmp_path: Path) -> None:
    path = tmp_path / "spinner.urdf"
    path.write_text(CONTINUOUS_URDF)
    robot = load_robot(path)
    assert robot.has_continuous_joints
    assert _worst_relative(robot, _ct, PUBLIC_STATES) < CT_RTOL


def _broken_supports(reg: Any, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """The kernel with each body's own joint only (the ancestors' rows dropped)."""
    kin = list(kinematics(reg.model))
    kin[5] = np.eye(kin[5].shape[0])
    out = np.zeros((reg.robot.nv, reg.n_inertial))
    coriolis_transpose_into(tuple(kin), q, qd, out)
    return out


def _c_not_transposed(reg: Any, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """``C q̇`` (Pinocchio's R(q, q̇, 0) − R(q, 0, 0)) in place of ``Cᵀ q̇``."""
    z, pq = reg.zeros, reg.configuration(q)
    r = pin.computeJointTorqueRegressor
    return np.asarray(r(reg.model, reg.data, pq, qd, z) - r(reg.model, reg.data, pq, z, z))


@pytest.mark.parametrize("broken", [_broken_supports, _c_not_transposed])
def test_the_oracle_catches_a_broken_regressor(broken: Any) -> None:
    robot = load_robot(asset("three_link_arm.urdf"))
    assert _worst_relative(robot, broken, 50) > 1e-3


def test_coriolis_transpose_is_the_gradient_of_the_kinetic_energy() -> None:
    """Independent of Pinocchio's C: ``Cᵀq̇ = ∂T/∂q``, T = ½ q̇ᵀ M q̇, central differences."""
    robot = load_robot(asset("three_link_arm.urdf"))
    reg = make_regressor(robot, "standard")
    model, data = robot.pin_model, robot.pin_model.createData()
    inertial = reg.theta_standard[: reg.n_inertial]
    q, qd, _ = robot.sample_states(20, seed=3)
    h = 1e-6

    def energy(x: np.ndarray, v: np.ndarray) -> float:
        return float(pin.computeKineticEnergy(model, data, robot.pin_configuration(x), v))

    for k in range(20):
        grad = np.array(
            [
                (energy(q[k] + h * e, qd[k]) - energy(q[k] - h * e, qd[k])) / (2 * h)
                for e in np.eye(robot.nv)
            ]
        )
        np.testing.assert_allclose(_ct(reg, q[k], qd[k]) @ inertial, grad, rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize(
    ("name", "kind"),
    [
        ("two_link_arm.xml", "paper"),
        ("two_link_arm.xml", "base"),
        ("two_link_arm.urdf", "standard"),
        ("three_link_arm.urdf", "base"),
        ("three_link_arm.urdf", "standard"),
    ],
)
def test_momentum_regressors_in_every_parameterisation(name: str, kind: str) -> None:
    """``Y_p θ = M q̇`` and ``N θ = g + D q̇ − Cᵀ q̇`` in the run's parameterisation."""
    robot = load_robot(asset(name))
    reg = make_regressor(robot, kind)
    model, data = robot.pin_model, robot.pin_model.createData()
    q, qd, _ = robot.sample_states(100, seed=11)
    for k in range(100):
        pq = robot.pin_configuration(q[k])
        upper = pin.crba(model, data, pq)
        mass = np.triu(upper) + np.triu(upper, 1).T
        gravity = pin.computeGeneralizedGravity(model, data, pq).copy()
        y_p, n = reg.momentum(q[k], qd[k])
        assert y_p.shape == n.shape == (robot.nv, reg.n_params)
        np.testing.assert_allclose(y_p @ reg.theta_true, mass @ qd[k], atol=TORQUE_ATOL)
        expected = gravity + robot.damping * qd[k] - _pin_coriolis_transpose(robot, q[k], qd[k])
        np.testing.assert_allclose(n @ reg.theta_true, expected, atol=TORQUE_ATOL)


def test_unknown_regression_form_is_refused() -> None:
    with pytest.raises(ConfigError, match=r"controller\.regression"):
        ControllerConfig(regression="jerk")  # type: ignore[arg-type]


def _run(**changes: Any) -> Any:
    cfg = with_overrides(load_config(experiment("case_a.toml")), **QUIET, **changes)
    return run_variant(prepare(cfg), cfg.variants[0])


def test_lre_holds_in_the_momentum_form_up_to_the_plant_step() -> None:
    """Z = Wθ: O(dt²) with RK4 (the trapezoid of the filters), O(dt) with implicitfast.

    ``uniform`` memory (β = 5/s), 3 s of Case A; the acceleration form is exact to
    round-off, the momentum form's residual is the discretisation's
    (docs/concepts/regression-forms.md).
    """
    common: dict[str, Any] = {"variants": ["uniform"], "simulation.duration": 3.0}
    residual = {}
    for integrator in ("RK4", "implicitfast"):
        for form in ("acceleration", "momentum"):
            run = _run(
                **common,
                **{"simulation.integrator": integrator, "controller.regression": form},
            )
            residual[integrator, form] = run.metrics.extra["lre_residual_final"]
    assert residual["RK4", "acceleration"] < 1e-11
    assert residual["implicitfast", "acceleration"] < 1e-11
    assert residual["RK4", "momentum"] < 1e-4
    assert residual["implicitfast", "momentum"] < 5e-2
    assert residual["RK4", "momentum"] < 0.01 * residual["implicitfast", "momentum"]


def test_momentum_form_learns_case_a() -> None:
    """Acceptance: spectral, noise-free, 20 s: ‖θ̃‖/‖θ‖ < 1 %, tracking within 2×."""
    runs = {
        form: _run(variants=["spectral"], **{"controller.regression": form})
        for form in ("acceleration", "momentum")
    }
    theta = runs["momentum"].result.trace["theta_hat"][-1]
    true = prepare(load_config(experiment("case_a.toml"))).theta_true
    assert np.linalg.norm(theta - true) / np.linalg.norm(true) < 0.01
    rms = {f: r.metrics.rms_tracking_error_last_half for f, r in runs.items()}
    assert rms["momentum"] < 2 * rms["acceleration"]


def test_with_the_noise_scenario_the_momentum_form_learns_theta_no_worse() -> None:
    """Acceptance: the shipped noise scenario (100 s, q̈ by differencing the noisy q̇)."""
    config = load_config(experiment("case_a_noise.toml"))
    assert config.scenario.noise is not None
    assert config.scenario.noise.acceleration == "differenced"
    error = {}
    for form in ("acceleration", "momentum"):
        cfg = with_overrides(config, **QUIET, **{"controller.regression": form})
        run = run_variant(prepare(cfg), "spectral")
        assert run.metrics.status == "ok"
        error[form] = run.metrics.excited_parameter_error_final
    assert error["momentum"] <= error["acceleration"]


def test_noise_on_the_acceleration_does_not_reach_the_momentum_form() -> None:
    short: dict[str, Any] = {"variants": ["spectral"], "simulation.duration": 1.0}
    traces = []
    for sigma_qdd in (0.0, 100.0):
        noise = {"sigma_q": 1e-3, "sigma_qd": 1e-2, "sigma_qdd": sigma_qdd, "seed": 0}
        run = _run(**short, **{"controller.regression": "momentum", "scenario.noise": noise})
        traces.append(run.result.trace["theta_hat"])
    np.testing.assert_array_equal(traces[0], traces[1])


def test_regression_flag_is_recorded(tmp_path: Path) -> None:
    out = tmp_path / "run"
    code = main(
        [
            "case-a", "--duration", "0.05", "--variants", "spectral", "--regression",
            "momentum", "--out", str(out), "--quiet", "--jobs", "1",
        ]
    )  # fmt: skip
    assert code == 0
    data = json.loads((out / "metrics.json").read_text())
    assert data["regression"] == "momentum"
    assert 'regression = "momentum"' in (out / "config.toml").read_text()
    assert main(["case-a", "--regression", "jerk", "--out", str(tmp_path / "bad"), "--quiet"]) == 2
