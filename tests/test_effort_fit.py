"""The derived reference scales itself to the effort limits (``arm_clac.comparison.effort``).

The arm is the shipped three-link URDF with its shoulder's effort limit lowered: 80 N·m in
the file, where the default sinusoids need 15.5 N·m.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from arm_clac.commands.compare import default_config
from arm_clac.comparison import with_overrides
from arm_clac.comparison.effort import EFFORT_FILL, effort_ratio, fit_effort, scaled
from arm_clac.errors import ConfigError
from arm_clac.paths import resolve_model_path
from arm_clac.robot import RobotModel, load_robot
from arm_clac.robot.crosscheck import constraint_free, mj_inverse
from arm_clac.tuning import arm_info

SHOULDER = 'effort="80" velocity="2.0"/>\n    <dynamics damping="0.8"'


def _weak_arm(tmp_path: Path, effort: float) -> tuple[RobotModel, Path]:
    text = resolve_model_path("three_link_arm.urdf").read_text()
    assert SHOULDER in text
    path = tmp_path / "weak.urdf"
    path.write_text(text.replace(SHOULDER, SHOULDER.replace('"80"', f'"{effort:g}"')))
    return load_robot(path), path


def _peak_mujoco(robot: RobotModel, config, duration: float) -> np.ndarray:  # type: ignore[no-untyped-def]
    """max_t |τ_r| from MuJoCo's inverse dynamics (not the Pinocchio path the fit uses)."""
    reference = config.reference.build(arm_info(robot, 0.001, duration))
    q, qd, qdd = reference.evaluate_many(np.arange(0.001, duration, 0.002))  # between its samples
    model, data = constraint_free(robot.mj_model)
    peak = np.zeros(robot.nv)
    for k in range(len(q)):
        np.maximum(peak, np.abs(mj_inverse(robot, model, data, q[k], qd[k], qdd[k])), out=peak)
    return peak


def test_reference_within_limits_is_unchanged() -> None:
    robot = load_robot(resolve_model_path("three_link_arm.urdf"))
    config = default_config("three_link_arm.urdf")
    fit = fit_effort(robot, config)
    assert fit.scale == 1.0 and fit.config is config and fit.notes() == []
    assert 0.1 < fit.ratio < 1.0  # 15.5 / 80 on the shoulder


@pytest.mark.parametrize("effort", [10.0, 5.0])
def test_reference_is_scaled_into_the_effort_limits(tmp_path: Path, effort: float) -> None:
    robot, path = _weak_arm(tmp_path, effort)
    config = with_overrides(default_config(path), **{"simulation.duration": 10.0})
    fit = fit_effort(robot, config)
    assert fit.ratio_unscaled > 1.0  # the configured reference does not fit ...
    assert 0.0 < fit.scale < 1.0 and fit.ratio <= EFFORT_FILL  # ... the scaled one does
    # checked by the other engine between the fit's 2 ms samples: a peak there may exceed
    # EFFORT_FILL by a little (|τ̇| dt ≪ 0.1 τ_max at these speeds), never the limit
    assert np.all(_peak_mujoco(robot, fit.config, 10.0) <= robot.effort_limits)
    assert len(fit.notes()) == 2 and f"{fit.scale:.3g}" in fit.notes()[1]
    # the sinusoids' amplitudes are the scale times those of the same centre unscaled
    moved = with_overrides(config, **{"reference.sinusoids.centre": list(fit.centre or ())})
    info = arm_info(robot, 0.001, 10.0)
    ratio = (
        fit.config.reference.build(info).path.amplitude / moved.reference.build(info).path.amplitude
    )
    np.testing.assert_allclose(ratio, fit.scale, rtol=1e-12)  # products of the same floats


def test_scaling_lowers_the_peak_torque(tmp_path: Path) -> None:
    robot, path = _weak_arm(tmp_path, 10.0)
    config = default_config(path)
    info = arm_info(robot, 0.001, 20.0)
    full = effort_ratio(robot, config.reference.build(info), 20.0)
    half = effort_ratio(robot, scaled(config, 0.5).reference.build(info), 20.0)
    assert np.all(half < full)


def test_gravity_beyond_the_limit_is_refused_with_the_numbers(tmp_path: Path) -> None:
    robot, path = _weak_arm(tmp_path, 0.05)  # gravity alone needs ≥ 1 N·m anywhere
    with pytest.raises(ConfigError, match=r"joint 'shoulder' even with its motion scaled"):
        fit_effort(robot, default_config(path))


def test_paper_reference_is_never_scaled() -> None:
    robot = load_robot(resolve_model_path("two_link_arm.xml"))
    config = with_overrides(default_config("two_link_arm.xml"), **{"reference.kind": "paper"})
    fit = fit_effort(robot, config)
    assert fit.scale == 1.0 and fit.config is config


def test_talos_left_arm_fits_its_limits() -> None:
    """The issue's refusal (26.4 N·m needed at arm_left_2_joint, limit 22.3): now it fits."""
    import importlib.metadata

    try:
        importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed (optional extra: pip install '.[robots]')")
    model = "example-robot-data:talos_data/robots/talos_left_arm.urdf"
    robot = load_robot(resolve_model_path(model))
    fit = fit_effort(robot, default_config(model))
    assert fit.ratio_unscaled > 1.0 and fit.ratio <= EFFORT_FILL
    assert fit.centre is not None and fit.notes()
