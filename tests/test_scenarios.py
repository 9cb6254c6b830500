"""Scenarios: sensor noise and torque disturbance, the scenario flags and bad settings.

The payload scenario is tested in ``test_scenario_payload.py``, Remark 7's noise floor in
``test_noise_floor.py``.

The acceptance runs of issue 8 use the shipped configs with recording and figures off; each
check reads the comparison's ``metrics.json`` or the traces, as a user would. The 600 s run
takes about a minute and runs in CI too.
"""

from __future__ import annotations

import json
import math
import resource
import time
from pathlib import Path

import numpy as np
import pytest
from scenario_configs import SIGMA_MAX, below_sigma_max, run_metrics, scenario_config

from arm_clac.cli import main
from arm_clac.comparison import (
    prepare,
    run_variant,
    with_overrides,
)
from arm_clac.paths import experiment
from arm_clac.scenarios import (
    BLOCK_STEPS,
    DisturbanceConfig,
    NoiseConfig,
    SensorNoise,
    SinusoidConfig,
    TorqueDisturbance,
)

NOISE_TRACKING_FACTOR = 1.1
"""Spectral's RMS tracking error with the shipped noise is within this multiple of its
noise-free value (measured: see docs/results/scenarios.md)."""
DISTURBANCE_TRACKING_FACTOR = 2.5
"""Each non-diverged variant's RMS tracking error with the shipped disturbance is within
this multiple of its disturbance-free value (measured: see docs/results/scenarios.md)."""


# -- noise ----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def noise_runs(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, dict]:
    noisy = run_metrics(tmp_path_factory, scenario_config("case_a_noise.toml"))
    clean = run_metrics(
        tmp_path_factory,
        scenario_config("case_a.toml", **{"simulation.duration": 100.0, "variants": ["spectral"]}),
    )
    return noisy, clean


def test_noise_keeps_every_variant_sane(noise_runs: tuple[dict, dict]) -> None:
    noisy, clean = noise_runs
    assert noisy["duration"] == 100.0
    for variant, run in noisy["runs"].items():
        if run["status"] == "ok":
            values = [run["rms_tracking_error"], run["eigenvalue_max"], *run["theta_hat_final"]]
            assert all(math.isfinite(x) for x in values), variant
            measured = run["scenario"]["noise"]["rms_measurement_error_q"]
            np.testing.assert_allclose(measured, 1e-3, rtol=0.01)
    spectral = noisy["runs"]["spectral"]
    assert spectral["status"] == "ok"
    assert below_sigma_max(spectral)
    ratio = spectral["rms_tracking_error"] / clean["runs"]["spectral"]["rms_tracking_error"]
    assert ratio < NOISE_TRACKING_FACTOR


def test_noise_same_seed_same_result_other_seed_other_result() -> None:
    short = {"simulation.duration": 2.0, "variants": ["spectral"]}
    runs = [
        run_variant(prepare(scenario_config("case_a_noise.toml", **short, **extra)), "spectral")
        for extra in ({}, {}, {"scenario.noise.seed": 1})
    ]
    a, b, c = (r.result.trace for r in runs)
    for signal in a.signals:
        np.testing.assert_array_equal(a[signal], b[signal])
    assert not np.array_equal(a["q_measured"], c["q_measured"])


def test_noise_is_at_the_sensor_only() -> None:
    """Zero σ: bit-identical to no noise; the recorded q is the plant's, never the measured."""
    short = {"simulation.duration": 1.0, "variants": ["spectral"]}
    plain = run_variant(prepare(scenario_config("case_a.toml", **short)), "spectral").result.trace
    zeros = {"scenario.noise.sigma_q": 0.0, "scenario.noise.sigma_qd": 0.0}
    zero = run_variant(prepare(scenario_config("case_a_noise.toml", **short, **zeros)), "spectral")
    for signal in plain.signals:
        np.testing.assert_array_equal(zero.result.trace[signal], plain[signal])
    setup = prepare(scenario_config("case_a_noise.toml", **short))
    noisy = run_variant(setup, "spectral").result.trace
    assert 0.5e-3 < np.std(noisy["q_measured"] - noisy["q"]) < 2e-3
    # Replay the recorded torques open loop on a fresh plant: if noise had touched the
    # plant's state, the recorded q would not be reproduced bit for bit.
    import copy

    import mujoco

    from arm_clac.plant import INTEGRATORS

    sim, robot = setup.config.simulation, setup.robot
    m = copy.copy(robot.mj_model)
    m.opt.timestep = sim.dt / sim.substeps
    m.opt.integrator = INTEGRATORS[sim.integrator]
    d = mujoco.MjData(m)
    d.qpos[robot.mj_qpos_index] = setup.q0
    d.qvel[robot.mj_dof_index] = setup.qd0
    mujoco.mj_forward(m, d)
    for k in range(len(noisy)):
        np.testing.assert_array_equal(d.qpos[robot.mj_qpos_index], noisy["q"][k])
        d.ctrl[:] = noisy["tau"][k]
        mujoco.mj_step(m, d)


