"""The lock that keeps two sweeps from writing one ``--out`` folder at the same time.

``arm-clac sweep`` holds an exclusive ``flock(2)`` on the folder itself while it runs, so a
second sweep on the same folder (``--resume`` or ``--overwrite`` beside a running one, or
two started at once) is refused in one line instead of interleaving its runs and tables
with the first's. Nothing is written for the lock, and the kernel releases it when the
process ends, however it ends. On a platform without ``fcntl`` (Windows) nothing is
locked.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from arm_clac.errors import OutputError

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None  # type: ignore[assignment]


@contextmanager
def folder_lock(out: Path) -> Iterator[None]:
    """Hold the folder ``out`` (created, empty, where missing) for the body's duration.

    Raises:
        OutputError: another process holds it, or the folder cannot be created or opened.
    """
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd = os.open(out, os.O_RDONLY)
    except OSError as exc:
        raise OutputError(f"--out {out}: cannot write: {exc.strerror or exc}") from None
    try:
        if fcntl is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise OutputError(
                    f"--out {out}: another arm-clac sweep is writing it; wait for it to end "
                    "(then --resume), or use another --out"
                ) from None
        yield
    finally:
        os.close(fd)
