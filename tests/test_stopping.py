"""Stopping and failing cleanly: Ctrl-C, SIGTERM, a worker that dies, a disk that fills.

The signal tests run ``arm-clac case-a`` (or ``sweep``) as a subprocess in its own session
(so a signal to its process group reaches it and its workers, not pytest) on a long run,
stop it while it imports or once its worker processes are running, and check the exit
status, that it stopped promptly, that no staging folder is left and that an earlier output
at ``--out`` is untouched. A worker ended by SIGINT or SIGTERM is an interrupt, not a failed
run; a command started with SIGINT ignored (a background job of a script) keeps ignoring it,
and so do its workers (the worker pool's own cases: ``test_workers.py``).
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
from arm_clac.sweep.sessions import read_sessions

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


def _ignore_sigint() -> None:
    """In the child before exec: SIGINT ignored, as a shell does for a background job."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _default_sigint() -> None:
    """In the child before exec: SIGINT at its default, as in a terminal's foreground job.

    Explicit, so that the tests mean the same when pytest itself runs with SIGINT ignored
    (started in the background by a script), which its children would otherwise inherit.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _popen(
    command: list[str], sigint_ignored: bool = False, cwd: Path | None = None
) -> subprocess.Popen[str]:
    """Start ``command`` in its own session (its own process group), in folder ``cwd``."""
    return subprocess.Popen(
        command,
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=_ignore_sigint if sigint_ignored else _default_sigint,
    )


def _start(
    out: Path,
    duration: float,
    *extra: str,
    entry: tuple[str, ...] = (sys.executable, "-m", "arm_clac"),
    sigint_ignored: bool = False,
    cwd: Path | None = None,
) -> subprocess.Popen[str]:
    command = [*entry, "case-a", "--duration", str(duration), "--out", str(out), "--quiet"]
    return _popen([*command, *extra], sigint_ignored, cwd)


def _stopped(proc: subprocess.Popen[str], limit: float = PROMPT) -> str:
    """``proc``'s stderr once it exited, at most ``limit`` s from now (else it is killed)."""
    try:
        _, stderr = proc.communicate(timeout=limit)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        raise AssertionError(f"still running {limit} s after the signal") from None
    return stderr


def _one_stop_line(stderr: str, signum: int) -> None:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert "stopped by" in lines[0] and signal.Signals(signum).name in lines[0], stderr
    assert "Traceback" not in stderr and "failed" not in stderr


def _wait_for_workers(proc: subprocess.Popen[str], count: int, limit: float = 180.0) -> list[int]:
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
    stderr = _stopped(proc)
    elapsed = time.monotonic() - sent
    assert proc.returncode == status, stderr
    assert elapsed < PROMPT
    _one_stop_line(stderr, signum)
    assert "nothing was written" in stderr
    _assert_untouched(out)
    time.sleep(0.2)
    assert [w for w in workers if Path(f"/proc/{w}").exists()] == []


IMPORT_MARKERS = (
    "numpy/_core/_multiarray_umath",
    "numba/_helperlib",
    "llvmlite",
    "mujoco/libmujoco",
    "pinocchio_pywrap",
)
"""Shared libraries the command maps in order while it imports its modules (numpy first):
seeing one in ``/proc/PID/maps`` means the command is that far into its start-up."""


def _signal_once_loaded(proc: subprocess.Popen[str], library: str, signum: int) -> None:
    """Send ``signum`` to ``proc``'s group as soon as it has mapped ``library``."""
    deadline = time.monotonic() + 120.0
    maps = Path(f"/proc/{proc.pid}/maps")
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            loaded = library in maps.read_text()
        except OSError:  # not yet exec'd, or gone
            loaded = False
        if loaded:
            os.killpg(proc.pid, signum)
            return
        time.sleep(0.002)
    os.killpg(proc.pid, signal.SIGKILL)
    raise AssertionError(f"{library} never loaded: {proc.communicate()}")


CONSOLE_SCRIPT = Path(sys.executable).with_name("arm-clac")


@pytest.mark.parametrize(
    ("library", "signum", "script"),
    [(m, signal.SIGINT, False) for m in IMPORT_MARKERS]
    + [("numba/_helperlib", signal.SIGINT, True), ("numba/_helperlib", signal.SIGTERM, False)],
    ids=[*(f"ctrl-c-at-{m.split('/')[0]}" for m in IMPORT_MARKERS), "console-script", "sigterm"],
)
def test_a_signal_while_the_command_starts_is_one_line_and_writes_nothing(
    tmp_path: Path, library: str, signum: int, script: bool
) -> None:
    if script and not CONSOLE_SCRIPT.exists():
        pytest.skip("the arm-clac console script is not installed beside this Python")
    out = tmp_path / "out"
    entry = (str(CONSOLE_SCRIPT),) if script else (sys.executable, "-m", "arm_clac")
    proc = _start(out, 1500.0, entry=entry)
    _signal_once_loaded(proc, library, signum)
    stderr = _stopped(proc)
    assert proc.returncode == 128 + signum, stderr
    _one_stop_line(stderr, signum)
    assert not out.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("library", "gap"),
    [("numba/_helperlib", 0.0005), ("pinocchio_pywrap", 0.002), ("workers", 0.001)],
    ids=["while-importing", "after-importing", "while-running"],
)
def test_ctrl_c_pressed_again_and_again_is_still_one_line_and_status_130(
    tmp_path: Path, library: str, gap: float
) -> None:
    """A burst of SIGINTs to the group (an impatient user): the first stops the command, the
    later ones land in its clean-up and in the interpreter's exit. Before, one landing after
    the handlers were restored escaped as an uncaught KeyboardInterrupt: status -2 (killed
    by SIGINT) or a traceback instead of 130 and one line."""
    out = _earlier_output(tmp_path)
    proc = _start(out, 1500.0, "--overwrite")
    if library == "workers":
        _wait_for_workers(proc, 2)
        time.sleep(0.5)
    else:
        _signal_once_loaded(proc, library, signal.SIGINT)
    for _ in range(200):
        try:
            os.killpg(proc.pid, signal.SIGINT)
        except ProcessLookupError:  # it has exited
            break
        time.sleep(gap)
    stderr = _stopped(proc)
    assert proc.returncode == 130, stderr
    _one_stop_line(stderr, signal.SIGINT)
    _assert_untouched(out)