def test_sensor_noise_does_not_depend_on_the_block_size() -> None:
    cfg = NoiseConfig(sigma_q=1.0, sigma_qd=2.0, sigma_qdd=3.0, seed=7)
    rows = []
    for block in (7, BLOCK_STEPS):
        noise = SensorNoise(cfg, 2, 0.001, block=block)
        out = np.zeros((50, 6))
        for k in range(50):
            q, qd, qdd = np.zeros(2), np.zeros(2), np.zeros(2)
            noise.measure(k, q, qd)
            noise.measure_acceleration(k, qdd)
            out[k] = np.concatenate([q, qd, qdd])
        rows.append(out)
    np.testing.assert_array_equal(rows[0], rows[1])
    assert rows[0][:, 2:4].std() > 1.5 * rows[0][:, :2].std()


@pytest.mark.parametrize("block", [1, 7, BLOCK_STEPS])
def test_differenced_acceleration_noise_is_the_difference_of_the_velocity_noise(
    block: int,
) -> None:
    """q̈ noise = (n_{k+1} − n_k)/dt of the q̇ noise n, across block boundaries too."""
    dt = 0.001
    cfg = NoiseConfig(sigma_q=1.0, sigma_qd=2.0, acceleration="differenced", seed=7)
    noise = SensorNoise(cfg, 2, dt, block=block)
    qd_noise, qdd_noise = np.zeros((51, 2)), np.zeros((50, 2))
    for k in range(51):
        q, qd, qdd = np.zeros(2), np.zeros(2), np.zeros(2)
        noise.measure(k, q, qd)
        qd_noise[k] = qd
        if k < 50:
            noise.measure_acceleration(k, qdd)
            qdd_noise[k] = qdd
    np.testing.assert_allclose(qdd_noise, np.diff(qd_noise, axis=0) / dt, rtol=1e-12)
    assert qdd_noise.std() > 1000.0  # ≈ √2·σ_q̇/dt = 2828 rad/s²


# -- disturbance ----------------------------------------------------------------------------


def test_disturbance_source_is_the_stated_signal() -> None:
    sine = SinusoidConfig(amplitude=(2.0, 1.0), frequency=0.5, phase=(0.0, 0.3))
    only_sine = TorqueDisturbance(DisturbanceConfig(sinusoids=(sine,)), 2, 0.001)
    k = np.arange(3000)
    d = np.array([only_sine.at(i).copy() for i in k])
    t = k * 0.001
    expected = np.stack([2.0 * np.sin(np.pi * t), 1.0 * np.sin(np.pi * t + 0.3)], axis=1)
    np.testing.assert_allclose(d, expected, rtol=0, atol=1e-12)
    cfg = DisturbanceConfig(noise_sigma=0.5, noise_bandwidth=2.0, seed=3)
    seqs = []
    for block in (13, BLOCK_STEPS):
        src = TorqueDisturbance(cfg, 2, 0.001, block=block)
        seqs.append(np.array([src.at(i).copy() for i in range(200_000)]))
    np.testing.assert_array_equal(seqs[0], seqs[1])
    x = seqs[0]
    a = math.exp(-2 * math.pi * 2.0 * 0.001)
    innovation = (x[1:] - a * x[:-1]) / (0.5 * math.sqrt(1 - a * a))
    assert abs(innovation.std() - 1.0) < 0.01  # the stated recursion, unit innovations
    assert abs(x.std() - 0.5) < 0.1  # stationary σ (0.5 N·m, a correlated sample)


def test_disturbance_bounded_and_tracking_growth_bounded(
    tmp_path_factory: pytest.TempPathFactory,
) -> None:
    variants = {"variants": ["uniform", "spectral"]}
    disturbed = run_metrics(
        tmp_path_factory, scenario_config("case_a_disturbance.toml", **variants)
    )
    clean = run_metrics(
        tmp_path_factory,
        scenario_config("case_a.toml", **variants, **{"simulation.duration": 30.0}),
    )
    for variant, run in disturbed["runs"].items():
        assert run["status"] == "ok", variant
        values = [run["rms_tracking_error"], run["eigenvalue_max"], *run["theta_hat_final"]]
        assert all(math.isfinite(x) for x in values)
        base = clean["runs"][variant]["rms_tracking_error"]
        assert run["rms_tracking_error"] < DISTURBANCE_TRACKING_FACTOR * base, variant
        peak = run["scenario"]["disturbance"]["max_abs_disturbance"]
        assert 2.0 < peak[0] < 5.0 and 1.0 < peak[1] < 4.0
    assert below_sigma_max(disturbed["runs"]["spectral"])


