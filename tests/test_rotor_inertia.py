"""``robot.rotor_inertia``: the rotor inertia a description file omits, as least armature.

The arms are the shipped three-link URDF (no armature: URDF cannot state one) and the
Panda MJCF (armature 0.1 kg·m² on every joint).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from arm_clac.cli import main
from arm_clac.comparison.config import RobotConfig
from arm_clac.comparison.setup import load_arm
from arm_clac.errors import ConfigError
from arm_clac.paths import resolve_model_path
from arm_clac.robot import RobotModel
from arm_clac.robot.rotor import rotor_hint

DT = 1e-3  # [s]
ROTOR = 0.05  # [kg·m²]


def _mass_diagonal(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    model = robot.pin_model
    return np.diag(pin.crba(model, model.createData(), robot.pin_configuration(q))).copy()


def test_every_joint_gets_the_rotor_inertia_in_both_engines() -> None:
    plain = load_arm(RobotConfig(model="three_link_arm.urdf", regressor="base"), DT)
    robot = load_arm(
        RobotConfig(model="three_link_arm.urdf", regressor="base", rotor_inertia=ROTOR), DT
    )
    np.testing.assert_array_equal(plain.armature, 0.0)
    np.testing.assert_array_equal(robot.armature, ROTOR)
    np.testing.assert_array_equal(robot.pin_model.armature, ROTOR)  # Pinocchio's too
    q = plain.sample_states(1)[0][0]
    np.testing.assert_allclose(
        _mass_diagonal(robot, q) - _mass_diagonal(plain, q), ROTOR, rtol=1e-9
    )
    notes = [n for n in robot.notes if "robot.rotor_inertia" in n]
    assert len(notes) == robot.nv
    assert notes[0] == (
        f"joint {robot.joint_names[0]!r}: armature 0 → {ROTOR:g} kg·m² (a model change: "
        "robot.rotor_inertia, the rotor inertia the file omits)"
    )


def test_a_table_sets_the_joints_it_names_only() -> None:
    robot = load_arm(
        RobotConfig(model="three_link_arm.urdf", regressor="base", rotor_inertia={"elbow": ROTOR}),
        DT,
    )
    elbow = robot.joint_names.index("elbow")
    expected = np.zeros(robot.nv)
    expected[elbow] = ROTOR
    np.testing.assert_array_equal(robot.armature, expected)
    assert sum("robot.rotor_inertia" in n for n in robot.notes) == 1


def test_a_file_that_states_more_keeps_its_armature() -> None:
    config = RobotConfig(model="panda_arm.xml", regressor="base", rotor_inertia=ROTOR)
    robot = load_arm(config, DT)
    np.testing.assert_array_equal(robot.armature, 0.1)
    assert not any("robot.rotor_inertia" in n for n in robot.notes)


def test_the_damping_rule_raises_on_top_of_it(tmp_path: Path) -> None:
    old = '<dynamics damping="0.4"/>'  # the elbow's: 100 N·m·s/rad is beyond the damping step
    text = resolve_model_path("three_link_arm.urdf").read_text()
    path = tmp_path / "damped.urdf"
    path.write_text(text.replace(old, '<dynamics damping="100"/>'))
    robot = load_arm(RobotConfig(model=str(path), regressor="base", rotor_inertia=1e-4), DT)
    elbow = robot.joint_names.index("elbow")
    assert robot.armature[elbow] > 1e-4  # raised further for its damping
    np.testing.assert_array_equal(np.delete(robot.armature, elbow), 1e-4)
    elbow_notes = [n for n in robot.notes if n.startswith("joint 'elbow': armature")]
    assert len(elbow_notes) == 2 and "robot.max_damping_step" in elbow_notes[1]


@pytest.mark.parametrize("value", [-0.1, math.nan, math.inf, True, "0.1", {"elbow": -1.0}])
def test_a_bad_value_is_refused_by_name(value: object) -> None:
    with pytest.raises(
        ConfigError, match=r"^robot\.rotor_inertia(\.elbow)? must be a finite number >= 0, got "
    ):
        RobotConfig(rotor_inertia=value)  # type: ignore[arg-type]


def test_a_joint_that_is_not_controlled_is_refused_by_name() -> None:
    config = RobotConfig(model="three_link_arm.urdf", regressor="base", rotor_inertia={"knee": 1.0})
    with pytest.raises(ConfigError, match=r"^robot\.rotor_inertia: 'knee' is not a controlled"):
        load_arm(config, DT)


def test_compare_refuses_a_negative_value_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    code = main(["compare", "two_link_arm.xml", "--rotor-inertia", "-1", "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert (
        code == 2 and "\n" not in err and "robot.rotor_inertia must be a finite number >= 0" in err
    )
    assert not out.exists()


def test_the_hint_asks_for_a_urdf_joint_without_armature(tmp_path: Path) -> None:
    """The loader's damping armature on a few joints is not a rotor inertia: still a hint.
    The format is the root element's, as the loader reads it, not the file name's."""
    renamed = tmp_path / "three_link_arm.xml"  # a URDF under an MJCF-like name
    renamed.write_text(resolve_model_path("three_link_arm.urdf").read_text())
    urdf = load_arm(RobotConfig(model=str(renamed), regressor="base"), DT)
    assert urdf.file_format == "URDF"
    some = dataclasses.replace(urdf, armature=np.array([0.0, 0.0045, 0.0045]))
    assert rotor_hint(some, None) is not None
    every = dataclasses.replace(urdf, armature=np.array([0.1, 0.0045, 0.0045]))
    assert rotor_hint(every, None) is None
    assert rotor_hint(urdf, 0.1) is None  # given
    mjcf = load_arm(RobotConfig(model="two_link_arm.xml", regressor="paper"), DT)
    assert mjcf.file_format == "MJCF" and rotor_hint(mjcf, None) is None  # MJCF can state it


def test_compare_prints_the_hint_and_keeps_it_in_metrics(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    flags = ["--variants", "spectral", "--duration", "0.1"]
    assert main(["compare", "three_link_arm.urdf", *flags, "--out", str(tmp_path / "a")]) == 0
    out = capsys.readouterr().out
    hints = json.loads((tmp_path / "a" / "metrics.json").read_text())["model_hints"]
    assert len(hints) == 1 and "--rotor-inertia" in hints[0]
    assert out.count("\nhint: ") == 1 and f"hint: {hints[0]}\n" in out
    given = [*flags, "--rotor-inertia", "0.05", "--out", str(tmp_path / "b")]
    assert main(["compare", "three_link_arm.urdf", *given]) == 0
    assert "hint:" not in capsys.readouterr().out
    assert json.loads((tmp_path / "b" / "metrics.json").read_text())["model_hints"] == []
