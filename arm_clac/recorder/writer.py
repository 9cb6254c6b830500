"""Writing a comparison: every run of an experiment, and its viewer layout, to one ``.rrd``.

Layout of a recording written by :func:`write_recording`::

    /                         ViewCoordinates RIGHT_HAND_Z_UP (static, MuJoCo's world)
    /{run}/run_info           AnyValues run_name, index, dt (static): original name, order
    /{run}/{signal}           Scalars, one series per component (SeriesLines names static)
    /{run}/events             TextLog, one row per Trace event, at the event's time
                              (and a WARN row "diverged" at a diverged run's end)
    /{run}/arm                LineStrips3D of the arm's joint/tool points (when given)
    /{run}/overview/{plot}    Scalars: the run's line of an overview plot (‖e‖, λ_min, …)
    /{run}/overview/{plot}/diverged   SeriesPoints ✕ where a diverged run's line ends
    /marks/{plot}/{event}     Scalars: a vertical line at a shared event (e.g. payload)
    /{document}               TextDocument (markdown, static): metrics table, parameters

``{run}`` is :func:`~arm_clac.recorder.blueprint.entity_name` of the run name (``"B.I"`` →
``"B_I"``); ``run_info`` keeps the original name, which :func:`read_recording` returns.

Two timelines index every sample (:mod:`~arm_clac.recorder.timelines`): ``step``
(sequence, the integer control step, exact) and ``time`` (duration, exact nanoseconds).
All data are sent with ``send_columns``, one call per entity over the whole array:
logging costs ≈ 1.5 µs per sample instead of ≈ 40 µs per entity and step for ``rr.log``.
At a ``signal_rate`` below
the control rate, signals and overview lines keep the samples of
:func:`~arm_clac.recorder.decimation.kept_samples` (true samples at their exact times).

The default blueprint (:func:`~arm_clac.recorder.blueprint.build_blueprint`) is stored
in the file. Colours are fixed per variant (:mod:`arm_clac.colors`).
"""

from __future__ import annotations

import re
import shutil
import uuid
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import rerun as rr

from arm_clac.colors import RUN_COLORS, run_colors
from arm_clac.errors import ConfigError, OutputError
from arm_clac.recorder.arm import ArmGeometry, arm_layout, log_arm
from arm_clac.recorder.blueprint import Layout, build_blueprint, entity_name, entity_names
from arm_clac.recorder.decimation import kept_samples, mark_steps, stride
from arm_clac.recorder.marks import log_end, log_events, log_marks
from arm_clac.recorder.overview import (
    OverviewPlot,
    axis_range,
    reduce_signal,
    robust_range,
    shared_events,
)
from arm_clac.recorder.timelines import period_ns, time_indexes
from arm_clac.trace import SignalSpec, Trace

__all__ = ["RUN_COLORS", "ArmGeometry", "write_recording"]

RESERVED_ENTITIES: tuple[str, ...] = ("arm", "events", "overview", "run_info")
"""Entity names below a run that belong to the recorder, not to signals."""

_ENTITY_PART = re.compile(r"[A-Za-z0-9_\-]+")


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


