"""Case C of the paper (§III, §IV-C): RBFNN dynamic surface control of a third-order system.

Plant (paper eq. simu_model), ``x ∈ R³``, scalar ``u``::

    ẋ1 = x2 + ψ1(x1) + d1(t),   ψ1 = 0.1 x1² + 0.5 sin x1,   d1 = 0.05 sin 2t,
    ẋ2 = x3 + ψ2(x2) + d2(t),   ψ2 = 0.1 x2² + 0.5 cos x2,   d2 = 0.05 cos 3t,
    ẋ3 = u  + ψ3(x3) + d3(t),   ψ3 = 0.1 x3² + 0.5 sin x3,   d3 = 0.05 sin 4t,

``f_j = 0``, reference ``x_r = sin t``, ``x(0) = [0.1, 0.9, 0.1]``, ``θ̂(0) = 0``.

The RBF network ``ψ_j ≈ φ_jᵀ θ_j*`` (eq. RBFNN), its compact form ``Φ = blockdiag(φ1, φ2,
φ3)`` and the ideal weights θ* of the metrics are in :mod:`arm_clac.cases.rbf`; the dynamic
surface control (Table III: surfaces z_j, virtual controls α_j, filters ᾱ_j, u) and the sign
check of its ``dsc_coupling`` are in :mod:`arm_clac.cases.dsc`.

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

**θ_true.** The network has no true weights; the metrics' ``theta_true`` is the
least-squares best fit of :func:`~arm_clac.cases.rbf.ideal_weights`, and the primary
estimation metric is ``psi_estimation_rms``: the RMS of ``ψ̂_j − ψ_j`` along the trajectory
over ``t ≥ t_end/2``, per subsystem.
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
from arm_clac.cases.dsc import (
    COUPLINGS,
    DscCoupling,
    initial_filter_state,
    reference_derivatives,
    surface_control,
)
from arm_clac.cases.rbf import (
    N_STATES,
    THETA_TRUE_DEFINITION,
    IdealWeights,
    RbfInput,
    block_regressor,
    ideal_weights,
    rbf_features,
    unknown_function,
)
from arm_clac.config import (
    check_finite,
    check_int_range,
    check_nonnegative,
    check_positive,
    from_mapping,
)
from arm_clac.errors import ConfigError
from arm_clac.filters import LowPassFilter, substitution_increment
from arm_clac.metrics import RunMetrics, summarize_run
from arm_clac.ode import rk4
from arm_clac.memory import Memory
from arm_clac.trace import SignalSpec, Trace, TraceBuffer
from arm_clac.variants import EstimatorConfig, build_estimator, check_variant

RUNS: dict[str, str] = {"C.I": "sigma-modification", "C.II": "composite"}
"""Run name → weight update law, in run order (paper Cases C.I and C.II)."""


def _default_law() -> AdaptiveLawConfig:
    return AdaptiveLawConfig(gamma=0.5, k_theta=20.0, mu=0.01)


@dataclass(frozen=True)
class CaseCConfig:
    """Every setting of Case C (defaults: the paper's §IV-C values; ``experiments/case_c.toml``).

    Attributes:
        experiment: Always ``"case_c"`` (lets a generic runner dispatch a TOML file).
        duration: Simulated time per run [s] (the paper plots 20 s).
        dt: Control and sampling period [s].
        plant_substeps: RK4 steps of the plant per control period (u held).
        variant: LRE variant of C.II (and of C.I's monitor); paper: ``"spectral"``.
        gains: ``(k1, k2, k3)`` surface gains [1/s].
        filter_gain: ι, gain of the first-order DSC filters [1/s] (time constant 1/ι).
        sigma_modification: σ of C.I's update ``θ̂' = γ Φ z − σ θ̂`` [1/s].
        dsc_coupling: ``"lyapunov"`` (``a = 2, c = −1``, the paper's eq. dot-V-h-1),
            ``"printed"`` (Table III as printed, ``a = 1, c = 1``) or ``"standard"``
            (``a = 1, c = 0``); see :mod:`arm_clac.cases.dsc`.
        rbf_input: ``"own_state"`` (``φ_j(x_j)``) or ``"leading_states"`` (``φ_j(x̄_j)``).
        rbf_centres: Centres μ_l of the Gaussians of every subsystem, strictly increasing.
        rbf_width: Width η of every Gaussian.
        initial_state: x(0).
        theta_hat0: θ̂(0), ``n · len(rbf_centres)`` entries (subsystem-major).
        disturbance_amplitudes: Amplitudes of ``d1 = A1 sin 2t, d2 = A2 cos 3t,
            d3 = A3 sin 4t`` (paper: 0.05 each).
        ideal_weight_interval: Ω = [lo, hi] per state, where θ* is fitted (see
            :mod:`arm_clac.cases.rbf`).
        ideal_weight_grid: Grid points per axis of that fit.
        divergence_bound: A run is stopped and marked diverged once ``|x|``, ``|u|``,
            ``|ᾱ|`` or ``|θ̂|`` exceeds this or becomes non-finite.
        adaptive_law: γ (both runs), k_θ, μ and the C.II discretisation.
        estimator: σ_min, σ_max, ε and the other variants' parameters.
    """

    experiment: Literal["case_c"] = "case_c"
    duration: float = 20.0
    dt: float = 0.001
    plant_substeps: int = 1
    variant: str = "spectral"
    gains: tuple[float, float, float] = (1.0, 1.0, 1.0)
    filter_gain: float = 8.0
    sigma_modification: float = 0.01
    dsc_coupling: DscCoupling = "lyapunov"
    rbf_input: RbfInput = "own_state"
    rbf_centres: tuple[float, ...] = (-4.0, -2.0, 0.0, 2.0, 4.0)
    rbf_width: float = 4.0
    initial_state: tuple[float, float, float] = (0.1, 0.9, 0.1)
    theta_hat0: tuple[float, ...] = (0.0,) * 15
    disturbance_amplitudes: tuple[float, float, float] = (0.05, 0.05, 0.05)
    ideal_weight_interval: tuple[float, float] = (-3.0, 3.0)
    ideal_weight_grid: int = 61
    divergence_bound: float = 1e6
    adaptive_law: AdaptiveLawConfig = field(default_factory=_default_law)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)

    def __post_init__(self) -> None:
        check_ode_settings(
            self.experiment, "case_c", self.duration, self.dt, self.plant_substeps, self.variant
        )
        _check_vector("gains", self.gains, N_STATES, check_positive)
        check_positive("filter_gain", self.filter_gain)
        check_positive("sigma_modification", self.sigma_modification)
        if self.dsc_coupling not in COUPLINGS:
            raise ConfigError(
                f"unknown dsc_coupling {self.dsc_coupling!r}; choose one of: "
                + ", ".join(sorted(COUPLINGS))
            )
        if self.rbf_input not in ("own_state", "leading_states"):
            raise ConfigError(
                f"unknown rbf_input {self.rbf_input!r}; choose one of: leading_states, own_state"
            )
        if not self.rbf_centres:
            raise ConfigError("rbf_centres must name at least one centre")
        for i, c in enumerate(self.rbf_centres):
            check_finite(f"rbf_centres[{i}]", c)
        if any(b <= a for a, b in zip(self.rbf_centres, self.rbf_centres[1:], strict=False)):
            raise ConfigError(f"rbf_centres must be strictly increasing, got {self.rbf_centres}")
        check_positive("rbf_width", self.rbf_width)
        _check_vector("initial_state", self.initial_state, N_STATES, check_finite)
        _check_vector("theta_hat0", self.theta_hat0, self.n_params, check_finite)
        _check_vector(
            "disturbance_amplitudes", self.disturbance_amplitudes, N_STATES, check_nonnegative
        )
        _check_vector("ideal_weight_interval", self.ideal_weight_interval, 2, check_finite)
        lo, hi = self.ideal_weight_interval
        if not lo < hi:
            raise ConfigError(f"ideal_weight_interval must have lo < hi, got [{lo}, {hi}]")
        high = 100_000 if self.rbf_input == "own_state" else 121
        check_int_range("ideal_weight_grid", self.ideal_weight_grid, 2, high)
        check_positive("divergence_bound", self.divergence_bound)
        if not isinstance(self.adaptive_law, AdaptiveLawConfig):
            raise ConfigError("adaptive_law must be an AdaptiveLawConfig")
        if not isinstance(self.estimator, EstimatorConfig):
            raise ConfigError("estimator must be an EstimatorConfig")
        # Variant-specific limits that depend on dt (e.g. uniform: β·dt < 1).
        check_variant(self.variant, self.estimator, self.dt)

    @property
    def n_centres(self) -> int:
        """p_j, Gaussians per subsystem."""
        return len(self.rbf_centres)

    @property
    def n_params(self) -> int:
        """The number of weights p = n · p_j."""
        return N_STATES * len(self.rbf_centres)

    @property
    def n_steps(self) -> int:
        """Number of control periods per run: ``round(duration / dt)``."""
        return max(1, round(self.duration / self.dt))


def _check_vector(name: str, vec: tuple[float, ...], size: int, check: Any) -> None:
    if len(vec) != size:
        raise ConfigError(f"{name} must have {size} entries, got {len(vec)}")
    for i, v in enumerate(vec):
        check(f"{name}[{i}]", v)


def config_from_mapping(data: Mapping[str, Any], where: str = "") -> CaseCConfig:
    """Build a :class:`CaseCConfig` from a parsed TOML mapping (missing keys: defaults).

    Raises:
        ConfigError: unknown keys, wrong types or invalid values (naming the key).
    """
    return from_mapping(CaseCConfig, data, where)


# -- plant ----------------------------------------------------------------------------------


def _rate(
    x1: float, x2: float, x3: float, u: float, t: float, amp: tuple[float, float, float]
) -> tuple[float, float, float]:
    return (
        x2 + 0.1 * x1 * x1 + 0.5 * math.sin(x1) + amp[0] * math.sin(2.0 * t),
        x3 + 0.1 * x2 * x2 + 0.5 * math.cos(x2) + amp[1] * math.cos(3.0 * t),
        u + 0.1 * x3 * x3 + 0.5 * math.sin(x3) + amp[2] * math.sin(4.0 * t),
    )


def _rate_at(
    x1: float, x2: float, x3: float, t: float, u: float, amp: tuple[float, float, float]
) -> tuple[float, float, float]:
    """:func:`_rate` in the argument order of :func:`arm_clac.ode.rk4`."""
    return _rate(x1, x2, x3, u, t, amp)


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
    return np.array(_rate(float(x[0]), float(x[1]), float(x[2]), float(u), t, amplitudes))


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
        ideal: θ* for the metrics (default: :func:`ideal_weights` of ``config``).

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
    ideal = ideal if ideal is not None else ideal_weights(config)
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
        config.variant, p, dt, config.estimator, config.adaptive_law, np.array(config.theta_hat0)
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
        x_next = rk4(_rate_at, x, t, h, n_sub, u, amp)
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
    ideal = ideal_weights(config)
    return {name: simulate_run(config, name, ideal) for name in RUNS}


# -- outputs --------------------------------------------------------------------------------


def _panels(n_params: int) -> list[Any]:
    from arm_clac.figures import Panel

    panels = [
        Panel(("x",), ("x_ref",), components=(0,), ylabel="x1", title="x1 (dashed: x_r = sin t)"),
        Panel(("x",), components=(1,), ylabel="x2", title="state x2"),
        Panel(("x",), components=(2,), ylabel="x3", title="state x3"),
        Panel(("z",), components=(0,), ylabel="z1", title="tracking error z1 = x1 − x_r"),
        Panel(("u",), ylabel="u", title="control input u"),
        Panel(("eigenvalues",), ylabel="λ(W)", title=f"the {n_params} eigenvalues of W",
              legend=False),
    ]  # fmt: skip
    panels += [
        Panel(("psi_hat",), ("psi",), components=(j,), ylabel=f"ψ{j + 1}",
              title=f"ψ̂{j + 1} (dashed: ψ{j + 1})")
        for j in range(N_STATES)
    ]  # fmt: skip
    return panels


def figure_name(run_name: str) -> str:
    """File name of a run's PNG figure: ``case_c_<run>.png`` with ``.`` → ``_``."""
    return cases.figure_name("case_c", run_name)


COMPARISON_FIGURES: tuple[str, ...] = ("case_c_tracking.png", "case_c_psi_error.png")
"""The overlay PNGs of C.I and C.II: z1, and ψ̂_j − ψ_j per subsystem."""


def run_case_c(config: CaseCConfig, out_dir: Path) -> dict[str, Any]:
    """Run Case C and write its outputs into the existing folder ``out_dir``.

    Writes ``metrics.json`` (common schema, experiment ``"case_c"``, runs ``C.I`` and
    ``C.II``, plus ``psi_estimation_rms`` per subsystem), ``case_c.rrd`` (x, z, u, ψ̂_j and
    ψ_j, θ̂, eigenvalues of W), one PNG per run (the paper's Figs. 12–13 layout), the two
    overlays :data:`COMPARISON_FIGURES` and ``config.toml`` (the resolved config).

    Args:
        config: The validated settings.
        out_dir: Existing, writable folder (e.g. the staging folder of
            :func:`arm_clac.outputs.staged_output`).

    Returns:
        The object written to ``metrics.json``.
    """
    from arm_clac.figures import plot_comparison

    out_dir = Path(out_dir)
    ideal = ideal_weights(config)
    runs = {name: simulate_run(config, name, ideal) for name in RUNS}
    metrics = cases.write_ode_outputs(
        out_dir,
        "case_c",
        config,
        {
            name: (
                run.trace,
                run.metrics,
                f"Case {name}: {run.law} update, {config.dsc_coupling} DSC coupling",
            )
            for name, run in runs.items()
        },
        [("x", "x_ref"), "z", "u", ("psi_hat", "psi"), "psi_error", "eigenvalues", "rank",
         "theta_hat", "alpha_bar"],
        _panels(config.n_params),
        dt=config.dt,
        duration=config.n_steps * config.dt,
        extra={
            "theta_true_definition": THETA_TRUE_DEFINITION,
            "ideal_weight_fit_rms": ideal.fit_rms.tolist(),
            "ideal_weight_fit_max": ideal.fit_max.tolist(),
            "rbf_input": config.rbf_input,
            "dsc_coupling": config.dsc_coupling,
        },
    )  # fmt: skip
    traces = {name: run.trace for name, run in runs.items()}
    plot_comparison(out_dir / COMPARISON_FIGURES[0], traces, "z", components=(0,),
                    title="tracking error z1 = x1 − x_r")  # fmt: skip
    plot_comparison(out_dir / COMPARISON_FIGURES[1], traces, "psi_error",
                    title="estimation error ψ̂_j − ψ_j")  # fmt: skip
    return metrics


__all__ = [
    "COMPARISON_FIGURES",
    "COUPLINGS",
    "N_STATES",
    "RUNS",
    "THETA_TRUE_DEFINITION",
    "CaseCConfig",
    "CaseCRun",
    "DscCoupling",
    "IdealWeights",
    "RbfInput",
    "block_regressor",
    "config_from_mapping",
    "figure_name",
    "ideal_weights",
    "initial_filter_state",
    "plant_rate",
    "rbf_features",
    "reference_derivatives",
    "run_case_c",
    "signal_specs",
    "simulate_case_c",
    "simulate_run",
    "surface_control",
    "unknown_function",
]
