"""Writing a comparison: every run of an experiment, and its viewer layout, to one ``.rrd``.

Layout of a recording written by :func:`write_recording`::

    /                         ViewCoordinates RIGHT_HAND_Z_UP (static, MuJoCo's world)
    /{run}/run_info           AnyValues run_name, index, dt (static): original name, order
    /{run}/{signal}           Scalars, one series per component (SeriesLines names static)
    /{run}/events             TextLog, one row per Trace event, at the event's time
    /{run}/arm                LineStrips3D of the arm's joint/tool points (when given)

``{run}`` is :func:`~arm_clac.recorder.blueprint.entity_name` of the run name (``"B.I"`` →
``"B_I"``); ``run_info`` keeps the original name, which :func:`read_recording` returns.

Two timelines index every sample: ``step`` (sequence, the integer control step, exact)
and ``time`` (duration, ``step · round(dt·1e9)`` nanoseconds computed in integers, so
exact whenever ``dt`` is a whole number of nanoseconds; a float ``duration=`` column
would truncate and put some stamps 1 ns early). All data are sent with
``send_columns``, one call per entity over the whole array: logging costs ≈ 1.5 µs per
sample instead of ≈ 40 µs per entity and step for ``rr.log``.

The default blueprint (:func:`~arm_clac.recorder.blueprint.build_blueprint`) is stored
in the file.
"""

from __future__ import annotations

import re
import shutil
import uuid
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rerun as rr

from arm_clac.errors import ConfigError, OutputError
from arm_clac.recorder.blueprint import build_blueprint, entity_name, entity_names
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
    except (RuntimeError, OSError) as exc:  # Rerun's file writer failed (e.g. a full disk)
        free = shutil.disk_usage(path.parent).free
        raise OutputError(f"{path}: cannot write: {exc} ({free} bytes free there)") from None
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
