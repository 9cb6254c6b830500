"""Streaming a run to a Rerun viewer while it runs, in batches of trace rows.

``--spawn`` / ``--connect ADDR`` give each run a :class:`LiveStream`: the simulation loop
calls it about every 1 % of the run (and at the end) with the rows simulated so far, and it
sends the new rows of every signal to the viewer, under the same entity paths and
timelines as the recording file (``/{run}/{signal}``, ``step`` and ``time``). All runs of a
comparison share one recording id, so they appear together in the viewer as they run. It
keeps the samples the recording file keeps (:func:`~arm_clac.recorder.decimation.kept_samples`
at the target's ``signal_rate``, around the run's events known when it starts). The
finished recording (with its layout and overview) is streamed afterwards as its own
recording (:func:`arm_clac.commands.live.stream_recording`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import rerun as rr

from arm_clac.colors import run_colors
from arm_clac.errors import ConfigError
from arm_clac.recorder.blueprint import entity_name
from arm_clac.recorder.decimation import kept_samples, mark_steps, stride
from arm_clac.recorder.timelines import period_ns, time_indexes
from arm_clac.recorder.writer import _log_series
from arm_clac.trace import TraceBuffer


@dataclass(frozen=True)
class LiveTarget:
    """Where the runs of one comparison stream to.

    Attributes:
        address: The viewer's gRPC URL, e.g. ``rerun+http://127.0.0.1:9876/proxy``.
        application_id: The recording's application id (the experiment's name).
        recording_id: Shared by every run of the comparison.
        runs: Every run's name, in order (their colours are fixed by it).
        signal_rate: Rate [Hz] of the streamed samples, as the recording's; None: all.
    """

    address: str
    application_id: str
    recording_id: str
    runs: tuple[str, ...]
    signal_rate: float | None = None


class LiveStream:
    """Sends the new rows of a run's :class:`TraceBuffer` each time it is called."""

    def __init__(
        self, target: LiveTarget, run: str, events: Mapping[str, float] | None = None
    ) -> None:
        self.run, self.entity = run, entity_name(run)
        self.color = run_colors(list(target.runs))[run]
        self.rate, self.events = target.signal_rate, dict(events or {})
        self.sent = 0
        self.kept: np.ndarray | None = None
        self.buf: TraceBuffer | None = None
        self.rec = rr.RecordingStream(
            entity_name(target.application_id), recording_id=target.recording_id
        )
        try:
            self.rec.connect_grpc(target.address)
        except (RuntimeError, OSError, ValueError) as exc:
            raise ConfigError(f"--connect {target.address}: {exc}") from None

    def __call__(self, buf: TraceBuffer, stop: int) -> None:
        """Send rows ``[sent, stop)`` of every signal (its names and colours with the first)."""
        if stop <= self.sent:
            return
        if self.kept is None:  # over the whole buffer: its last row is the planned end
            marks = mark_steps(self.events.values(), buf.dt)
            self.kept = kept_samples(buf.step, stride(self.rate, buf.dt), marks)
        self.buf = buf
        rows = self.kept[(self.kept >= self.sent) & (self.kept < stop)]
        self._send(buf, rows, first=self.sent == 0)
        self.sent = stop

    def _send(self, buf: TraceBuffer, rows: np.ndarray, first: bool) -> None:
        """Send the given rows of every signal (its names and colours with the first)."""
        if not rows.size:
            return
        step = buf.step[rows]
        dt_ns = period_ns(buf.dt, self.run)
        for name, spec in buf.specs.items():
            path = f"/{self.entity}/{name}"
            values = buf.arrays[name][rows]
            if first:
                labels = [f"{self.run}: {label}" for label in spec.labels]
                _log_series(self.rec, path, labels, self.color, step, dt_ns, values)
            else:
                self.rec.send_columns(
                    path,
                    indexes=time_indexes(step, dt_ns),
                    columns=rr.Scalars.columns(scalars=np.ascontiguousarray(values)),
                    strict=True,
                )

    def close(self) -> None:
        """Send the last sample (a run that stopped early), flush what was sent, disconnect."""
        last = self.sent - 1
        if self.buf is not None and self.kept is not None and last not in self.kept:
            self._send(self.buf, np.array([last]), first=False)
        self.rec.flush()
        self.rec.disconnect()
