"""``arm-clac view``: open a run's Rerun recording in the viewer shipped with rerun-sdk.

The viewer is the ``rerun`` executable of the *same* environment as arm_clac (the script
beside ``sys.executable``, else ``python -m rerun_cli``), so the viewer always matches
the SDK version that wrote the file. Given a run directory, the single ``*.rrd`` in it
is opened. ``--web [--port N]`` serves Rerun's web viewer on 127.0.0.1 instead (for
headless machines and remote work, e.g. through ``ssh -L N:127.0.0.1:N``), prints its URL
and serves until interrupted (:func:`arm_clac.commands.live.serve_web`).
"""

from __future__ import annotations

import argparse
import importlib.util
import shlex
import subprocess
import sys
from pathlib import Path

from arm_clac.errors import ConfigError


def find_recording(path: Path) -> Path:
    """The ``.rrd`` file named by ``path``: the file itself, or the only one in a folder.

    Raises:
        ConfigError: ``path`` does not exist, is not a ``.rrd`` file, or is a folder with
            no or several ``.rrd`` files (they are listed).
    """
    if path.is_dir():
        found = sorted(path.glob("*.rrd"))
        if not found:
            raise ConfigError(f"{path}: no .rrd recording in this directory")
        if len(found) > 1:
            names = ", ".join(p.name for p in found)
            raise ConfigError(f"{path}: several recordings ({names}); name one of them")
        return found[0]
    if not path.exists():
        raise ConfigError(f"{path}: no such file or directory")
    if path.suffix != ".rrd":
        raise ConfigError(f"{path}: not a .rrd recording")
    return path


def rerun_executable() -> list[str]:
    """The command prefix that runs the ``rerun`` CLI of this Python environment.

    Raises:
        ConfigError: rerun-sdk is not installed in this environment.
    """
    bindir = Path(sys.executable).parent
    for name in ("rerun", "rerun.exe"):
        candidate = bindir / name
        if candidate.is_file():
            return [str(candidate)]
    if importlib.util.find_spec("rerun_cli") is not None:
        return [sys.executable, "-m", "rerun_cli"]
    raise ConfigError("the Rerun viewer is not installed; pip install 'rerun-sdk>=0.41,<0.42'")


def viewer_command(recording: Path) -> list[str]:
    """The command that opens ``recording`` in the Rerun viewer."""
    return [*rerun_executable(), str(recording)]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``view``."""
    p = subparsers.add_parser(
        "view",
        help="open a run's Rerun recording (.rrd) in the Rerun viewer",
        description="Open a run's Rerun recording in the viewer shipped with rerun-sdk.",
    )
    p.add_argument("path", type=Path, metavar="DIR_OR_RRD", help="run directory or .rrd file")
    p.add_argument(
        "--print",
        action="store_true",
        dest="print_only",
        help="print the viewer command instead of running it",
    )
    p.add_argument(
        "--web",
        action="store_true",
        help="serve Rerun's web viewer on 127.0.0.1, print its URL, serve until Ctrl-C",
    )
    p.add_argument("--port", type=int, help="with --web: the web viewer's HTTP port")
    p.add_argument(
        "--no-analytics",
        action="store_true",
        help="first run `rerun analytics disable` (persists in Rerun's user config; "
        "stops the viewer's first-use analytics notice and usage reports)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Open (or with ``--print`` print) the viewer command; return its exit status."""
    recording = find_recording(args.path)
    commands = []
    if args.no_analytics:
        commands.append([*rerun_executable(), "analytics", "disable"])
    if args.port is not None and not args.web:
        raise ConfigError("--port needs --web")
    if args.web and not args.print_only:
        for cmd in commands:
            subprocess.run(cmd, check=False)
        from arm_clac.commands.live import serve_web

        return serve_web(rerun_executable(), recording, args.port)
    commands.append(viewer_command(recording))
    if args.print_only:
        for cmd in commands:
            print(shlex.join(cmd))
        return 0
    for cmd in commands:
        try:
            status = subprocess.run(cmd, check=False).returncode
        except OSError as exc:
            raise ConfigError(f"cannot start {cmd[0]}: {exc.strerror}") from None
        if status != 0:
            return status
    return 0
