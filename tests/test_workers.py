"""The worker pool (arm_clac.workers): how a worker's end reaches the command.

A worker ended by SIGINT or SIGTERM is an interrupt of the command, not a failed task; one
ended otherwise is a :class:`~arm_clac.workers.Failure`; workers ignore SIGINT when their
parent does.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest

from arm_clac.interrupts import Interrupted
from arm_clac.workers import Failure, run_tasks

pytestmark = pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs Linux /proc")


def _end(how: str) -> str:
    """A task that ends its worker process as ``how`` says (or returns "ok")."""
    if how == "killed by SIGINT":
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        os.kill(os.getpid(), signal.SIGINT)
    elif how.startswith("killed by "):
        signum = signal.Signals[how.removeprefix("killed by ")]
        if signum != signal.SIGKILL:  # killed even when started ignoring it (nohup: SIGHUP)
            signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)
    elif how.startswith("exit "):
        os._exit(int(how.removeprefix("exit ")))
    elif how == "Ctrl-C":
        os.kill(os.getpid(), signal.SIGINT)  # the worker's KeyboardInterrupt: exit 130
    time.sleep(0.5)  # a signal sent to oneself is delivered at once; never reached then
    return "ok"


@pytest.mark.parametrize(
    ("how", "signum"),
    [
        ("Ctrl-C", signal.SIGINT),
        ("killed by SIGINT", signal.SIGINT),
        ("exit 130", signal.SIGINT),
        ("killed by SIGTERM", signal.SIGTERM),
        ("exit 143", signal.SIGTERM),
    ],
)
def test_a_worker_ended_by_sigint_or_sigterm_raises_the_interrupt(how: str, signum: int) -> None:
    expected = KeyboardInterrupt if signum == signal.SIGINT else Interrupted
    with pytest.raises(expected) as raised:
        run_tasks(_end, ["ok", how, "ok"], 1)
    if isinstance(raised.value, Interrupted):
        assert raised.value.signum == signum


@pytest.mark.parametrize("how", ["killed by SIGKILL", "killed by SIGHUP", "exit 1"])
def test_a_worker_ended_otherwise_is_a_failure(how: str) -> None:
    assert run_tasks(_end, ["ok", how, "ok"], 2)[0::2] == ["ok", "ok"]
    (failure,) = run_tasks(_end, [how], 1)
    assert isinstance(failure, Failure) and how.split()[-1] in failure.reason


def test_workers_ignore_sigint_when_their_parent_does() -> None:
    def disposition(item: int) -> bool:
        os.kill(os.getpid(), signal.SIGINT)
        return signal.getsignal(signal.SIGINT) is signal.SIG_IGN

    before = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        assert run_tasks(disposition, [0, 1], 2) == [True, True]
    finally:
        signal.signal(signal.SIGINT, before)
    assert run_tasks(lambda i: signal.getsignal(signal.SIGINT), [0], 1) == [
        signal.default_int_handler
    ]
