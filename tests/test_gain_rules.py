"""The derived gains on a scaled copy of an arm (``arm_clac.tuning``, step 4 and the rules).

The copy is the shipped three-link URDF with every mass-like number × 100: masses,
inertias, joint damping and effort limits (so the reference fits the limits as before and
the plant is the same arm in other units of mass). Then ``M``, ``Y θ``, ``D`` and the
torques scale by 100 while the regressor ``Y`` and so ``Φ_f``, W and the σ bounds do not:
the rules must give γ × 100, k_q × 100 (its floor from the torques too), k_θ / 100 and the
same σ bounds, ε, plant-step factors and margins, and the closed loop is the same loop in
other units (tracking within 2×, the acceptance bound; in exact arithmetic it is identical).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import mujoco
import numpy as np
import pytest

from arm_clac import cli
from arm_clac.commands.compare import default_config
from arm_clac.comparison import prepare, run_variant, with_overrides
from arm_clac.comparison.setup import ArmSetup
from arm_clac.paths import resolve_model_path

SCALE = 100.0
MASS_LIKE = re.compile(r'((?:value|i[xyz]{2}|effort|damping)=")([-0-9.e+]+)(")')

RTOL = 1e-6
"""The derived numbers are the same arithmetic on numbers × 100: round-off (1e-15) plus
the eigen-solvers' relative accuracy (1e-12) on matrices whose scale moved by 100; 1e-6
is far above that and far below any change of a rule (a factor ≥ 1.1)."""


def _setup(model: Path | str) -> ArmSetup:
    return prepare(with_overrides(default_config(str(model)), **{"simulation.duration": 4.0}))


@pytest.fixture(scope="module")
def pair(tmp_path_factory: pytest.TempPathFactory) -> tuple[ArmSetup, ArmSetup]:
    text = resolve_model_path("three_link_arm.urdf").read_text()
    heavy, count = MASS_LIKE.subn(lambda m: f"{m[1]}{float(m[2]) * SCALE!r}{m[3]}", text)
    assert count > 20  # every mass, inertia entry, effort and damping of the file
    path = tmp_path_factory.mktemp("heavy") / "heavy.urdf"
    path.write_text(heavy)
    return _setup("three_link_arm.urdf"), _setup(path)


def test_settings_scale_as_stated(pair: tuple[ArmSetup, ArmSetup]) -> None:
    light, heavy = (s.tuning for s in pair)
    assert light is not None and heavy is not None
    np.testing.assert_allclose(heavy.gamma, SCALE * light.gamma, rtol=RTOL)
    np.testing.assert_allclose(heavy.k_q, np.multiply(SCALE, light.k_q), rtol=RTOL)
    np.testing.assert_allclose(heavy.k_theta, light.k_theta / SCALE, rtol=RTOL)
    for name in ("sigma_min", "sigma_max", "rank_threshold", "bandwidth", "plant_scale"):
        np.testing.assert_allclose(getattr(heavy, name), getattr(light, name), rtol=RTOL)
    # Both per-joint rules act on this arm: the floor max_t |τ_r,i| / 0.1 rad/s lifts the
    # shoulder and the elbow above ω_c M_ii, and the plant-step check lowers only them.
    floor = np.array(light.peak_torque) / 0.1
    assert np.sum(floor > light.bandwidth * np.array(light.mass_diagonal)) == 2
    assert light.plant_scale[0] == 1.0 and max(light.plant_scale[1:]) < 1.0
    for name, value in light.margins.items():
        np.testing.assert_allclose(heavy.margins[name], value, rtol=RTOL)
    assert light.margins["tracking_step"] == pytest.approx(0.05, rel=RTOL)  # the rule's target
    assert all(
        v < light.margins["stability_limit"]
        for k, v in light.margins.items()
        if k != "stability_limit"
    )


def test_tracking_is_the_same_loop(pair: tuple[ArmSetup, ArmSetup]) -> None:
    light, heavy = (run_variant(s, "spectral").metrics for s in pair)
    assert light.status == heavy.status == "ok"
    ratio = heavy.rms_tracking_error_last_half / light.rms_tracking_error_last_half
    assert 0.5 <= ratio <= 2.0, ratio


def test_gamma_follows_the_arm_not_the_config(pair: tuple[ArmSetup, ArmSetup]) -> None:
    light = pair[0]
    assert light.tuning is not None
    assert light.config.adaptive_law.gamma == light.tuning.gamma != 5.0  # the paper's γ replaced


DAMPING = re.compile(r'(damping=")([-0-9.e+]+)(")')


def test_damping_step_is_mujocos_and_inspect_names_it(
    pair: tuple[ArmSetup, ArmSetup], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``damping_step = dt max_t λ_max(M⁻¹D)``, recomputed from MuJoCo's M and damping.

    The arm's damping × 1000 (0.0118 → about 12 per period): with the file's armature
    (``robot.max_damping_step = inf``) the step is past 1; by default the loader adds the
    armature that brings it near 0.2, and ``inspect`` names each joint so changed.
    """
    text = resolve_model_path("three_link_arm.urdf").read_text()
    damped, count = DAMPING.subn(lambda m: f"{m[1]}{float(m[2]) * 1000.0!r}{m[3]}", text)
    assert count == 3
    path = tmp_path / "damped.urdf"
    path.write_text(damped)
    kept = prepare(
        with_overrides(
            default_config(str(path)),
            **{"simulation.duration": 4.0, "robot.max_damping_step": math.inf},
        )
    )
    for setup in (pair[0], _setup(path), kept):
        tuning, robot, sim = setup.tuning, setup.robot, setup.config.simulation
        assert tuning is not None
        model = robot.mj_model
        data = mujoco.MjData(model)
        dofs, full = np.asarray(robot.mj_dof_index), np.zeros((model.nv, model.nv))
        damping = np.diag(model.dof_damping[dofs])
        every = round(0.01 / sim.dt)  # the probe's M(q) samples: every 10 ms
        steps = round(setup.config.tuning.probe_duration / sim.dt)
        q_r = setup.reference().evaluate_many(np.arange(0, steps, every) * sim.dt)[0]
        worst = 0.0
        for q in q_r:
            data.qpos[np.asarray(robot.mj_qpos_index)] = q
            mujoco.mj_forward(model, data)
            mujoco.mj_fullM(model, data, full)
            m = full[np.ix_(dofs, dofs)]
            worst = max(worst, float(np.max(np.linalg.eigvals(np.linalg.solve(m, damping)).real)))
        np.testing.assert_allclose(tuning.damping_step, sim.dt * worst, rtol=RTOL)
    assert pair[0].tuning is not None and pair[0].tuning.damping_step < 1
    assert kept.tuning is not None and kept.tuning.damping_step > 1
    repaired = _setup(path).tuning
    assert repaired is not None and repaired.damping_step < 0.3
    assert cli.main(["inspect", "three_link_arm.urdf"]) == 0
    assert "armature 0 → " not in capsys.readouterr().out
    assert cli.main(["inspect", str(path)]) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.startswith("margins"))
    assert "(above 1" not in line
    assert out.count("armature 0 → ") == 3  # one note per damped joint


def test_rank_ratio_sets_epsilon_and_nothing_else() -> None:
    """``tuning.rank_ratio`` is ``ε / σ_min``; the gains and σ bounds do not depend on it."""
    default = _setup("three_link_arm.urdf").tuning
    low = prepare(
        with_overrides(
            default_config("three_link_arm.urdf"),
            **{"simulation.duration": 4.0, "tuning.rank_ratio": 2e-5},
        )
    ).tuning
    assert default is not None and low is not None
    assert math.isclose(default.rank_threshold, 0.002 * default.sigma_min, rel_tol=1e-12)
    assert math.isclose(low.rank_threshold, 2e-5 * low.sigma_min, rel_tol=1e-12)
    for name in ("k_q", "gamma", "k_theta", "sigma_min", "sigma_max", "eta"):
        assert getattr(low, name) == getattr(default, name), name
