"""Rerun recordings of a comparison: every run of an experiment in one ``.rrd`` file.

This is the only module of arm_clac that imports :mod:`rerun` (its API moves between
releases; this is the one place to adapt).

Layout of a recording written by :func:`write_recording`::

    /                         ViewCoordinates RIGHT_HAND_Z_UP (static, MuJoCo's world)
    /{run}/run_info           AnyValues run_name, index, dt (static): original name, order
    /{run}/{signal}           Scalars, one series per component (SeriesLines names static)
    /{run}/events             TextLog, one row per Trace event, at the event's time
    /{run}/arm                LineStrips3D of the arm's joint/tool points (when given)

``{run}`` is :func:`entity_name` of the run name (``"B.I"`` → ``"B_I"``): only letters,
digits, ``_`` and ``-`` survive, so the name is a single entity-path part that needs no
escaping anywhere (blueprint queries included). ``run_info`` keeps the original name,
which :func:`read_recording` returns.

Two timelines index every sample: ``step`` (sequence, the integer control step, exact)
and ``time`` (duration, ``step · round(dt·1e9)`` nanoseconds computed in integers, so
exact whenever ``dt`` is a whole number of nanoseconds; a float ``duration=`` column
would truncate and put some stamps 1 ns early). All data are sent with
``send_columns``, one call per entity over the whole array: logging costs ≈ 1.5 µs per
sample instead of ≈ 40 µs per entity and step for ``rr.log``.

The default blueprint (:func:`build_blueprint`) is stored in the file: one time-series
view per quantity overlaying every run, a 3-D view of the arms, and the event log; when
the traces carry events (e.g. a payload switch) the time panel's selection spans from the
first event to the end, so every plot shades the time after it.
"""

from __future__ import annotations

import re
import uuid
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb

from arm_clac.errors import ConfigError, OutputError
from arm_clac.trace import SignalSpec, Trace

RUN_COLORS: tuple[tuple[int, int, int], ...] = (
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
)
"""Colour of run ``i`` (matplotlib's tab10), shared with :mod:`arm_clac.figures`."""

RESERVED_ENTITIES: tuple[str, ...] = ("arm", "events", "run_info")
"""Entity names below a run that belong to the recorder, not to signals."""

_ENTITY_PART = re.compile(r"[A-Za-z0-9_\-]+")


@dataclass(frozen=True)
class ArmGeometry:
    """The arm's pose over time, per run, as the points its links join.

    Attributes:
        points: Run name → (M, n_links + 1, 3) world positions [m] of the base joint,
            the following joints and the tool point, in chain order (the simulation takes
            them from MuJoCo's ``xanchor``/``xpos``). Rows with a non-finite entry (a
            diverged sample) are skipped.
        radius: Link radius [m] of the drawn segments.
        steps: Run name → (M,) control steps of the rows of ``points``; omitted (None or a
            missing run) means the rows are the samples of the run's :class:`Trace`
            (M = its length).
    """

    points: Mapping[str, np.ndarray]
    radius: float = 0.03
    steps: Mapping[str, np.ndarray] | None = None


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


def entity_name(run_name: str) -> str:
    """The entity-path part of a run: every character but ``[A-Za-z0-9_-]`` becomes ``_``.

    ``"B.I"`` → ``"B_I"``, ``"spectral"`` → ``"spectral"``.
    """
    return re.sub(r"[^A-Za-z0-9_\-]", "_", run_name) or "_"


def entity_names(run_names: Sequence[str]) -> dict[str, str]:
    """Run name → entity-path part, refusing names that collide after sanitising.

    Raises:
        ConfigError: Two run names map to the same entity name.
    """
    out: dict[str, str] = {}
    seen: dict[str, str] = {}
    for name in run_names:
        ent = entity_name(name)
        if ent in seen:
            raise ConfigError(
                f"run names {seen[ent]!r} and {name!r} both become entity {ent!r}; rename one"
            )
        seen[ent] = name
        out[name] = ent
    return out


def _check_signal_name(name: str) -> None:
    if not _ENTITY_PART.fullmatch(name) or name in RESERVED_ENTITIES:
        raise ConfigError(
            f"signal name {name!r} cannot be an entity name: use letters, digits, '_' and "
            f"'-', and none of {', '.join(RESERVED_ENTITIES)}"
        )


