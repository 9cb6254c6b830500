"""The arm-only plant: self-contacts off by default, and inertias MuJoCo refuses repaired.

Every model is the shipped three-link URDF with one change written to ``tmp_path``.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
from tolerances import N_STATES, SEED, TORQUE_ATOL

from arm_clac.comparison import ArmExperimentConfig
from arm_clac.errors import ModelError
from arm_clac.paths import resolve_model_path
from arm_clac.robot import load_robot
from arm_clac.robot.inertia import SMALL_INERTIA_RADIUS, repaired_moments

THREE_LINK = resolve_model_path("three_link_arm.urdf")
BOX = '<collision><geometry><box size="2 2 2"/></geometry></collision>'
"""A 2 m box: on the base and on the forearm (not parent and child) they always overlap."""

BAD = 'ixx="0.0425" ixy="0.05" ixz="0" iyy="0.0425" iyz="0" izz="0.0016"'
"""The upper arm's inertia with a product of inertia that makes it indefinite
(eigenvalues 0.0016, 0.0925, −0.0075 kg·m²)."""


def _variant(tmp_path: Path, old: str, new: str, count: int = 1) -> Path:
    text = THREE_LINK.read_text()
    assert text.count(old) >= count, old
    path = tmp_path / "arm.urdf"
    path.write_text(text.replace(old, new, count))
    return path


def _contacts(robot_mj: mujoco.MjModel) -> int:
    data = mujoco.MjData(robot_mj)
    mujoco.mj_forward(robot_mj, data)
    return int(data.ncon)


def test_self_contacts_are_off_by_default_and_an_option(tmp_path: Path) -> None:
    path = _variant(tmp_path, "</visual>\n  </link>", "</visual>" + BOX + "\n  </link>", 5)
    assert ArmExperimentConfig().robot.self_collision is False
    robot = load_robot(path)
    assert _contacts(robot.mj_model) == 0
    assert any("robot.self_collision = false" in note for note in robot.notes)
    colliding = load_robot(path, self_collision=True)
    assert _contacts(colliding.mj_model) > 0  # the boxes do touch once contacts are on
    assert any("robot.self_collision = true" in note for note in colliding.notes)


def test_arm_without_collision_geoms_has_no_contact_note() -> None:
    assert not any("self_collision" in note for note in load_robot(THREE_LINK).notes)


def test_balance_rule_on_principal_moments() -> None:
    assert repaired_moments(np.array([1.0, 2.0, 2.5]), 1.0) is None  # valid: untouched
    np.testing.assert_allclose(repaired_moments(np.array([1.0, 1.0, 3.0]), 1.0), [5 / 3] * 3)
    np.testing.assert_allclose(repaired_moments(np.array([-1.0, 1.0, 2.0]), 1.0), [1.0] * 3)
    np.testing.assert_allclose(
        repaired_moments(np.array([-2.0, -1.0, 0.0]), 0.5), [0.5 * SMALL_INERTIA_RADIUS**2] * 3
    )
    assert repaired_moments(np.zeros(3), 1.0) is None  # massless fixed link: MuJoCo accepts it


@pytest.mark.parametrize(("joints", "inside"), [(None, True), (("elbow",), False)])
def test_indefinite_inertia_is_repaired_in_both_engines(
    tmp_path: Path, joints: tuple[str, ...] | None, inside: bool
) -> None:
    old = 'ixx="0.0425" ixy="0" ixz="0" iyy="0.0425" iyz="0" izz="0.0016"'
    path = _variant(tmp_path, old, BAD)
    spec = mujoco.MjSpec.from_file(str(path))
    with pytest.raises(ValueError, match="positive eigenvalues"):
        spec.compile()  # what MuJoCo alone does with the file
    robot = load_robot(path, joints=joints)
    notes = [n for n in robot.notes if n.startswith("link 'upper_arm'")]
    assert len(notes) == 1
    assert ("a model change" in notes[0]) is inside
    assert ("nothing simulated" in notes[0]) is not inside
    q, qd, qdd = robot.sample_states(N_STATES, seed=SEED)
    for k in range(N_STATES):  # both engines hold the same repaired link
        np.testing.assert_allclose(
            robot.inverse_dynamics_pinocchio(q[k], qd[k], qdd[k]),
            robot.inverse_dynamics_mujoco(q[k], qd[k], qdd[k]),
            atol=TORQUE_ATOL,
        )


def test_valid_file_is_read_as_it_is() -> None:
    robot = load_robot(THREE_LINK)
    assert not any("inertia" in note for note in robot.notes)


def test_unrepairable_load_error_still_one_line(tmp_path: Path) -> None:
    path = _variant(tmp_path, '<mass value="2.0"/>', '<mass value="-2.0"/>')
    with pytest.raises(ModelError) as info:
        load_robot(path)
    assert "\n" not in str(info.value)


def _public(rel: str) -> str:
    import importlib.metadata

    try:
        importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed (optional extra: pip install '.[robots]')")
    path = resolve_model_path(f"example-robot-data:{rel}")
    if not path.is_file():
        pytest.skip(f"example-robot-data installed but {path} is missing")
    return str(path)


def test_tiago_arm_loads_with_its_repair_notes() -> None:
    path = _public("tiago_description/robots/tiago_no_hand.urdf")
    robot = load_robot(path, joints=[f"arm_{i}_joint" for i in range(1, 8)])
    repaired = [n for n in robot.notes if "repaired" in n]
    assert len(repaired) == 2 and all("antenna" in n and "outside" in n for n in repaired)
