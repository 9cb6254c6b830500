"""Case B of the paper (§IV-B): a first-order system under sufficient and partial excitation.

Plant (paper eqs. model, simu_1), ``x ∈ R³``, ``θ ∈ R³``::

    ẋ = f(x) + u + φ(x)ᵀ θ,   f = [x1, x2, sin x3],
    φ(x) = [[x2, x1, x2²], [x1, x2, x1²], [sin x2, sin x1, x3²]]   (p × n, rows: parameters)

so ``(φᵀθ)_1 = θ1 x2 + θ2 x1 + θ3 sin x2`` etc. Controller (eqs. CE, adaptive-law)::

    e = x − x_r,   x_r = [sin t, sin t, cos t],
    u = −k_e e − f(x) − φ(x)ᵀ θ̂ + ẋ_r,
    θ̂' = γ φ(x) e + γ k_θ (Z − W θ̂) − μ W⊥ θ̂.

The tracking term's sign ``+γ φ e`` is the Lyapunov one for this plant: ``ė = −k_e e + φᵀθ̃``
and ``V = ½eᵀe + ½γ⁻¹θ̃ᵀθ̃`` give ``V̇ = −k_e‖e‖² + θ̃ᵀ(φ e − γ⁻¹θ̂')`` (θ̃ = θ − θ̂), so
the cross term cancels with ``θ̂' = γ φ e`` (it is the arm's Table IV that has a wrong sign).

Sampled-data implementation, period ``dt`` (the paper's 1 ms): at ``t_k`` the controller
reads ``x_k``, computes ``u_k`` (held over the period) and updates θ̂ with the LRE's
``Z_k, W_k`` (explicit or semi-implicit); the plant is integrated from ``t_k`` to ``t_{k+1}``
by ``plant_substeps`` RK4 steps with ``u_k`` held (local error O(dt⁵)); then the LRE takes
Remark 1's increment ``φ(x_k)[(x_{k+1} − x_k) − (f(x_k) + u_k) dt]`` — no ẋ is used.

B.I ``x(0) = [.5, 1.5, .5]``: rank φ(x(0)) = 3, θ̂ → θ. B.II ``x(0) = [2, 2, .5]``:
x1 ≡ x2 for all t, N[W] = span{[1, −1, 0]}, and θ̂ → θ − Proj(θ̃(0), N[W]) = [1.5, 1.5, −1]
(eq. simu_eq_1).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from arm_clac import cases
from arm_clac.laws import AdaptiveLawConfig
from arm_clac.cases import check_ode_settings
from arm_clac.config import (
    check_finite,
    check_positive,
    from_mapping,
)
from arm_clac.errors import ConfigError
from arm_clac.metrics import RunMetrics, summarize_run
from arm_clac.ode import rk4
from arm_clac.trace import SignalSpec, Trace, TraceBuffer
from arm_clac.variants import EstimatorConfig, build_estimator, check_variant

N_STATES = 3
N_PARAMS = 3

SIGNALS: tuple[SignalSpec, ...] = (
    SignalSpec("x", ("x1", "x2", "x3"), "", "plant state x"),
    SignalSpec(
        "x_ref", ("x1_ref", "x2_ref", "x3_ref"), "", "reference x_r = [sin t, sin t, cos t]"
    ),
    SignalSpec("e", ("e1", "e2", "e3"), "", "tracking error e = x − x_r"),
    SignalSpec("u", ("u1", "u2", "u3"), "", "control input u (held over the period)"),
    SignalSpec("theta_hat", ("θ̂1", "θ̂2", "θ̂3"), "", "parameter estimate θ̂"),
    SignalSpec("theta_true", ("θ1", "θ2", "θ3"), "", "true parameters θ"),
    SignalSpec("eigenvalues", ("λ1", "λ2", "λ3"), "", "eigenvalues of W, ascending"),
    SignalSpec("rank", ("rank W",), "", "number of eigenvalues of W ≥ ε"),
    SignalSpec(
        "lyapunov",
        ("½eᵀe", "½eᵀe + θ̃ₑᵀθ̃ₑ/(2γ)"),
        "",
        "tracking part ½eᵀe, and the paper's V_e (eq. Ve) with θ̃_e = Proj(θ̃, R[W])",
    ),
)
"""Signals recorded per run (every control step, t = 0 … duration)."""


def _default_law() -> AdaptiveLawConfig:
    return AdaptiveLawConfig(gamma=0.05, k_theta=50.0, mu=5.0)


@dataclass(frozen=True)
class CaseBConfig:
    """Every setting of Case B (defaults: the paper's values; ``experiments/case_b.toml``).

    Attributes:
        experiment: Always ``"case_b"`` (lets a generic runner dispatch a TOML file).
        duration: Simulated time per run [s] (paper: 40 s).
        dt: Control and sampling period [s] (paper: 1 ms).
        plant_substeps: RK4 steps of the plant per control period (u held).
        variant: LRE variant (paper: ``"spectral"``).
        k_e: Feedback gain k_e [1/s].
        theta: True parameters θ.
        theta_hat0: Initial estimate θ̂(0).
        run_names: Names of the runs, in order.
        initial_states: x(0) of each run (same order as ``run_names``).
        divergence_bound: A run is stopped and marked diverged when ``‖x‖₁ + ‖θ̂‖₁``
            exceeds this or becomes non-finite.
        adaptive_law: γ, k_θ, μ and the θ̂ discretisation.
        estimator: σ_min, σ_max, ε and the other variants' parameters.
    """

    experiment: Literal["case_b"] = "case_b"
    duration: float = 40.0
    dt: float = 0.001
    plant_substeps: int = 1
    variant: str = "spectral"
    k_e: float = 5.0
    theta: tuple[float, float, float] = (1.0, 2.0, -1.0)
    theta_hat0: tuple[float, float, float] = (0.5, 0.5, 0.5)
    run_names: tuple[str, ...] = ("B.I", "B.II")
    initial_states: tuple[tuple[float, float, float], ...] = ((0.5, 1.5, 0.5), (2.0, 2.0, 0.5))
    divergence_bound: float = 1e6
    adaptive_law: AdaptiveLawConfig = field(default_factory=_default_law)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)

    def __post_init__(self) -> None:
        check_ode_settings(
            self.experiment, "case_b", self.duration, self.dt, self.plant_substeps, self.variant
        )
        check_positive("k_e", self.k_e)
        for name in ("theta", "theta_hat0"):
            vec = getattr(self, name)
            if len(vec) != N_PARAMS:
                raise ConfigError(f"{name} must have {N_PARAMS} entries, got {len(vec)}")
            for i, v in enumerate(vec):
                check_finite(f"{name}[{i}]", v)
        if not self.run_names:
            raise ConfigError("run_names must name at least one run")
        if len(set(self.run_names)) != len(self.run_names) or not all(self.run_names):
            raise ConfigError(f"run_names must be distinct and non-empty, got {self.run_names}")
        if len(self.initial_states) != len(self.run_names):
            raise ConfigError(
                f"initial_states must have one entry per run ({len(self.run_names)}), "
                f"got {len(self.initial_states)}"
            )
        for r, x0 in enumerate(self.initial_states):
            if len(x0) != N_STATES:
                raise ConfigError(f"initial_states[{r}] must have {N_STATES} entries")
            for i, v in enumerate(x0):
                check_finite(f"initial_states[{r}][{i}]", v)
        check_positive("divergence_bound", self.divergence_bound)
        if not isinstance(self.adaptive_law, AdaptiveLawConfig):
            raise ConfigError("adaptive_law must be an AdaptiveLawConfig")
        if not isinstance(self.estimator, EstimatorConfig):
            raise ConfigError("estimator must be an EstimatorConfig")
        # Variant-specific limits that depend on dt (e.g. uniform: β·dt < 1).
        check_variant(self.variant, self.estimator, self.dt)

    @property
    def n_steps(self) -> int:
        """Number of control periods per run: ``round(duration / dt)``."""
        return max(1, round(self.duration / self.dt))


def config_from_mapping(data: Mapping[str, Any], where: str = "") -> CaseBConfig:
    """Build a :class:`CaseBConfig` from a parsed TOML mapping (missing keys: defaults).

    Raises:
        ConfigError: unknown keys, wrong types or invalid values (naming the key).
    """
    return from_mapping(CaseBConfig, data, where)


@dataclass(frozen=True)
class CaseBRun:
    """The outcome of one Case B run.

    Attributes:
        name: Run name (e.g. ``"B.I"``).
        initial_state: x(0).
        trace: Recorded signals (see :data:`SIGNALS`).
        excitation_matrix: W at the last sample.
        lre_vector: Z at the last sample.
        null_space: (p, p − rank) orthonormal basis of N[W] at the last sample (λ < ε).
        metrics: The common metrics of the run.
    """

    name: str
    initial_state: tuple[float, float, float]
    trace: Trace
    excitation_matrix: np.ndarray
    lre_vector: np.ndarray
    null_space: np.ndarray
    metrics: RunMetrics


def _reference(t: float) -> tuple[float, float, float, float, float, float]:
    s, c = math.sin(t), math.cos(t)
    return s, s, c, c, c, -s  # x_r, ẋ_r


def _plant_rate(
    x1: float,
    x2: float,
    x3: float,
    _t: float,
    u: tuple[float, float, float],
    th: tuple[float, ...],
) -> tuple[float, float, float]:
    """ẋ = f(x) + u + φ(x)ᵀθ."""
    s1, s2 = math.sin(x1), math.sin(x2)
    return (
        x1 + u[0] + th[0] * x2 + th[1] * x1 + th[2] * s2,
        x2 + u[1] + th[0] * x1 + th[1] * x2 + th[2] * s1,
        math.sin(x3) + u[2] + th[0] * x2 * x2 + th[1] * x1 * x1 + th[2] * x3 * x3,
    )


def regressor(x: np.ndarray) -> np.ndarray:
    """φ(x) of Case B, (p, n) = (3, 3), rows: parameters (paper eq. simu_1)."""
    x1, x2, x3 = (float(v) for v in x)
    return np.array([[x2, x1, x2 * x2], [x1, x2, x1 * x1], [math.sin(x2), math.sin(x1), x3 * x3]])


def simulate_run(config: CaseBConfig, name: str, initial_state: tuple[float, ...]) -> CaseBRun:
    """Simulate one closed-loop run of Case B (pure: depends on its arguments only).

    Args:
        config: The validated settings.
        name: Run name.
        initial_state: x(0).

    Returns:
        The run's trace, final LRE state and metrics. A divergence stops the run and is
        recorded (``metrics.status == "diverged"``), never raised.
    """
    dt, n_steps = config.dt, config.n_steps
    law_cfg = config.adaptive_law
    theta = tuple(float(v) for v in config.theta)
    theta_arr = np.array(theta)
    lre, law = build_estimator(
        config.variant,
        N_PARAMS,
        dt,
        config.estimator,
        law_cfg,
        np.array(config.theta_hat0, dtype=float),
    )
    th_hat = law.theta_hat
    buf = TraceBuffer(dt, n_steps + 1, SIGNALS)
    rec = buf.arrays
    rec["theta_true"][:] = theta_arr
    rec_x, rec_xr, rec_e, rec_u = rec["x"], rec["x_ref"], rec["e"], rec["u"]
    rec_th, rec_lam, rec_rank, rec_v = (
        rec["theta_hat"],
        rec["eigenvalues"],
        rec["rank"],
        rec["lyapunov"],
    )
    k_e, gamma, h = config.k_e, law_cfg.gamma, dt / config.plant_substeps
    n_sub = config.plant_substeps
    bound = config.divergence_bound
    x: tuple[float, float, float] = (
        float(initial_state[0]),
        float(initial_state[1]),
        float(initial_state[2]),
    )
    e = np.empty(N_STATES)
    u_vec = np.empty(N_STATES)
    phi = np.empty((N_PARAMS, N_STATES))
    known = np.empty(N_STATES)
    dx = np.empty(N_STATES)
    divergence_time: float | None = None
    divergence_reason: str | None = None
    n_samples = n_steps + 1
    start = time.perf_counter()
    for k in range(n_steps + 1):
        t = k * dt
        x1, x2, x3 = x
        r1, r2, r3, rd1, rd2, rd3 = _reference(t)
        s1, s2, s3 = math.sin(x1), math.sin(x2), math.sin(x3)
        phi[0, 0], phi[0, 1], phi[0, 2] = x2, x1, x2 * x2
        phi[1, 0], phi[1, 1], phi[1, 2] = x1, x2, x1 * x1
        phi[2, 0], phi[2, 1], phi[2, 2] = s2, s1, x3 * x3
        e1, e2, e3 = x1 - r1, x2 - r2, x3 - r3
        e[0], e[1], e[2] = e1, e2, e3
        a1, a2, a3 = th_hat
        # u = −k_e e − f − φᵀθ̂ + ẋ_r
        u = (
            -k_e * e1 - x1 - (a1 * x2 + a2 * x1 + a3 * s2) + rd1,
            -k_e * e2 - x2 - (a1 * x1 + a2 * x2 + a3 * s1) + rd2,
            -k_e * e3 - s3 - (a1 * x2 * x2 + a2 * x1 * x1 + a3 * x3 * x3) + rd3,
        )
        u_vec[0], u_vec[1], u_vec[2] = u
        rec_x[k] = x
        rec_xr[k] = (r1, r2, r3)
        rec_e[k] = e
        rec_u[k] = u_vec
        rec_th[k] = th_hat
        rec_lam[k] = lre.eigenvalues
        rec_rank[k, 0] = lre.rank
        v_track = 0.5 * (e1 * e1 + e2 * e2 + e3 * e3)
        te = lre.project_excited(theta_arr - th_hat)
        rec_v[k] = (v_track, v_track + float(te @ te) / (2.0 * gamma))
        if k == n_steps:
            break
        law.step(gamma * (phi @ e), lre)
        x_next = rk4(_plant_rate, x, 0.0, h, n_sub, u, theta)
        # A sum propagates NaN (Python's max() would skip a NaN that is not first).
        size = abs(x_next[0]) + abs(x_next[1]) + abs(x_next[2]) + float(np.abs(th_hat).sum())
        if not size <= bound:  # also catches NaN
            divergence_time = (k + 1) * dt
            divergence_reason = f"‖x‖₁ + ‖θ̂‖₁ exceeded {bound:g} (or became non-finite)"
            n_samples = k + 1
            break
        # Remark 1: ΔZ = φ(x_k)[(x_{k+1} − x_k) − (f(x_k) + u_k) dt]
        known[0], known[1], known[2] = x1 + u[0], x2 + u[1], s3 + u[2]
        dx[0], dx[1], dx[2] = x_next[0] - x1, x_next[1] - x2, x_next[2] - x3
        dx -= dt * known
        lre.step_increment(phi, phi @ dx)
        x = x_next
    wall = time.perf_counter() - start
    trace = buf.finish(n_samples)
    w_final = lre.W.copy()
    null = lre.eigenvectors[:, lre.eigenvalues < config.estimator.rank_threshold]
    theta_tilde = theta_arr - trace["theta_hat"][-1]
    theta_tilde0 = theta_arr - np.array(config.theta_hat0)
    unexcited_error = null @ (null.T @ theta_tilde)
    t_end = float(trace.time[-1])
    last = trace.time >= t_end - 10.0
    metrics = summarize_run(
        time=trace.time,
        tracking_error=trace["e"],
        eigenvalues=trace["eigenvalues"],
        excitation_matrix_final=w_final,
        theta_true=theta_arr,
        theta_hat_final=trace["theta_hat"][-1],
        threshold=config.estimator.rank_threshold,
        wall_time=wall,
        divergence_time=divergence_time,
        divergence_reason=divergence_reason,
        extra={
            "initial_state": [float(v) for v in initial_state],
            "variant": config.variant,
            "eigenvalues_final": trace["eigenvalues"][-1].tolist(),
            "null_space_final": _canonical_basis(null).T.tolist(),
            "unexcited_parameter_error": unexcited_error.tolist(),
            # Paper eq. simu_eq_1: θ̂_∞ = θ − Proj(θ̃(0), N[W]) with the final null space.
            "theta_hat_predicted": (theta_arr - null @ (null.T @ theta_tilde0)).tolist(),
            "tracking_error_max_last_10s": float(np.abs(trace["e"][last]).max()),
            "lre_residual_final": float(np.linalg.norm(lre.Z - w_final @ theta_arr)),
        },
    )
    return CaseBRun(
        name=name,
        initial_state=tuple(float(v) for v in initial_state),  # type: ignore[arg-type]
        trace=trace,
        excitation_matrix=w_final,
        lre_vector=lre.Z.copy(),
        null_space=null.copy(),
        metrics=metrics,
    )


def _canonical_basis(basis: np.ndarray) -> np.ndarray:
    """Flip each basis column so its first entry of magnitude > 1e-8 is positive."""
    if basis.size == 0:
        return basis
    idx = np.argmax(np.abs(basis) > 1e-8, axis=0)
    signs = np.sign(basis[idx, np.arange(basis.shape[1])])
    return basis * signs


def simulate_case_b(config: CaseBConfig) -> dict[str, CaseBRun]:
    """Simulate every run of the config (B.I and B.II by default), in order. No I/O."""
    return {
        name: simulate_run(config, name, x0)
        for name, x0 in zip(config.run_names, config.initial_states, strict=True)
    }


def _panels() -> list[Any]:
    from arm_clac.figures import Panel

    panels = [
        Panel(("x",), ("x_ref",), components=(i,), ylabel=f"x{i + 1}", title=f"state x{i + 1}")
        for i in range(N_STATES)
    ]
    panels += [
        Panel(("theta_hat",), ("theta_true",), components=(i,), ylabel=f"θ̂{i + 1}",
              title=f"estimate θ̂{i + 1} (dashed: θ{i + 1})")
        for i in range(N_PARAMS)
    ]  # fmt: skip
    panels += [
        Panel(("u",), ylabel="u", title="control input u"),
        Panel(("eigenvalues",), components=(0, N_PARAMS - 1), ylabel="λ(W)",
              title="λ_min(W), λ_max(W)"),
        Panel(("lyapunov",), ylabel="V", title="Lyapunov functions", log_scale=True),
    ]  # fmt: skip
    return panels


def figure_name(run_name: str) -> str:
    """File name of a run's PNG figure: ``case_b_<run>.png`` with ``.`` → ``_``."""
    return cases.figure_name("case_b", run_name)


def run_case_b(config: CaseBConfig, out_dir: Path) -> dict[str, Any]:
    """Run Case B and write its outputs into the existing folder ``out_dir``.

    Writes ``metrics.json`` (common schema, experiment ``"case_b"``), ``case_b.rrd`` (every
    run), one PNG per run (the paper's Figs. 10–11 layout) and ``config.toml`` (the
    resolved config).

    Args:
        config: The validated settings.
        out_dir: Existing, writable folder (e.g. the staging folder of
            :func:`arm_clac.outputs.staged_output`).

    Returns:
        The object written to ``metrics.json``.
    """
    runs = simulate_case_b(config)
    return cases.write_ode_outputs(
        out_dir,
        "case_b",
        config,
        {
            name: (
                run.trace,
                run.metrics,
                f"Case {name}: x(0) = {list(run.initial_state)}, {config.variant} LRE",
            )
            for name, run in runs.items()
        },
        [("x", "x_ref"), "e", "u", ("theta_hat", "theta_true"), "eigenvalues", "rank", "lyapunov"],
        _panels(),
        dt=config.dt,
        duration=config.n_steps * config.dt,
    )
