"""``arm-clac inspect``: reports for the shipped arms, one-line refusals for bad models."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from tolerances import TORQUE_ATOL

from arm_clac import cli
from arm_clac.commands import inspect as inspect_command
from arm_clac.paths import asset


@pytest.fixture(autouse=True)
def _short_timing(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(inspect_command, "TIMING_BATCHES", 3)
    monkeypatch.setattr(inspect_command, "TIMING_CALLS", 50)


def _run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = cli.main(["inspect", *args])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("model", ["two_link_arm.xml", "two_link_arm.urdf"])
def test_json_report_of_shipped_arms(capsys: pytest.CaptureFixture[str], model: str) -> None:
    code, out, err = _run(capsys, model, "--json")
    assert (code, err) == (0, "")
    report = json.loads(out)
    assert report["joints"] == ["shoulder", "elbow"]
    assert report["nv"] == 2
    assert report["n_params_standard"] == 22
    assert report["n_params_base"] == 8
    assert report["n_params_paper"] == 7
    assert 0 <= report["max_torque_mismatch"] <= TORQUE_ATOL
    assert report["tolerance"] == 1e-9
    assert report["regressor_kind"] == "paper"
    assert report["regressor_us"] > 0
    assert set(report["regressor_us_by_kind"]) == {"standard", "base", "paper"}


def test_text_report(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, str(asset("two_link_arm.urdf")))
    assert code == 0
    assert "shoulder" in out and "elbow" in out
    assert "standard 22, base 8, paper 7" in out
    assert "max |Δτ| =" in out and "tolerance 1e-09" in out
    assert "µs per call" in out


def test_console_script_runs_the_readme_command() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "arm_clac", "inspect", "two_link_arm.xml", "--json"],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["n_params_base"] == 8


MISSING_MESH_URDF = """<?xml version="1.0"?>
<robot name="meshy">
  <link name="base">
    <visual><geometry><mesh filename="package://gone/base.dae"/></geometry></visual>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="0" velocity="0"/>
  </joint>
  <link name="l1">
    <inertial><origin xyz="0.2 0 0"/><mass value="1"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
    <visual><geometry><mesh filename="package://gone/l1.stl"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/l1_collision.stl"/></geometry></collision>
  </link>
</robot>
"""


def test_urdf_with_missing_meshes_loads(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = tmp_path / "meshy.urdf"
    path.write_text(MISSING_MESH_URDF)
    code, out, err = _run(capsys, str(path), "--json")
    assert (code, err) == (0, "")
    report = json.loads(out)
    assert report["joints"] == ["j1"]
    assert report["n_params_paper"] is None
    assert report["max_torque_mismatch"] <= TORQUE_ATOL


def _refused(capsys: pytest.CaptureFixture[str], path: Path | str) -> str:
    code, out, err = _run(capsys, str(path))
    assert code == 2
    assert out == ""
    assert err.count("\n") == 1, err
    assert err.startswith("arm-clac inspect: error: ")
    return err


def test_missing_file(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    err = _refused(capsys, tmp_path / "absent.xml")
    assert "absent.xml: no such robot description file" in err


def test_malformed_xml(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = tmp_path / "bad.urdf"
    path.write_text('<robot name="r">\n  <link name="a">\n</robot>\n')
    err = _refused(capsys, path)
    assert f"{path}: malformed XML: mismatched tag: line 3" in err


def test_no_movable_joint(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = tmp_path / "rock.xml"
    path.write_text('<mujoco><worldbody><body><geom size="1"/></body></worldbody></mujoco>')
    assert "has no movable joint" in _refused(capsys, path)


def test_neither_urdf_nor_mjcf(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = tmp_path / "notes.xml"
    path.write_text("<notes><note>hi</note></notes>")
    assert "neither URDF (<robot>) nor MJCF (<mujoco>)" in _refused(capsys, path)


def test_mismatched_damping_is_named(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """MuJoCo ignores damping (damper flag off) while Pinocchio applies it."""
    text = asset("two_link_arm.xml").read_text()
    path = tmp_path / "nodamp.xml"
    path.write_text(text.replace('<flag contact="disable"/>', '<flag damper="disable"/>'))
    err = _refused(capsys, path)
    assert "MuJoCo and Pinocchio disagree" in err
    assert "damping differs at joint 'shoulder': MuJoCo 0 vs Pinocchio 0.8" in err


def test_gravity_is_taken_from_mujoco(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """load_robot copies MuJoCo's effective gravity (here: disabled) into Pinocchio.

    A gravity mismatch therefore cannot come from one file; RobotModel.from_models
    refuses a mismatched pair (tests/test_robot.py).
    """
    text = asset("two_link_arm.xml").read_text()
    path = tmp_path / "nograv.xml"
    path.write_text(text.replace('<flag contact="disable"/>', '<flag gravity="disable"/>'))
    code, out, _ = _run(capsys, str(path), "--json")
    assert code == 0
    assert json.loads(out)["gravity"] == [0.0, 0.0, 0.0]


def test_inspect_joints_locks_the_others(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["inspect", "three_link_arm.urdf", "--json", "--joints", "shoulder,elbow"]
    assert cli.main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["joints"] == ["shoulder", "elbow"] and report["nv"] == 2
    assert cli.main(["inspect", "three_link_arm.urdf", "--joints", "wrist"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "movable joints: base_yaw, shoulder, elbow" in err[0]


def test_a_urdf_without_rotor_inertia_gets_a_hint_that_the_flag_answers(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """The hint names the flag; with it the armature and the derived γ rise, without a hint."""
    code, out, _ = _run(capsys, "three_link_arm.urdf", "--json")
    bare = json.loads(out)
    assert code == 0 and "--rotor-inertia" in bare["rotor_hint"]
    assert max(bare["armature"]) == 0.0
    code, out, _ = _run(capsys, "three_link_arm.urdf", "--json", "--rotor-inertia", "0.1")
    rotor = json.loads(out)
    assert code == 0 and rotor["rotor_hint"] is None
    assert rotor["armature"] == [0.1, 0.1, 0.1]
    assert rotor["n_params_base"] > bare["n_params_base"]  # the armature columns
    assert rotor["tuning"]["gamma"] > bare["tuning"]["gamma"]
    code, out, _ = _run(capsys, "three_link_arm.urdf")
    assert code == 0 and out.count("\nhint    ") == 1


def test_an_mjcf_gets_no_rotor_hint(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "two_link_arm.xml", "--json")
    assert code == 0 and json.loads(out)["rotor_hint"] is None
