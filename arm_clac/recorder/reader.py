"""Reading a recording of arm_clac back into arrays: runs, signals, events, arm pose.

:func:`read_recording` reads the layout written by
:func:`~arm_clac.recorder.writer.write_recording`; :func:`has_blueprint` tells whether a
file carries a viewer layout.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import rerun as rr

from arm_clac.errors import ConfigError


@dataclass(frozen=True)
class RecordedSignal:
    """One signal of one run read back from a recording.

    Attributes:
        step: (N,) int64 control steps.
        time_ns: (N,) int64 times [ns] of the ``time`` timeline.
        values: (N, width) float64 samples.
    """

    step: np.ndarray
    time_ns: np.ndarray
    values: np.ndarray

    def __len__(self) -> int:
        return int(self.step.shape[0])


@dataclass(frozen=True)
class RecordedRun:
    """Everything of one run read back from a recording.

    Attributes:
        name: Original run name (e.g. ``"B.I"``).
        entity: Its entity-path part (e.g. ``"B_I"``).
        dt: Sampling period [s] stored with the run.
        signals: Signal name → :class:`RecordedSignal` (static vectors included, as two
            samples at the run's first and last step).
        labels: Signal name → series names as shown in the viewer (``"B.I: q1"``, ...).
        events: Event name → time [s].
        arm: The logged arm pose as a :class:`RecordedSignal` whose ``values`` are
            (M, n_points · 3) positions [m] (float32 in the file), or None.
    """

    name: str
    entity: str
    dt: float
    signals: dict[str, RecordedSignal]
    labels: dict[str, tuple[str, ...]]
    events: dict[str, float]
    arm: RecordedSignal | None

    def __getitem__(self, signal: str) -> RecordedSignal:
        return self.signals[signal]


def _list_values(column: pa.Array, rows: int, where: str) -> np.ndarray:
    """(rows, width) float64 from an Arrow list<double> column of equal-length lists."""
    lengths = column.value_lengths().to_numpy(zero_copy_only=False)
    if rows and not np.all(lengths == lengths[0]):
        raise ConfigError(f"{where}: rows of different widths; not written by arm_clac")
    flat = column.flatten().to_numpy(zero_copy_only=False).astype(np.float64, copy=False)
    return flat.reshape(rows, -1) if rows else np.zeros((0, 0))


def read_recording(path: Path) -> dict[str, RecordedRun]:
    """Read a recording written by :func:`write_recording` back into arrays.

    Values round-trip exactly (float64 in, float64 out); the arm pose is stored as
    float32 by Rerun.

    Args:
        path: The ``.rrd`` file.

    Returns:
        Original run name → :class:`RecordedRun`, in the order the runs were written.

    Raises:
        ConfigError: ``path`` does not exist or is not a recording of arm_clac.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such recording")
    try:
        chunks = list(rr.chunk.RrdReader(path).stream())
    except (ValueError, OSError, RuntimeError) as exc:
        raise ConfigError(f"{path}: cannot read as a Rerun recording: {exc}") from None
    info: dict[str, tuple[int, str, float]] = {}
    parts: dict[tuple[str, str], list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = {}
    labels: dict[tuple[str, str], tuple[str, ...]] = {}
    events: dict[str, dict[str, float]] = {}
    for chunk in chunks:
        pieces = chunk.entity_path.strip("/").split("/")
        if len(pieces) != 2:
            continue
        ent, leaf = pieces
        batch = chunk.to_record_batch()
        names = batch.schema.names
        if chunk.is_static:
            if leaf == "run_info" and "run_name" in names:
                info[ent] = (
                    int(batch.column("index")[0][0].as_py()),
                    batch.column("run_name")[0][0].as_py(),
                    float(batch.column("dt")[0][0].as_py()),
                )
            elif "SeriesLines:names" in names:
                labels[(ent, leaf)] = tuple(batch.column("SeriesLines:names")[0].as_py())
            continue
        if "step" not in names or "time" not in names:
            continue
        step = batch.column("step").to_numpy().astype(np.int64)
        time_ns = batch.column("time").cast(pa.int64()).to_numpy()
        where = f"{path}: {chunk.entity_path}"
        if "Scalars:scalars" in names:
            vals = _list_values(batch.column("Scalars:scalars"), batch.num_rows, where)
            parts.setdefault((ent, leaf), []).append((step, time_ns, vals))
        elif "LineStrips3D:strips" in names:
            col = batch.column("LineStrips3D:strips").flatten().flatten()
            vals = _list_values(col, batch.num_rows, where)
            parts.setdefault((ent, "\0arm"), []).append((step, time_ns, vals))
        elif "TextLog:text" in names:
            texts = batch.column("TextLog:text").to_pylist()
            for t, text in zip(time_ns, texts, strict=True):
                events.setdefault(ent, {})[text[0]] = int(t) * 1e-9
    if not info:
        raise ConfigError(f"{path}: no arm_clac runs in this recording")
    out: dict[str, RecordedRun] = {}
    for ent, (_, name, dt) in sorted(info.items(), key=lambda item: item[1][0]):
        signals: dict[str, RecordedSignal] = {}
        arm_signal = None
        for (e, leaf), pieces_ in parts.items():
            if e != ent:
                continue
            step = np.concatenate([p[0] for p in pieces_])
            order = np.argsort(step, kind="stable")
            sig = RecordedSignal(
                step=step[order],
                time_ns=np.concatenate([p[1] for p in pieces_])[order],
                values=np.concatenate([p[2] for p in pieces_])[order],
            )
            if leaf == "\0arm":
                arm_signal = sig
            elif not len(sig) and (ent, leaf) in labels:
                empty = np.zeros((0, len(labels[(ent, leaf)])))
                signals[leaf] = RecordedSignal(sig.step, sig.time_ns, empty)
            else:
                signals[leaf] = sig
        out[name] = RecordedRun(
            name=name,
            entity=ent,
            dt=float(dt),
            signals=signals,
            labels={leaf: lab for (e, leaf), lab in labels.items() if e == ent},
            events=events.get(ent, {}),
            arm=arm_signal,
        )
    return out


def has_blueprint(path: Path) -> bool:
    """True if the ``.rrd`` file at ``path`` carries a blueprint store with a viewport."""
    reader = rr.chunk.RrdReader(Path(path))
    for store in reader.blueprints():
        if any(chunk.entity_path == "/viewport" for chunk in reader.stream(store=store)):
            return True
    return False
