"""The sweep's progress bar on stderr: runs done of all, elapsed time and ETA."""

from __future__ import annotations

import sys
import time


def clock(seconds: float) -> str:
    """``1h02m``, ``3m05s`` or ``12s``."""
    s = round(seconds)
    if s >= 3600:
        return f"{s // 3600}h{s % 3600 // 60:02d}m"
    if s >= 60:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s}s"


class SweepProgress:
    """``sweep [#####     ] 12/80 runs, 1m02s, ETA 4m30s`` (only on a terminal, not --quiet).

    The ETA assumes the remaining runs take as long as those run so far (runs kept by
    ``--resume`` count as done but not in the rate).
    """

    def __init__(self, total: int, enabled: bool) -> None:
        self.total = total
        self.enabled = enabled and sys.stderr.isatty()
        self.done = 0
        self.ran = 0
        self.start = time.monotonic()

    def skip(self, n: int) -> None:
        """``n`` runs were already done (``--resume``)."""
        self.done += n
        self.show()

    def advance(self) -> None:
        """One more run finished here."""
        self.done += 1
        self.ran += 1
        self.show()

    def show(self) -> None:
        """Redraw the line (a newline when all runs are done)."""
        if not self.enabled or self.total == 0:
            return
        elapsed = time.monotonic() - self.start
        eta = elapsed / self.ran * (self.total - self.done) if self.ran else float("nan")
        bar = "#" * (25 * self.done // self.total)
        tail = f", ETA {clock(eta)}" if self.ran and self.done < self.total else ""
        end = "\n" if self.done >= self.total else ""
        sys.stderr.write(
            f"\rsweep [{bar:<25}] {self.done}/{self.total} runs, {clock(elapsed)}{tail}   {end}"
        )
        sys.stderr.flush()
