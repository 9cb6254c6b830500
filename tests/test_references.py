"""The reference kinds: derivatives, bounds, phases, refusals (``arm_clac/reference/``).

Derivatives are checked against central differences of the kind's own q_r (and q̇_r) at
h = 1e-4 s: the difference's truncation error is h²/6 |q⁽³⁾| ≲ 1e-8·|q⁽³⁾|, and its round-off
≈ 1e-16/h² ≈ 1e-8 for q̈ (|q| ≲ 3 rad), so 1e-5 absolute separates a correct derivative from a
wrong one by orders of magnitude. Bounds are checked on a 1 ms grid with 1e-9 slack (round-off
of the closed-form peaks).
"""

from __future__ import annotations

import itertools
import json
import re
from pathlib import Path

import numpy as np
import pytest

from arm_clac.cli import main
from arm_clac.comparison import load_config, prepare
from arm_clac.paths import experiment
from arm_clac.reference import (
    PHASE_KINDS,
    ArmInfo,
    JointLimits,
    ReferenceConfig,
    bounds,
)
from arm_clac.reference.file import FileConfig
from arm_clac.reference.intermittent import IntermittentConfig
from arm_clac.reference.point_to_point import PointToPointConfig
from arm_clac.tuning import arm_info

H = 1e-4
"""Step [s] of the central differences."""
DERIVATIVE_ATOL = 1e-5
"""Agreement of a derivative with the central difference (module docstring)."""


def _arm(duration: float = 20.0) -> ArmInfo:
    limits = JointLimits(
        low=np.array([-2.0, -1.0, -2.5]),
        high=np.array([2.0, 1.5, 0.5]),
        velocity=np.array([2.0, np.inf, 1.5]),
        prismatic=np.zeros(3, bool),
        limited=np.ones(3, bool),
    )
    keys = {"home": np.array([0.0, 0.2, -1.0]), "pick": np.array([0.5, 0.8, -1.5])}
    return ArmInfo(("a", "b", "c"), limits, 0.001, duration, None, keys, True)


CASES = {
    "point_to_point drawn": ReferenceConfig(kind="point_to_point", seed=3),
    "point_to_point keyframes": ReferenceConfig(
        kind="point_to_point",
        kinds={"point_to_point": PointToPointConfig(keyframes=("home", "pick"), cycles=2)},
    ),
    "intermittent": ReferenceConfig(
        kind="intermittent", seed=1, kinds={"intermittent": IntermittentConfig(jitter=0.3)}
    ),
    "moving_joints": ReferenceConfig(kind="sinusoids", seed=2, moving_joints=("b",)),
}


@pytest.mark.parametrize("name", list(CASES))
def test_derivatives_bounds_and_phases(name: str) -> None:
    cfg, arm = CASES[name], _arm()
    task = cfg.build(arm)
    # Half-period times: every join (at whole periods) is ≥ 5 h away, so no difference
    # straddles a jump of the third derivative (C², not C³, by construction).
    mid = np.arange(0.5 * arm.dt, arm.duration, arm.dt)
    _, qd, qdd = task.evaluate_many(mid)
    qp, qdp, _ = task.evaluate_many(mid + H)
    qm, qdm, _ = task.evaluate_many(mid - H)
    np.testing.assert_allclose((qp - qm) / (2 * H), qd, atol=DERIVATIVE_ATOL)
    np.testing.assert_allclose((qdp - qdm) / (2 * H), qdd, atol=DERIVATIVE_ATOL)
    # C² at every join: q, q̇, q̈ agree 1e-7 s either side (q̈ moves ≤ jerk·2e-7 there).
    joins = np.array([p.start for p in task.phases[1:]])
    for a, b in zip(
        task.evaluate_many(joins - 1e-7), task.evaluate_many(joins + 1e-7), strict=True
    ):
        np.testing.assert_allclose(a, b, atol=1e-4)
    t = np.arange(0.0, arm.duration, arm.dt)
    q, qd, qdd = task.evaluate_many(t)
    b = bounds(arm.limits, cfg, margin=0.0)
    assert np.all((q >= arm.limits.low - 1e-9) & (q <= arm.limits.high + 1e-9))
    assert np.all(np.abs(qd) <= b.velocity + 1e-9)
    assert np.all(np.abs(qdd) <= b.acceleration + 1e-9)
    # Phases: known kinds, in order, covering [0, duration] without gaps.
    phases = task.phases
    assert phases[0].start == 0.0 and phases[-1].stop == pytest.approx(arm.duration)
    for p, nxt in itertools.pairwise(phases):
        assert p.kind in PHASE_KINDS and p.stop == pytest.approx(nxt.start) and p.start < p.stop
    # Still phases are still: q̇_r = 0 on dwells and holds.
    for p in phases:
        if p.kind in ("dwell", "hold"):
            sel = (t >= p.start) & (t < p.stop)
            assert np.all(np.abs(qd[sel]) < 1e-9), p


