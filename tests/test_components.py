"""A memory written in this file runs on the compiled path; a Python override is honoured.

The memory below is the whole recipe of ``docs/ARCHITECTURE.md``: a settings dataclass, a
``step`` kernel, a class registered with ``register_memory`` (by a fixture here, so the other
test files see the built-in registry) — no other file touched.
"""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from dataclasses import dataclass

import numpy as np
import pytest

from arm_clac.comparison import load_config, prepare, run_variant, with_overrides
from arm_clac.controller import CompositeLearningController
from arm_clac.errors import ConfigError
from arm_clac.jit import kernel
from arm_clac.laws import CompositeAdaptiveLaw
from arm_clac.memory import MEMORIES, Memory, SpectralForgetting, register_memory
from arm_clac.memory.lre import BASE_PARAMS, accumulate, lre_views
from arm_clac.paths import experiment
from arm_clac.regressor import PaperRegressor
from arm_clac.simulation import arm_signal_specs, run_closed_loop
from arm_clac.trace import SignalSpec
from arm_clac.variants import build_estimator

RELATIVE = 1e-9
"""Two orders of the same arithmetic agree to this relative tolerance."""

LRE_ROUNDOFF = 1e-10
"""``‖Z − W θ‖`` of exact samples, relative to max(1, λ_max(W)): round-off only."""


@dataclass(frozen=True)
class ConstantConfig:
    """``[estimator.constant]``: the factor kept each period."""

    keep: float = 0.99

    def __post_init__(self) -> None:
        if not 0.0 < self.keep <= 1.0:
            raise ConfigError(f"estimator.constant.keep must be in (0, 1], got {self.keep!r}")


@kernel
def constant_step(state: np.ndarray, params: np.ndarray, phi: np.ndarray, dz: np.ndarray) -> None:
    """``W ← c W + dt Φ Φᵀ``, ``Z ← c Z + dz``."""
    w, z = lre_views(state, params)[:2]
    w *= params[BASE_PARAMS]
    z *= params[BASE_PARAMS]
    accumulate(state, params, phi, dz)


class ConstantForgetting(Memory):
    """Forgetting by a constant factor per period (discrete exponential forgetting)."""

    name = "constant"
    Config = ConstantConfig
    step_kernel = constant_step

    def own_params(self) -> tuple[float, ...]:
        return (self.config.keep,)

    def signals(self) -> list[tuple[SignalSpec, np.ndarray]]:
        """Recorded beside the common signals: the steps taken (a view of the state)."""
        return [(SignalSpec("memory_steps", ("steps",)), lre_views(self.state, self.params)[5][1:])]

    def events(self) -> dict[str, float]:
        return {"constant: 100 steps": 100 * self.dt} if self.steps >= 100 else {}


class CountingSpectral(SpectralForgetting):
    """Spectral forgetting whose Python step also counts its calls (a Python override)."""

    name = "counting_spectral"
    calls = 0

    def step_increment(self, regressor: np.ndarray, z_increment: np.ndarray) -> None:
        type(self).calls += 1
        super().step_increment(regressor, z_increment)


@pytest.fixture(autouse=True)
def constant_memory():
    """The plug-in is registered for this file's tests only (the registry is global)."""
    register_memory(ConstantForgetting)
    yield
    del MEMORIES["constant"]


def _setup(duration: float = 0.3, **changes: object):
    config = load_config(experiment("case_a.toml"))
    return prepare(with_overrides(config, **{"simulation.duration": duration, **changes}))


def test_the_plugin_matches_the_closed_form_of_w_and_z() -> None:
    rng = np.random.default_rng(3)
    p, dt, keep, steps = 4, 0.01, 0.97, 200
    memory = ConstantForgetting(p, dt, ConstantConfig(keep))
    theta = rng.standard_normal(p)
    phis = rng.standard_normal((steps, p, 2))
    for phi in phis:
        memory.step(phi, phi.T @ theta)
    # W(t_N) = Σ_j c^(N−j) dt Φ_j Φ_jᵀ,  Z(t_N) = Σ_j c^(N−j) dt Φ_j Φ_jᵀ θ
    weights = keep ** np.arange(steps - 1, -1, -1)
    w = dt * np.einsum("k,kia,kja->ij", weights, phis, phis)
    np.testing.assert_allclose(memory.W, w, rtol=RELATIVE, atol=0)
    np.testing.assert_allclose(memory.Z, w @ theta, rtol=RELATIVE, atol=LRE_ROUNDOFF)
    np.testing.assert_allclose(memory.eigenvalues, np.linalg.eigvalsh(w), rtol=RELATIVE)
    assert memory.steps == steps and memory.rank == p


def test_the_plugin_runs_compiled_in_an_arm_comparison() -> None:
    setup = _setup(**{"variants": ["constant"], "estimator.constant.keep": 0.995})
    assert "constant" in MEMORIES
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the compiled path warns about nothing
        result = run_variant(setup, "constant")
    metrics = result.metrics
    assert metrics.extra["loop"] == "compiled"
    assert metrics.extra["loop_reason"] is None
    assert metrics.status == "ok"
    # Exact samples: Z = W θ holds to round-off whatever the forgetting (same operator).
    assert metrics.extra["lre_residual_final"] < LRE_ROUNDOFF * max(1.0, metrics.eigenvalue_max)
    assert setup.config.estimator.settings("constant").keep == 0.995
    # What the memory keeps is recorded at every sample, its events marked.
    trace = result.result.trace
    np.testing.assert_array_equal(trace["memory_steps"][:, 0], np.arange(len(trace)))
    assert trace.events["constant: 100 steps"] == pytest.approx(0.1)


