"""Case C's simulation: the plant, the recorded signals and the closed-loop runs (no I/O).

Plant (paper eq. simu_model), ``x ∈ R³``, scalar ``u``::

    ẋ1 = x2 + ψ1(x1) + d1(t),   ψ1 = 0.1 x1² + 0.5 sin x1,   d1 = 0.05 sin 2t,
    ẋ2 = x3 + ψ2(x2) + d2(t),   ψ2 = 0.1 x2² + 0.5 cos x2,   d2 = 0.05 cos 3t,
    ẋ3 = u  + ψ3(x3) + d3(t),   ψ3 = 0.1 x3² + 0.5 sin x3,   d3 = 0.05 sin 4t,

``f_j = 0``, reference ``x_r = sin t``, ``x(0) = [0.1, 0.9, 0.1]``, ``θ̂(0) = 0``. The RBF
network ``ψ_j ≈ φ_jᵀ θ_j*``, its compact form ``Φ = blockdiag(φ1, φ2, φ3)`` and the ideal
weights θ* of the metrics are in :mod:`arm_clac.cases.rbf`; the dynamic surface control
(Table III) and the sign check of its ``dsc_coupling`` are in :mod:`arm_clac.cases.dsc`.

Weight updates: C.I ``θ̂' = γ Φ z − σ θ̂`` (σ-modification), C.II ``θ̂' = γ Φ z + γ k_θ
(Z − W θ̂) − μ W⊥ θ̂`` with the registered ``spectral`` LRE (eqs. Zh, Wh) fed by Remark 1's
increment (no ẋ)::

    ΔZ = Φ(x_k) [(x_{k+1} − x_k) − F(x_k, u_k) dt],    ΔW = dt Φ(x_k) Φ(x_k)ᵀ.

Sampled-data implementation, period ``dt`` (1 ms): at ``t_k`` the controller reads
``x_k``, computes ``z, α, u_k`` (u held over the period) and updates θ̂ (forward Euler for
C.I; the shared :class:`~arm_clac.laws.CompositeAdaptiveLaw` for C.II) and ᾱ
(exact zero-order hold of ``ᾱ̇ = ι((α + c z/ι) − ᾱ)``, the shared
:class:`~arm_clac.filters.LowPassFilter`); the plant is integrated to ``t_{k+1}`` by
``plant_substeps`` RK4 steps with ``u_k`` held (``d_j(t)`` evaluated inside RK4); then the
LRE takes the increment above. The left-rectangle ``x_{j+1,k} dt`` of ``∫x_{j+1}`` biases
ΔZ by ``≈ dt²/2·ẋ_{j+1}`` per step, small next to the disturbances (0.05).

C.I runs the same LRE as a passive monitor (it does not enter the C.I update), so both
runs report W's eigenvalues and the excited/unexcited split with one definition.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from arm_clac.cases.case_c.config import CaseCConfig
from arm_clac.cases.dsc import COUPLINGS, initial_filter_state, surface_control
from arm_clac.cases.rbf import (
    N_STATES,
    IdealWeights,
    block_regressor,
    rbf_features,
)
from arm_clac.errors import ConfigError
from arm_clac.filters import LowPassFilter, substitution_increment
from arm_clac.memory import Memory
from arm_clac.metrics import RunMetrics, summarize_run
from arm_clac.ode import rk4
from arm_clac.trace import SignalSpec, Trace, TraceBuffer
from arm_clac.variants import build_estimator

RUNS: dict[str, str] = {"C.I": "sigma-modification", "C.II": "composite"}
"""Run name → weight update law, in run order (paper Cases C.I and C.II)."""


# -- plant ----------------------------------------------------------------------------------


def _rate(
    x1: float, x2: float, x3: float, t: float, u: float, amp: tuple[float, float, float]
) -> tuple[float, float, float]:
    """ẋ in the argument order of :func:`arm_clac.ode.rk4`."""
    return (
        x2 + 0.1 * x1 * x1 + 0.5 * math.sin(x1) + amp[0] * math.sin(2.0 * t),
        x3 + 0.1 * x2 * x2 + 0.5 * math.cos(x2) + amp[1] * math.cos(3.0 * t),
        u + 0.1 * x3 * x3 + 0.5 * math.sin(x3) + amp[2] * math.sin(4.0 * t),
    )


def plant_rate(
    x: np.ndarray, u: float, t: float, amplitudes: tuple[float, float, float] = (0.05,) * 3
) -> np.ndarray:
    """ẋ of the plant (paper eq. simu_model): ``[x2 + ψ1 + d1, x3 + ψ2 + d2, u + ψ3 + d3]``.

    Args:
        x: (3,) state.
        u: Control input.
        t: Time [s] (for the disturbances d_j(t)).
        amplitudes: Disturbance amplitudes ``(A1, A2, A3)``.

    Returns:
        (3,) state derivative.
    """
    return np.array(_rate(float(x[0]), float(x[1]), float(x[2]), t, float(u), amplitudes))


# -- simulation -----------------------------------------------------------------------------


def signal_specs(n_params: int) -> tuple[SignalSpec, ...]:
    """Signals recorded per run (every control step, t = 0 … duration)."""
    return (
        SignalSpec("x", ("x1", "x2", "x3"), "", "plant state x"),
        SignalSpec("x_ref", ("x_r",), "", "reference x_r = sin t"),
        SignalSpec("z", ("z1", "z2", "z3"), "", "error surfaces z_j (z1 = x1 − x_r)"),
        SignalSpec("u", ("u",), "", "control input u (held over the period)"),
        SignalSpec("alpha_bar", ("ᾱ1", "ᾱ2"), "", "DSC filter states ᾱ_j"),
        SignalSpec("psi_hat", ("ψ̂1", "ψ̂2", "ψ̂3"), "", "network outputs ψ̂_j = φ_jᵀθ̂_j"),
        SignalSpec("psi", ("ψ1", "ψ2", "ψ3"), "", "true unknown functions ψ_j(x_j)"),
        SignalSpec("psi_error", ("ψ̃1", "ψ̃2", "ψ̃3"), "", "ψ̂_j − ψ_j"),
        SignalSpec("theta_hat", tuple(f"θ̂{i + 1}" for i in range(n_params)), "", "weights θ̂"),
        SignalSpec(
            "eigenvalues",
            tuple(f"λ{i + 1}" for i in range(n_params)),
            "",
            "eigenvalues of W, ascending",
        ),
        SignalSpec("rank", ("rank W",), "", "number of eigenvalues of W ≥ ε"),
    )


@dataclass(frozen=True)
class CaseCRun:
    """The outcome of one Case C run.

    Attributes:
        name: Run name (``"C.I"`` or ``"C.II"``).
        law: ``"sigma-modification"`` or ``"composite"``.
        trace: Recorded signals (see :func:`signal_specs`).
        excitation_matrix: W at the last sample.
        lre_vector: Z at the last sample.
        max_step_growth: ``dt · max_k λ_max(Φ_k Φ_kᵀ)``, the most one sample can add to an
            eigenvalue of W (the σ_max bound's tolerance).
        metrics: The common metrics of the run.
        estimator: The LRE object of the run (built by
            :func:`~arm_clac.variants.build_estimator`, in its final state).
    """

    name: str
    law: str
    trace: Trace
    excitation_matrix: np.ndarray
    lre_vector: np.ndarray
    max_step_growth: float
    metrics: RunMetrics
    estimator: Memory


def simulate_run(config: CaseCConfig, name: str, ideal: IdealWeights | None = None) -> CaseCRun:
    """Simulate one closed-loop run of Case C (pure: depends on its arguments only).

    Args:
        config: The validated settings.
        name: ``"C.I"`` (σ-modification) or ``"C.II"`` (composite law with the LRE).
        ideal: θ* for the metrics (default: ``config.ideal_weights()``).

    Returns:
        The run's trace, final LRE state and metrics. A divergence stops the run and is
        recorded (``metrics.status == "diverged"``), never raised.

    Raises:
        ConfigError: ``name`` is not a key of :data:`RUNS`.
    """
    if name not in RUNS:
        raise ConfigError(f"unknown run {name!r}; choose one of: {', '.join(RUNS)}")
    law_name = RUNS[name]
    composite = law_name == "composite"
    ideal = ideal if ideal is not None else config.ideal_weights()
    dt, n_steps, n, pj, p = (
        config.dt,
        config.n_steps,
        N_STATES,
        config.n_centres,
        config.n_params,
    )
    gains, iota, coupling = config.gains, config.filter_gain, config.dsc_coupling
    c_filter = COUPLINGS[coupling][1]
    gamma, sigma = config.adaptive_law.gamma, config.sigma_modification
    amp = config.disturbance_amplitudes
    h = dt / config.plant_substeps
    n_sub = config.plant_substeps
    bound = config.divergence_bound
    centres = np.asarray(config.rbf_centres, dtype=float)

    lre, law = build_estimator(
        config.variant, p, dt, config.estimator, config.adaptive_law, np.array(config.theta_hat0), n
    )
    th = law.theta_hat  # C.I updates the same array with its own law
    th_blocks = th.reshape(n, pj)
    feats = np.empty((n, pj))
    phi = np.zeros((p, n))
    buf = TraceBuffer(dt, n_steps + 1, signal_specs(p))
    rec = buf.arrays
    rec_x, rec_xr, rec_z, rec_u = rec["x"], rec["x_ref"], rec["z"], rec["u"]
    rec_ab, rec_ph, rec_ps, rec_pe = rec["alpha_bar"], rec["psi_hat"], rec["psi"], rec["psi_error"]
    rec_th, rec_lam, rec_rank = rec["theta_hat"], rec["eigenvalues"], rec["rank"]

    x0, x1, x2 = (float(v) for v in config.initial_state)
    x: tuple[float, float, float] = (x0, x1, x2)
    x_arr, x_next_arr = np.array(x), np.empty(n)
    rbf_features(x_arr, centres, config.rbf_width, config.rbf_input, out=feats)
    psi_hat = np.einsum("jl,jl->j", feats, th_blocks)
    alpha_filter = LowPassFilter(
        iota, dt, n - 1, initial_filter_state(0.0, x, psi_hat, gains, iota, coupling)
    )
    alpha_bar = alpha_filter.value
    z_arr, known, target = np.empty(n), np.empty(n), np.empty(n - 1)
    psi = np.empty(n)
    growth = 0.0
    divergence_time: float | None = None
    divergence_reason: str | None = None
    n_samples = n_steps + 1
    start = time.perf_counter()
    for k in range(n_steps + 1):
        t = k * dt
        x_arr[:] = x
        rbf_features(x_arr, centres, config.rbf_width, config.rbf_input, out=feats)
        block_regressor(feats, out=phi)
        np.einsum("jl,jl->j", feats, th_blocks, out=psi_hat)
        sc = surface_control(t, x, alpha_bar, psi_hat, gains, iota, coupling)
        u = sc.u
        z_arr[:] = sc.z
        psi[0] = 0.1 * x[0] * x[0] + 0.5 * math.sin(x[0])
        psi[1] = 0.1 * x[1] * x[1] + 0.5 * math.cos(x[1])
        psi[2] = 0.1 * x[2] * x[2] + 0.5 * math.sin(x[2])
        rec_x[k] = x
        rec_xr[k, 0] = math.sin(t)
        rec_z[k] = z_arr
        rec_u[k, 0] = u
        rec_ab[k] = alpha_bar
        rec_ph[k] = psi_hat
        rec_ps[k] = psi
        np.subtract(psi_hat, psi, out=rec_pe[k])
        rec_th[k] = th
        rec_lam[k] = lre.eigenvalues
        rec_rank[k, 0] = lre.rank
        if k == n_steps:
            break
        # γ Φ z = γ [φ1 z1; φ2 z2; φ3 z3]
        tracking = (feats * z_arr[:, None]).reshape(p)
        tracking *= gamma
        if composite:
            law.step(tracking, lre)
        else:  # C.I: θ̂' = γ Φ z − σ θ̂ (forward Euler)
            tracking -= sigma * th
            tracking *= dt
            th += tracking
        for j in range(n - 1):  # ᾱ̇ = ι((α + c z/ι) − ᾱ), exact ZOH
            target[j] = sc.alpha[j] + c_filter * sc.z[j] / iota
        alpha_filter.update(target)
        x_next = rk4(_rate, x, t, h, n_sub, u, amp)
        size = max(
            abs(x_next[0]),
            abs(x_next[1]),
            abs(x_next[2]),
            abs(u),
            abs(float(alpha_bar[0])),
            abs(float(alpha_bar[1])),
            float(th.max()),
            -float(th.min()),
        )
        # max() skips a NaN that is not its first argument; a sum propagates NaN and inf.
        total = sum(x_next) + u + float(alpha_bar.sum()) + float(th.sum())
        if not (size <= bound and math.isfinite(total)):
            divergence_time = (k + 1) * dt
            divergence_reason = f"|x|, |u|, |ᾱ| or |θ̂| exceeded {bound:g} (or non-finite)"
            n_samples = k + 1
            break
        # Remark 1: ΔZ = Φ(x_k)[(x_{k+1} − x_k) − F(x_k, u_k) dt], F = [x2, x3, u]
        known[0], known[1], known[2] = x[1], x[2], u
        x_next_arr[:] = x_next
        lre.step_increment(phi, substitution_increment(phi, x_arr, x_next_arr, known, dt))
        # λ_max(ΦΦᵀ) = max_j ‖φ_j‖² (the columns of Φ are orthogonal)
        step_growth = dt * float(np.einsum("jl,jl->j", feats, feats).max())
        if step_growth > growth:
            growth = step_growth
        x = x_next
    wall = time.perf_counter() - start
    trace = buf.finish(n_samples)
    return CaseCRun(
        name=name,
        law=law_name,
        trace=trace,
        excitation_matrix=lre.W.copy(),
        lre_vector=lre.Z.copy(),
        max_step_growth=growth,
        metrics=_metrics(config, trace, lre.W.copy(), ideal, law_name, growth, wall,
                         divergence_time, divergence_reason),
        estimator=lre,
    )  # fmt: skip


def _metrics(
    config: CaseCConfig,
    trace: Trace,
    w_final: np.ndarray,
    ideal: IdealWeights,
    law_name: str,
    growth: float,
    wall: float,
    divergence_time: float | None,
    divergence_reason: str | None,
) -> RunMetrics:
    t = trace.time
    half = t >= 0.5 * t[-1]
    psi_err = trace["psi_error"][half]
    lo, hi = config.ideal_weight_interval
    x = trace["x"]
    return summarize_run(
        time=t,
        tracking_error=trace["z"][:, :1],
        eigenvalues=trace["eigenvalues"],
        excitation_matrix_final=w_final,
        theta_true=ideal.theta,
        theta_hat_final=trace["theta_hat"][-1],
        threshold=config.estimator.rank_threshold,
        wall_time=wall,
        divergence_time=divergence_time,
        divergence_reason=divergence_reason,
        extra={
            "law": law_name,
            "variant": config.variant,
            "lre_feeds_update": law_name == "composite",
            "psi_estimation_rms": np.sqrt(np.mean(psi_err * psi_err, axis=0)).tolist(),
            "max_abs_state": np.abs(x).max(axis=0).tolist(),
            "max_abs_input": float(np.abs(trace["u"]).max()),
            "max_abs_weight": float(np.abs(trace["theta_hat"]).max()),
            "states_within_ideal_interval": bool(np.all((x >= lo) & (x <= hi))),
            "max_step_growth": growth,
            "eigenvalues_final": trace["eigenvalues"][-1].tolist(),
        },
    )


def simulate_case_c(config: CaseCConfig) -> dict[str, CaseCRun]:
    """Simulate C.I and C.II, in that order (one θ* for both). No I/O."""
    ideal = config.ideal_weights()
    return {name: simulate_run(config, name, ideal) for name in RUNS}