def _log_series(
    rec: rr.RecordingStream,
    path: str,
    names: Sequence[str],
    color: tuple[int, int, int],
    step: np.ndarray,
    dt_ns: int,
    values: np.ndarray,
    width_px: float = 1.5,
) -> None:
    """Static series names/colours, then all (N, width) samples in one ``send_columns``."""
    width = len(names)
    rec.log(
        path,
        rr.SeriesLines(
            names=list(names),
            colors=[_shade(color, k, width) for k in range(width)],
            widths=[width_px] * width,
        ),
        static=True,
        strict=True,
    )
    rec.send_columns(
        path,
        indexes=time_indexes(step, dt_ns),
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
    signal_rate: float | None = None,
    arm_offset: Sequence[float] | None = None,
    overview: Sequence[OverviewPlot] = (),
    diverged: Mapping[str, float] | None = None,
    documents: Mapping[str, str] | None = None,
    labels: Mapping[str, Sequence[str]] | None = None,
    references: Sequence[str] = (),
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
        overlay: The views of each run's tab, as for :func:`build_blueprint`; None: one
            per signal.
        arm: Arm pose per run; runs missing from ``arm.points`` get no 3-D pose.
        static: Name → (width,) constant vector (e.g. the true θ) shown under every run as
            a flat line from its first to its last step; labels are ``name1…`` (or
            ``labels[name]``). A vector that differs between runs or over time belongs in
            the traces instead.
        pose_rate: Rate [Hz] of the logged arm pose: every ``round(1/(pose_rate·dt))``-th
            step, plus the last pose sample.
        signal_rate: Rate [Hz] of the recorded signals and overview lines: every
            ``round(1/(signal_rate·dt))``-th sample, plus the first, the last and those
            around each event and the divergence (:mod:`arm_clac.recorder.decimation`);
            None: every sample. Events, the ✕ and the shared-event lines keep their
            exact times.
        arm_offset: Translation [m] between consecutive runs' arms (run ``i`` is shifted
            by ``i · arm_offset``; (0, 0, 0) overlays them); None: side by side on a grid
            spaced by the arm's reach (:mod:`arm_clac.recorder.arm`), the camera framed on
            them.
        overview: The overview tab's plots (one line per run); empty: the overview
            overlays every run's signals of ``overlay``.
        diverged: Run name → divergence time [s] of the runs that diverged: their lines
            end there with a ✕ and a "diverged" event, and never set the overview's axes.
        documents: Entity name → markdown text, shown as text panels in the overview.
        labels: Signal (or static) name → component labels replacing its spec's (e.g.
            ``θ1…θp`` for long base-parameter expressions).
        references: Signals drawn as thin (0.6 px) lines: the references q_r, H, θ.

    Raises:
        ConfigError: Colliding run names, a signal name that is not an entity name, an
            ``overlay`` naming an unknown signal, an arm array of the wrong shape, or bad
            ``dt``/``pose_rate``/``arm_offset``/``labels``.
        OutputError: ``path``'s folder does not exist.
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise OutputError(f"{path}: folder {path.parent} does not exist")
    if path.is_dir():
        raise OutputError(f"{path}: is a directory, expected a .rrd file path")
    if not (np.isfinite(pose_rate) and pose_rate > 0):
        raise ConfigError(f"pose_rate must be a finite number > 0 [Hz], got {pose_rate!r}")
    stride(signal_rate, 1.0)  # refuses a bad rate before anything is written
    offset = None if arm_offset is None else np.asarray(arm_offset, dtype=float)
    if offset is not None and (offset.shape != (3,) or not np.all(np.isfinite(offset))):
        raise ConfigError(f"arm_offset must be 3 finite numbers [m], got {arm_offset!r}")
    ents = entity_names(list(runs))
    for run, trace in runs.items():
        _check_trace(run, trace)
    diverged = {r: float(t) for r, t in (diverged or {}).items() if r in runs}
    documents = dict(documents or {})
    statics = {k: np.asarray(v, dtype=np.float64).reshape(-1) for k, v in (static or {}).items()}
    specs: dict[str, SignalSpec] = {}
    for trace in runs.values():
        for name, spec in trace.specs.items():
            specs.setdefault(name, spec)
    for name, vec in statics.items():
        if name in specs:
            raise ConfigError(f"static {name!r} has the name of a signal; rename it")
        specs[name] = SignalSpec(name, tuple(f"{name}{i + 1}" for i in range(vec.size)))
    for name, labs in (labels or {}).items():
        if name in specs:
            if len(labs) != len(specs[name].labels):
                raise ConfigError(
                    f"labels of {name!r}: {len(labs)} given, it has {len(specs[name].labels)}"
                )
            old = specs[name]
            specs[name] = SignalSpec(name, tuple(labs), old.unit, old.description)
    for name in [*specs, *documents, *(p.name for p in overview)]:
        _check_signal_name(name)
    has_arm = arm is not None and any(r in arm.points for r in runs)
    arms = arm_layout(list(runs), arm.points, offset) if arm is not None and has_arm else None
    has_events = any(t.events for t in runs.values()) or bool(diverged)
    mark = None
    if any(t.events for t in runs.values()):
        first = min(v for t in runs.values() for v in t.events.values())
        mark = (first, max(float(t.time[-1]) for t in runs.values() if len(t)))
    lines = {p.name: _reduced(runs, p) for p in overview}
    ranges = {p.name: axis_range(lines[p.name], diverged, integer=p.integer) for p in overview}
    marks = shared_events(runs) if overview else {}
    groups = [(g,) if isinstance(g, str) else tuple(g) for g in (overlay or list(specs))]
    layout = Layout(
        overview=tuple(overview),
        ranges={k: v for k, v in ranges.items() if v is not None},
        run_ranges={r: _run_ranges(runs[r], groups) for r in diverged},
        marks=frozenset(p.name for p in overview if marks and ranges[p.name] is not None),
        documents=tuple(documents),
        camera=None if arms is None else (arms.eye, arms.target),
    )
    blueprint = build_blueprint(
        list(runs), specs, overlay, arm=has_arm, events=has_events, mark=mark, layout=layout
    )
    colors = run_colors(list(runs))

    # Rerun 0.41 renames (with a warning) application ids that are not entry names, e.g.
    # "arm_clac.case_b" -> "arm_clac-case_b<hash>"; sanitise them the way run names are.
    rec = rr.RecordingStream(entity_name(application_id), recording_id=uuid.uuid4())
    try:
        rec.save(path, default_blueprint=blueprint)
    except Exception as exc:  # rerun raises plain RuntimeError/OSError for I/O failures
        raise OutputError(f"{path}: cannot write: {exc}") from None
    try:
        rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True, strict=True)
        for doc, text in documents.items():
            rec.log(f"/{doc}", rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN),
                    static=True, strict=True)  # fmt: skip
        for plot in overview:
            if plot.name in layout.marks:
                log_marks(rec, plot.name, marks, layout.ranges[plot.name])
        for i, (run, trace) in enumerate(runs.items()):
            ent, color = ents[run], colors[run]
            dt_ns = period_ns(trace.dt, run)
            rec.log(
                f"/{ent}/run_info",
                rr.AnyValues(run_name=run, index=i, dt=trace.dt),
                static=True,
                strict=True,
            )
            instants = [*trace.events.values(), *([diverged[run]] if run in diverged else [])]
            kept = kept_samples(
                trace.step, stride(signal_rate, trace.dt), mark_steps(instants, trace.dt)
            )
            rows = slice(None) if len(kept) == len(trace) else kept
            step_kept = trace.step[rows]
            series = [(name, step_kept, trace.signals[name][rows]) for name in trace.specs]
            if len(trace):
                ends = np.asarray([trace.step[0], trace.step[-1]], dtype=np.int64)
                series += [(name, ends, np.vstack([v, v])) for name, v in statics.items()]
            for name, step, values in series:
                labs = [f"{run}: {lab}" for lab in specs[name].labels]
                px = 0.6 if name in references else 1.5
                _log_series(rec, f"/{ent}/{name}", labs, color, step, dt_ns, values, px)
            for plot in overview:
                y = lines[plot.name].get(run)
                if y is not None and len(trace):
                    path_ = f"/{ent}/overview/{plot.name}"
                    _log_series(rec, path_, [run], color, step_kept, dt_ns, y[rows, None])
                    if run in diverged:
                        log_end(rec, path_, run, color, trace, y, ranges[plot.name])
            events = dict(trace.events)
            if run in diverged:
                events["diverged"] = diverged[run]
            if events:
                log_events(rec, f"/{ent}/events", events, dt_ns, "diverged")
            if arm is not None and arms is not None and run in arm.points:
                log_arm(rec, f"/{ent}/arm", run, trace.step, trace.dt, arm, color, pose_rate,
                        arms.offsets[run])  # fmt: skip
        rec.flush()
    except (RuntimeError, OSError) as exc:  # Rerun's file writer failed (e.g. a full disk)
        free = shutil.disk_usage(path.parent).free
        raise OutputError(f"{path}: cannot write: {exc} ({free} bytes free there)") from None
    finally:
        rec.disconnect()


def _reduced(runs: Mapping[str, Trace], plot: OverviewPlot) -> dict[str, np.ndarray]:
    """Run → (N,) values of an overview plot (runs lacking its signal left out)."""
    out = {}
    for run, trace in runs.items():
        y = reduce_signal(trace, plot)
        if y is not None:
            out[run] = y
    return out


def _run_ranges(trace: Trace, groups: Sequence[tuple[str, ...]]) -> dict[int, tuple[float, float]]:
    """View index → robust y-range of a diverged run's own views."""
    out = {}
    for k, group in enumerate(groups):
        arrays = [np.asarray(trace.signals[s]) for s in group if s in trace.signals]
        y_range = robust_range(np.hstack(arrays)) if arrays else None
        if y_range is not None:
            out[k] = y_range
    return out
