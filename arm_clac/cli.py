"""The ``arm-clac`` command line: one subcommand per module in :mod:`arm_clac.commands`.

Every subcommand module defines ``add_parser(subparsers)`` and ``run(args) -> int``.
User mistakes (:class:`~arm_clac.errors.ArmClacError`, bad flags) become one line on
stderr and exit status 2, never a traceback. SIGINT (Ctrl-C) and SIGTERM stop every
command within about a second, with one line, exit status 130 or 143, and no output
written (a run's outputs are staged and only moved into place when complete).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence
from typing import NoReturn

from arm_clac import __version__
from arm_clac.errors import ArmClacError
from arm_clac.workers import Interrupted, stop_on_signals

COMMANDS: tuple[str, ...] = (
    "bench",
    "case-a",
    "case-b",
    "case-c",
    "compare",
    "inspect",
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


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``arm-clac`` console script."""
    # Rerun's own log lines (e.g. a file sink's I/O error) would add to our one-line errors;
    # its failures surface as exceptions, reported once. RUST_LOG=warn shows them again.
    os.environ.setdefault("RUST_LOG", "off")
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with stop_on_signals():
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
    except (KeyboardInterrupt, Interrupted) as exc:
        name = "SIGINT" if isinstance(exc, KeyboardInterrupt) else str(exc)
        print(f"arm-clac {args.command}: stopped by {name}; nothing was written", file=sys.stderr)
        return 130 if isinstance(exc, KeyboardInterrupt) else 128 + exc.signum


if __name__ == "__main__":
    sys.exit(main())
