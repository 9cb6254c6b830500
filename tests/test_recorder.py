"""The Rerun recorder: one .rrd per comparison, exact read-back, blueprint, arm pose."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rerun as rr

from arm_clac.errors import ConfigError, OutputError
from arm_clac.recorder import (
    ArmGeometry,
    build_blueprint,
    entity_name,
    entity_names,
    has_blueprint,
    read_recording,
    write_recording,
)
from arm_clac.recorder.layout import read_layout
from arm_clac.trace import SignalSpec, Trace, TraceBuffer

DT = 1e-3
N_FULL = 2001
N_SHORT = 737  # the diverged run
SPECS = (
    SignalSpec("q", ("q1", "q2"), "rad"),
    SignalSpec("q_ref", ("q1_ref", "q2_ref"), "rad"),
    SignalSpec("theta_hat", tuple(f"theta{i}" for i in range(7))),
    SignalSpec("eigenvalues", tuple(f"lambda{i}" for i in range(10))),
)
RUN_NAMES = ("B.I", "B.II", "spectral")
N_POINTS = 3  # base joint, elbow, tool


def _trace(seed: int, n: int, events: dict[str, float] | None = None) -> Trace:
    rng = np.random.default_rng(seed)
    buf = TraceBuffer(DT, N_FULL, SPECS)
    for spec in SPECS:
        # Values that a float32 or text path would not round-trip exactly.
        buf[spec.name][:] = rng.standard_normal(buf[spec.name].shape) * 10.0 ** rng.integers(
            -300, 300, size=buf[spec.name].shape
        )
    buf["q"][n - 1] = [np.inf, np.nan]  # the divergence leaves non-finite last samples
    return buf.finish(n, events=events)


@pytest.fixture(scope="module")
def runs() -> dict[str, Trace]:
    return {
        "B.I": _trace(1, N_FULL, events={"switch": 1.25}),
        "B.II": _trace(2, N_SHORT),
        "spectral": _trace(3, N_FULL, events={"switch": 1.25, "payload": 0.5}),
    }


@pytest.fixture(scope="module")
def arm(runs: dict[str, Trace]) -> ArmGeometry:
    rng = np.random.default_rng(7)
    return ArmGeometry(
        points={name: rng.standard_normal((len(t), N_POINTS, 3)) for name, t in runs.items()},
        radius=0.04,
    )


THETA = np.array([1.0, 2.0, -1.0, 0.1, 0.2, 0.3, 0.4])


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory, runs, arm) -> Path:
    path = tmp_path_factory.mktemp("rec") / "comparison.rrd"
    write_recording(
        path,
        "arm_clac.test",
        runs,
        overlay=[("q", "q_ref"), "theta_hat", "theta", "eigenvalues"],
        arm=arm,
        static={"theta": THETA},
        pose_rate=50.0,
    )
    return path


def test_entity_names_sanitise_and_refuse_collisions() -> None:
    assert entity_name("B.I") == "B_I"
    assert entity_name("spectral") == "spectral"
    assert entity_name("a b/c") == "a_b_c"
    assert entity_names(["B.I", "B.II"]) == {"B.I": "B_I", "B.II": "B_II"}
    with pytest.raises(ConfigError, match=r"'B\.I' and 'B_I' both become entity 'B_I'"):
        entity_names(["B.I", "B_I"])


def test_every_signal_round_trips_exactly(recording: Path, runs: dict[str, Trace]) -> None:
    back = read_recording(recording)
    assert list(back) == list(RUN_NAMES)
    for name, trace in runs.items():
        run = back[name]
        assert run.entity == entity_name(name)
        assert run.dt == DT
        assert set(run.signals) == {s.name for s in SPECS} | {"theta"}
        for spec in SPECS:
            sig = run[spec.name]
            assert len(sig) == len(trace)
            np.testing.assert_array_equal(sig.step, trace.step)
            np.testing.assert_array_equal(sig.time_ns, trace.step * 1_000_000)
            assert sig.values.dtype == np.float64
            assert sig.values.shape == (len(trace), spec.width)
            # Bitwise: NaN, inf and ±1e±300 survive unchanged.
            np.testing.assert_array_equal(
                sig.values.view(np.int64), np.ascontiguousarray(trace[spec.name]).view(np.int64)
            )
            assert run.labels[spec.name] == tuple(f"{name}: {lab}" for lab in spec.labels)
        theta = run["theta"]
        np.testing.assert_array_equal(theta.step, [0, len(trace) - 1])
        np.testing.assert_array_equal(theta.values, np.vstack([THETA, THETA]))
        assert run.events == pytest.approx(trace.events, abs=1e-9)


def test_arm_pose_is_downsampled_with_the_last_sample(
    recording: Path, runs: dict[str, Trace], arm: ArmGeometry
) -> None:
    back = read_recording(recording)
    stride = 20  # 50 Hz at dt = 1 ms
    for name, trace in runs.items():
        pose = back[name].arm
        assert pose is not None
        expected = sorted(set(range(0, len(trace), stride)) | {len(trace) - 1})
        np.testing.assert_array_equal(pose.step, expected)
        want = arm.points[name][expected].reshape(len(expected), N_POINTS * 3)
        np.testing.assert_array_equal(pose.values, want.astype(np.float32))


def test_application_id_is_an_entry_name(recording: Path) -> None:
    (store,) = rr.chunk.RrdReader(recording).recordings()
    assert store.application_id == "arm_clac_test"


def test_blueprint_is_stored_with_an_overview_and_a_tab_per_run(recording: Path) -> None:
    assert has_blueprint(recording)
    tabs = read_layout(recording)
    assert [t.name for t in tabs] == ["overview", *RUN_NAMES]
    kinds = sorted(v.kind for v in tabs[0].views)
    assert kinds == ["3D", "TextLog", "TimeSeries", "TimeSeries", "TimeSeries", "TimeSeries"]
    q_view = next(v for v in tabs[0].views if v.name.startswith("q vs q_ref"))
    for ent in ("B_I", "B_II", "spectral"):
        assert f"+ /{ent}/q" in q_view.contents and f"+ /{ent}/q_ref" in q_view.contents
    # The run's own tab shows that run only.
    assert tabs[1].view("q vs q_ref [rad]").contents == ["+ /B_I/q", "+ /B_I/q_ref"]


def test_rrd_verify_accepts_the_file(recording: Path, tmp_path: Path) -> None:
    exe = Path(sys.executable).parent / "rerun"
    if not exe.is_file():
        pytest.skip("no rerun CLI beside the interpreter")
    # A throw-away HOME: the CLI's first use writes an analytics notice and config.
    home = {"HOME": "", "XDG_CONFIG_HOME": "cfg", "XDG_DATA_HOME": "data"}
    env = {**os.environ, **{k: str(tmp_path / v) for k, v in home.items()}}
    proc = subprocess.run(
        [str(exe), "rrd", "verify", str(recording)],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    assert "without error" in proc.stdout + proc.stderr


def test_default_overlay_is_one_view_per_signal() -> None:
    specs = {s.name: s for s in SPECS}
    blueprint = build_blueprint(RUN_NAMES, specs)
    root = blueprint.root_container
    assert root is not None
    assert len(root.contents) == len(SPECS)


def test_bad_overlay_lists_the_signals(tmp_path: Path, runs: dict[str, Trace]) -> None:
    with pytest.raises(ConfigError, match="unknown signal 'tau'; choose from: q, q_ref"):
        write_recording(tmp_path / "x.rrd", "t", runs, overlay=["tau"])
    assert not (tmp_path / "x.rrd").exists()


def test_mismatched_signal_shape_is_refused(tmp_path: Path) -> None:
    trace = Trace(
        dt=DT,
        step=np.arange(5),
        signals={"q": np.zeros((4, 2))},
        specs={"q": SignalSpec("q", ("a", "b"))},
    )
    with pytest.raises(ConfigError, match=r"signal 'q' has shape \(4, 2\), expected \(5, 2\)"):
        write_recording(tmp_path / "x.rrd", "t", {"r": trace})


def test_signal_name_must_be_an_entity_name(tmp_path: Path) -> None:
    trace = Trace(
        dt=DT,
        step=np.arange(2),
        signals={"a/b": np.zeros((2, 1))},
        specs={"a/b": SignalSpec("a/b", ("x",))},
    )
    with pytest.raises(ConfigError, match="signal name 'a/b' cannot be an entity name"):
        write_recording(tmp_path / "x.rrd", "t", {"r": trace})


def test_arm_shape_is_checked(tmp_path: Path, runs: dict[str, Trace]) -> None:
    bad = ArmGeometry(points={"B.I": np.zeros((len(runs["B.I"]), 3, 2))})
    with pytest.raises(ConfigError, match=r"arm points of run 'B\.I' must be"):
        write_recording(tmp_path / "x.rrd", "t", runs, arm=bad)


def test_missing_folder_is_an_output_error(tmp_path: Path, runs: dict[str, Trace]) -> None:
    with pytest.raises(OutputError, match="does not exist"):
        write_recording(tmp_path / "no" / "x.rrd", "t", runs)


def test_empty_run_reads_back_empty(tmp_path: Path) -> None:
    buf = TraceBuffer(DT, 4, SPECS[:1])
    write_recording(tmp_path / "e.rrd", "t", {"dead": buf.finish(0), "ok": buf.finish(4)})
    back = read_recording(tmp_path / "e.rrd")
    assert back["dead"]["q"].values.shape == (0, 2)
    assert back["ok"]["q"].values.shape == (4, 2)


def test_read_refuses_a_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no such recording"):
        read_recording(tmp_path / "none.rrd")


def test_time_selection_marks_the_first_event(recording: Path, runs: dict[str, Trace]) -> None:
    reader = rr.chunk.RrdReader(recording)
    (store,) = reader.blueprints()
    selections = []
    for chunk in reader.stream(store=store):
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            if name.endswith("time_selection"):
                selections += [v for v in batch.column(name).to_pylist() if v]
    first = min(v for t in runs.values() for v in t.events.values())
    end = max(float(t.time[-1]) for t in runs.values())
    assert selections == [[{"min": round(first * 1e9), "max": round(end * 1e9)}]]


def test_overview_marks_plant_events_but_not_phase_changes() -> None:
    # A task's phase changes ("dwell 1", "move 2", …) would be a line per dwell in every
    # overview plot, each named in its legend; they stay in the event log and phase lane.
    from arm_clac.recorder.overview import shared_events

    events = {"move 2": 0.3, "dwell 1": 0.2, "attach 1": 0.25, "release 1": 0.6, "switch": 1.0}
    traces = {name: _trace(seed, N_FULL, events=events) for seed, name in enumerate("ab")}
    assert shared_events(traces) == {"attach 1": 0.25, "release 1": 0.6, "switch": 1.0}
