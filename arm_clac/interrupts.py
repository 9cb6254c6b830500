"""Interrupts: SIGINT and SIGTERM stop a command; a worker ended by one is an interrupt too.

:func:`stop_on_signals` turns SIGTERM into :class:`Interrupted` and SIGINT into
:class:`KeyboardInterrupt`: both unwind the stack, so staged outputs are removed, and the
command reports one line and exits with status 128 + the signal number (130, 143).
:func:`raise_if_interrupted` raises the same for a worker process that ended by one of
them (killed by it, or exit status 130 or 143), so its end is never a failed run.

A process started with SIGINT ignored (a background job of a shell script: POSIX shells
start those so, to keep Ctrl-C in the terminal from reaching them) keeps ignoring it, and
so do its workers, which take the parent's SIGINT disposition at fork; SIGTERM always
stops it. This module imports only the standard library, so the entry point installs the
handling before anything heavy loads.

Only the first stop signal interrupts: later ones (Ctrl-C pressed again and again) are
recorded and swallowed, so they cannot break the clean-up it started. At the end of a
process (``at_exit=True``, the console script's mode) both signals are ignored after the
block rather than restored: one that lands while the interpreter exits (its atexit
handlers join the workers; its finalisation resets Python-level handlers to the default)
would otherwise escape as an uncaught ``KeyboardInterrupt`` or kill the process (exit
status −2 and a traceback, not 130 and one line). SIGKILL still ends it at once.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass


class Interrupted(BaseException):
    """SIGTERM received, or a worker ended by it (a ``BaseException``, as ``KeyboardInterrupt``)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


STOP_SIGNALS = frozenset({signal.SIGINT, signal.SIGTERM})
"""The signals that interrupt a command."""


@dataclass
class SignalLog:
    """What :func:`stop_on_signals` saw.

    Attributes:
        received: the first stop signal, or None.
        swallowed: how many stop signals arrived after it (or after the block ended).
        closing: the block has ended; signals no longer interrupt.
    """

    received: int | None = None
    swallowed: int = 0
    closing: bool = False


@contextmanager
def stop_on_signals(*, at_exit: bool = False) -> Iterator[SignalLog]:
    """Within the block, SIGTERM raises :class:`Interrupted`, SIGINT :class:`KeyboardInterrupt`.

    Only the first of them raises; later ones are counted in ``swallowed``. SIGINT stays
    ignored if it is ignored on entry. The log records the signal handled, so a caller can
    tell an exception that a signal caused (e.g. an ``ImportError`` raised from a
    :class:`KeyboardInterrupt` in a native module's initialisation). On leaving the block
    the previous handlers come back, unless ``at_exit`` (the process ends after the block):
    then both signals are ignored. Main thread only.
    """
    log = SignalLog()

    def handler(signum: int, frame: object) -> None:
        if log.received is not None or log.closing:
            log.swallowed += 1
            return
        log.received = signum
        if signum == signal.SIGINT:
            raise KeyboardInterrupt
        raise Interrupted(signum)

    previous = {s: signal.getsignal(s) for s in STOP_SIGNALS}
    for s in STOP_SIGNALS:
        if s == signal.SIGTERM or previous[s] is not signal.SIG_IGN:
            signal.signal(s, handler)
    try:
        yield log
    finally:
        log.closing = True
        for s, before in previous.items():
            if at_exit:  # ignored, not a Python handler: the interpreter's exit resets those
                signal.signal(s, signal.SIG_IGN)
            else:
                signal.signal(s, before if before is not None else signal.SIG_DFL)


def raise_if_interrupted(code: int | None) -> None:
    """Raise the interrupt a child's end means: killed by SIGINT/SIGTERM or exit 130/143."""
    for signum in STOP_SIGNALS:
        if code in (-signum, 128 + signum):
            if signum == signal.SIGINT:
                raise KeyboardInterrupt
            raise Interrupted(signum)


def signal_number(exc: KeyboardInterrupt | Interrupted) -> int:
    """The signal an interrupt stands for: SIGINT for :class:`KeyboardInterrupt`."""
    return exc.signum if isinstance(exc, Interrupted) else signal.SIGINT