def test_moving_joints_hold_the_others() -> None:
    task = CASES["moving_joints"].build(_arm())
    q, qd, _ = task.evaluate_many(np.arange(0.0, 10.0, 0.01))
    assert np.ptp(q[:, 1]) > 0.1
    assert np.all(np.ptp(q[:, [0, 2]], axis=0) == 0.0) and not np.any(qd[:, [0, 2]])


def test_intermittent_has_bursts_and_holds() -> None:
    task = CASES["intermittent"].build(_arm())
    kinds = {p.kind for p in task.phases}
    assert kinds == {"burst", "hold"}
    t = np.arange(0.0, 20.0, 0.001)
    q, _, _ = task.evaluate_many(t)
    for p in task.phases:
        sel = (t >= p.start) & (t < p.stop)
        if p.kind == "hold":
            assert np.ptp(q[sel], axis=0).max() < 1e-12
        else:
            assert np.ptp(q[sel], axis=0).max() > 0.01


def test_given_segment_too_short_is_refused() -> None:
    cfg = ReferenceConfig(
        kind="point_to_point",
        kinds={
            "point_to_point": PointToPointConfig(keyframes=("home", "pick"), segment_duration=0.1)
        },
    )
    with pytest.raises(Exception, match=r"segment_duration = 0\.1 s is too short"):
        cfg.build(_arm())


# -- the file kind ------------------------------------------------------------------------

TWO_LINK = "two_link_arm.xml"


def _task_config(tmp_path: Path, reference: str, duration: float = 2.0) -> Path:
    text = (
        f'experiment = "t"\nvariants = ["spectral"]\n[robot]\nmodel = "{TWO_LINK}"\n'
        f"[simulation]\nduration = {duration}\n[output]\nrecording = false\nfigures = false\n"
        f"{reference}"
    )
    path = tmp_path / "task.toml"
    path.write_text(text)
    return path


def _write_csv(path: Path, t: np.ndarray, q: np.ndarray, names: tuple[str, ...]) -> None:
    rows = ["t," + ",".join(names)]
    rows += [",".join(repr(float(x)) for x in (ti, *qi)) for ti, qi in zip(t, q, strict=True)]
    path.write_text("\n".join(rows) + "\n")


def _sinusoids(tmp_path: Path, duration: float = 2.0) -> tuple[Path, object]:
    path = _task_config(tmp_path, '[reference]\nkind = "sinusoids"\nseed = 4\n', duration)
    return path, prepare(load_config(path))


@pytest.mark.parametrize("rate", [1000.0, 100.0])
def test_file_reproduces_a_sampled_sinusoid(rate: float, tmp_path: Path) -> None:
    _, setup = _sinusoids(tmp_path)
    ref = setup.reference()
    t_file = np.arange(0.0, 2.0 + 0.05, 1.0 / rate)
    _write_csv(tmp_path / "s.csv", t_file, ref.evaluate_many(t_file)[0], ("shoulder", "elbow"))
    cfg = ReferenceConfig(kind="file", kinds={"file": FileConfig(str(tmp_path / "s.csv"))})
    task = cfg.build(arm_info(setup.robot, 0.001, 2.0))
    t = np.arange(0.0, 2.0, 0.001)
    errors = [
        float(np.max(np.abs(a - b)))
        for a, b in zip(task.evaluate_many(t), ref.evaluate_many(t), strict=True)
    ]
    print(f"rate {rate:g} Hz: max |Δq_r|, |Δq̇_r|, |Δq̈_r| = {errors}")
    if rate == 1000.0:
        # Quintic interpolation at h = 1 ms: error ~ h⁶|q⁽⁶⁾| on q, h⁴ on q̈, far below 1e-6.
        assert max(errors) < 1e-6


