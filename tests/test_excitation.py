"""``reference.kind = "excitation"`` and ``arm-clac excite``: bounds, determinism, cache, CLI.

Short designs (period 1–2 s, 2 harmonics, ≤ 150 criterion evaluations) on the shipped
two-link URDF, so each test takes seconds. The cache folder of the designs is a fresh
temporary folder per test (the compiled kernels keep the user's cache).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from arm_clac.cli import main
from arm_clac.paths import asset
from arm_clac.reference import ReferenceConfig, SinusoidsConfig
from arm_clac.reference import excitation as excitation_module
from arm_clac.reference.excitation import ExcitationConfig, designed
from arm_clac.reference.excitation_design import stacked, summary
from arm_clac.reference.file import FileConfig
from arm_clac.regressor import make_regressor
from arm_clac.robot import RobotModel, load_robot
from arm_clac.tuning import arm_info

DT = 0.001
QUICK = ExcitationConfig(period=1.0, harmonics=2, evaluations=150)
"""A design of seconds: 2 harmonics of 1 Hz, 150 criterion evaluations."""


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return load_robot(asset("two_link_arm.urdf"))


@pytest.fixture(autouse=True)
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    folder = tmp_path / "designs"
    monkeypatch.setattr(excitation_module, "cache_folder", lambda: folder)
    return folder


def _config(settings: ExcitationConfig = QUICK, seed: int = 0) -> ReferenceConfig:
    return ReferenceConfig(kind="excitation", seed=seed, kinds={"excitation": settings})


def test_limits_hold_at_every_sample_of_the_run(robot: RobotModel) -> None:
    # A period that is no multiple of dt: later periods are sampled at other phases than
    # the first, which the design's dt/4 grid covers.
    settings = ExcitationConfig(period=0.9995, harmonics=2, evaluations=60)
    cfg = _config(settings)
    duration = 3.5
    arm = arm_info(robot, DT, duration)
    result = designed(settings, cfg, arm)
    q, qd, qdd = cfg.build(arm).evaluate_many(np.arange(round(duration / DT) + 1) * DT)
    room = result.room
    # Between the grid points (dt/4 apart) a series of highest angular frequency ω_H peaks
    # above the largest sample by at most ≈ (ω_H h)²/8 of its amplitude: 4e-7 here; 1e-6
    # relative covers it and fails on any scaling error of the bounds.
    tol = 1 + 1e-6
    assert np.all(np.abs(q - result.series.centre) <= tol * room.position)
    assert np.all(np.abs(qd) <= tol * room.velocity)
    assert np.all(np.abs(qdd) <= tol * room.acceleration)
    # The file's bounds themselves hold with the margins (2 %) to spare.
    limits = arm.limits
    assert np.all((q > limits.low) & (q < limits.high))
    assert np.all(np.abs(qdd) < cfg.max_acceleration)
    # Each joint uses its room: one of its three bounds is reached (to 1e-4 relative: the
    # run's samples miss the peak by at most (ω_H dt)²/8).
    used = np.maximum.reduce(
        [
            np.max(np.abs(q - result.series.centre), axis=0) / room.position,
            np.max(np.abs(qd), axis=0) / room.velocity,
            np.max(np.abs(qdd), axis=0) / room.acceleration,
        ]
    )
    assert np.all(used > 1 - 1e-4)


def test_same_inputs_same_coefficients_and_the_seed_matters(
    robot: RobotModel, cache: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    arm = arm_info(robot, DT, 2.0)
    first = designed(QUICK, _config(), arm).series
    monkeypatch.setattr(excitation_module, "cache_folder", lambda: cache.parent / "other")
    again = designed(QUICK, _config(), arm)
    assert not again.cached  # designed anew, not read back
    # The same arithmetic in the same order: equal to round-off (1e-12 relative allows a
    # BLAS that sums in another order; a different search would differ at 1e-2).
    scale = np.max(np.abs(first.sine))
    for name in ("sine", "cosine", "offset"):
        np.testing.assert_allclose(getattr(again.series, name), getattr(first, name),
                                   rtol=0, atol=1e-12 * scale)  # fmt: skip
    other = designed(QUICK, _config(seed=1), arm).series
    assert np.max(np.abs(other.sine - first.sine)) > 1e-3 * scale


def test_second_design_is_a_cache_hit_and_settings_change_the_key(
    robot: RobotModel, cache: Path
) -> None:
    arm = arm_info(robot, DT, 2.0)
    first = designed(QUICK, _config(), arm)
    assert not first.cached and first.evaluations > 0
    assert first.file is not None and first.file.parent == cache and first.file.is_file()
    hit = designed(QUICK, _config(), arm)
    assert hit.cached and hit.evaluations == 0 and hit.file == first.file
    np.testing.assert_array_equal(hit.series.sine, first.series.sine)  # JSON keeps every bit
    longer = ExcitationConfig(period=1.5, harmonics=2, evaluations=150)
    assert not designed(longer, _config(longer), arm).cached
    assert len(list(cache.glob("*.json"))) == 2


@pytest.mark.parametrize("criterion", ["cond", "logdet"])
def test_design_beats_the_sinusoids_under_the_same_bounds(
    robot: RobotModel, criterion: str
) -> None:
    settings = ExcitationConfig(period=2.0, harmonics=3, evaluations=150, criterion=criterion)
    arm = arm_info(robot, DT, 2.0)
    result = designed(settings, _config(settings), arm)
    centre = tuple(float(x) for x in result.series.centre)
    sinusoids = ReferenceConfig(
        kind="sinusoids", kinds={"sinusoids": SinusoidsConfig(centre=centre)}
    ).build(arm)
    regressor = make_regressor(robot, "base")
    times = np.arange(20000) * DT  # 20 s: the sinusoids' slowest harmonic is 0.6 rad/s
    ours = summary(stacked(regressor.full, result.series, times), len(times))
    theirs = summary(stacked(regressor.full, sinusoids, times), len(times))
    assert ours.rank == theirs.rank == regressor.n_params
    # Each criterion improves on the sinusoids' in both measures. Measured on this short
    # design: cond W 35.2 (cond) and 30.5 (logdet) against 147.6; log det 9.1 and 13.0
    # against 3.5. Half the sinusoids' cond leaves room for a search that ends elsewhere.
    assert ours.condition < theirs.condition / 2
    assert ours.logdet > theirs.logdet + 3
    assert np.all((ours.independence > 0) & (ours.independence <= 1 + 1e-12))


def test_excite_writes_a_csv_the_file_kind_follows(
    robot: RobotModel, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "traj.csv"
    argv = ["excite", "two_link_arm.urdf", "--period", "2", "--harmonics", "2",
            "--evaluations", "100", "--duration", "3", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "sinusoids" in text and "cond W" in text and "base parameters" in text
    assert out.is_file()
    assert main([*argv, "--overwrite"]) == 0
    assert "read from the cache" in capsys.readouterr().out
    arm = arm_info(robot, DT, 3.0)
    settings = ExcitationConfig(period=2.0, harmonics=2, evaluations=100)
    series = designed(settings, _config(settings), arm).series
    follow = ReferenceConfig(kind="file", kinds={"file": FileConfig(str(out))}).build(arm)
    t = np.arange(3001) * DT
    want, got = series.evaluate_many(t), follow.evaluate_many(t)
    # A quintic spline through samples 0.01 s apart of a series whose highest angular
    # frequency is ω_H = 2π: its error is of order (ω_H h)^(6−d) per derivative d, times the
    # amplitude: ≤ 1e-7 rad, 1e-5 rad/s, 1e-3 rad/s² with room to spare.
    for k, atol in enumerate((1e-7, 1e-5, 1e-3)):
        np.testing.assert_allclose(got[k], want[k], rtol=0, atol=atol)


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--centre", "12.566,0"], "leaves no room"),  # the shoulder's upper limit
        (["--joints", "shoulder,wrist"], "unknown joint 'wrist'"),
        (["--period", "0.009"], "shorter than 10 control periods"),
        (["--harmonics", "0"], "harmonics"),
    ],
)
def test_bad_input_is_one_line_exit_2_nothing_written(
    flags: list[str], message: str, tmp_path: Path, cache: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    out = tmp_path / "traj.csv"
    argv = ["excite", "two_link_arm.urdf", "--evaluations", "20", "--out", str(out), *flags]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and "Traceback" not in err
    assert not out.exists() and not cache.exists()


def test_a_run_refuses_a_period_under_ten_dt_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cfg = tmp_path / "x.toml"
    cfg.write_text(
        'variants = ["spectral"]\n[robot]\nmodel = "two_link_arm.urdf"\nregressor = "base"\n'
        '[simulation]\nduration = 0.1\n[reference]\nkind = "excitation"\n'
        "[reference.excitation]\nperiod = 0.005\n"
    )
    out = tmp_path / "out"
    assert main(["run", str(cfg), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "reference.excitation.period" in err
    assert not out.exists()


def test_sinusoids_excursion_is_unchanged_by_the_shared_helper() -> None:
    # sinusoid_excitation's position bound now comes from `excursion`; the closed form
    # (1 − margin)·min(c − low, high − c), capped on revolute joints, must still hold.
    from arm_clac.reference.base import JointLimits
    from arm_clac.reference.sinusoids import excursion

    limits = JointLimits(np.array([-1.0, 0.0]), np.array([3.0, 0.5]), np.full(2, math.inf),
                         np.array([False, True]), np.ones(2, bool))  # fmt: skip
    c, room = excursion(limits, (0.0, 0.1), 0.2, 0.5, "x")
    np.testing.assert_allclose(room, [min(0.8 * 1.0, 0.5), 0.8 * 0.1], rtol=1e-15)
    np.testing.assert_array_equal(c, [0.0, 0.1])