def _check_trace(run: str, trace: Trace) -> None:
    """Refuse a trace whose arrays do not match its specs (rerun would drop them)."""
    n = len(trace)
    if trace.step.ndim != 1:
        raise ConfigError(f"run {run!r}: step must be (N,), got {trace.step.shape}")
    if set(trace.signals) != set(trace.specs):
        raise ConfigError(
            f"run {run!r}: signals {sorted(trace.signals)} do not match specs {sorted(trace.specs)}"
        )
    for name, spec in trace.specs.items():
        shape = np.shape(trace.signals[name])
        if shape != (n, spec.width):
            raise ConfigError(
                f"run {run!r}: signal {name!r} has shape {shape}, expected {(n, spec.width)}"
            )


def _shade(color: tuple[int, int, int], k: int, n: int) -> tuple[int, int, int]:
    """Component ``k`` of ``n`` of a run: the run colour, lightened/darkened across k."""
    if n <= 1:
        return color
    f = -0.45 + 0.9 * k / (n - 1)  # -0.45 (darker) … +0.45 (lighter)
    c = np.asarray(color, dtype=float)
    c = c + f * (255.0 - c) if f > 0 else c * (1.0 + f)
    return (round(c[0]), round(c[1]), round(c[2]))


def _views(
    signal_specs: Mapping[str, SignalSpec], overlay: Sequence[str | Sequence[str]] | None
) -> list[tuple[str, ...]]:
    """The groups of signals shown together, one group per time-series view."""
    if overlay is None:
        return [(name,) for name in signal_specs]
    groups = [(item,) if isinstance(item, str) else tuple(item) for item in overlay]
    for group in groups:
        for name in group:
            if name not in signal_specs:
                raise ConfigError(
                    f"overlay names unknown signal {name!r}; choose from: "
                    + ", ".join(signal_specs)
                )
    return groups


def build_blueprint(
    run_names: Sequence[str],
    signal_specs: Mapping[str, SignalSpec],
    overlay: Sequence[str | Sequence[str]] | None = None,
    *,
    arm: bool = False,
    events: bool = False,
    columns: int = 3,
    mark: tuple[float, float] | None = None,
) -> rrb.Blueprint:
    """The default viewer layout of a comparison.

    One :class:`~rerun.blueprint.TimeSeriesView` per quantity, each overlaying that
    quantity under every run (``/{run}/{signal}`` for all runs), laid out in a grid;
    left of it a :class:`~rerun.blueprint.Spatial3DView` of the arms (when ``arm``); below
    it a text-log view of the events (when ``events``). The time panel starts on the
    ``time`` timeline.

    Args:
        run_names: Run names (original, unsanitised), in display order.
        signal_specs: Signal name → spec of every signal that may be shown.
        overlay: Views in order; each item is a signal name, or a sequence of names drawn
            in the same plot (e.g. ``("q", "q_ref")``). None: one view per signal.
        arm: Add the 3-D view of ``/{run}/arm``.
        events: Add the event log view of ``/{run}/events``.
        columns: Number of grid columns of the time-series views.
        mark: ``(start, end)`` [s]: a time selection of the time panel, shaded in every
            time-series view (the recording marks from its first event to its end).

    Raises:
        ConfigError: ``overlay`` names a signal not in ``signal_specs``, or two run names
            collide after sanitising.
    """
    ents = list(entity_names(run_names).values())
    plots: list[rrb.View] = []
    for group in _views(signal_specs, overlay):
        units = sorted({signal_specs[s].unit for s in group if signal_specs[s].unit})
        title = ", ".join(group) + (f" [{', '.join(units)}]" if units else "")
        contents = [f"+ /{e}/{s}" for s in group for e in ents]
        plots.append(rrb.TimeSeriesView(origin="/", contents=contents, name=title))
    main: rrb.Container | rrb.View = rrb.Grid(
        *plots, grid_columns=max(1, min(columns, len(plots))), name="signals"
    )
    if events:
        log = rrb.TextLogView(origin="/", contents=[f"+ /{e}/events" for e in ents], name="events")
        main = rrb.Vertical(main, log, row_shares=[6, 1])
    if arm:
        space = rrb.Spatial3DView(
            origin="/", contents=["+ /"] + [f"+ /{e}/arm/**" for e in ents], name="arm"
        )
        main = rrb.Horizontal(space, main, column_shares=[1, 2])
    selection = None
    if mark is not None:
        start_ns, end_ns = (round(t * 1e9) for t in mark)
        selection = rrb.components.AbsoluteTimeRange(min=start_ns, max=max(start_ns, end_ns))
    panel = rrb.TimePanel(timeline="time", time_selection=selection)
    return rrb.Blueprint(main, panel, collapse_panels=False)


