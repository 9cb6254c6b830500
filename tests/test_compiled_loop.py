"""The compiled loop (arm_clac.kernels) reproduces the reference loop bit for bit.

Every comparison runs the same configuration twice, ``simulation.loop = "reference"``
(the plain NumPy controller, estimators and law) and ``"compiled"``, and requires the
traces, arm poses, divergence and the final estimator state to be *equal* — not close.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from arm_clac import kernel_numerics as numerics
from arm_clac.cases.case_a import VariantResult, load_config, prepare, run_variant, with_overrides
from arm_clac.errors import ConfigError
from arm_clac.metrics import WALL_CLOCK_FIELDS
from arm_clac.paths import asset, experiment


def _run(config_name: str, variant: str, **overrides: Any) -> dict[str, VariantResult]:
    cfg = with_overrides(load_config(experiment(config_name)), **overrides)
    out = {}
    for loop in ("reference", "compiled"):
        setup = prepare(with_overrides(cfg, **{"simulation.loop": loop}))
        out[loop] = run_variant(setup, variant)
    return out


def _assert_identical(runs: dict[str, VariantResult]) -> None:
    ref, fast = runs["reference"], runs["compiled"]
    assert ref.result.loop == "reference"
    assert fast.result.loop == "compiled"
    a, b = ref.result.trace, fast.result.trace
    assert set(a.signals) == set(b.signals)
    np.testing.assert_array_equal(a.step, b.step)
    for name in a.signals:
        assert np.array_equal(a[name], b[name], equal_nan=True), name
    assert np.array_equal(ref.result.arm_points, fast.result.arm_points, equal_nan=True)
    assert ref.result.divergence == fast.result.divergence
    skip = {*WALL_CLOCK_FIELDS, "loop"}
    ma, mb = ({k: v for k, v in r.metrics.to_dict().items() if k not in skip} for r in (ref, fast))
    assert json.dumps(ma, sort_keys=True) == json.dumps(mb, sort_keys=True)


@pytest.mark.parametrize("variant", ["none", "uniform", "spectral", "periodic"])
@pytest.mark.parametrize("regressor", ["paper", "base", "standard"])
@pytest.mark.parametrize("update", ["explicit", "semi-implicit"])
def test_compiled_loop_equals_the_reference(variant: str, regressor: str, update: str) -> None:
    runs = _run(
        "case_a.toml",
        variant,
        **{
            "simulation.duration": 1.5,
            "robot.regressor": regressor,
            "adaptive_law.discretisation": update,
        },
    )
    _assert_identical(runs)


def test_periodic_attenuation_equals_the_reference_across_instants() -> None:
    """Δt = 0.05 s: 60 attenuation instants in 3 s, with eigenvalues above η at many."""
    runs = _run(
        "case_a.toml",
        "periodic",
        **{"simulation.duration": 3.0, "estimator.attenuation_period": 0.05},
    )
    _assert_identical(runs)
    assert runs["compiled"].result.divergence is None
    assert runs["compiled"].result.trace["eigenvalues"].max() > 10.0  # above η: capped


def test_compiled_loop_equals_the_reference_through_forgetting_and_rank_changes() -> None:
    """8 s of spectral: the forgetting band is entered and the rank grows to 7."""
    runs = _run("case_a.toml", "spectral", **{"simulation.duration": 8.0})
    _assert_identical(runs)
    eig = runs["compiled"].result.trace["eigenvalues"]
    assert eig[-1, -1] > 5.0  # above σ_min: forgetting was active
    ranks = runs["compiled"].result.trace["rank"][:, 0]
    assert ranks.min() < 7 and ranks[-1] == 7


@pytest.mark.parametrize(
    ("name", "overrides"),
    [
        ("case_a_payload.toml", {"scenario.payload.time": 0.8, "scenario.payload.window": 0.4}),
        ("case_a_noise.toml", {"scenario.noise.sigma_qdd": 0.1}),
        ("case_a_disturbance.toml", {}),
    ],
)
def test_compiled_loop_equals_the_reference_with_scenarios(
    name: str, overrides: dict[str, Any]
) -> None:
    runs = _run(name, "spectral", **{"simulation.duration": 1.5, **overrides})
    _assert_identical(runs)


@pytest.mark.parametrize(
    "overrides",
    [
        {"simulation.integrator": "RK4"},
        {"simulation.substeps": 3},
        {"divergence.torque_bound": 30.0},
        {"divergence.velocity_bound": 0.9},
        {"controller.tracking_sign": "printed"},
    ],
)
def test_compiled_loop_equals_the_reference_on_other_paths(overrides: dict[str, Any]) -> None:
    runs = _run("case_a.toml", "uniform", **{"simulation.duration": 1.0, **overrides})
    _assert_identical(runs)


def test_divergences_are_the_same() -> None:
    runs = _run("case_a.toml", "none", **{"simulation.duration": 1.5})
    _assert_identical(runs)
    assert runs["compiled"].result.divergence is not None


def test_three_joint_arm_equals_the_reference() -> None:
    """n = 3: the regressor Gram matrix's 3×3 closed-form eigenvalue."""
    runs = _run("compare_three_link.toml", "spectral", **{"simulation.duration": 1.0})
    _assert_identical(runs)


