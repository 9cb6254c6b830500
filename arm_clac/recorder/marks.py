"""What marks a recording's plots: events, a diverged run's ✕, shared-event lines."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import rerun as rr

from arm_clac.recorder.blueprint import entity_name
from arm_clac.trace import Trace


def log_events(
    rec: rr.RecordingStream, path: str, events: Mapping[str, float], dt_ns: int, warn: str
) -> None:
    """One TextLog row per event, at its time (level WARN for ``warn``, else INFO)."""
    names = list(events)
    t_ns = np.asarray([round(events[n] * 1e9) for n in names], dtype=np.int64)
    rec.send_columns(
        path,
        indexes=[
            rr.TimeColumn("step", sequence=np.round(t_ns / dt_ns).astype(np.int64)),
            rr.TimeColumn("time", duration=t_ns.astype("timedelta64[ns]")),
        ],
        columns=rr.TextLog.columns(
            text=names, level=["WARN" if n == warn else "INFO" for n in names]
        ),
        strict=True,
    )


def log_end(
    rec: rr.RecordingStream,
    path: str,
    run: str,
    color: tuple[int, int, int],
    trace: Trace,
    y: np.ndarray,
    y_range: tuple[float, float] | None,
) -> None:
    """A ✕ where a diverged run's line ends: its last finite value, clipped into the axis."""
    finite = np.flatnonzero(np.isfinite(y))
    if not finite.size:
        return
    k = int(finite[-1])
    value = float(y[k])
    if y_range is not None:
        lo, hi = y_range
        inset = 0.03 * (hi - lo)
        value = min(max(value, lo + inset), hi - inset)
    rec.log(
        f"{path}/diverged",
        rr.SeriesPoints(
            colors=[color], markers=["cross"], marker_sizes=[9.0], names=[f"{run} diverged"]
        ),
        static=True,
        strict=True,
    )
    rec.send_columns(
        f"{path}/diverged",
        indexes=[
            rr.TimeColumn("step", sequence=trace.step[k : k + 1]),
            rr.TimeColumn(
                "time",
                duration=(trace.step[k : k + 1] * round(trace.dt * 1e9)).astype("timedelta64[ns]"),
            ),
        ],
        columns=rr.Scalars.columns(scalars=np.array([value])),
        strict=True,
    )


def log_marks(
    rec: rr.RecordingStream, plot: str, events: Mapping[str, float], y_range: tuple[float, float]
) -> None:
    """A grey vertical line per shared event across a plot's y-range (two samples 1 ns apart)."""
    for name, t in events.items():
        path = f"/marks/{plot}/{entity_name(name)}"
        rec.log(path, rr.SeriesLines(
                colors=[(90, 90, 90)], widths=[1.5], names=[name], aggregation_policy="Off"
            ),
                static=True, strict=True)  # fmt: skip
        t_ns = round(t * 1e9)
        rec.send_columns(
            path,
            indexes=[
                rr.TimeColumn("time", duration=np.array([t_ns, t_ns + 1], dtype="timedelta64[ns]"))
            ],
            columns=rr.Scalars.columns(scalars=np.array(y_range, dtype=np.float64)),
            strict=True,
        )
