"""Streaming a run to a Rerun viewer while it runs, in batches of trace rows.

``--spawn`` / ``--connect ADDR`` give each run a :class:`LiveStream`: the simulation loop
calls it about every 1 % of the run (and at the end) with the rows simulated so far, and it
sends the new rows of every signal to the viewer, under the same entity paths and
timelines as the recording file (``/{run}/{signal}``, ``step`` and ``time``). All runs of a
comparison share one recording id, so they appear together in the viewer as they run. The
finished recording (with its layout and overview) is streamed afterwards as its own
recording (:func:`arm_clac.commands.live.stream_recording`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import rerun as rr

from arm_clac.colors import run_colors
from arm_clac.errors import ConfigError
from arm_clac.recorder.blueprint import entity_name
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
    """

    address: str
    application_id: str
    recording_id: str
    runs: tuple[str, ...]


class LiveStream:
    """Sends the new rows of a run's :class:`TraceBuffer` each time it is called."""

    def __init__(self, target: LiveTarget, run: str) -> None:
        self.run, self.entity = run, entity_name(run)
        self.color = run_colors(list(target.runs))[run]
        self.sent = 0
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
        step = buf.step[self.sent : stop]
        dt_ns = period_ns(buf.dt, self.run)
        for name, spec in buf.specs.items():
            path = f"/{self.entity}/{name}"
            values = buf.arrays[name][self.sent : stop]
            if self.sent == 0:
                labels = [f"{self.run}: {label}" for label in spec.labels]
                _log_series(self.rec, path, labels, self.color, step, dt_ns, values)
            else:
                self.rec.send_columns(
                    path,
                    indexes=time_indexes(step, dt_ns),
                    columns=rr.Scalars.columns(scalars=np.ascontiguousarray(values)),
                    strict=True,
                )
        self.sent = stop

    def close(self) -> None:
        """Flush what was sent and disconnect."""
        self.rec.flush()
        self.rec.disconnect()
