"""Gains and σ_min/σ_max for any arm, from its mass matrix and an open-loop excitation probe.

The paper's Case A values (``k_q = 10``, ``k_θ = 10``, ``σ_min = 5``, ``σ_max = 10``) were
tuned for its two-link arm and its 7-parameter regressor; on another arm (or another
parameterisation) the scales of ``M(q)`` and of the filtered regressor ``Φ_f`` differ by
orders of magnitude. :func:`tune` derives them from the arm instead, in three steps, all
deterministic (no randomness, no wall clock):

1. **Open-loop probe.** The reference is sampled at the control period ``dt`` for
   ``probe_duration`` seconds; at each sample the true regressor
   ``Y(q_r, q̇_r, q̇_r, q̈_r)`` (what the plant produces when it tracks perfectly) is passed
   through the controller's own filter ``a/(s+a)`` to give ``Φ_f`` (paper eq. LPFs), and
   ``M(q_r)`` (Pinocchio ``crba``) and the feed-forward torque ``Y θ`` are evaluated.

2. **Feedback gain, per joint.** With ``τ = −K_q e_f + Y θ̂`` the filtered error obeys
   ``M ė_f = −(C + K_q) e_f − Y θ̃``: joint ``i`` settles at the rate ``k_q,i / M_ii``.
   The same bandwidth ``ω_c`` on every joint is ``k_q,i = ω_c · max_t M_ii(q_r(t))``
   [N·m·s/rad] (the paper's ``k_q = 10`` is ``ω_c ≈ 3.4`` on its shoulder,
   ``≈ 31`` on its elbow). A per-joint floor ``k_q,i ≥ max_t |τ_r,i| / filtered_error``
   (default 0.1 rad/s: the e_f at which the feedback alone holds the joint's whole
   feed-forward torque, e.g. the gravity load while θ̂ is still 0) raises the gains of
   the joints whose load is large for their inertia. Sampled at ``dt`` with the torque
   held, the fastest mode ``ė_f = −M⁻¹K_q e_f`` is stable while ``dt λ_max(M⁻¹K_q) < 2``;
   the gains are lowered until ``dt · max_t λ_max(M⁻¹K_q) ≤ feedback_margin`` (default
   0.2, well inside) joint by joint, only on the joints that carry the offending mode
   (:func:`arm_clac.plant_step.limit_gains`), so a floor on one joint no longer lowers
   every other joint's gain as one common ω_c did (measured on a UR10, 10 s, spectral:
   with the common factor the floor of 0.1 rad/s lowered ω_c to 6.2 rad/s on every joint).

3. **σ_max, σ_min and k_θ.** Without forgetting ``W`` gains ``Φ_fΦ_fᵀ dt`` per step; the
   probe's mean Gram matrix ``Ḡ = (1/T) Σ Φ_fΦ_fᵀ dt`` says how fast. σ_max is what the
   strongest direction collects in ``window`` seconds: ``σ_max = window · λ_max(Ḡ)``
   [units of W], so the spectral variant caps it after about that time (with the
   paper's arm, regressor and reference this gives σ_max of the paper's order).
   ``σ_min = sigma_ratio · σ_max`` (paper: 5/10). The explicit θ̂ update is stable only
   while ``dt γ k_θ λ_max(W) < 2``: one explicit Euler step of its term ``γ k_θ (Z − W θ̂)``
   multiplies θ̃ along an eigenvector of W (eigenvalue λ) by ``1 − dt γ k_θ λ``, which
   leaves (−1, 1) once ``dt γ k_θ λ`` passes 2; the spectral variant keeps
   ``λ_max(W) ≤ σ_max``, so ``k_θ = composite_margin / (dt γ σ_max)`` puts it at
   ``dt γ k_θ σ_max = composite_margin`` (default 0.5, the paper's own value:
   0.001 · 5 · 10 · 10); the product γ k_θ, which sets how fast θ̂ follows the LRE, does
   not depend on γ. The rank threshold is ``ε = rank_ratio · σ_min`` (default 0.002)
   and the periodic variant's cap ``η = σ_max`` (the paper's ratios, 0.01/5 and 10/10).

4. **γ, the gain of the tracking term.** With ``θ̃' = −γ Yᵀ e_f`` and
   ``M ė_f = −K_q e_f + Y θ̃`` the pair (e_f, θ̃) oscillates at
   ``ω_θ = sqrt(γ λ_max(Yᵀ M⁻¹ Y))`` [rad/s] (the energy ``½ e_fᵀ M e_f + θ̃ᵀθ̃ / 2γ``
   is exchanged between the two), and the explicit θ̂ update takes ``dt ω_θ`` per step.
   ``γ = (tracking_margin / dt)² / Λ`` with ``Λ = max_t λ_max(Yᵀ M⁻¹ Y)`` along the probe
   puts it at ``dt ω_θ = tracking_margin`` (default 0.05, the paper's own Case A value:
   0.052). A fixed γ does not: the paper's 5 gives ``dt ω_θ`` = 0.05 on its arm but 1.1
   on a UR10 and 5.1 on an SO-100 (whose wrist has ``M_ii`` = 2e-5 kg·m²), which
   diverge in 0.03 s and 5 ms. Λ scales like 1/mass, so γ scales like the parameters'
   mass (all masses × 100: γ × 100, k_q × 100, k_θ / 100, σ bounds unchanged).

The predicted margins (:attr:`Tuning.margins`) are the three explicit steps: the plant's
``dt λ_max(M⁻¹K_q)``, the tracking term's ``dt ω_θ`` and the composite term's
``dt γ k_θ σ_max``, each stable below 2. A fourth, ``damping_step = dt max_t λ_max(M⁻¹D)``
(D the joint damping), is not a stability limit (MuJoCo integrates joint damping
implicitly) but says whether the sampled controller's model holds: past about 1 a joint's
own damping settles within one control period, the plant's step is ``(M + dt D)⁻¹`` rather
than the held-torque step the controller assumes, and MuJoCo's forward acceleration (the
measured q̈) is far from the one it integrates. Measured on TIAGo's arm (250, its wrist
``M_ii`` = 4e-6 kg·m² with ``D`` = 1 N·m·s/rad): the oracle, θ̂ = θ, tracks the derived
sinusoids at 0.13 rad RMS over 2 s at dt = 1 ms and at 0.0097 rad at dt = 0.2 ms. So by
default the loader adds armature to such joints (:mod:`arm_clac.robot.damping`).

When no setting keeps the first three (the feedback margin would need a joint's
``k_q,i / M_ii`` below :data:`MIN_BANDWIDTH_RATIO` of the configured ω_c, or Λ is not
finite), :func:`tune` refuses in one line saying which.

The probe also checks the reference against the file's effort limits: a feed-forward
torque beyond a limit cannot be applied (MuJoCo clamps it, which breaks ``τ = Y θ``) and
is refused, naming the joint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from arm_clac.config import check_choice, check_nonnegative, check_positive
from arm_clac.errors import ConfigError
from arm_clac.plant_step import inverse_masses, limit_gains, worst_mode
from arm_clac.probe import Probe
from arm_clac.reference import ArmInfo, JointLimits, Reference
from arm_clac.regressor import Regressor
from arm_clac.robot import RobotModel

STABILITY_LIMIT = 2.0
"""An explicit step ``x⁺ = (1 − h) x`` is stable while ``h < 2``."""

MIN_BANDWIDTH_RATIO = 0.01
"""Smallest ``k_q,i / (M_ii ω_c)`` the feedback margin may ask for before :func:`tune` refuses."""


@dataclass(frozen=True)
class TuningConfig:
    """Whether and how gains and σ_min/σ_max are derived from the arm (:func:`tune`).

    Attributes:
        auto: Derive ``controller.k_q`` (per joint), ``adaptive_law.gamma``, ``k_theta`` and
            ``estimator.rank_threshold``, ``estimator.spectral.sigma_min/sigma_max`` and
            ``estimator.periodic.eta`` with :func:`tune`;
            the configured values of those keys are then replaced (the resolved config
            written with the results holds the derived numbers and ``auto = false``).
        bandwidth: ω_c [rad/s], the filtered-error bandwidth of every joint.
        feedback_margin: Largest ``dt λ_max(M⁻¹K_q)`` allowed (stability limit 2).
        window: Seconds of excitation the strongest direction collects before it
            reaches σ_max [s].
        sigma_ratio: σ_min/σ_max, in (0, 1).
        composite_margin: ``dt γ k_θ σ_max`` (stability limit 2).
        probe_duration: Length of the open-loop probe of the reference [s].
        tracking_margin: ``dt ω_θ`` of the tracking term, from which γ is derived
            (stability limit 2).
        filtered_error: The per-joint floor of k_q: ``k_q,i ≥ max_t |τ_r,i| / filtered_error``
            [rad/s], the e_f at which the feedback alone holds the whole feed-forward
            torque of joint i; ``inf``: no floor (module docstring, step 2).
        parameter_scale: ``"none"``, or ``"probe"``: measure each parameter in units of
            its own size on the probe, before the rest is derived when ``auto``
            (:mod:`arm_clac.param_scale`); γ, k_θ, σ bounds, ε and θ̂(0) are then in
            the scaled parameters.
        scale_floor: δ of the probe scale ``s_j = (Ḡ_jj + δ max_k Ḡ_kk)^(-1/2)``, ≥ 0.
        rank_ratio: ``ε / σ_min``, in (0, 1) (paper: 0.01/5 = 0.002).
    """

    auto: bool = False
    bandwidth: float = 10.0
    feedback_margin: float = 0.2
    window: float = 1.0
    sigma_ratio: float = 0.5
    composite_margin: float = 0.5
    probe_duration: float = 10.0
    tracking_margin: float = 0.05
    filtered_error: float = 0.1
    parameter_scale: str = "none"
    scale_floor: float = 0.01
    rank_ratio: float = 0.002

    def __post_init__(self) -> None:
        names = ("bandwidth", "feedback_margin", "window", "composite_margin", "tracking_margin")
        for name in names:
            check_positive(f"tuning.{name}", getattr(self, name))
        check_positive("tuning.probe_duration", self.probe_duration)
        if not self.filtered_error > 0:  # inf allowed: no floor
            raise ConfigError(
                f"tuning.filtered_error must be > 0 (inf: no floor), got {self.filtered_error!r}"
            )
        check_choice("tuning.parameter_scale", self.parameter_scale, ("none", "probe"))
        check_nonnegative("tuning.scale_floor", self.scale_floor)
        for name in ("sigma_ratio", "rank_ratio"):
            if not 0.0 < getattr(self, name) < 1.0:
                raise ConfigError(f"tuning.{name} must be in (0, 1), got {getattr(self, name)!r}")
        for name in ("feedback_margin", "composite_margin", "tracking_margin"):
            if getattr(self, name) >= 2.0:
                raise ConfigError(
                    f"tuning.{name} must be < 2 (the explicit stability limit), got "
                    f"{getattr(self, name)!r}"
                )


@dataclass(frozen=True)
class Tuning:
    """The derived values and what they were derived from (see the module docstring).

    Attributes:
        k_q: (n,) feedback gain per joint [N·m·s/rad or N·s/m].
        bandwidth: ω_c of the rule [rad/s] (``tuning.bandwidth``).
        k_theta: Weight of the composite term.
        sigma_min: σ_min [units of W].
        sigma_max: σ_max [units of W].
        rank_threshold: ε [units of W].
        eta: η of the periodic variant [units of W].
        mass_diagonal: (n,) ``max_t M_ii(q_r(t))`` [kg·m² or kg].
        fastest_mode: ``dt · max_t λ_max(M⁻¹K_q)`` (dimensionless).
        gram_max: ``λ_max(Ḡ)`` [units of W per s].
        gram_min: ``λ_min(Ḡ)`` [units of W per s].
        peak_torque: (n,) ``max_t |Y θ|`` along the reference [N·m or N].
        gamma: γ of the tracking term (step 4).
        tracking_eigenvalue: ``Λ = max_t λ_max(Yᵀ M⁻¹ Y)`` [1/(s² · unit of γ)].
        tracking_step: ``dt ω_θ = dt sqrt(γ Λ)``.
        composite_step: ``dt γ k_θ σ_max``.
        plant_scale: (n,) the factor in (0, 1] the plant-step check applied to each
            joint's requested gain (:func:`arm_clac.plant_step.limit_gains`).
        damping_step: ``dt max_t λ_max(M⁻¹D)``: the joint damping's step per control
            period (module docstring; not a stability limit).
    """

    k_q: tuple[float, ...]
    bandwidth: float
    k_theta: float
    sigma_min: float
    sigma_max: float
    rank_threshold: float
    eta: float
    mass_diagonal: tuple[float, ...]
    fastest_mode: float
    gram_max: float
    gram_min: float
    peak_torque: tuple[float, ...]
    gamma: float = math.nan
    tracking_eigenvalue: float = math.nan
    tracking_step: float = math.nan
    composite_step: float = math.nan
    plant_scale: tuple[float, ...] = ()
    damping_step: float = math.nan

    @property
    def margins(self) -> dict[str, float]:
        """The predicted explicit steps of the run (class docstring)."""
        return {
            "feedback_step": self.fastest_mode,
            "tracking_step": self.tracking_step,
            "composite_step": self.composite_step,
            "damping_step": self.damping_step,
            "stability_limit": STABILITY_LIMIT,
        }

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready mapping (for ``metrics.json``)."""
        out = {k: list(v) if isinstance(v, tuple) else v for k, v in self.__dict__.items()}
        return {**out, "margins": self.margins}


