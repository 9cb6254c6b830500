"""``[output] signal_rate``: decimated recordings keep true samples, marks and exact times."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
import rerun as rr

from arm_clac.comparison import run_comparison
from arm_clac.comparison.config import ArmExperimentConfig, load_config, with_overrides
from arm_clac.comparison.recording import setup_rate
from arm_clac.comparison.setup import prepare
from arm_clac.errors import ConfigError
from arm_clac.paths import experiment, resolve_model_path
from arm_clac.recorder import entity_name, read_recording, write_recording
from arm_clac.recorder.budget import RunShape, auto_stride, estimate_bytes
from arm_clac.recorder.decimation import kept_samples
from arm_clac.recorder.live import LiveStream, LiveTarget
from arm_clac.scenarios.plan import PAYLOAD_SWITCH
from arm_clac.trace import SignalSpec, TraceBuffer

DT = 1e-3
STRIDE = 100  # 10 Hz at dt = 1 ms
PAYLOAD_TIME = 1.234  # [s] a control step (the plant switches at one) between two kept ones
NS = 1_000_000  # ns per control step at dt = 1 ms


def _expected_steps(steps: np.ndarray, k: int, instants: list[float]) -> list[int]:
    """The oracle: multiples of k, the ends, and the steps next to round(t/dt) of a mark."""
    marks = [round(t / DT) for t in instants]
    return [
        int(s)
        for i, s in enumerate(steps)
        if s % k == 0 or i in (0, len(steps) - 1) or any(abs(s - m) <= 1 for m in marks)
    ]


def test_kept_samples_are_multiples_ends_and_neighbours_of_marks() -> None:
    step = np.arange(3, 1004)  # a trace need not start at step 0
    kept = kept_samples(step, 100, np.array([450, 1003]))
    assert step[kept].tolist() == [3, 100, 200, 300, 400, 449, 450, 451, 500, 600, 700, 800,
                                   900, 1000, 1002, 1003]  # fmt: skip
    assert kept_samples(step, 1).tolist() == list(range(step.size))  # full rate: all


def _trace(n: int, widths: tuple[int, ...], seed: int) -> TraceBuffer:
    specs = [SignalSpec(f"s{i}", tuple(f"c{j}" for j in range(w))) for i, w in enumerate(widths)]
    buf = TraceBuffer(DT, n, specs)
    buf.block[:] = np.random.default_rng(seed).standard_normal(buf.block.shape)
    return buf


# The model is fitted on varying data; the written file also holds the blueprint and the
# stream's headers (tens of kB), so a 1 MB recording may differ from it by a few %.
ESTIMATE_RTOL = 0.1


@pytest.mark.parametrize("k", [1, 7])
def test_size_estimate_matches_a_written_recording(tmp_path: Path, k: int) -> None:
    widths, n = (2, 7, 1, 3), 10_001
    path = tmp_path / "r.rrd"
    write_recording(path, "t", {"a": _trace(n, widths, 0).finish(n)}, signal_rate=1 / (k * DT))
    shape = RunShape(samples=n, scalars=sum(widths), entities=len(widths))
    assert estimate_bytes([shape], k) == pytest.approx(os.path.getsize(path), rel=ESTIMATE_RTOL)


def test_auto_stride_is_the_smallest_that_fits() -> None:
    shapes = [RunShape(samples=600_001, scalars=80, entities=17, pose_points=8, pose_stride=20)]
    budget = estimate_bytes(shapes, 1) / 5.5
    k = auto_stride(shapes, budget)
    assert estimate_bytes(shapes, k) <= budget < estimate_bytes(shapes, k - 1)
    assert auto_stride(shapes, 2 * estimate_bytes(shapes, 1)) == 1


@pytest.mark.parametrize("name", ["case_a", "case_a_payload", "case_a_disturbance", "case_a_noise"])
def test_shipped_experiments_record_at_the_control_rate(name: str) -> None:
    rate = setup_rate(prepare(load_config(experiment(f"{name}.toml"))))
    assert rate.stride == 1 and rate.note() is None


def test_a_long_run_is_decimated_under_the_budget_with_one_line() -> None:
    config = with_overrides(load_config(experiment("case_a.toml")), **{"simulation.duration": 600})
    rate = setup_rate(prepare(config))
    assert rate.stride > 1 and rate.estimate <= 200e6 < rate.full
    assert rate.rate == pytest.approx(1 / (rate.stride * DT), rel=1e-12)
    note = rate.note()
    assert note is not None and "\n" not in note and f"{rate.rate:.4g} Hz" in note


@pytest.mark.parametrize(
    ("rate", "fragment"),
    [
        (0.0, "output.signal_rate must be a finite number > 0"),
        (-5.0, "output.signal_rate must be a finite number > 0"),
        (1000.5, "output.signal_rate must be at most 1/simulation.dt = 1000 Hz"),
        ("fast", "output.signal_rate must be a number"),
    ],
)
def test_bad_signal_rate_is_refused(rate: float | str, fragment: str) -> None:
    with pytest.raises(ConfigError, match=fragment):
        with_overrides(ArmExperimentConfig(), **{"output.signal_rate": rate})


@pytest.fixture(scope="module")
def pair(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, dict]:
    """The payload scenario at full rate and at 10 Hz; ``none`` diverges at ≈ 0.9 s."""
    base = with_overrides(
        load_config(experiment("case_a_payload.toml")),
        **{
            "simulation.duration": 2.0,
            "variants": ["none", "spectral"],
            "scenario.payload.time": PAYLOAD_TIME,
            "output.figures": False,
        },
    )
    folders = []
    for rate in (1000.0, 10.0):
        out = tmp_path_factory.mktemp(f"r{rate:g}") / "run"
        data, _ = run_comparison(with_overrides(base, **{"output.signal_rate": rate}), out)
        folders.append(out / "case_a_payload.rrd")
    return folders[0], folders[1], data


def _chunk_times(path: Path, entity: str) -> tuple[np.ndarray, np.ndarray]:
    """(time [ns], values) of every temporal chunk of ``entity``."""
    times, values = [], []
    for chunk in rr.chunk.RrdReader(path).stream():
        if chunk.entity_path == entity and not chunk.is_static:
            batch = chunk.to_record_batch()
            times.append(batch.column("time").cast(pa.int64()).to_numpy())
            values.append(np.concatenate(batch.column("Scalars:scalars").to_pylist()))
    return np.concatenate(times), np.concatenate(values)


def test_low_rate_keeps_true_samples_at_exact_times(pair: tuple[Path, Path, dict]) -> None:
    full_path, low_path, data = pair
    assert data["signal_rate"] == 10.0 and data["signal_stride"] == STRIDE
    assert data["runs"]["none"]["status"] == "diverged"  # the ✕ case is exercised
    full, low = read_recording(full_path), read_recording(low_path)
    for run in ("none", "spectral"):
        instants = list(full[run].events.values())
        steps = full[run]["q"].step
        expected = _expected_steps(steps, STRIDE, instants)
        for name, sig in low[run].signals.items():
            if name == "theta_true" and len(sig) == 2:
                continue  # a static vector's two ends
            assert sig.step.tolist() == expected, (run, name)
            assert np.array_equal(sig.time_ns, sig.step * NS)  # exact integer stamps
            ref = full[run][name]
            rows = np.searchsorted(ref.step, sig.step)
            # Picked, never averaged: the same float64 values (NaN where the run blew up).
            assert np.array_equal(sig.values, ref.values[rows], equal_nan=True), (run, name)
        assert low[run].events == full[run].events  # event rows at their exact times
    assert low["spectral"].events[PAYLOAD_SWITCH] == pytest.approx(PAYLOAD_TIME, abs=1e-9)
    # 100x fewer rows; a 2 s run's file is mostly per-entity headers (~20 kB each), hence 3.
    assert full_path.stat().st_size > 3 * low_path.stat().st_size


def test_overview_keeps_the_cross_and_the_event_line(pair: tuple[Path, Path, dict]) -> None:
    full_path, low_path, data = pair
    for plot in ("e_norm", "theta_e"):
        cross_full = _chunk_times(full_path, f"/none/overview/{plot}/diverged")
        cross_low = _chunk_times(low_path, f"/none/overview/{plot}/diverged")
        assert np.array_equal(cross_full[0], cross_low[0]) and cross_low[0].size == 1
        assert np.array_equal(cross_full[1], cross_low[1])
        line_t, _ = _chunk_times(low_path, f"/none/overview/{plot}")
        full_t, _ = _chunk_times(full_path, f"/none/overview/{plot}")
        assert line_t[-1] == full_t[-1] >= cross_low[0][0]  # it ends where it did, at the ✕
        # The run's last sample is the step before the divergence, no multiple of the stride.
        divergence_step = round(data["runs"]["none"]["divergence_time"] / DT)
        assert divergence_step % STRIDE and (divergence_step - 1) * NS in line_t.tolist()
        mark_t, _ = _chunk_times(low_path, f"/marks/{plot}/{entity_name(PAYLOAD_SWITCH)}")
        assert mark_t.tolist() == [round(PAYLOAD_TIME * 1e9), round(PAYLOAD_TIME * 1e9) + 1]


def test_live_stream_sends_the_kept_rows(tmp_path: Path) -> None:
    n, k = 1001, 50
    buf = _trace(n, (2, 1), 1)
    target = LiveTarget("rerun+http://127.0.0.1:1/proxy", "t", "rid", ("a",), 1 / (k * DT))
    stream = LiveStream(target, "a", {"switch": 0.4321})
    path = tmp_path / "live.rrd"
    stream.rec = rr.RecordingStream("t", recording_id="rid")
    stream.rec.save(path)
    stop = 777  # the run stopped early: its last row is sent at close
    for batch_end in (10, 300, 433, 600, stop):
        stream(buf, batch_end)
    stream.close()
    steps: list[int] = []
    for chunk in rr.chunk.RrdReader(path).stream():
        if chunk.entity_path == "/a/s0" and not chunk.is_static:
            steps += chunk.to_record_batch().column("step").to_numpy().tolist()
    expected = [s for s in range(stop) if s % k == 0 or abs(s - 432) <= 1] + [stop - 1]
    assert sorted(steps) == expected


@pytest.mark.parametrize(("model", "duration", "decimated"), [
    ("two_link_arm.xml", 20.0, False),
    ("panda_arm.xml", 600.0, True),
])  # fmt: skip
def test_inspect_estimates_the_compare_recording(
    model: str, duration: float, decimated: bool
) -> None:
    from arm_clac.commands.inspect import recording_estimate
    from arm_clac.regressor import make_regressor
    from arm_clac.robot import load_robot

    robot = load_robot(resolve_model_path(model))
    names = tuple(make_regressor(robot, "base").param_names)
    est = recording_estimate(model, robot.joint_names, names, duration)
    assert (est["signal_stride"] > 1) == decimated
    assert est["estimated_bytes"] <= 200e6 and est["variants"] == ["none", "uniform", "spectral"]
    assert est["summary"].startswith("recording: signals at ") and "\n" not in est["summary"]
