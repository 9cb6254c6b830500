"""``arm_clac.env``: the dm_env contract on three arms, and the compiled run reproduced.

The built-in composite controller driven step by step through the environment calls the
loop's own compiled period on the same plant step, so its metrics equal the compiled run's
up to the one computation that differs: the env takes λ(W) from ``numpy.linalg.eigvalsh``
of the reported W, the loop from the memory's own ``eigh`` (round-off, 6e-14 relative
measured). 1e-9 relative is the issue's bound. Episodes are short (0.05–1 s simulated).
"""

from __future__ import annotations

import importlib.util
import json
import math
import unittest
from pathlib import Path
from typing import ClassVar

import dm_env
import numpy as np
import pytest
from dm_env import test_utils

from arm_clac import env as arm_env
from arm_clac.cli import main
from arm_clac.commands.compare import default_config
from arm_clac.comparison import load_config, prepare, run_variant, with_overrides
from arm_clac.env.composite import CompositeController
from arm_clac.paths import experiment

ROOT = Path(__file__).resolve().parent.parent
RELATIVE = 1e-9
METRICS = (
    "rms_tracking_error", "rms_tracking_error_last_half", "eigenvalue_max",
    "eigenvalue_min_final", "parameter_error_final", "excited_parameter_error_final",
    "unexcited_parameter_error_final", "rank_final", "steps",
)  # fmt: skip


def _case_a(duration: float, **changes: object):
    config = load_config(experiment("case_a.toml"))
    return with_overrides(config, **{"simulation.duration": duration, **changes})


@pytest.mark.parametrize("variant", ["spectral", "uniform"])
def test_the_composite_controller_through_the_env_reproduces_the_compiled_run(
    variant: str,
) -> None:
    config = _case_a(1.0)
    compiled = run_variant(prepare(config), variant).metrics.to_dict()
    env = arm_env.load(config)
    last = arm_env.drive(env, CompositeController(variant))
    assert last.last() and last.discount == 1.0  # the episode's end, not a divergence
    through = env.metrics().to_dict()
    assert through["status"] == "ok"
    for key in METRICS:
        assert through[key] == pytest.approx(compiled[key], rel=RELATIVE, abs=0.0), key


def test_reward_is_minus_the_squared_error_times_dt() -> None:
    env = arm_env.load(_case_a(0.01))
    step = env.reset()
    total = 0.0
    while not step.last():
        step = env.step(np.zeros(2))
        e = step.observation["q"] - step.observation["q_ref"]
        assert step.reward == -float(e @ e) * env.dt
        total += step.reward
    assert len(env.metrics().to_dict()) > 0 and total < 0.0


def test_out_of_limit_actions_are_clamped_and_counted() -> None:
    base = default_config("panda_arm.xml")
    env = arm_env.load(with_overrides(base, **{"simulation.duration": 0.005, "tuning.auto": False}))
    limits = env.action_spec().maximum
    assert np.all(np.isfinite(limits)) and np.all(limits == env.setup.robot.effort_limits)
    env.reset()
    step = env.step(3.0 * limits)  # accepted, clamped by MuJoCo's ctrlrange
    np.testing.assert_allclose(step.observation["tau_applied"], limits, rtol=1e-12)
    env.step(0.5 * limits)
    assert env.metrics().to_dict()["saturated_samples"] == 1


def test_bad_actions() -> None:
    env = arm_env.load(_case_a(0.01))
    env.reset()
    with pytest.raises(ValueError, match=r"action must have shape \(2,\), got \(3,\)"):
        env.step(np.zeros(3))
    step = env.step(np.array([math.nan, 0.0]))
    assert step.last() and step.discount == 0.0
    metrics = env.metrics().to_dict()
    assert metrics["status"] == "diverged"
    assert "not finite" in metrics["divergence_reason"]
    assert env.step(np.zeros(2)).first()  # the next step starts a new episode