def joint_limits(robot: RobotModel) -> JointLimits:
    """The bounds a generic reference must respect on ``robot``'s controlled joints."""
    limited = np.array(
        [bool(robot.mj_model.jnt_limited[robot.mj_model.joint(n).id]) for n in robot.joint_names]
    )
    velocity = robot.velocity_limits if robot.velocity_limits.size else np.full(robot.nv, np.inf)
    return JointLimits(
        low=np.array(robot.joint_ranges[:, 0]),
        high=np.array(robot.joint_ranges[:, 1]),
        velocity=np.array(velocity),
        prismatic=np.array([t == "prismatic" for t in robot.joint_types]),
        limited=limited,
    )


def arm_info(robot: RobotModel, dt: float, duration: float) -> ArmInfo:
    """What a reference kind may know of ``robot`` (limits, keyframes) and of the run."""
    m = robot.mj_model
    qidx = np.asarray(robot.mj_qpos_index)
    keys = {}
    for k in range(m.nkey):
        name = m.key(k).name or f"key{k}"
        keys[name] = np.array(m.key_qpos[k][qidx], dtype=float)
    mjcf = robot.path is not None and robot.path.suffix.lower() == ".xml"
    return ArmInfo(
        tuple(robot.joint_names), joint_limits(robot), dt, duration, robot.home, keys, mjcf, robot
    )


