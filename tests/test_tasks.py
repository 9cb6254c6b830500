"""Tasks: pick-and-place's payload, moving_joints' rank, the shipped task experiments.

Closed-loop runs are a few simulated seconds on the shipped arms with fixed seeds.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from arm_clac.cli import main
from arm_clac.comparison import load_config, prepare, with_overrides
from arm_clac.comparison.hooks import task_switches
from arm_clac.comparison.run import run_variant
from arm_clac.comparison.setup import ArmSetup
from arm_clac.paths import experiment
from arm_clac.reference.base import PHASE_KINDS
from arm_clac.robot.crosscheck import mj_inverse

TASKS = sorted(p.name for p in experiment("case_a.toml").parent.glob("task_*.toml"))


def _setup(name: str, **changes: object) -> ArmSetup:
    cfg = load_config(experiment(name))
    return prepare(with_overrides(cfg, **changes) if changes else cfg)


def _plant_torque(
    setup: ArmSetup, model: mujoco.MjModel, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
) -> np.ndarray:
    """MuJoCo's constraint-free inverse dynamics of ``model`` (the robot's joint layout)."""
    m = copy.copy(model)
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    return mj_inverse(setup.robot, m, mujoco.MjData(m), q, qd, qdd)


@pytest.mark.parametrize("name", ["task_pick_and_place.toml", "task_pick_and_place_panda.toml"])
def test_payload_is_in_the_plant_exactly_during_the_carry(name: str) -> None:
    setup = _setup(name, **{"simulation.duration": 30.0, "tuning.auto": False})
    ref = setup.reference()
    carry = ref.carry
    assert len(carry) >= 2 and all(a < b for a, b in carry)
    # The carry phases are the attach-release intervals.
    spans = [(p.start, p.stop) for p in ref.phases if p.kind == "carry"]
    assert spans == [(a, min(b, 30.0)) for a, b in carry]
    switches = task_switches(setup, ref)
    dt = setup.config.simulation.dt
    ends = [x for ab in carry for x in ab if x < 30.0]
    assert [s.step for s in switches] == [round(x / dt) for x in ends]
    assert setup.carried is not None
    t = np.arange(0.0, 30.0, 0.01) + 0.5 * dt  # between samples: no switch instant itself
    qs, qds, qdds = ref.evaluate_many(t)
    for k, (q, qd, qdd) in enumerate(zip(qs, qds, qdds, strict=True)):
        step = t[k] / dt
        model = setup.robot.mj_model
        for s in switches:  # the plant of the loop at that step: the last switch before it
            if s.step <= step:
                model = s.model
        plant = _plant_torque(setup, model, q, qd, qdd)
        nominal = setup.robot.inverse_dynamics_pinocchio(q, qd, qdd)
        payload = setup.carried.inverse_dynamics_pinocchio(q, qd, qdd) - nominal
        carried = any(a <= t[k] < b for a, b in carry)
        # MuJoCo and Pinocchio agree to round-off (~1e-12 N·m here; 1e-8 leaves room), and
        # the payload's torque is ≥ 1e-3 N·m everywhere on these paths (gravity on 0.5–1 kg).
        expected = nominal + payload if carried else nominal
        np.testing.assert_allclose(plant, expected, atol=1e-8)
        if carried:
            assert np.max(np.abs(payload)) > 1e-3


def test_closed_loop_switches_theta_at_attach_and_release() -> None:
    setup = _setup("task_pick_and_place.toml", **{"simulation.duration": 8.0})
    ref = setup.reference()
    trace = run_variant(setup, "spectral").result.trace
    assert setup.theta_carried is not None
    carried = np.zeros(len(trace.time), dtype=bool)
    for a, b in ref.carry:
        carried |= (trace.time >= a - 1e-9) & (trace.time < b - 1e-9)
    assert carried.any() and not carried.all()
    theta = trace["theta_true"]
    assert np.all(theta[carried] == setup.theta_carried)
    assert np.all(theta[~carried] == setup.theta_true)


def test_pick_and_place_on_a_urdf_arm_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = experiment("task_pick_and_place.toml").read_text()
    cfg = tmp_path / "urdf.toml"
    cfg.write_text(text.replace('model = "two_link_arm.xml"', 'model = "two_link_arm.urdf"'))
    out = tmp_path / "out"
    assert main(["run", str(cfg), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'pick_and_place' needs an MJCF robot.model" in err[0], err
    assert not out.exists()


def test_rank_of_w_is_the_rank_of_the_stacked_regressor() -> None:
    # Only the elbow moves: the shoulder's terms are never excited, and W (no forgetting:
    # ∫ Φ_f Φ_fᵀ of the run) has the rank of the trajectory's stacked regressor. A slow
    # task (0.5 rad/s²) and θ̂(0) = θ: the held shoulder's tracking error then excites its
    # directions to λ ≈ 1e-3, below ε = 0.01 (at 4 rad/s² it reaches 1.6e-2 > ε: one more).
    changes = {
        "simulation.duration": 6.0,
        "reference.moving_joints": ["elbow"],
        "reference.max_acceleration": 0.5,
    }
    theta = _setup("task_point_to_point.toml", **changes).theta_true
    setup = _setup(
        "task_point_to_point.toml", **changes, **{"initial.theta_hat0": [float(x) for x in theta]}
    )
    result = run_variant(setup, "none")
    trace = result.result.trace
    q_r, qd_r, qdd_r = setup.reference().evaluate_many(trace.time)
    stacked = np.vstack([setup.regressor.full(*x) for x in zip(q_r, qd_r, qdd_r, strict=True)])
    sv = np.linalg.svd(stacked, compute_uv=False)
    # Its singular values fall from ≈ 6 to ≈ 1e-30 at the rank: any relative cut in
    # between gives the same rank.
    numerical = int(np.sum(sv > 1e-9 * sv[0]))
    rank = result.metrics.rank_final
    print(f"rank W = {rank}, numerical rank of the stacked regressor = {numerical}, sv = {sv}")
    assert rank == numerical < setup.regressor.n_params
    assert result.metrics.extra["phases"]["task"]["rank"] == numerical


@pytest.mark.parametrize("name", TASKS)
def test_shipped_task_experiment_validates_and_runs(name: str, tmp_path: Path) -> None:
    text = experiment(name).read_text()
    duration = "3.0"
    text = text.replace("duration = 60.0", f"duration = {duration}")
    text = text.replace("duration = 20.0", f"duration = {duration}")
    text = text.replace("duration = 10.0 ", f"duration = {duration} ")
    text = text.replace('path = "data/', f'path = "{experiment(name).parent / "data"}/')
    text = text.replace("evaluations = 2000 ", "evaluations = 20 ")  # an excitation: seconds
    cfg = tmp_path / name
    cfg.write_text(text + "\n[output]\nrecording = false\nfigures = false\n")
    out = tmp_path / "out"
    assert main(["run", str(cfg), "--out", str(out), "--quiet", "--jobs", "1"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    # `none` may diverge on the two-link arm (explicit update, λ_max(W) unbounded; as in
    # Case A); the paper's spectral memory must not.
    assert metrics["runs"]["spectral"]["status"] == "ok"
    for run in metrics["runs"].values():
        phases = run["phases"]
        assert set(phases["kinds"]) <= set(PHASE_KINDS)
        assert phases["intervals"][0]["start"] == 0.0
        assert 0 < phases["task"]["rank"] <= phases["task"]["parameters"]
