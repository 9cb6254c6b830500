"""Worker processes: run independent tasks in forked children, survive one that dies.

:func:`run_tasks` runs ``fn(item)`` for each item, at most ``jobs`` at a time, each in its
own forked process (one process per task: a child that is killed, runs out of memory or
crashes in a native library takes only its own task with it). Its result comes back through
a pipe; an exception raised by ``fn`` is re-raised here, as if ``fn`` had run in this
process. A child that ends without a result is a :class:`Failure` naming the signal or exit
status. When this process is interrupted (Ctrl-C, :class:`Interrupted`) or anything else
goes wrong while waiting, every running child is killed before the exception propagates,
so a command stops within a fraction of a second.

:func:`stop_on_signals` turns SIGTERM into :class:`Interrupted`, as Python turns SIGINT into
:class:`KeyboardInterrupt`: both unwind the stack, so staged outputs are removed.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")


class Interrupted(BaseException):
    """SIGTERM received (a ``BaseException``: ``except Exception`` does not swallow it)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


@contextmanager
def stop_on_signals() -> Iterator[None]:
    """Within the block, SIGTERM raises :class:`Interrupted` (main thread only)."""

    def handler(signum: int, frame: object) -> None:
        raise Interrupted(signum)

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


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
        The first exception a task raised (the other children are killed first).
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
                process.start()
                send.close()
                running[index] = (process, receive)
            ready = set(wait([r for _, r in running.values()]))
            for index, (process, receive) in list(running.items()):
                if receive not in ready:
                    continue
                try:
                    kind, value = receive.recv()
                except EOFError:  # the child died before sending its result
                    process.join()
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
    """Run one task in the child and send ``("ok", result)`` or ``("raised", exception)``."""
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # killed by its parent, never caught
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        message: tuple[str, Any] = ("ok", fn(item))
    except KeyboardInterrupt:
        os._exit(130)  # Ctrl-C reached the whole process group: the parent handles it
    except Exception as exc:  # re-raised by the parent
        message = ("raised", exc)
    send.send(message)
    send.close()


def _death(code: int | None) -> str:
    """Why a child ended without a result, from its exit code."""
    if code is not None and code < 0:
        return f"worker killed by {signal.Signals(-code).name}"
    return f"worker exited with status {code} without a result"
