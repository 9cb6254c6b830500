"""A derived reference scaled to the arm's effort limits, as it is to its other limits.

The derived references (every kind but ``paper`` and ``file``) respect the position,
velocity and acceleration bounds by construction; the torque they need,
``τ_r(t) = M(q_r) q̈_r + C(q_r, q̇_r) q̇_r + g(q_r) + D q̇_r`` [N·m or N] (Pinocchio's
``rnea`` with armature, plus damping), is only known once the arm's dynamics are applied.
A feed-forward torque beyond an effort limit cannot be applied (MuJoCo clamps it, which
breaks ``τ = Y θ``). :func:`fit_effort` therefore samples ``τ_r`` over the run and the
tuning probe (every :data:`SAMPLE_PERIOD`) and, when the peak ratio
``ρ = max_{t,j} |τ_r,j| / τ_max,j`` is above 1, scales the motion by ``s``:
``reference.max_acceleration``, ``reference.velocity_fraction``, the usable range
``1 − reference.margin`` and (sinusoids, intermittent) ``max_amplitude`` all by ``s``, so
that the sinusoids' amplitudes scale by ``s`` exactly and the other kinds move less far,
and slower. The dynamic part of ``τ_r`` falls like ``s`` (or ``s²``), the gravity part
only as far as the excursion does, so ``s`` is found by iteration:
``s ← s · clip(EFFORT_FILL / ρ, 1/2, 0.95)`` until ``ρ ≤ EFFORT_FILL`` (the feed-forward
then leaves ``1 − EFFORT_FILL`` of the limit to the feedback). When ``s`` falls below
:data:`MIN_SCALE` (gravity alone at the posture exceeds the limit), the reference is
refused with the numbers.

Before scaling, a sinusoid centre that the config leaves to the default (mid-range, no
keyframe) is moved when gravity alone there, ``g(c)``, needs more than
``EFFORT_FILL / 2`` of a limit (Talos' shoulder held out sideways at mid-range needs 97 %):
``c ← c + β (q_g − c)`` with ``q_g`` the posture of least gravity load inside the range
kept by ``reference.margin`` (:func:`low_gravity_posture`), and β the smallest of
:data:`CENTRE_STEPS` that brings ``g`` under that bound (else 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin

from arm_clac.comparison.config import ArmExperimentConfig
from arm_clac.errors import ConfigError
from arm_clac.reference import Reference
from arm_clac.robot import RobotModel
from arm_clac.tuning import arm_info

EFFORT_FILL = 0.9
"""Largest ``|τ_r| / τ_max`` a scaled reference keeps (the rest is the feedback's)."""

MIN_SCALE = 1e-2
"""Smallest motion scale ``s`` tried before refusing."""

SAMPLE_PERIOD = 0.002
"""Sampling period [s] of ``τ_r`` (the fastest default harmonic is 2.4 rad/s)."""

AMPLITUDE_KINDS = ("sinusoids", "intermittent")
"""Kinds whose ``[reference.sinusoids] max_amplitude`` bounds the excursion."""

CENTRE_STEPS = (0.25, 0.5, 0.75, 1.0)
"""Fractions β of the way from the mid-range centre to the clipped zero posture tried."""

GRID = 9
"""Values per joint tried by :func:`low_gravity_posture`."""

FIXED_KINDS = ("paper", "file")
"""Kinds whose path is given (the paper's, a file), never scaled."""


@dataclass(frozen=True)
class EffortFit:
    """The outcome of :func:`fit_effort`.

    Attributes:
        config: The config with the scaled reference (the given one when ``scale == 1``).
        scale: ``s`` in (0, 1].
        ratio: ``max_{t,j} |τ_r,j| / τ_max,j`` of the reference finally used.
        ratio_unscaled: The same for the configured reference.
        joint: The joint of ``ratio_unscaled``.
        centre: The moved sinusoid centre [rad or m], else None.
    """

    config: ArmExperimentConfig
    scale: float
    ratio: float
    ratio_unscaled: float
    joint: str
    centre: tuple[float, ...] | None = None

    def notes(self) -> list[str]:
        """One sentence when the reference was scaled, one when its centre moved, else none."""
        out = []
        if self.centre is not None:
            out.append(
                "reference centre moved towards the posture of least gravity load, where "
                "it needs less of the effort limits: reference.sinusoids.centre = "
                + ", ".join(f"{v:.3g}" for v in self.centre)
            )
        if self.scale == 1.0:
            return out
        return [
            *out,
            f"reference scaled by {self.scale:.3g} to the effort limits: it needed "
            f"{self.ratio_unscaled:.3g} × the limit at joint {self.joint!r}, now "
            f"{self.ratio:.3g} (reference.max_acceleration, velocity_fraction, 1 − margin"
            + (", sinusoids.max_amplitude" if self.config.reference.kind in AMPLITUDE_KINDS else "")
            + f" × {self.scale:.3g})",
        ]


def effort_ratio(robot: RobotModel, reference: Reference, duration: float) -> np.ndarray:
    """(n,) ``max_t |τ_r,j(t)| / τ_max,j`` over ``[0, duration]`` (module docstring)."""
    times = np.arange(0.0, duration + 0.5 * SAMPLE_PERIOD, SAMPLE_PERIOD)
    q, qd, qdd = reference.evaluate_many(times)
    peak = np.zeros(robot.nv)
    model = robot.pin_model
    data = model.createData()
    for k in range(len(times)):
        tau = pin.rnea(model, data, robot.pin_configuration(q[k]), qd[k], qdd[k])
        np.maximum(peak, np.abs(tau + robot.damping * qd[k]), out=peak)
    return peak / np.asarray(robot.effort_limits, dtype=float)


def scaled(config: ArmExperimentConfig, scale: float) -> ArmExperimentConfig:
    """``config`` with the reference's motion scaled by ``scale`` (module docstring)."""
    ref = config.reference
    ref = replace(
        ref,
        margin=1.0 - (1.0 - ref.margin) * scale,
        max_acceleration=ref.max_acceleration * scale,
        velocity_fraction=ref.velocity_fraction * scale,
    )
    if ref.kind in AMPLITUDE_KINDS:
        sin = ref.settings("sinusoids")
        ref = ref.with_settings("sinusoids", replace(sin, max_amplitude=sin.max_amplitude * scale))
    return replace(config, reference=ref)


def fit_effort(robot: RobotModel, config: ArmExperimentConfig) -> EffortFit:
    """Scale ``config``'s derived reference until it fits the effort limits.

    Raises:
        ConfigError: even scaled by :data:`MIN_SCALE` the reference needs more than a limit.
    """
    sim = config.simulation
    names = robot.joint_names
    span = max(sim.duration, config.tuning.probe_duration)  # the run and the tuning probe

    def ratios(cfg: ArmExperimentConfig) -> np.ndarray:
        return effort_ratio(robot, cfg.reference.build(arm_info(robot, sim.dt, sim.duration)),
                            span)  # fmt: skip

    if config.reference.kind in FIXED_KINDS or not np.isfinite(robot.effort_limits).any():
        return EffortFit(config, 1.0, math.nan, math.nan, "")
    first = ratios(config)
    j0 = int(np.argmax(first))
    rho, scale = float(first[j0]), 1.0
    if rho <= 1.0:
        return EffortFit(config, 1.0, rho, rho, names[j0])
    config, centre = _moved_centre(robot, config)
    cfg = config
    worst = first if centre is None else ratios(config)
    rho = float(np.max(worst))
    while rho > EFFORT_FILL:
        scale *= float(np.clip(EFFORT_FILL / rho, 0.5, 0.95))
        if scale < MIN_SCALE:
            j = int(np.argmax(worst))
            raise ConfigError(
                f"the reference needs {worst[j] * robot.effort_limits[j]:.3g} N·m at joint "
                f"{names[j]!r} even with its motion scaled by {MIN_SCALE:g} (the configured one "
                f"{first[j0] * robot.effort_limits[j0]:.3g} at {names[j0]!r}), beyond its effort "
                f"limit {robot.effort_limits[j]:.3g}: gravity alone exceeds it; move "
                "reference.sinusoids.centre or lock the joint"
            )
        cfg = scaled(config, scale)
        worst = ratios(cfg)
        rho = float(np.max(worst))
    return EffortFit(cfg, scale, rho, float(first[j0]), names[j0], centre)


def gravity_ratio(robot: RobotModel, q: np.ndarray) -> float:
    """``max_j |g_j(q)| / τ_max,j``: the share of the effort limits gravity alone needs at q."""
    z = np.zeros(robot.nv)
    return float(np.max(np.abs(robot.inverse_dynamics_pinocchio(q, z, z)) / robot.effort_limits))


def low_gravity_posture(
    robot: RobotModel, start: np.ndarray, low: np.ndarray, high: np.ndarray
) -> np.ndarray:
    """The posture in ``[low, high]`` of least :func:`gravity_ratio`, from ``start``.

    Coordinate descent: :data:`GRID` values per joint, joint after joint, two sweeps
    (gravity depends smoothly and weakly on each joint, so two sweeps settle it).
    """
    q = np.array(start, dtype=float)
    best = gravity_ratio(robot, q)
    for _ in range(2):
        for j in range(robot.nv):
            for value in np.linspace(low[j], high[j], GRID):
                trial = q.copy()
                trial[j] = value
                ratio = gravity_ratio(robot, trial)
                if ratio < best:
                    best, q = ratio, trial
    return q


def _moved_centre(
    robot: RobotModel, config: ArmExperimentConfig
) -> tuple[ArmExperimentConfig, tuple[float, ...] | None]:
    """``config`` with its default sinusoid centre moved (module docstring), and the centre."""
    ref = config.reference
    if ref.kind not in AMPLITUDE_KINDS or ref.settings("sinusoids").centre is not None:
        return config, None
    low, high = robot.joint_ranges[:, 0], robot.joint_ranges[:, 1]
    centre = 0.5 * (low + high)
    if gravity_ratio(robot, centre) <= 0.5 * EFFORT_FILL:
        return config, None
    keep = 0.5 * ref.margin * (high - low)
    target = low_gravity_posture(robot, centre, low + keep, high - keep)
    for beta in CENTRE_STEPS:
        moved = centre + beta * (target - centre)
        if gravity_ratio(robot, moved) <= 0.5 * EFFORT_FILL:
            break
    value = tuple(float(v) for v in moved)
    sin = replace(ref.settings("sinusoids"), centre=value)
    return replace(config, reference=ref.with_settings("sinusoids", sin)), value
