"""Armature for a joint whose own damping settles within one control period.

The models are the shipped arms with one joint's damping raised, written to ``tmp_path``:
with ``D`` = 100 N·m·s/rad the elbow's damping step ``dt D / M_jj`` is about 0.7 per 1 ms
period, beyond the default ``robot.max_damping_step`` = 0.2.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from arm_clac.comparison.config import RobotConfig
from arm_clac.comparison.setup import load_arm
from arm_clac.errors import ConfigError, ModelError
from arm_clac.paths import resolve_model_path
from arm_clac.robot import RobotModel, load_robot
from arm_clac.robot.damping import POSTURES, damping_armature
from arm_clac.scenarios.payload import PayloadConfig, load_composed_robot

DT = 1e-3  # [s]
DAMPING = 100.0  # [N·m·s/rad]


def _variant(tmp_path: Path, asset: str, old: str, new: str) -> Path:
    source = resolve_model_path(asset)
    text = source.read_text()
    assert text.count(old) == 1, old
    path = tmp_path / source.name
    path.write_text(text.replace(old, new))
    return path


def _urdf(tmp_path: Path) -> Path:
    old = '<dynamics damping="0.4"/>'
    return _variant(tmp_path, "three_link_arm.urdf", old, old.replace("0.4", f"{DAMPING:g}"))


def _smallest_inertia(robot: RobotModel, joint: int) -> float:
    """``min M_jj`` over the postures :func:`damping_armature` samples (armature included)."""
    data = robot.pin_model.createData()
    return min(
        float(pin.crba(robot.pin_model, data, robot.pin_configuration(q))[joint, joint])
        for q in robot.sample_states(POSTURES)[0]
    )


def test_the_joint_gets_the_armature_that_brings_its_damping_step_to_the_limit(
    tmp_path: Path,
) -> None:
    path = _urdf(tmp_path)
    plain = load_robot(path)
    elbow = plain.joint_names.index("elbow")
    assert DT * DAMPING / _smallest_inertia(plain, elbow) > 0.5  # the file: beyond the limit
    assert set(damping_armature(plain, DT, 0.2)) == {"elbow"}

    robot = load_arm(RobotConfig(model=str(path), regressor="base"), DT)
    assert DT * DAMPING / _smallest_inertia(robot, elbow) == pytest.approx(0.2, rel=1e-9)
    others = [j for j in range(robot.nv) if j != elbow]
    assert np.all(robot.armature[others] == 0.0)
    np.testing.assert_array_equal(robot.armature, robot.pin_model.armature)  # both engines
    notes = [n for n in robot.notes if "armature" in n]
    assert len(notes) == 1
    assert notes[0].startswith("joint 'elbow': armature 0 → ")
    assert "model change" in notes[0] and "robot.max_damping_step = inf" in notes[0]

    kept = load_arm(RobotConfig(model=str(path), regressor="base", max_damping_step=math.inf), DT)
    assert np.all(kept.armature == 0.0)
    assert not any("armature" in n for n in kept.notes)


def test_a_smaller_period_needs_less_armature(tmp_path: Path) -> None:
    plain = load_robot(_urdf(tmp_path))
    coarse = damping_armature(plain, DT, 0.2)["elbow"]
    fine = damping_armature(plain, DT / 2, 0.2)["elbow"]
    m = _smallest_inertia(plain, plain.joint_names.index("elbow"))
    assert coarse + m == pytest.approx(2 * (fine + m), rel=1e-12)  # a_j + M_jj ∝ dt


@pytest.mark.parametrize("asset", ["two_link_arm.xml", "three_link_arm.urdf", "panda_arm.xml"])
def test_the_shipped_arms_are_left_as_they_are(asset: str) -> None:
    assert damping_armature(load_robot(resolve_model_path(asset)), DT, 0.2) == {}


def test_the_payload_plant_keeps_the_added_armature(tmp_path: Path) -> None:
    old = '<joint name="elbow" type="hinge" axis="0 -1 0" damping="1.6"/>'
    path = _variant(tmp_path, "two_link_arm.xml", old, old.replace("1.6", f"{DAMPING:g}"))
    robot = load_arm(RobotConfig(model=str(path), regressor="base"), DT)
    assert robot.armature[1] > 0.0 and robot.armature[0] == 0.0
    composed = load_composed_robot(robot, PayloadConfig(time=1.0, mass=0.5))
    np.testing.assert_array_equal(composed.armature, robot.armature)


@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, "0.2", True])
def test_a_bad_max_damping_step_is_refused_by_name(value: object) -> None:
    with pytest.raises(ConfigError, match=r"^robot\.max_damping_step must be a number > 0"):
        RobotConfig(max_damping_step=value)  # type: ignore[arg-type]


def test_armature_for_a_joint_that_is_not_controlled_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match="armature for 'nowhere', not a controlled joint"):
        load_robot(_urdf(tmp_path), armature=[({"nowhere": 1.0}, "given")])
