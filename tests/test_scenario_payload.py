"""The payload scenario: a mass attached at t_s (dm_control.mjcf), on the shipped Case A config.

Each check reads the comparison's ``metrics.json`` or the traces, as a user would.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scenario_configs import below_sigma_max, run_metrics, scenario_config
from tolerances import PARAM_ATOL

from arm_clac.comparison import (
    ArmExperimentConfig,
    prepare,
    run_variant,
)
from arm_clac.config import from_mapping
from arm_clac.errors import ConfigError
from arm_clac.paths import asset
from arm_clac.regressor import make_regressor
from arm_clac.robot import load_robot
from arm_clac.scenarios import (
    PAYLOAD_SWITCH,
    PayloadConfig,
    compose_payload,
    payload_recovery,
)

ZERO_PAYLOAD_ATOL = 1e-9
"""[rad] A zero payload changes the trajectory by at most round-off of the composed model."""


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def payload_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, str]:
    before = _sha(asset("two_link_arm.xml"))
    metrics = run_metrics(tmp_path_factory, scenario_config("case_a_payload.toml"))
    return metrics, before


def test_payload_metrics_report_every_figure(payload_run: tuple[dict, str]) -> None:
    metrics, _ = payload_run
    assert metrics["duration"] == 30.0
    assert metrics["scenario"]["payload"]["time"] == 10.0
    for variant, run in metrics["runs"].items():
        block = run["scenario"]["payload"]
        for key in (
            "theta_true_before",
            "theta_true_after",
            "excited_parameter_error_before",
            "excited_parameter_error_peak_after",
            "recovery_time",
            "rms_tracking_error_before",
            "rms_tracking_error_after",
            "rms_tracking_error_final",
        ):
            assert key in block, (variant, key)
        if run["status"] == "ok":
            assert block["excited_parameter_error_peak_after"] > 0
            assert block["rms_tracking_error_before"] > 0
            assert block["rms_tracking_error_after"] > 0
            rec = block["recovery_time"]
            assert rec is None or 0.0 <= rec <= 20.0
        assert run["theta_true"] == block["theta_true_after"]
    # Spectral is converged before the switch and kicked far off by it.
    spectral = metrics["runs"]["spectral"]["scenario"]["payload"]
    assert spectral["excited_parameter_error_before"] < 0.1 * spectral["recovery_threshold"]
    assert spectral["excited_parameter_error_peak_after"] > 10 * spectral["recovery_threshold"]


def test_payload_theta_after_is_pinocchios_composed_model(
    payload_run: tuple[dict, str], tmp_path: Path
) -> None:
    metrics, _ = payload_run
    after = np.array(metrics["scenario"]["payload"]["theta_true_after"])
    # Oracle 1: Pinocchio's own MJCF parser on the composed file, mapped by the regressor.
    robot = load_robot(asset("two_link_arm.xml"))
    payload = PayloadConfig(time=10.0, mass=0.5, offset=(0.8, 0.0, 0.0))
    xml, _ = compose_payload(asset("two_link_arm.xml"), payload, "link2")
    path = tmp_path / "composed.xml"
    path.write_text(xml)
    model = pin.buildModelFromMJCF(str(path))
    theta_std = np.concatenate(
        [
            *(model.inertias[i].toDynamicParameters() for i in range(1, model.njoints)),
            robot.damping,
        ]
    )
    reg = make_regressor(robot, "paper")
    np.testing.assert_allclose(after, reg.standard_map @ theta_std, rtol=0, atol=PARAM_ATOL)
    # Oracle 2: the paper's θ with a point mass m_p at the tip (l1 = l2 = 0.8).
    m_p, l1, l2 = 0.5, 0.8, 0.8
    delta = m_p * np.array([l1**2 + l2**2, l2**2, l1 * l2, l1, l2, 0.0, 0.0])
    before = np.array(metrics["scenario"]["payload"]["theta_true_before"])
    np.testing.assert_allclose(after - before, delta, rtol=0, atol=PARAM_ATOL)


def test_payload_leaves_the_asset_byte_identical_and_uses_dm_control(
    payload_run: tuple[dict, str],
) -> None:
    _, before = payload_run
    assert _sha(asset("two_link_arm.xml")) == before
    xml, _ = compose_payload(asset("two_link_arm.xml"), PayloadConfig(1.0, 0.5), "link2")
    # dm_control's namescopes: the attached model's bodies are "<model>/<name>".
    assert 'name="arm_clac_payload/mass"' in xml
    assert _sha(asset("two_link_arm.xml")) == before


def test_spectral_stays_bounded_through_the_switch(payload_run: tuple[dict, str]) -> None:
    metrics, _ = payload_run
    assert metrics["runs"]["spectral"]["status"] == "ok"
    assert below_sigma_max(metrics["runs"]["spectral"])


def test_recovery_measurement_matches_a_direct_scan() -> None:
    cfg = scenario_config("case_a_payload.toml", **{"simulation.duration": 14.0})
    setup = prepare(cfg)
    result = run_variant(setup, "spectral")
    trace = result.result.trace
    ks = 10_000
    # θ_true in the trace switches exactly at the switch sample.
    theta = trace["theta_true"]
    np.testing.assert_array_equal(theta[:ks], np.broadcast_to(setup.theta_true, (ks, 7)))
    after = np.broadcast_to(setup.scenario.theta_after, theta[ks:].shape)
    np.testing.assert_array_equal(theta[ks:], after)
    assert trace.events[PAYLOAD_SWITCH] == 10.0
    eps = trace["param_error"][:, 0]
    for threshold in (0.3, 0.6, 2.0):
        pay = PayloadConfig(time=10.0, mass=0.5, recovery_threshold=threshold, window=2.0)
        got = payload_recovery(trace, pay, diverged=False)
        expected = None
        for k in range(ks, len(eps)):
            if all(e <= threshold for e in eps[k:]):
                expected = round((k - ks) * 0.001, 9)
                break
        assert (got["recovery_time"] is None) == (expected is None), threshold
        if expected is not None:
            assert math.isclose(got["recovery_time"], expected, abs_tol=1e-9)
        assert got["excited_parameter_error_before"] == eps[ks - 1]
        assert got["excited_parameter_error_peak_after"] == eps[ks:].max()
        e = trace["error"]
        rms = np.sqrt(np.mean(np.sum(e[8000:10000] ** 2, axis=1)))
        assert math.isclose(got["rms_tracking_error_before"], rms, rel_tol=1e-12)
    assert payload_recovery(trace, pay, diverged=True)["recovery_time"] is None


def test_zero_payload_changes_nothing() -> None:
    common = {"simulation.duration": 3.0, "variants": ["spectral"]}
    plain = run_variant(prepare(scenario_config("case_a.toml", **common)), "spectral")
    cfg = scenario_config(
        "case_a_payload.toml",
        **common,
        **{"scenario.payload.mass": 0.0, "scenario.payload.time": 1.0},
    )
    setup = prepare(cfg)
    np.testing.assert_allclose(setup.scenario.theta_after, setup.theta_true, atol=PARAM_ATOL)
    zero = run_variant(setup, "spectral")
    for signal in ("q", "theta_hat", "tau", "eigenvalues", "param_error"):
        np.testing.assert_allclose(
            zero.result.trace[signal], plain.result.trace[signal], rtol=0, atol=ZERO_PAYLOAD_ATOL
        )
    block = zero.metrics.extra["scenario"]["payload"]
    eps = plain.result.trace["param_error"][:, 0]
    assert math.isclose(
        block["excited_parameter_error_peak_after"], eps[1000:].max(), abs_tol=ZERO_PAYLOAD_ATOL
    )


def test_payload_on_a_urdf_arm_is_refused(tmp_path: Path) -> None:
    data = {
        "robot": {"model": "two_link_arm.urdf"},
        "scenario": {"payload": {"time": 1, "mass": 1}},
    }
    cfg = from_mapping(ArmExperimentConfig, data)
    with pytest.raises(ConfigError, match=r"needs an MJCF robot\.model"):
        prepare(cfg)