def test_a_bad_plugin_setting_is_refused_naming_its_key() -> None:
    with pytest.raises(ConfigError, match=r"estimator\.constant\.keep must be in \(0, 1\]"):
        _setup(**{"variants": ["constant"], "estimator.constant.keep": 1.5})


def test_a_python_override_is_honoured_on_the_python_path() -> None:
    register_memory(CountingSpectral)
    try:
        setup = _setup(0.1, variants=["counting_spectral"])
        CountingSpectral.calls = 0
        with pytest.warns(RuntimeWarning, match=r"CountingSpectral\.step_increment"):
            slow = run_variant(setup, "counting_spectral")
        fast = run_variant(setup, "spectral")
    finally:
        del MEMORIES["counting_spectral"]
    assert slow.metrics.extra["loop"] == "python"
    assert "CountingSpectral.step_increment" in slow.metrics.extra["loop_reason"]
    assert CountingSpectral.calls == len(slow.result.trace) - 1  # every period
    assert fast.metrics.extra["loop"] == "compiled"
    # Same kernels, called one by one: the same run.
    for name in ("q", "theta_hat", "eigenvalues", "tau"):
        np.testing.assert_allclose(
            slow.result.trace[name], fast.result.trace[name], rtol=RELATIVE, atol=1e-12
        )


def test_numba_disabled_runs_the_same_code_as_python(tmp_path) -> None:
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1", "ARM_CLAC_CACHE_DIR": str(tmp_path / "c")}
    code = (
        "from arm_clac.comparison import load_config, prepare, run_variant, with_overrides;"
        "from arm_clac.paths import experiment;"
        "c = with_overrides(load_config(experiment('case_a.toml')),"
        " **{'simulation.duration': 0.02});"
        "r = run_variant(prepare(c), 'spectral');"
        "print(r.metrics.status, r.metrics.extra['loop'], r.result.trace['theta_hat'][-1][0])"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    status, loop, theta0 = out.stdout.split()
    assert (status, loop) == ("ok", "python")
    compiled = run_variant(_setup(0.02), "spectral").result.trace["theta_hat"][-1][0]
    assert float(theta0) == pytest.approx(compiled, rel=RELATIVE)


class CountingLaw(CompositeAdaptiveLaw):
    """The composite law whose Python step also counts its calls."""

    calls = 0

    def step(self, tracking_term: np.ndarray, memory: Memory) -> np.ndarray:
        type(self).calls += 1
        return super().step(tracking_term, memory)


class CountingPaper(PaperRegressor):
    """The paper's regressor whose Python ``__call__`` also counts its calls."""

    calls = 0

    def __call__(self, q: np.ndarray, qd: np.ndarray, v: np.ndarray, vd: np.ndarray) -> np.ndarray:
        type(self).calls += 1
        return super().__call__(q, qd, v, vd)


def _run_with(setup, law_cls=CompositeAdaptiveLaw, regressor=None):
    """Run ``spectral`` with the given law class and regressor (else the setup's)."""
    cfg = setup.config
    p, dt = len(setup.theta_true), cfg.simulation.dt
    memory, _ = build_estimator("spectral", p, dt, cfg.estimator, cfg.adaptive_law)
    law = law_cls(p, dt, cfg.adaptive_law)
    reg = regressor or setup.regressor
    controller = CompositeLearningController(
        reg, setup.reference(), memory, law, cfg.controller, dt
    )
    robot = setup.robot
    return run_closed_loop(
        robot.mj_model, robot.mj_qpos_index, robot.mj_dof_index,
        np.array([robot.mj_model.joint(j).id for j in robot.joint_names]), controller,
        setup.theta_true, setup.q0, setup.qd0, cfg.simulation, cfg.divergence,
        arm_signal_specs(robot.joint_names, setup.param_names),
    )  # fmt: skip


@pytest.mark.parametrize("part", ["law", "regressor"])
def test_a_law_or_regressor_override_is_never_bypassed(part: str) -> None:
    setup = _setup(0.05)
    CountingLaw.calls = CountingPaper.calls = 0
    with pytest.warns(RuntimeWarning, match="Counting"):
        if part == "law":
            slow = _run_with(setup, law_cls=CountingLaw)
        else:
            slow = _run_with(setup, regressor=CountingPaper(setup.robot))
    fast = _run_with(setup)
    assert (slow.loop, fast.loop) == ("python", "compiled")
    assert (CountingLaw.calls if part == "law" else CountingPaper.calls) == len(slow.trace) - (
        1 if part == "law" else 0
    )
    np.testing.assert_allclose(slow.trace["q"], fast.trace["q"], rtol=RELATIVE, atol=1e-12)


@pytest.mark.parametrize("name", ["bounded_gain", "history_stack", "interval_excitation"])
def test_what_a_shipped_memory_keeps_is_recorded(name: str) -> None:
    setup = _setup(0.3, variants=[name])
    result = run_variant(setup, name)
    p = len(setup.theta_true)
    memory, _ = build_estimator(name, p, 1e-3, setup.config.estimator, setup.config.adaptive_law)
    trace = result.result.trace
    assert memory.signals(), name
    for spec, _ in memory.signals():
        assert trace[spec.name].shape == (len(trace), spec.width)
        assert np.all(np.isfinite(trace[spec.name]))
    if name == "history_stack":
        assert trace["stack_size"][-1, 0] > 0
    if name == "interval_excitation":
        switches = trace["switches"][:, 0]
        assert switches[-1] >= 1 and np.all(np.diff(switches) >= 0)
        assert trace.events["kept window ends"] <= trace.time[-1]