def _time_indexes(step: np.ndarray, dt_ns: int) -> list[rr.TimeColumn]:
    step = np.asarray(step, dtype=np.int64)
    return [
        rr.TimeColumn("step", sequence=step),
        rr.TimeColumn("time", duration=(step * np.int64(dt_ns)).astype("timedelta64[ns]")),
    ]


def _dt_ns(dt: float, run: str) -> int:
    if not (np.isfinite(dt) and dt > 0):
        raise ConfigError(f"run {run!r}: dt must be a finite number > 0, got {dt!r}")
    return round(dt * 1e9)


def _log_series(
    rec: rr.RecordingStream,
    path: str,
    names: Sequence[str],
    color: tuple[int, int, int],
    step: np.ndarray,
    dt_ns: int,
    values: np.ndarray,
) -> None:
    """Static series names/colours, then all (N, width) samples in one ``send_columns``."""
    width = len(names)
    rec.log(
        path,
        rr.SeriesLines(
            names=list(names),
            colors=[_shade(color, k, width) for k in range(width)],
        ),
        static=True,
        strict=True,
    )
    rec.send_columns(
        path,
        indexes=_time_indexes(step, dt_ns),
        columns=rr.Scalars.columns(scalars=np.ascontiguousarray(values, dtype=np.float64)),
        strict=True,
    )