def test_clamped_torques_equal_the_reference(tmp_path: Path) -> None:
    text = asset("two_link_arm.xml").read_text()
    model = tmp_path / "clamped_arm.xml"
    model.write_text(
        text.replace('name="shoulder"', 'name="shoulder" actuatorfrcrange="-20 20"', 1)
    )
    runs = _run(
        "case_a.toml", "spectral", **{"simulation.duration": 1.0, "robot.model": str(model)}
    )
    _assert_identical(runs)
    assert runs["compiled"].metrics.extra["saturated_samples"] > 100


def test_final_controller_state_is_written_back() -> None:
    cfg = with_overrides(load_config(experiment("case_a.toml")), **{"simulation.duration": 1.0})
    states = {}
    for loop in ("reference", "compiled"):
        setup = prepare(with_overrides(cfg, **{"simulation.loop": loop}))
        from arm_clac.adaptive_law import CompositeAdaptiveLaw
        from arm_clac.controller import CompositeLearningController
        from arm_clac.estimators import make_estimator
        from arm_clac.simulation import arm_signal_specs, run_closed_loop

        est = make_estimator("spectral", 7, setup.config.estimator, dt=0.001)
        law = CompositeAdaptiveLaw(7, 0.001, setup.config.adaptive_law)
        ctl = CompositeLearningController(
            setup.regressor, setup.reference(), est, law, setup.config.controller, 0.001
        )
        robot = setup.robot
        run_closed_loop(
            robot.mj_model,
            robot.mj_qpos_index,
            robot.mj_dof_index,
            np.array([robot.mj_model.joint(j).id for j in robot.joint_names]),
            ctl,
            setup.theta_true,
            setup.q0,
            setup.qd0,
            setup.config.simulation,
            setup.config.divergence,
            arm_signal_specs(robot.joint_names, setup.param_names),
        )
        states[loop] = (
            ctl.theta_hat.copy(),
            np.array(est.W),
            np.array(est.Z),
            est.eigenvalues,
            est.eigenvectors,
            est.unexcited_mask,
            est.rank,
            est.steps,
            est.forgetting_rates,
            ctl.regressor_filter.value.copy(),
            ctl.torque_filter.value.copy(),
            ctl.max_step_growth,
            ctl.tau.copy(),
            ctl.Y,
        )
    for a, b in zip(states["reference"], states["compiled"], strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("update", ["explicit", "semi-implicit"])
def test_remark_7_noise_floor_equals_the_reference(update: str) -> None:
    """A floor between the weak and strong eigenvalues: some directions get s_k = 0."""
    overrides = {
        "simulation.duration": 3.0,
        "estimator.noise_floor": 2.0,
        "adaptive_law.discretisation": update,
    }
    runs = _run("case_a.toml", "spectral", **overrides)
    _assert_identical(runs)
    eig = runs["compiled"].result.trace["eigenvalues"]
    assert np.any((eig > 0.01) & (eig < 2.0)) and eig.max() > 2.0  # both weights occur


def test_an_estimator_class_without_a_kernel_takes_the_reference_loop() -> None:
    from arm_clac.estimators.uniform import UniformForgetting

    class MyUniform(UniformForgetting):
        name = "my_uniform"

    from arm_clac.compiled_loop import unsupported_reason

    setup = prepare(with_overrides(load_config(experiment("case_a.toml"))))
    ctl = type("C", (), {})()
    ctl.estimator = MyUniform(7, 0.001, setup.config.estimator)
    assert "no compiled kernel" in str(unsupported_reason(ctl))


def test_unknown_loop_is_refused() -> None:
    with pytest.raises(ConfigError, match=r"simulation\.loop"):
        with_overrides(load_config(experiment("case_a.toml")), **{"simulation.loop": "fast"})


def test_hypot_is_pythons() -> None:
    assert numerics.hypot_matches_python(samples=200_000, seed=3)
    for a, b in [(3.0, 4.0), (1e-320, 1e-321), (1e300, 1e300), (-0.0, 0.0), (math.inf, math.nan)]:
        assert numerics.py_hypot(a, b) == math.hypot(a, b)
    assert math.isnan(numerics.py_hypot(math.nan, 1.0))


@pytest.mark.parametrize("p", [1, 2, 3, 7, 8, 18, 22, 50])
@pytest.mark.parametrize("m", [1, 2, 3, 6, 7])
def test_gram_products_and_eigenvalue_equal_numpys(p: int, m: int) -> None:
    from arm_clac.estimators.base import regressor_gram_max_eigenvalue

    rng = np.random.default_rng(p * 10 + m)
    for _ in range(5):
        phi = rng.standard_normal((p, m)) * 10.0 ** rng.integers(-3, 3)
        out = np.empty((p, p))
        numerics.syrk(phi, out, False)
        np.testing.assert_array_equal(out, phi @ phi.T)
        out = np.empty((m, m))
        numerics.syrk(phi, out, True)
        if m > 1:
            np.testing.assert_array_equal(out, phi.T @ phi)
        assert numerics.gram_max_eigenvalue(phi) == regressor_gram_max_eigenvalue(phi)


def test_sinusoid_reference_evaluated_many_at_once_is_the_same() -> None:
    from arm_clac.commands.compare import default_config

    ref = prepare(default_config(str(asset("three_link_arm.urdf")))).reference()
    times = [round(k * 0.001, 12) for k in range(5000)]
    many = ref.evaluate_many(np.array(times))
    one = np.zeros((3, ref.n))
    for k, t in enumerate(times):
        ref.evaluate(t, *one)
        for row, values in zip(one, many, strict=True):
            assert np.array_equal(row, values[k]), k


def test_kernels_linear_algebra_is_numpys_here() -> None:
    assert numerics.linear_algebra_matches_numpy(seed=5)


@pytest.mark.parametrize("check", ["_hypot_matches_python", "_linear_algebra_matches_numpy"])
def test_a_failed_self_check_falls_back_to_the_reference_loop(
    check: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    import arm_clac.compiled_loop as compiled_loop

    monkeypatch.setattr(compiled_loop, check, lambda: False)
    cfg = with_overrides(load_config(experiment("case_a.toml")), **{"simulation.duration": 0.1})
    result = run_variant(prepare(cfg), "spectral")
    assert result.result.loop == "reference"
    assert result.metrics.extra["loop"] == "reference"