def test_the_observation_names_what_the_scenario_measures() -> None:
    noisy = _case_a(0.01, **{"scenario.noise": {"sigma_q": 1e-3}})
    env = arm_env.load(noisy, seed=4)
    observation = env.reset().observation
    assert list(observation) == [
        "time", "q", "qd", "q_ref", "qd_ref", "qdd_ref", "qdd", "tau_applied", "q_measured",
        "qd_measured",
    ]  # fmt: skip
    assert not np.array_equal(observation["q_measured"], observation["q"])
    assert list(arm_env.load(_case_a(0.01)).observation_spec())[-1] == "tau_applied"


def test_regressor_and_theta_give_the_inverse_dynamics() -> None:
    env = arm_env.load(_case_a(0.01))
    obs = env.reset().observation
    q, qd = obs["q"], obs["qd"]
    y = env.regressor(q, qd, qd, np.zeros(2))
    assert y.shape == (2, len(env.param_names)) == (2, len(env.theta))
    step = env.step(np.array([1.0, -0.5]))  # Y(q, q̇, q̇, q̈) θ = τ applied
    full = env.regressor(q, qd, qd, step.observation["qdd"])
    np.testing.assert_allclose(full @ env.theta, step.observation["tau_applied"], atol=1e-9)


def _configs():
    yield "case_a", _case_a(0.05)
    for model in ("three_link_arm.urdf", "panda_arm.xml"):
        base = default_config(model)
        yield model, with_overrides(base, **{"simulation.duration": 0.05, "tuning.auto": False})


class _Contract(test_utils.EnvironmentTestMixin):
    config: object = None
    setups: ClassVar[dict[str, object]] = {}

    def make_object_under_test(self) -> dm_env.Environment:
        """A fresh env on the class's loaded arm (loading it once per class)."""
        name = type(self).__name__
        if name not in self.setups:
            self.setups[name] = arm_env.load(self.config).setup  # type: ignore[arg-type]
        return arm_env.ArmEnv(self.setups[name])  # type: ignore[arg-type]

    def make_action(self) -> np.ndarray:  # random torques within the limits, seeded
        spec = self.environment.action_spec()
        rng = getattr(self, "rng", None) or np.random.default_rng(0)
        self.rng = rng
        high = np.minimum(spec.maximum, 5.0)  # Case A's arm has no limits (±inf)
        return rng.uniform(-high, high)

    def make_action_sequence(self):  # long enough to reach the end of an episode
        for _ in range(60):
            yield self.make_action()


for _name, _config in _configs():
    _cls = type(
        f"TestContract_{_name.replace('.', '_')}", (_Contract, unittest.TestCase),
        {"config": _config},
    )  # fmt: skip
    globals()[_cls.__name__] = _cls


def test_the_slotine_li_example_runs_against_the_env_alone() -> None:
    path = ROOT / "examples" / "slotine_li.py"
    assert len(path.read_text().splitlines()) <= 80
    spec = importlib.util.spec_from_file_location("slotine_li_example", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    env = arm_env.load(_case_a(0.5))
    arm_env.drive(env, module.SlotineLi())
    metrics = env.metrics()
    assert metrics.status == "ok"
    # It reported a θ̂ that moved: the parameter error is no longer ‖θ‖ (θ̂(0) = 0).
    assert metrics.parameter_error_final < float(np.linalg.norm(env.theta)) - 1e-3


def test_bench_times_an_external_controller(capsys: pytest.CaptureFixture[str]) -> None:
    flags = ["--duration", "0.05", "--repeat", "1", "--json"]
    assert main(["bench", "--controller", "arm_clac.env.external:ZeroTorque", *flags]) == 0
    timing = json.loads(capsys.readouterr().out)
    assert timing["steps"] == 50 and timing["real_time_factor"] > 0.0
    assert set(timing) >= {"env_overhead_us", "bare_step_us", "controller_us"}


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("no_such_module:X", "controller 'no_such_module:X': cannot import 'no_such_module'"),
        ("arm_clac.env.external:Nope",
         "controller 'arm_clac.env.external:Nope': module 'arm_clac.env.external' has no "
         "class 'Nope'"),
        ("ZeroTorque", "controller 'ZeroTorque' must be module:Class"),
    ],
)  # fmt: skip
def test_a_bad_controller_is_one_line(
    spec: str, message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["bench", "--controller", spec, "--duration", "0.05"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"arm-clac bench: error: {message}") and err.count("\n") == 1


del _cls, _name, _config
