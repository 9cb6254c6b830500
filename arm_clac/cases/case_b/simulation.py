"""Case B's simulation: the plant, its regressor φ(x) and the closed-loop runs (no I/O).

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
from dataclasses import dataclass

import numpy as np

from arm_clac.cases.case_b.config import N_PARAMS, N_STATES, CaseBConfig
from arm_clac.metrics import RunMetrics, summarize_run
from arm_clac.ode import rk4
from arm_clac.trace import SignalSpec, Trace, TraceBuffer
from arm_clac.variants import build_estimator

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
        N_STATES,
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
