"""Parameters measured in units of their own size on the probe (``tuning.parameter_scale``).

``θ_s = θ / s`` and ``Y_s = Y diag(s)`` leave ``Y θ`` and so the plant unchanged; the
probe's scaled Gram has a diagonal of at most 1 (exactly 1 without the floor δ); the
pick-and-place payload's θ follows the scale; bad values are refused by name.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from arm_clac.cli import main
from arm_clac.commands.compare import default_config
from arm_clac.comparison import prepare, with_overrides
from arm_clac.errors import ConfigError
from arm_clac.param_scale import probe_scale
from arm_clac.paths import resolve_model_path
from arm_clac.probe import Probe
from arm_clac.regressor import make_regressor
from arm_clac.robot import load_robot

RTOL = 1e-9
"""``Y diag(s) (θ / s)`` against ``Y θ``: a product and a quotient per term, round-off."""


def _states(n: int, seed: int = 3) -> list[tuple[np.ndarray, ...]]:
    rng = np.random.default_rng(seed)
    return [tuple(rng.uniform(-1.0, 1.0, n) for _ in range(4)) for _ in range(5)]


@pytest.mark.parametrize("kind", ["base", "standard"])
def test_rescaling_changes_the_units_not_the_torque(kind: str) -> None:
    robot = load_robot(resolve_model_path("three_link_arm.urdf"))
    plain, scaled = make_regressor(robot, kind), make_regressor(robot, kind)
    scale = np.asarray(np.random.default_rng(0).uniform(0.01, 100.0, plain.n_params))
    scaled.rescale(scale)
    np.testing.assert_allclose(scaled.theta_true, plain.theta_true / scale, rtol=RTOL)
    for q, qd, v, vd in _states(robot.nv):
        y, y_s = plain(q, qd, v, vd), scaled(q, qd, v, vd)
        np.testing.assert_allclose(y_s, y * scale, rtol=RTOL, atol=0.0)
        torque = y @ plain.theta_true
        np.testing.assert_allclose(y_s @ scaled.theta_true, torque, rtol=RTOL, atol=1e-12)
        np.testing.assert_allclose(scaled.full(q, qd, vd), plain.full(q, qd, vd) * scale, rtol=RTOL)
        for a, b in zip(scaled.momentum(q, qd), plain.momentum(q, qd), strict=True):
            np.testing.assert_allclose(a, b * scale, rtol=RTOL, atol=0.0)
    scaled.rescale(np.ones(plain.n_params))  # relative to the unscaled parameterisation
    np.testing.assert_allclose(scaled.theta_true, plain.theta_true, rtol=RTOL)


def test_the_paper_parameterisation_is_refused_by_name() -> None:
    regressor = make_regressor(load_robot(resolve_model_path("two_link_arm.xml")), "paper")
    with pytest.raises(ConfigError, match=r"^tuning\.parameter_scale: the 'paper' .* 'base'"):
        regressor.rescale(np.ones(regressor.n_params))


@pytest.mark.parametrize("floor", [0.0, 0.01])
def test_the_probe_gram_is_unit_on_its_diagonal(floor: float) -> None:
    setup = prepare(with_overrides(default_config("three_link_arm.urdf")))
    regressor, reference = setup.regressor, setup.reference()
    rates = {"dt": 0.001, "filter_bandwidth": setup.config.controller.a}
    unscaled = Probe.of(regressor, reference, 2.0, **rates)
    scale = probe_scale(unscaled.gram, floor)
    regressor.rescale(scale)
    scaled = Probe.of(regressor, reference, 2.0, **rates)  # probed again, in the new units
    # The setup's shortcut: diag(s) Ḡ diag(s) is the scaled regressor's probe.
    np.testing.assert_allclose(unscaled.rescaled(scale).gram, scaled.gram, rtol=RTOL, atol=0)
    np.testing.assert_array_equal(unscaled.rescaled(scale).peak, unscaled.peak)
    diagonal = np.diag(scaled.gram)
    if floor == 0.0:
        np.testing.assert_allclose(diagonal, 1.0, rtol=1e-9)
    else:
        assert diagonal.max() <= 1.0 and diagonal.min() >= 0.0
        assert diagonal.max() > 0.99  # the largest column's floor is 1 % of itself


def test_a_scaled_run_records_its_scale_and_scales_the_payload() -> None:
    overrides = {
        "reference.kind": "pick_and_place",
        "reference.pick_and_place.mass": 0.5,
        "robot.regressor": "base",
        "tuning.parameter_scale": "probe",
        "simulation.duration": 2.0,
    }
    scaled = prepare(with_overrides(default_config("two_link_arm.xml"), **overrides))
    overrides["tuning.parameter_scale"] = "none"
    plain = prepare(with_overrides(default_config("two_link_arm.xml"), **overrides))
    scale = scaled.regressor.parameter_scale
    assert scaled.tuning is not None and plain.tuning is not None
    assert np.all(plain.regressor.parameter_scale == 1.0) and np.any(scale != 1.0)
    assert scaled.theta_carried is not None and plain.theta_carried is not None
    np.testing.assert_allclose(scaled.theta_carried, plain.theta_carried / scale, rtol=RTOL)
    # the same k_q: the feedback gains do not depend on the parameters' units
    np.testing.assert_allclose(scaled.tuning.k_q, plain.tuning.k_q, rtol=1e-9)


def test_metrics_and_the_resolved_config_carry_the_scale(tmp_path: Path) -> None:
    source = Path(__file__).parents[1] / "experiments" / "compare_three_link.toml"
    text = source.read_text().replace("[tuning]\n", '[tuning]\nparameter_scale = "probe"\n')
    cfg = tmp_path / "scaled.toml"
    cfg.write_text(text.replace("duration = 20.0", "duration = 1.0"))
    assert main(["run", str(cfg), "--out", str(tmp_path / "a"), "--quiet"]) == 0
    again = tmp_path / "a" / "config.toml"  # auto = false, the derived gains, the scale
    assert main(["run", str(again), "--out", str(tmp_path / "b"), "--quiet"]) == 0
    first, second = (json.loads((tmp_path / d / "metrics.json").read_text()) for d in "ab")
    assert len(first["parameter_scale"]) == len(first["param_names"])
    np.testing.assert_allclose(second["parameter_scale"], first["parameter_scale"], rtol=1e-12)
    for variant, run in first["runs"].items():
        rerun = second["runs"][variant]["rms_tracking_error"]
        np.testing.assert_allclose(rerun, run["rms_tracking_error"], rtol=1e-9)


@pytest.mark.parametrize(
    ("line", "fragment"),
    [
        ('parameter_scale = "jacobi"', "unknown tuning.parameter_scale 'jacobi'; choose one of"),
        ("scale_floor = -0.1", "tuning.scale_floor must be a finite number >= 0"),
        ("rank_ratio = 0.0", "tuning.rank_ratio must be in (0, 1), got 0.0"),
        ("rank_ratio = 1.5", "tuning.rank_ratio must be in (0, 1), got 1.5"),
    ],
)
def test_bad_scale_settings_get_one_line(
    line: str, fragment: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    source = Path(__file__).parents[1] / "experiments" / "compare_three_link.toml"
    cfg = tmp_path / "bad.toml"
    cfg.write_text(source.read_text().replace("[tuning]\n", f"[tuning]\n{line}\n"))
    out = tmp_path / "o"
    assert main(["run", str(cfg), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0]
    assert not out.exists()
