"""Viewing a run while or after it runs: ``--spawn``/``--connect`` and ``view --web``.

``--spawn`` / ``--connect ADDR`` follow Rerun's SDK conventions (``rr.spawn``,
``rr.connect_grpc``). For ``case-a``, ``compare`` and ``run``, every run streams its
samples to the viewer while it runs, in batches of about 1 % of the run
(:class:`arm_clac.recorder.live.LiveStream`, one recording for all runs); when the
comparison is written, its finished recording (with the layout and the overview) follows
as a second recording. Cases B and C stream only the finished recording. ``--spawn`` needs
a display; on a machine without one it is refused before the run, in one line (use
``arm-clac view --web`` there).

``arm-clac view --web`` serves Rerun's web viewer on 127.0.0.1 (``rerun --serve-web``)
with the recording, prints the URL to open, and serves until interrupted.
"""

from __future__ import annotations

import argparse
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path
from urllib.parse import quote

from arm_clac.errors import ConfigError


def add_live_arguments(p: argparse.ArgumentParser) -> None:
    """``--spawn`` and ``--connect ADDR``: stream the run's recording to a viewer."""
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--spawn",
        action="store_true",
        help="stream the runs to a newly spawned Rerun viewer while they run, then their "
        "recording (needs a display; else use `arm-clac view --web`)",
    )
    g.add_argument(
        "--connect",
        metavar="ADDR",
        help="stream the runs to the Rerun viewer at ADDR while they run, then their "
        "recording, e.g. rerun+http://127.0.0.1:9876/proxy",
    )


def has_display() -> bool:
    """True where a native viewer window can open (not a Linux machine without X/Wayland)."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def check_live(args: argparse.Namespace) -> None:
    """Refuse ``--spawn`` without a display and a malformed ``--connect``, before the run.

    Raises:
        ConfigError: As above (one line, exit status 2).
    """
    if getattr(args, "spawn", False) and not has_display():
        raise ConfigError(
            "--spawn: no display here (DISPLAY and WAYLAND_DISPLAY are unset); "
            "run without it, then `arm-clac view --web RUN_DIR` and open the printed URL"
        )
    addr = getattr(args, "connect", None)
    if addr is not None and not addr.startswith(("rerun://", "rerun+http://", "rerun+https://")):
        raise ConfigError(
            f"--connect must be a Rerun gRPC URL like rerun+http://127.0.0.1:9876/proxy, "
            f"got {addr!r}"
        )


def live_address(args: argparse.Namespace) -> str | None:
    """The viewer the runs stream to while they run: ``--connect``'s, or a spawned one's.

    ``--spawn`` starts a Rerun viewer (listening on gRPC port 9876) and returns its URL.
    """
    if getattr(args, "connect", None):
        return str(args.connect)
    if not getattr(args, "spawn", False):
        return None
    import rerun as rr

    try:
        rr.spawn(port=SPAWN_PORT, connect=False)
    except (RuntimeError, OSError) as exc:
        raise ConfigError(f"--spawn: cannot start the Rerun viewer: {exc}") from None
    return f"rerun+http://127.0.0.1:{SPAWN_PORT}/proxy"


SPAWN_PORT = 9876
"""Rerun's default gRPC port, where a spawned viewer listens."""


def stream_recording(recording: Path, args: argparse.Namespace) -> None:
    """Stream a finished ``.rrd`` (data and layout) to the viewer ``--spawn``/``--connect`` name.

    Does nothing without either flag.
    """
    if not (getattr(args, "spawn", False) or getattr(args, "connect", None)):
        return
    import rerun as rr

    reader = rr.chunk.RrdReader(recording)
    stores = reader.recordings()
    if not stores:
        raise ConfigError(f"{recording}: no recording to stream")
    store = stores[0]
    rec = rr.RecordingStream(store.application_id, recording_id=store.recording_id)
    try:
        if args.spawn:
            rec.spawn()
        else:
            rec.connect_grpc(args.connect)
        rec.log_file_from_path(recording)
        rec.flush()
    except (RuntimeError, OSError) as exc:
        raise ConfigError(f"cannot stream {recording.name} to the viewer: {exc}") from None
    finally:
        rec.disconnect()
    where = "the spawned viewer" if args.spawn else args.connect
    print(f"streamed {recording} to {where}")


def free_port() -> int:
    """A TCP port free on 127.0.0.1 right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def web_url(web_port: int, grpc_port: int) -> str:
    """The page that opens the web viewer on the recording served at ``grpc_port``."""
    return f"http://127.0.0.1:{web_port}/?url=" + quote(
        f"rerun+http://127.0.0.1:{grpc_port}/proxy", safe=""
    )


def serve_web(rerun: list[str], recording: Path, port: int | None, timeout: float = 60.0) -> int:
    """Serve the web viewer with ``recording`` on 127.0.0.1; print its URL; serve until stopped.

    Runs ``rerun --serve-web`` in its own process group, waits until the page answers,
    prints the URL, then waits; Ctrl-C or SIGTERM stop the server (its whole group).

    Raises:
        ConfigError: ``port`` is out of range or taken, or the server did not start.
    """
    if port is not None and not 1 <= port <= 65535:
        raise ConfigError(f"--port must be in 1..65535, got {port}")
    web = port if port is not None else free_port()
    grpc = free_port()
    if grpc == web:
        grpc = free_port()
    cmd = [*rerun, "--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", str(web)]
    cmd += ["--port", str(grpc), str(recording)]
    try:
        proc = subprocess.Popen(
            cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True
        )
    except OSError as exc:
        raise ConfigError(f"cannot start {cmd[0]}: {exc.strerror}") from None
    try:
        deadline = time.monotonic() + timeout
        while True:
            if proc.poll() is not None:
                err = (proc.stderr.read().decode(errors="replace") if proc.stderr else "").strip()
                last = err.splitlines()[-1] if err else f"exit status {proc.returncode}"
                raise ConfigError(f"the web viewer did not start on port {web}: {last}")
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{web}/", timeout=2) as page:
                    if page.status == 200:
                        break
            except (urllib.error.URLError, OSError):
                pass
            if time.monotonic() > deadline:
                raise ConfigError(f"the web viewer did not answer on port {web} in {timeout:g} s")
            time.sleep(0.3)
        print(f"serving {recording} in Rerun's web viewer; open {web_url(web, grpc)}")
        print("press Ctrl-C to stop", flush=True)
        return int(proc.wait())
    finally:
        if proc.poll() is None:
            try:
                os.killpg(proc.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