def write_recording(
    path: Path,
    application_id: str,
    runs: Mapping[str, Trace],
    *,
    overlay: Sequence[str | Sequence[str]] | None = None,
    arm: ArmGeometry | None = None,
    static: Mapping[str, np.ndarray] | None = None,
    pose_rate: float = 50.0,
    arm_offset: Sequence[float] = (0.0, 0.0, 0.0),
) -> None:
    """Write every run of a comparison, and its viewer layout, to one ``.rrd`` file.

    Each run lives in its own entity subtree ``/{entity_name(run)}/…`` (see the module
    docstring), so the viewer overlays the runs in one plot per quantity. Every signal is
    sent with one ``send_columns`` call over its whole (N, width) array, on the ``step``
    and ``time`` timelines.

    Args:
        path: Output ``.rrd`` file (its folder must exist; an existing file is replaced).
        application_id: Rerun application id (e.g. ``"arm_clac.case_b"``); characters
            other than ``[A-Za-z0-9_-]`` become ``_`` (Rerun 0.41 would otherwise rename
            it with a warning), so ``"arm_clac.case_b"`` is stored as ``"arm_clac_case_b"``.
        runs: Run name → trace, in display order. Runs may differ in length (a diverged
            run stops early).
        overlay: Time-series views, as for :func:`build_blueprint`; None: one per signal.
        arm: Arm pose per run; runs missing from ``arm.points`` get no 3-D pose.
        static: Name → (width,) constant vector (e.g. the true θ) shown under every run as
            a flat line from its first to its last step; labels are ``name1…``. A vector
            that differs between runs or over time belongs in the traces instead.
        pose_rate: Rate [Hz] of the logged arm pose: every ``round(1/(pose_rate·dt))``-th
            step, plus the last pose sample.
        arm_offset: Translation [m] between consecutive runs' arms (run ``i`` is shifted
            by ``i · arm_offset``); the default (0, 0, 0) overlays the arms, each in its
            run's colour, which shows how their motions differ.

    Raises:
        ConfigError: Colliding run names, a signal name that is not an entity name, an
            ``overlay`` naming an unknown signal, an arm array of the wrong shape, or bad
            ``dt``/``pose_rate``/``arm_offset``.
        OutputError: ``path``'s folder does not exist.
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise OutputError(f"{path}: folder {path.parent} does not exist")
    if path.is_dir():
        raise OutputError(f"{path}: is a directory, expected a .rrd file path")
    if not (np.isfinite(pose_rate) and pose_rate > 0):
        raise ConfigError(f"pose_rate must be a finite number > 0 [Hz], got {pose_rate!r}")
    offset = np.asarray(arm_offset, dtype=float)
    if offset.shape != (3,) or not np.all(np.isfinite(offset)):
        raise ConfigError(f"arm_offset must be 3 finite numbers [m], got {arm_offset!r}")
    ents = entity_names(list(runs))
    for run, trace in runs.items():
        _check_trace(run, trace)
    statics = {k: np.asarray(v, dtype=np.float64).reshape(-1) for k, v in (static or {}).items()}
    specs: dict[str, SignalSpec] = {}
    for trace in runs.values():
        for name, spec in trace.specs.items():
            specs.setdefault(name, spec)
    for name, vec in statics.items():
        if name in specs:
            raise ConfigError(f"static {name!r} has the name of a signal; rename it")
        specs[name] = SignalSpec(name, tuple(f"{name}{i + 1}" for i in range(vec.size)))
    for name in specs:
        _check_signal_name(name)
    has_arm = arm is not None and any(r in arm.points for r in runs)
    has_events = any(t.events for t in runs.values())
    mark = None
    if has_events:
        first = min(v for t in runs.values() for v in t.events.values())
        mark = (first, max(float(t.time[-1]) for t in runs.values() if len(t)))
    blueprint = build_blueprint(
        list(runs), specs, overlay, arm=has_arm, events=has_events, mark=mark
    )

    # Rerun 0.41 renames (with a warning) application ids that are not entry names, e.g.
    # "arm_clac.case_b" -> "arm_clac-case_b<hash>"; sanitise them the way run names are.
    rec = rr.RecordingStream(entity_name(application_id), recording_id=uuid.uuid4())
    try:
        rec.save(path, default_blueprint=blueprint)
    except Exception as exc:  # rerun raises plain RuntimeError/OSError for I/O failures
        raise OutputError(f"{path}: cannot write: {exc}") from None
    try:
        rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True, strict=True)
        for i, (run, trace) in enumerate(runs.items()):
            ent, color = ents[run], RUN_COLORS[i % len(RUN_COLORS)]
            dt_ns = _dt_ns(trace.dt, run)
            rec.log(
                f"/{ent}/run_info",
                rr.AnyValues(run_name=run, index=i, dt=trace.dt),
                static=True,
                strict=True,
            )
            series = [(name, trace.step, trace.signals[name]) for name in trace.specs]
            if len(trace):
                ends = np.asarray([trace.step[0], trace.step[-1]], dtype=np.int64)
                series += [(name, ends, np.vstack([v, v])) for name, v in statics.items()]
            for name, step, values in series:
                labels = [f"{run}: {lab}" for lab in specs[name].labels]
                _log_series(rec, f"/{ent}/{name}", labels, color, step, dt_ns, values)
            if trace.events:
                names = list(trace.events)
                t_ns = np.asarray([round(trace.events[n] * 1e9) for n in names], dtype=np.int64)
                rec.send_columns(
                    f"/{ent}/events",
                    indexes=[
                        rr.TimeColumn("step", sequence=np.round(t_ns / dt_ns).astype(np.int64)),
                        rr.TimeColumn("time", duration=t_ns.astype("timedelta64[ns]")),
                    ],
                    columns=rr.TextLog.columns(text=names, level=["INFO"] * len(names)),
                    strict=True,
                )
            if arm is not None and run in arm.points:
                _log_arm(rec, f"/{ent}/arm", run, trace, arm, color, pose_rate, i * offset)
        rec.flush()
    finally:
        rec.disconnect()


def _log_arm(
    rec: rr.RecordingStream,
    path: str,
    run: str,
    trace: Trace,
    arm: ArmGeometry,
    color: tuple[int, int, int],
    pose_rate: float,
    offset: np.ndarray,
) -> None:
    points = np.asarray(arm.points[run], dtype=np.float64)
    steps = arm.steps.get(run) if arm.steps is not None else None
    step = np.asarray(trace.step if steps is None else steps, dtype=np.int64)
    if points.ndim != 3 or points.shape[2] != 3 or points.shape[1] < 2:
        raise ConfigError(
            f"arm points of run {run!r} must be (M, n_links + 1 >= 2, 3), got {points.shape}"
        )
    if points.shape[0] != step.shape[0]:
        raise ConfigError(
            f"arm points of run {run!r} have {points.shape[0]} rows but {step.shape[0]} steps"
        )
    stride = max(1, round(1.0 / (pose_rate * trace.dt)))
    keep = (step % stride) == 0
    if keep.size:
        keep[-1] = True
    keep &= np.all(np.isfinite(points), axis=(1, 2))
    rec.log(
        path,
        rr.Transform3D(translation=offset),
        rr.LineStrips3D.from_fields(radii=[arm.radius], colors=[color], labels=[run]),
        static=True,
        strict=True,
    )
    if np.any(keep):
        rec.send_columns(
            path,
            indexes=_time_indexes(step[keep], _dt_ns(trace.dt, run)),
            columns=rr.LineStrips3D.columns(strips=points[keep]),
            strict=True,
        )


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
