"""Stopping and failing cleanly: Ctrl-C, SIGTERM, a worker that dies, a disk that fills.

The signal tests run ``arm-clac case-a`` as a subprocess in its own session (so a signal to
its process group reaches it and its workers, not pytest) on a long run, stop it once its
worker processes are running, and check the exit status, that it stopped promptly, that no
staging folder is left and that an earlier output at ``--out`` is untouched.
"""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from arm_clac import cli

pytestmark = pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs Linux /proc")

PROMPT = 10.0
"""Seconds within which a signalled command must have exited (it takes ~1 s; without the
handling it runs the whole 1500 s simulation, a minute or more)."""


def _children(pid: int) -> list[int]:
    """PIDs of the live child processes of ``pid`` (from /proc)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            found.append(int(stat.parent.name))
    return found


def _start(out: Path, duration: float, *extra: str) -> subprocess.Popen[str]:
    command = [sys.executable, "-m", "arm_clac", "case-a", "--duration", str(duration)]
    return subprocess.Popen(
        [*command, "--out", str(out), "--quiet", *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def _wait_for_workers(proc: subprocess.Popen[str], count: int, limit: float = 90.0) -> list[int]:
    """Wait until ``proc`` has ``count`` worker processes (compiling or running)."""
    deadline = time.monotonic() + limit
    while time.monotonic() < deadline:
        workers = _children(proc.pid)
        if len(workers) >= count:
            return workers
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.1)
    proc.kill()
    raise AssertionError("the workers never started")


def _earlier_output(tmp_path: Path) -> Path:
    out = tmp_path / "out"
    out.mkdir()
    (out / "earlier.txt").write_text("an earlier run\n")
    return out


def _assert_untouched(out: Path) -> None:
    assert sorted(p.name for p in out.iterdir()) == ["earlier.txt"]
    assert [p.name for p in out.parent.iterdir() if ".partial-" in p.name] == []


@pytest.mark.parametrize(
    ("signum", "whole_group", "status"),
    [(signal.SIGINT, True, 130), (signal.SIGTERM, False, 143)],
    ids=["ctrl-c-to-the-group", "sigterm-to-the-command"],
)
def test_a_signal_stops_a_long_run_promptly_and_writes_nothing(
    tmp_path: Path, signum: int, whole_group: bool, status: int
) -> None:
    out = _earlier_output(tmp_path)
    proc = _start(out, 1500.0, "--overwrite")
    workers = _wait_for_workers(proc, 2)
    time.sleep(1.0)
    sent = time.monotonic()
    if whole_group:
        os.killpg(proc.pid, signum)  # what Ctrl-C in a terminal does
    else:
        os.kill(proc.pid, signum)  # `kill PID`: the command must stop its workers itself
    try:
        _, stderr = proc.communicate(timeout=PROMPT)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        raise AssertionError(f"still running {PROMPT} s after the signal") from None
    elapsed = time.monotonic() - sent
    assert proc.returncode == status, stderr
    assert elapsed < PROMPT
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "stopped by" in lines[0] and "nothing was written" in lines[0]
    assert signal.Signals(signum).name in lines[0]
    _assert_untouched(out)
    time.sleep(0.2)
    assert [w for w in workers if Path(f"/proc/{w}").exists()] == []


def test_a_killed_worker_is_a_failed_run_and_the_others_are_written(tmp_path: Path) -> None:
    out = tmp_path / "out"
    proc = _start(out, 300.0)  # uniform and spectral each take seconds; none diverges at 0.9 s
    _wait_for_workers(proc, 2)
    time.sleep(2.0)
    victims = _children(proc.pid)
    assert victims, "no worker left to kill"
    os.kill(victims[0], signal.SIGKILL)
    _, stderr = proc.communicate(timeout=180)
    assert proc.returncode == 3, stderr
    assert "Traceback" not in stderr
    failed_lines = [line for line in stderr.splitlines() if "failed" in line]
    assert len(failed_lines) == 1 and "worker killed by SIGKILL" in failed_lines[0]
    runs = json.loads((out / "metrics.json").read_text())["runs"]
    failed = [name for name, run in runs.items() if run["status"] == "failed"]
    assert len(failed) == 1 and f"run {failed[0]!r}" in failed_lines[0]
    assert runs[failed[0]]["divergence_reason"] == "worker killed by SIGKILL"
    others = [name for name in runs if name not in failed]
    assert len(others) == 2 and all(runs[n]["status"] in ("ok", "diverged") for n in others)
    written = {p.name for p in out.iterdir()}
    assert "case_a.rrd" in written and "config.toml" in written
    assert {f"case_a_{n}.png" for n in others} <= written
    assert f"case_a_{failed[0]}.png" not in written


def test_a_full_disk_is_one_line_and_nothing_is_written(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def full(*args: object, **kwargs: object) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr("arm_clac.comparison.outputs.write_recording", full)
    out = _earlier_output(tmp_path)
    status = cli.main(["case-a", "--duration", "0.05", "--out", str(out), "--overwrite", "--quiet"])
    stderr = capsys.readouterr().err
    assert status == 2
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and os.strerror(errno.ENOSPC) in lines[0], stderr
    _assert_untouched(out)


@pytest.fixture
def tiny_filesystem(tmp_path: Path):
    """A 600 kB tmpfs (a real full disk for the recording); skipped where mount is refused."""
    mount = tmp_path / "tiny"
    mount.mkdir()
    made = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=600k", "tmpfs", str(mount)], capture_output=True
    )
    if made.returncode != 0:
        pytest.skip("cannot mount a tmpfs here (needs root)")
    yield mount
    subprocess.run(["umount", str(mount)], check=True)


def test_a_recording_on_a_full_disk_is_one_line_and_nothing_is_left(tiny_filesystem: Path) -> None:
    out = tiny_filesystem / "out"
    proc = _start(out, 2.0)
    _, stderr = proc.communicate(timeout=180)
    assert proc.returncode == 2, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot write" in lines[0], stderr
    assert list(tiny_filesystem.iterdir()) == []
