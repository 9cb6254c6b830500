"""Worker processes: run independent tasks in forked children, survive one that dies.

:func:`run_tasks` runs ``fn(item)`` for each item, at most ``jobs`` at a time, each in its
own forked process (one process per task: a child that is killed, runs out of memory or
crashes in a native library takes only its own task with it). Its result comes back through
a pipe; an exception raised by ``fn`` is re-raised here, as if ``fn`` had run in this
process. A child that ends without a result is a :class:`Failure` naming the signal or exit
status, except one ended by SIGINT or SIGTERM (killed by it, or exit status 130 or 143):
that is an interrupt, raised here as :class:`KeyboardInterrupt` or :class:`Interrupted`,
never a failed task. When this process is interrupted (Ctrl-C, :class:`Interrupted`) or
anything else goes wrong while waiting, every running child is killed before the exception
propagates, so a command stops within a fraction of a second.

A child takes the parent's SIGINT disposition (ignored if the parent ignores it, see
:mod:`arm_clac.interrupts`; otherwise it raises :class:`KeyboardInterrupt` and the child
exits with status 130); SIGTERM kills it. The signals are blocked while a child is forked
and until it has installed its handlers, so a signal in that window reaches the child's
handler, not multiprocessing's start-up code (which would print a traceback).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any, TypeVar

from arm_clac.interrupts import STOP_SIGNALS, raise_if_interrupted

T = TypeVar("T")
R = TypeVar("R")


@dataclass(frozen=True)
class Failure:
    """A task whose process ended without a result.

    Attributes:
        reason: E.g. ``"worker killed by SIGKILL"``, ``"worker exited with status 1"``.
    """

    reason: str


def can_fork() -> bool:
    """True where worker processes can be forked (they inherit the loaded models)."""
    return "fork" in mp.get_all_start_methods()


def run_tasks(
    fn: Callable[[T], R],
    items: Sequence[T],
    jobs: int,
    on_done: Callable[[T, R | Failure], None] | None = None,
) -> list[R | Failure]:
    """``[fn(item) for item in items]``, each in a forked child, ``jobs`` at a time.

    Args:
        fn: The task; it and its result must be picklable only in the result's direction
            (the children are forked: ``fn`` and the items are inherited, not sent).
        items: One task per item.
        jobs: Children running at once (≥ 1).
        on_done: Called in this process as each task ends, in the order they end.

    Returns:
        The results in the order of ``items``; a :class:`Failure` for a child that died.

    Raises:
        The first exception a task raised (the other children are killed first);
        :class:`KeyboardInterrupt` or :class:`~arm_clac.interrupts.Interrupted` when a
        child ended by SIGINT or SIGTERM.
    """
    ctx = mp.get_context("fork")
    outcomes: dict[int, Any] = {}
    queue = list(enumerate(items))
    running: dict[int, tuple[Any, Connection]] = {}
    try:
        while queue or running:
            while queue and len(running) < jobs:
                index, item = queue.pop(0)
                receive, send = ctx.Pipe(duplex=False)
                process = ctx.Process(target=_child, args=(fn, item, send), daemon=True)
                mask = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
                try:
                    process.start()
                    running[index] = (process, receive)
                finally:  # a signal that came meanwhile is handled here, the child registered
                    signal.pthread_sigmask(signal.SIG_SETMASK, mask)
                send.close()
            ready = set(wait([r for _, r in running.values()]))
            for index, (process, receive) in list(running.items()):
                if receive not in ready:
                    continue
                try:
                    kind, value = receive.recv()
                except EOFError:  # the child died before sending its result
                    process.join()
                    raise_if_interrupted(process.exitcode)
                    kind, value = "failed", Failure(_death(process.exitcode))
                process.join()
                receive.close()
                del running[index]
                if kind == "raised":
                    raise value
                outcomes[index] = value
                if on_done is not None:
                    on_done(items[index], value)
    finally:
        for process, receive in running.values():
            process.kill()
            process.join()
            receive.close()
    return [outcomes[i] for i in range(len(items))]


def _child(fn: Callable[[Any], Any], item: Any, send: Connection) -> None:
    """Run one task in the child and send ``("ok", result)`` or ``("raised", exception)``.

    Forked with :data:`STOP_SIGNALS` blocked: SIGTERM kills it (never caught), SIGINT
    raises :class:`KeyboardInterrupt` (exit status 130) unless the parent ignores it.
    """
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)
        try:
            message: tuple[str, Any] = ("ok", fn(item))
        except Exception as exc:  # re-raised by the parent
            message = ("raised", exc)
        send.send(message)
        send.close()
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # done: multiprocessing's exit is quiet
    except KeyboardInterrupt:
        os._exit(130)  # the parent treats it as its own Ctrl-C


def _death(code: int | None) -> str:
    """Why a child ended without a result, from its exit code."""
    if code is not None and code < 0:
        return f"worker killed by {signal.Signals(-code).name}"
    return f"worker exited with status {code} without a result"
