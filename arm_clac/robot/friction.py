"""Dry (Coulomb) friction: the regressor's column and how far MuJoCo's ``frictionloss`` is from it.

The regressor models joint j's dry friction as the smooth Coulomb torque

    τ_c,j = f_c,j · tanh(q̇_j / v_s)      [N·m or N],

``f_c,j`` the parameter ``JOINT.coulomb`` (MuJoCo's ``frictionloss``) and ``v_s`` [rad/s or
m/s] the smoothing speed (:data:`DEFAULT_COULOMB_VELOCITY`). The ``tanh`` replaces
``sign(q̇)``, which is discontinuous at rest and makes ``Y θ̂`` chatter there (the smooth
form of Makkar, Dixon, Sawyer and Hu, "A new continuously differentiable friction model
for control systems design", IEEE/ASME AIM 2005).

MuJoCo's ``frictionloss`` is not this function: it is a soft constraint on the joint's
acceleration (force bounded by ``|f| ≤ f_c``, solved with the rest of the dynamics), so the
friction torque depends on the applied torque and the acceleration, not on ``q̇`` alone.
:func:`measure_friction` measures the difference on random states, by band of ``|q̇|``:

    Δ_j = |−qfrc_constraint_j − f_c,j tanh(q̇_j / v_s)| / f_c,j       (relative to f_c,j)

(``−qfrc_constraint``: MuJoCo's friction torque on the joint, with joint limits, contacts
and equalities disabled). ``Δ ≤ 2`` always (both are bounded by ``f_c``).
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import math

import mujoco
import numpy as np

from arm_clac.errors import ModelError
from arm_clac.jit import kernel
from arm_clac.robot.pair import EnginePair

DEFAULT_COULOMB_VELOCITY = 0.01
"""Smoothing speed ``v_s`` [rad/s or m/s] of the Coulomb column ``tanh(q̇ / v_s)``."""

SPEED_BANDS = (0.0, 1e-3, 1e-2, 1e-1, 1.0, np.inf)
"""Edges [rad/s or m/s] of the ``|q̇|`` bands the friction mismatch is reported in."""

FRICTION_STATES = 2000
"""Random states of the friction measurement (fixed seed :data:`FRICTION_SEED`)."""

FRICTION_SEED = 2
"""Seed of the friction measurement."""

FAST_SPEED = 1.0
"""``|q̇| ≥ FAST_SPEED`` [rad/s or m/s] is the band where the check requires agreement."""

FAST_TOLERANCE = 1e-6
"""Largest relative mismatch allowed at ``|q̇| ≥ FAST_SPEED`` (measured: below 1e-9 on the
shipped arms with ``v_s = 0.01``; MuJoCo's friction is saturated there)."""

MAX_TORQUE_FACTOR = 3.0
"""Applied torques of the measurement: uniform in ``±MAX_TORQUE_FACTOR · f_c`` per joint,
on top of the rigid-body torque of a random acceleration."""


@kernel
def coulomb(qd: float, velocity: float) -> float:
    """The Coulomb column's value ``tanh(q̇_j / v_s)`` of one joint (dimensionless).

    The regressor's column (:func:`arm_clac.regressor.base.columns_into`) and
    :func:`measure_friction` both evaluate it here.
    """
    return math.tanh(qd / velocity)


@dataclasses.dataclass(frozen=True)
class FrictionMismatch:
    """MuJoCo's dry friction against the Coulomb column, by band of ``|q̇|``.

    Attributes:
        bands: ``(low, high)`` speed bands [rad/s or m/s].
        relative: Max ``Δ`` (relative to ``f_c``) over joints and states, per band
            (``nan`` for a band without a sample).
        absolute: Max ``|Δτ|`` [N·m or N] per band.
        velocity: The smoothing speed ``v_s`` [rad/s or m/s] compared with.
        states: Number of states.
    """

    bands: tuple[tuple[float, float], ...]
    relative: tuple[float, ...]
    absolute: tuple[float, ...]
    velocity: float
    states: int

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form (``inf`` band edge as ``None``)."""
        return {
            "coulomb_velocity": self.velocity,
            "states": self.states,
            "bands": [[lo, None if np.isinf(hi) else hi] for lo, hi in self.bands],
            "relative": list(self.relative),
            "absolute": list(self.absolute),
        }


def measure_friction(
    robot: EnginePair, velocity: float, n: int = FRICTION_STATES
) -> FrictionMismatch:
    """Measure MuJoCo's ``frictionloss`` torque against ``f_c tanh(q̇/v_s)`` on ``n`` states.

    q and q̈ are :meth:`RobotModel.sample_states`; ``|q̇_j|`` is log-uniform in
    ``[1e-5, 3]`` with a random sign; the applied torque is the rigid-body inverse dynamics
    of (q, q̇, q̈) plus a uniform ``±3 f_c``; MuJoCo's ``mj_forward`` gives the friction
    torque ``−qfrc_constraint`` (limits, contacts and equalities off).
    """
    model = copy.copy(robot.mj_model)
    model.opt.disableflags |= int(
        mujoco.mjtDisableBit.mjDSBL_LIMIT
        | mujoco.mjtDisableBit.mjDSBL_CONTACT
        | mujoco.mjtDisableBit.mjDSBL_EQUALITY
    )
    data = mujoco.MjData(model)
    f = robot.frictionloss
    live = f > 0
    rng = np.random.default_rng(FRICTION_SEED)
    q, _, qdd = robot.sample_states(n, seed=FRICTION_SEED)
    speed = 10.0 ** rng.uniform(-5.0, np.log10(3.0), size=(n, robot.nv))
    qd = speed * rng.choice([-1.0, 1.0], size=(n, robot.nv))
    extra = rng.uniform(-MAX_TORQUE_FACTOR, MAX_TORQUE_FACTOR, size=(n, robot.nv)) * f
    err = np.zeros((n, robot.nv))
    for k in range(n):
        tau = robot.inverse_dynamics_pinocchio(q[k], qd[k], qdd[k]) + extra[k]
        data.qpos[:] = model.qpos0
        data.qvel[:] = 0.0
        robot.write_state(data, q[k], qd[k])
        data.ctrl[:] = tau
        mujoco.mj_forward(model, data)
        friction = -data.qfrc_constraint[robot.mj_dof_index]
        column = np.array([coulomb(x, velocity) for x in qd[k]])
        err[k] = np.abs(friction - f * column)
    bands = tuple(itertools.pairwise(SPEED_BANDS))
    rel, absolute = [], []
    scale = np.where(live, f, 1.0)
    for lo, hi in bands:
        mask = (speed >= lo) & (speed < hi) & live
        rel.append(float(np.max((err / scale)[mask])) if mask.any() else float("nan"))
        absolute.append(float(np.max(err[mask])) if mask.any() else float("nan"))
    return FrictionMismatch(bands, tuple(rel), tuple(absolute), float(velocity), n)


def check_friction(mismatch: FrictionMismatch, where: str) -> None:
    """Refuse a plant whose friction differs from the column where MuJoCo's is saturated.

    Raises:
        ModelError: the relative mismatch at ``|q̇| ≥`` :data:`FAST_SPEED` exceeds
            :data:`FAST_TOLERANCE`.
    """
    for (lo, _), rel in zip(mismatch.bands, mismatch.relative, strict=True):
        if lo >= FAST_SPEED and rel > FAST_TOLERANCE:
            raise ModelError(
                f"{where}: MuJoCo's frictionloss differs from f_c·tanh(q̇/v_s) by {rel:.3g}·f_c "
                f"at |q̇| ≥ {lo:g} (allowed {FAST_TOLERANCE:g}); use robot.coulomb_velocity "
                "<= 0.1, or check the joint's solreffriction (MuJoCo's must be saturated there)"
            )