INTERRUPTED_IN_EXEC = """
import os, signal, time
exec("os.kill(os.getpid(), signal.SIGINT)\\ntime.sleep(30)")
"""
"""A plugin whose import is interrupted inside code run by ``exec`` from a string."""


def test_ctrl_c_inside_exec_of_a_string_is_still_status_130(tmp_path: Path) -> None:
    """Dataclasses and .pth files run generated code with ``exec``: a Ctrl-C landing
    there marks itself unhandled in CPython even once caught, and ``python -m`` then ended
    by SIGINT (status -2) after printing the one line (a flake of the burst test above)."""
    (tmp_path / "interrupted_in_exec.py").write_text(INTERRUPTED_IN_EXEC)
    out = _earlier_output(tmp_path)
    proc = _start(out, 1500.0, "--overwrite", "--plugin", "interrupted_in_exec", cwd=tmp_path)
    stderr = _stopped(proc)
    assert proc.returncode == 130, stderr
    _one_stop_line(stderr, signal.SIGINT)
    _assert_untouched(out)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["sigint", "sigterm"])
def test_a_worker_ended_by_a_signal_interrupts_the_command(tmp_path: Path, signum: int) -> None:
    """One worker ends by SIGINT (exit 130) or SIGTERM: the command was interrupted, no run
    is marked failed, nothing is written (before, it was a failed run and the rest ran on)."""
    out = _earlier_output(tmp_path)
    proc = _start(out, 1500.0, "--overwrite")
    workers = _wait_for_workers(proc, 2)
    time.sleep(1.0)
    os.kill(workers[0], signum)
    stderr = _stopped(proc)
    assert proc.returncode == 128 + signum, stderr
    _one_stop_line(stderr, signum)
    _assert_untouched(out)


def test_a_command_started_with_sigint_ignored_keeps_ignoring_it(tmp_path: Path) -> None:
    """A background job of a script inherits SIGINT ignored: the command and its workers go
    on through a SIGINT to the group (before, the workers died and were failed runs)."""
    out = _earlier_output(tmp_path)
    proc = _start(out, 1500.0, "--overwrite", sigint_ignored=True)
    workers = _wait_for_workers(proc, 2)
    time.sleep(1.0)
    os.killpg(proc.pid, signal.SIGINT)
    with pytest.raises(subprocess.TimeoutExpired):
        proc.wait(timeout=2.0)
    assert [w for w in workers if w not in _children(proc.pid)] == []
    os.killpg(proc.pid, signal.SIGTERM)
    stderr = _stopped(proc)
    assert proc.returncode == 143, stderr
    _one_stop_line(stderr, signal.SIGTERM)
    _assert_untouched(out)


SWEEP = """
base = "case_a.toml"
variants = ["uniform", "spectral"]
[set]
"simulation.duration" = 1500.0
[grid]
"estimator.uniform.forgetting_rate" = [1.0]
"""


@pytest.mark.parametrize(
    ("signum", "whole_group"),
    [(signal.SIGINT, True), (signal.SIGTERM, False)],
    ids=["ctrl-c-to-the-group", "sigterm-to-one-worker"],
)
def test_a_signal_stops_a_sweep_and_keeps_the_finished_runs(
    tmp_path: Path, signum: int, whole_group: bool
) -> None:
    path = tmp_path / "long.toml"
    path.write_text(SWEEP)
    out = tmp_path / "sweep"
    command = [sys.executable, "-m", "arm_clac", "sweep", str(path), "--out", str(out)]
    proc = _popen([*command, "--jobs", "2", "--quiet"])
    workers = _wait_for_workers(proc, 2)
    time.sleep(1.0)
    if whole_group:
        os.killpg(proc.pid, signum)
    else:
        os.kill(workers[0], signum)
    stderr = _stopped(proc)
    assert proc.returncode == 128 + signum, stderr
    _one_stop_line(stderr, signum)
    assert "the 0 runs finished are kept" in stderr and "--resume" in stderr
    assert not (out / "results.csv").exists()
    assert list((out / "runs").iterdir()) == []
    (session,) = read_sessions(out)  # the stopped invocation's cost is kept too
    assert (session["ended"], session["runs_run"]) == ("stopped", "0")


def test_an_error_a_signal_caused_while_importing_is_the_interrupt(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A native module's initialisation turns Ctrl-C into ``ImportError`` (pybind11 does):
    still one line and exit 130, since the command saw the SIGINT."""

    def interrupted_import() -> None:
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5.0)  # the handler raises at once; never slept through
        except KeyboardInterrupt:
            raise ImportError("initialization failed") from None

    monkeypatch.setattr(cli, "build_parser", interrupted_import)
    assert cli.main(["case-a"]) == 130
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines == ["arm-clac: stopped by SIGINT; nothing was written"]
    monkeypatch.setattr(cli, "build_parser", lambda: 1 / 0)
    with pytest.raises(ZeroDivisionError):  # an error no signal caused is not swallowed
        cli.main(["case-a"])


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
