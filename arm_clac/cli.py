"""The ``arm-clac`` command line: one subcommand per module in :mod:`arm_clac.commands`.

Every subcommand module defines ``add_parser(subparsers)`` and ``run(args) -> int``.
User mistakes (:class:`~arm_clac.errors.ArmClacError`, bad flags) become one line on
stderr and exit status 2, never a traceback. SIGINT (Ctrl-C) and SIGTERM stop every
command within about a second, with one line, exit status 130 or 143, and no output
written (a run's outputs are staged and only moved into place when complete), from the
first statement of :func:`main` on: this module and the package's ``__init__`` import
nothing heavy, so the subcommands' imports (NumPy, Numba, MuJoCo, Pinocchio, Rerun) run
under the same handling. A worker process ended by SIGINT or SIGTERM interrupts the
command the same way. A command started with SIGINT ignored (a background job of a shell
script) keeps ignoring it, as do its workers (:mod:`arm_clac.workers`); SIGTERM stops it.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence
from signal import Signals
from typing import NoReturn

from arm_clac import __version__
from arm_clac.errors import ArmClacError
from arm_clac.interrupts import Interrupted, signal_number, stop_on_signals

COMMANDS: tuple[str, ...] = (
    "bench",
    "case-a",
    "case-b",
    "case-c",
    "compare",
    "excite",
    "inspect",
    "report",
    "run",
    "sweep",
    "view",
)
"""Subcommand modules under ``arm_clac.commands``, in the order ``--help`` lists them."""


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line and exit status 2."""

    def error(self, message: str) -> NoReturn:
        """Print ``arm-clac <cmd>: error: <message>`` and exit 2."""
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every registered subcommand."""
    parser = OneLineParser(
        prog="arm-clac",
        description="Composite learning adaptive control benchmark for robot arms "
        "(MuJoCo + Pinocchio + Rerun).",
    )
    parser.add_argument("--version", action="version", version=f"arm-clac {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    for name in COMMANDS:
        module = importlib.import_module(f"arm_clac.commands.{name.replace('-', '_')}")
        module.add_parser(sub)
    return parser


def entry() -> NoReturn:
    """The ``arm-clac`` console script (and ``python -m arm_clac``): :func:`main`, then exit.

    The process ends after the command, so the signal handling stays in place through the
    interpreter's exit: a Ctrl-C landing then is swallowed, not an uncaught interrupt.

    ``exec("pass")`` before the exit clears a flag of CPython's: a ``KeyboardInterrupt``
    raised inside code that ``exec``/``eval`` ran from a string (a dataclass's generated
    methods, a ``.pth`` line: imports run many) marks itself unhandled even when :func:`main`
    caught it, and ``python -m`` then ends the process by SIGINT (status −2), not 130. A
    string that runs to its end resets the flag.
    """
    status = main(at_exit=True)
    exec("pass")  # resets CPython's "unhandled KeyboardInterrupt" flag (see above)
    raise SystemExit(status)


def main(argv: Sequence[str] | None = None, *, at_exit: bool = False) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); its exit status.

    ``at_exit``: the process ends right after (see :func:`entry`); callers in a longer-lived
    process (tests, scripts) leave it false, so their own signal handlers come back.
    """
    command: str | None = None  # known once the arguments are parsed
    with stop_on_signals(at_exit=at_exit) as signals:
        try:
            # Rerun's own log lines (e.g. a file sink's I/O error) would add to our one-line
            # errors; its failures surface as exceptions, reported once. RUST_LOG=warn shows
            # them again.
            os.environ.setdefault("RUST_LOG", "off")
            args = build_parser().parse_args(argv)
            command = args.command
            return _run(args)
        except (KeyboardInterrupt, Interrupted) as exc:
            return _stopped(command, signal_number(exc))
        except Exception:
            if signals.received is None:
                raise
            return _stopped(command, signals.received)  # e.g. an ImportError from Ctrl-C


def _run(args: argparse.Namespace) -> int:
    """Run the parsed subcommand; user mistakes become one line and exit status 2."""
    try:
        if hasattr(args, "plugin"):  # before any config is read: it may name their components
            from arm_clac.plugins import load_plugins

            load_plugins(args.plugin, "--plugin")
        return int(args.func(args))
    except ArmClacError as exc:
        print(f"arm-clac {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except MemoryError:
        print(
            f"arm-clac {args.command}: error: not enough memory for this run's preallocated "
            "trace; shorten simulation.duration or lengthen dt",
            file=sys.stderr,
        )
        return 2


def _stopped(command: str | None, signum: int) -> int:
    """Report an interrupt in one line; its exit status 128 + signal number."""
    name = f"arm-clac {command}" if command else "arm-clac"
    print(f"{name}: stopped by {Signals(signum).name}; nothing was written", file=sys.stderr)
    return 128 + signum


if __name__ == "__main__":
    entry()
