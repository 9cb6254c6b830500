"""``arm-clac view``: resolves a run folder or .rrd, prints the viewer command, one-line errors."""

from __future__ import annotations

import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from arm_clac.cli import main


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    status = main(["view", *argv])
    out, err = capsys.readouterr()
    return status, out, err


def test_print_names_the_file_and_a_rerun_of_this_environment(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rrd = tmp_path / "comparison.rrd"
    rrd.write_bytes(b"")
    status, out, err = _run(capsys, str(rrd), "--print")
    assert status == 0 and err == ""
    cmd = shlex.split(out)
    assert cmd[-1] == str(rrd)
    assert Path(cmd[0]).is_file()
    assert Path(cmd[0]).parent == Path(sys.executable).parent or cmd[1:3] == ["-m", "rerun_cli"]


def test_a_run_folder_opens_its_single_recording(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "metrics.json").write_text("{}")
    (tmp_path / "case_b.rrd").write_bytes(b"")
    status, out, _ = _run(capsys, str(tmp_path), "--print")
    assert status == 0
    assert shlex.split(out)[-1] == str(tmp_path / "case_b.rrd")


def test_no_analytics_disables_first(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "a.rrd").write_bytes(b"")
    status, out, _ = _run(capsys, str(tmp_path), "--print", "--no-analytics")
    lines = out.splitlines()
    assert status == 0 and len(lines) == 2
    assert shlex.split(lines[0])[-2:] == ["analytics", "disable"]
    assert shlex.split(lines[1])[-1] == str(tmp_path / "a.rrd")


@pytest.mark.parametrize(
    ("setup", "fragment"),
    [
        (lambda d: None, "no .rrd recording in this directory"),
        (lambda d: [(d / n).write_bytes(b"") for n in ("a.rrd", "b.rrd")], "(a.rrd, b.rrd)"),
        (lambda d: (d / "x.txt").write_text(""), "not a .rrd recording"),
    ],
)
def test_bad_targets_are_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], setup, fragment: str
) -> None:
    setup(tmp_path)
    target = tmp_path / "x.txt" if fragment == "not a .rrd recording" else tmp_path
    status, out, err = _run(capsys, str(target), "--print")
    assert status == 2 and out == ""
    assert len(err.strip().splitlines()) == 1
    assert err.startswith("arm-clac view: error: ") and fragment in err


def test_missing_path_from_the_console_is_one_line_exit_2(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "arm_clac", "view", str(tmp_path / "nope"), "--print"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        f"arm-clac view: error: {tmp_path / 'nope'}: no such file or directory"
    ]