# -- bad settings ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("table", "fragment"),
    [
        ("[scenario.payload]\ntime = 5.0\nmass = -0.5\n", "scenario.payload.mass must be"),
        ("[scenario.payload]\ntime = 25.0\nmass = 0.5\n", "scenario.payload.time must be <"),
        ("[scenario.payload]\nmass = 0.5\n", "missing 1 required"),
        ("[scenario.payload]\ntime = 5.0\nmass = 0.5\nbody = 'hand'\n", "is not a body"),
        (
            "[scenario.payload]\ntime = 5.0\nmass = 0.5\ninertia = [1.0, 0.1, 0.1]\n",
            "triangle inequality",
        ),
        ("[scenario.payload]\ntime = 5.0004\nmass = 0.5\n", "whole number of periods"),
        ("[scenario.noise]\nsigma_q = -1e-3\n", "scenario.noise.sigma_q must be"),
        ("[scenario.noise]\nsigma_qdd = 'big'\n", "scenario.noise.sigma_qdd must be a number"),
        ("[scenario.noise]\nsigmaq = 1e-3\n", "unknown key 'scenario.noise.sigmaq'"),
        ("[scenario.disturbance]\nnoise_sigma = -1.0\n", "noise_sigma must be"),
        (
            "[[scenario.disturbance.sinusoids]]\namplitude = [1.0]\nfrequency = 1.0\n",
            "amplitude must have 2 entries",
        ),
        ("[adaptive_law]\nnoise_floor = -1.0\n", "adaptive_law.noise_floor must be"),
        ("[adaptive_law]\nnoise_floor = 'high'\n", "adaptive_law.noise_floor must be a number"),
        # Its old place, spectral-only before the restructuring, is refused by name.
        ("[estimator]\nnoise_floor = 1.0\n", "unknown key 'estimator.noise_floor'"),
    ],
)
def test_bad_scenario_settings_are_one_line_and_write_nothing(
    table: str, fragment: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text(table)
    out = tmp_path / "out"
    assert main(["case-a", "--config", str(cfg), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0], err
    assert not out.exists()


def test_scenario_flag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    flags = ["--scenario", "noise,disturbance", "--duration", "0.3", "--variants", "spectral"]
    assert main(["case-a", "--out", str(out), "--quiet", *flags]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["experiment"] == "case_a"
    assert set(metrics["scenario"]) == {"noise", "disturbance"}
    assert set(metrics["runs"]["spectral"]["scenario"]) == {"noise", "disturbance"}
    assert (out / "case_a.rrd").is_file()
    bad = tmp_path / "bad"
    assert main(["case-a", "--out", str(bad), "--quiet", "--scenario", "payload,wind"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown --scenario 'wind'" in err[0]
    assert not bad.exists()


def test_shipped_scenario_configs_run(tmp_path: Path) -> None:
    for name in ("payload", "noise", "disturbance"):
        text = experiment(f"case_a_{name}.toml").read_text()
        cfg = tmp_path / f"{name}.toml"
        short = text.replace("duration = 30.0", "duration = 0.2").replace(
            "duration = 100.0", "duration = 0.2"
        )
        cfg.write_text(short.replace("time = 10.0 ", "time = 0.1  "))
        out = tmp_path / name
        assert main(["run", str(cfg), "--out", str(out), "--quiet"]) == 0
        metrics = json.loads((out / "metrics.json").read_text())
        assert metrics["experiment"] == f"case_a_{name}"
        assert name in metrics["scenario"]


# -- long run -------------------------------------------------------------------------------


def test_600_s_spectral_run_with_noise_is_bounded(tmp_path: Path) -> None:
    cfg = scenario_config(
        "case_a_noise.toml",
        **{"simulation.duration": 600.0, "variants": ["spectral"]},
    )
    start = time.perf_counter()
    result = run_variant(prepare(cfg), "spectral")
    wall = time.perf_counter() - start
    trace = result.result.trace
    assert result.metrics.status == "ok"
    assert len(trace) == 600_001
    for signal in trace.signals.values():
        assert np.all(np.isfinite(signal))
    growth = result.metrics.extra["max_step_growth"]
    assert trace["eigenvalues"].max() <= SIGMA_MAX + growth
    assert np.abs(trace["theta_hat"]).max() < 10.0
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    recorded_mb = sum(v.nbytes for v in trace.signals.values()) / 2**20
    print(
        f"600 s spectral with noise: wall {wall:.1f} s, peak RSS {peak_mb:.0f} MB, "
        f"recorded arrays {recorded_mb:.0f} MB"
    )


def test_memory_beyond_the_recorded_arrays_does_not_grow_with_run_length() -> None:
    """Traced peak memory minus the recorded arrays is the same for a 5 s and a 25 s run.

    20 000 more steps may add at most 512 KiB (a leak of ≥ 27 bytes per step fails); the
    600 s run above is the long version of this check.
    """
    import tracemalloc

    setup = prepare(scenario_config("case_a_noise.toml", **{"variants": ["spectral"]}))
    extra = []
    for duration in (5.0, 25.0):
        setup.config = with_overrides(setup.config, **{"simulation.duration": duration})
        tracemalloc.start()
        result = run_variant(setup, "spectral")
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        trace = result.result.trace
        recorded = sum(v.nbytes for v in trace.signals.values()) + result.result.arm_points.nbytes
        # The loop holds the preallocated buffer and the finished copy: twice the arrays.
        extra.append(peak - 2 * recorded)
        assert result.metrics.status == "ok"
    assert abs(extra[1] - extra[0]) < 512 * 2**10, extra
