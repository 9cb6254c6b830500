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


def _recording(tmp_path: Path) -> Path:
    import numpy as np

    from arm_clac.recorder import write_recording
    from arm_clac.trace import SignalSpec, TraceBuffer

    buf = TraceBuffer(0.01, 11, [SignalSpec("error", ("e1",))])
    buf["error"][:] = np.linspace(1.0, 0.0, 11)[:, None]
    path = tmp_path / "r.rrd"
    write_recording(path, "arm_clac.test", {"spectral": buf.finish(11)})
    return path


def test_web_prints_a_url_that_serves_the_viewer_until_interrupted(tmp_path: Path) -> None:
    import os
    import signal
    import socket
    import urllib.request

    if not (Path(sys.executable).parent / "rerun").is_file():
        pytest.skip("no rerun CLI beside the interpreter")
    rrd = _recording(tmp_path)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = {**os.environ, "HOME": str(tmp_path), "XDG_CONFIG_HOME": str(tmp_path / "cfg")}
    proc = subprocess.Popen(
        [sys.executable, "-m", "arm_clac", "view", "--web", str(rrd), "--port", str(port)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        # SIGINT at its default even when pytest runs with it ignored (a background job),
        # which the command would otherwise inherit and keep ignoring.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        assert f"http://127.0.0.1:{port}/?url=rerun%2Bhttp" in line, proc.stderr
        url = line.split("open ", 1)[1].strip()
        with urllib.request.urlopen(url, timeout=10) as page:
            assert page.status == 200
            assert b"<html" in page.read(4096).lower()
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            status = proc.wait(timeout=30)
        except subprocess.TimeoutExpired:  # never leave the server running: SIGTERM stops it
            proc.terminate()
            proc.wait(timeout=30)
            raise
    assert status == 130
    with pytest.raises(OSError):  # the server is gone with it
        urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=2)


def test_port_needs_web(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "a.rrd").write_bytes(b"")
    status, _, err = _run(capsys, str(tmp_path), "--port", "8080")
    assert status == 2 and err.strip() == "arm-clac view: error: --port needs --web"


@pytest.mark.parametrize("command", [["case-a"], ["case-b"]])
def test_spawn_without_a_display_is_one_line_exit_2(tmp_path: Path, command: list[str]) -> None:
    import os

    if not sys.platform.startswith("linux"):
        pytest.skip("the display check is Linux's")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run(
        [sys.executable, "-m", "arm_clac", *command, "--spawn", "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "--spawn: no display here" in lines[0]
    assert not (tmp_path / "o").exists()  # refused before the run