def test_file_run_reproduces_the_sinusoid_run(tmp_path: Path) -> None:
    path, setup = _sinusoids(tmp_path)
    t_file = np.arange(0.0, 2.05, 0.001)
    q = setup.reference().evaluate_many(t_file)[0]
    _write_csv(tmp_path / "s.csv", t_file, q, ("shoulder", "elbow"))
    (tmp_path / "f").mkdir()  # a path relative to the experiment file's folder
    file_cfg = _task_config(
        tmp_path / "f", '[reference]\nkind = "file"\n[reference.file]\npath = "../s.csv"\n'
    )
    outs = {}
    for name, cfg in (("sin", path), ("file", file_cfg)):
        out = tmp_path / f"out_{name}"
        assert main(["run", str(cfg), "--out", str(out), "--quiet"]) == 0
        outs[name] = json.loads((out / "metrics.json").read_text())["runs"]["spectral"]
    a, b = outs["sin"]["rms_tracking_error"], outs["file"]["rms_tracking_error"]
    print(f"RMS e: sinusoids {a!r}, file (1 kHz) {b!r}, relative {abs(a - b) / a:.3g}")
    assert abs(a - b) <= 1e-4 * a  # acceptance: within 1e-4 relative


FILE_ROWS = "t,shoulder,elbow\n" + "".join(f"{k * 0.1:.1f},0.0,0.0\n" for k in range(40))


@pytest.mark.parametrize(
    ("csv", "fragment"),
    [
        (FILE_ROWS.replace("0.5,0.0", "0.4,0.0", 1), "row 6: t = 0.4 does not increase"),
        (FILE_ROWS.replace("0.7,0.0,0.0", "0.7,0.0,nan"), "row 8, joint elbow: nan is not finite"),
        (FILE_ROWS.replace("t,shoulder,elbow", "t,shoulder,wrist"), "column 'wrist' is not"),
        (
            "t,shoulder\n" + "".join(f"{k * 0.1:.1f},0.0\n" for k in range(40)),
            "no column 'elbow'",
        ),
        (FILE_ROWS.replace("1.0,0.0,0.0", "1.0,2.0,0.0"), "joint shoulder: the speed reaches"),
        (
            FILE_ROWS.replace("1.0,0.0,0.0", "1.0,0.05,0.0"),
            "joint shoulder: the acceleration reaches",
        ),
        (FILE_ROWS[: FILE_ROWS.index("2.5,")], "ends at t = 2.4 s, shorter than the run"),
        # The two-link MJCF's joints are unlimited: their range is the sampling one, [-π, π].
        (
            FILE_ROWS.replace("0.0,0.0,0.0", "0.0,4.0,0.0", 1),
            "row 1, joint shoulder: q = 4 outside",
        ),
    ],
)
def test_file_refusals_are_one_line_exit_2(
    csv: str, fragment: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "traj.csv").write_text(csv)
    cfg = _task_config(
        tmp_path, '[reference]\nkind = "file"\n[reference.file]\npath = "traj.csv"\n', 3.0
    )
    out = tmp_path / "out"
    assert main(["run", str(cfg), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "traj.csv" in err[0] and fragment in err[0], err
    assert re.search(r"traj\.csv: (row \d+|header)", err[0]), err  # the file and the row
    assert not out.exists()


def test_shipped_file_example_validates() -> None:
    setup = prepare(load_config(experiment("task_file.toml")))
    assert setup.reference().phases[0].kind == "move"