def tune(
    robot: RobotModel,
    regressor: Regressor,
    reference: Reference,
    config: TuningConfig,
    *,
    dt: float,
    filter_bandwidth: float,
    probe: Probe | None = None,
) -> Tuning:
    """Derive gains and σ bounds for ``robot`` following ``reference`` (module docstring).

    Args:
        robot: The arm.
        regressor: Its regressor in the parameterisation of the run (θ = ``theta_true``).
        reference: The joint reference of the run.
        config: Tuning settings.
        dt: Control period [s].
        filter_bandwidth: ``a`` of the regression filter ``a/(s+a)`` [rad/s].
        probe: The open-loop probe of ``reference`` in ``regressor``'s parameters, if the
            caller already has it; else it is taken here (``config.probe_duration``).

    Returns:
        The derived values.

    Raises:
        ConfigError: the reference needs more torque than an effort limit allows, excites
            nothing, or no setting keeps the predicted margins (module docstring).
    """
    n = robot.nv
    if probe is None:
        probe = Probe.of(
            regressor, reference, config.probe_duration, dt=dt, filter_bandwidth=filter_bandwidth
        )
    gram, peak, steps = probe.gram, probe.peak, probe.steps
    crba_every = max(1, round(0.01 / dt))  # M(q) every 10 ms is plenty for its maximum
    mass_diag = np.zeros(n)
    masses = []
    data = robot.pin_model.createData()
    tracking_eig = 0.0
    samples = reference.evaluate_many(np.arange(0, steps, crba_every) * dt)
    for q, qd, qdd in zip(*samples, strict=True):
        m = pin.crba(robot.pin_model, data, robot.pin_configuration(q))
        m = np.triu(m) + np.triu(m, 1).T
        masses.append(m)
        np.maximum(mass_diag, np.diag(m), out=mass_diag)
        tracking_eig = max(tracking_eig, tracking_eigenvalue(m, regressor.full(q, qd, qdd)))
    _check_effort(robot, peak)

    bandwidth = config.bandwidth
    requested = np.maximum(bandwidth * mass_diag, peak / config.filtered_error)  # floor
    inverse = inverse_masses(np.array(masses))
    k_q, fastest = limit_gains(inverse, requested, dt, config.feedback_margin)
    low = np.flatnonzero(k_q < MIN_BANDWIDTH_RATIO * bandwidth * mass_diag)
    if low.size:
        j = int(low[0])
        raise ConfigError(
            f"no stable setting: the plant step dt·λ_max(M⁻¹K_q) ≤ {config.feedback_margin:g} "
            f"needs joint {robot.joint_names[j]!r} at k_q/M_ii = {k_q[j] / mass_diag[j]:.3g} "
            f"rad/s (below {MIN_BANDWIDTH_RATIO:g} × tuning.bandwidth: M(q) is too "
            "ill-conditioned for simulation.dt); lower simulation.dt"
        )
    if not (tracking_eig > 0 and math.isfinite(tracking_eig)):
        raise ConfigError(
            f"no stable setting: λ_max(Yᵀ M⁻¹ Y) along the reference is {tracking_eig!r}, "
            "so no γ bounds the tracking term's step"
        )
    gamma = (config.tracking_margin / dt) ** 2 / tracking_eig

    eig = np.linalg.eigvalsh(0.5 * (gram + gram.T))
    gram_max, gram_min = float(eig[-1]), float(max(eig[0], 0.0))
    if not gram_max > 0 or not math.isfinite(gram_max):
        raise ConfigError("the reference excites no parameter (λ_max of the probe's Gram is 0)")
    sigma_max = config.window * gram_max
    sigma_min = config.sigma_ratio * sigma_max
    k_theta = config.composite_margin / (dt * gamma * sigma_max)
    return Tuning(
        k_q=tuple(float(v) for v in k_q),
        bandwidth=float(bandwidth),
        plant_scale=tuple(float(v) for v in k_q / requested),
        k_theta=float(k_theta),
        sigma_min=float(sigma_min),
        sigma_max=float(sigma_max),
        rank_threshold=float(config.rank_ratio * sigma_min),
        eta=float(sigma_max),
        mass_diagonal=tuple(float(v) for v in mass_diag),
        fastest_mode=float(fastest),
        gram_max=gram_max,
        gram_min=gram_min,
        peak_torque=tuple(float(v) for v in peak),
        gamma=float(gamma),
        tracking_eigenvalue=float(tracking_eig),
        tracking_step=float(dt * math.sqrt(gamma * tracking_eig)),
        composite_step=float(dt * gamma * k_theta * sigma_max),
        damping_step=float(dt * worst_mode(inverse, robot.damping)[0]),
    )


def tracking_eigenvalue(mass: np.ndarray, y: np.ndarray) -> float:
    """``λ_max(Yᵀ M⁻¹ Y)`` = ``λ_max(X Xᵀ)`` with ``X = L⁻¹ Y``, ``M = L Lᵀ`` (n × n, not p × p)."""
    x = np.linalg.solve(np.linalg.cholesky(mass), y)
    return float(np.linalg.eigvalsh(x @ x.T)[-1])


def _check_effort(robot: RobotModel, peak: np.ndarray) -> None:
    over = np.flatnonzero(peak > robot.effort_limits)
    if over.size:
        j = int(over[0])
        raise ConfigError(
            f"the reference needs {peak[j]:.3g} N·m at joint {robot.joint_names[j]!r}, beyond "
            f"its effort limit {robot.effort_limits[j]:.3g}; lower reference.max_acceleration "
            "or reference.sinusoids.max_amplitude, or move reference.sinusoids.centre"
        )
