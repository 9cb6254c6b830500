"""The robot model: one arm in two engines, the MuJoCo plant and the Pinocchio model.

A :class:`RobotModel` is built by :func:`arm_clac.robot.load_robot` (from a file) or
:meth:`RobotModel.from_models`, which checks that the two engines agree (see
:mod:`arm_clac.robot.crosscheck`). The joints are matched **by name**; arm_clac's joint
order is Pinocchio's (tree order), and every joint vector of arm_clac (``q``, ``q̇``, ``τ``)
has one entry per joint, in that order, joint positions being plain angles [rad] or
displacements [m] (see :meth:`RobotModel.pin_configuration` for continuous joints).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from arm_clac.errors import ModelError
from arm_clac.robot.crosscheck import (
    CHECK_ACCELERATION,
    CHECK_SEED,
    CHECK_VELOCITY,
    DEFAULT_CHECK_STATES,
    DEFAULT_TOLERANCE,
    _check_actuators,
    _check_mass_matrix,
    _explain_mismatch,
    _match_joints,
    _measure_agreement,
    _refuse_unsupported,
    constraint_free,
    mj_inverse,
)
from arm_clac.robot.friction import (
    DEFAULT_COULOMB_VELOCITY,
    FrictionMismatch,
    check_friction,
    measure_friction,
)

UNLIMITED_REVOLUTE_RANGE = (-math.pi, math.pi)
"""Sampling range [rad] of a revolute joint without limits."""

UNLIMITED_PRISMATIC_RANGE = (-1.0, 1.0)
"""Sampling range [m] of a prismatic joint without limits."""


@dataclasses.dataclass(frozen=True, slots=True, eq=False)
class RobotModel:
    """An arm loaded into MuJoCo (the plant) and Pinocchio (the model), checked to agree.

    Build it with :func:`load_robot` (from a file) or :meth:`from_models`. Arrays are
    read-only; vectors are indexed in :attr:`joint_names` order.

    Attributes:
        path: The robot description it was loaded from (``None`` if built from models).
        mj_model: MuJoCo plant: one unit-gear motor per joint, contacts disabled.
        pin_model: Pinocchio model, gravity equal to MuJoCo's.
        joint_names: Controlled joints, in Pinocchio's (tree) order; same names in both.
        joint_types: ``"revolute"``, ``"continuous"`` or ``"prismatic"`` per joint.
        nq: Size of Pinocchio's configuration vector (a continuous joint takes 2: cos, sin).
        nv: Number of joints (degrees of freedom); size of ``q``, ``q̇``, ``τ``.
        gravity: Gravity (3,) [m/s²] in the world frame (zero if MuJoCo disables it).
        damping: Viscous friction D (nv,) [N·m·s/rad or N·s/m]: ``τ_friction = D q̇``.
        armature: Rotor inertia a (nv,) [kg·m² or kg]: ``τ_armature = a q̈`` (MuJoCo's
            ``dof_armature``, Pinocchio's ``model.armature``).
        effort_limits: Largest torque/force magnitude (nv,) the plant applies (MuJoCo
            clamps the motor's torque to the joint's ``actuatorfrcrange``); ``inf`` where
            the file states none.
        joint_ranges: Sampling ranges (nv, 2): the joint limits, or
            :data:`UNLIMITED_REVOLUTE_RANGE` / :data:`UNLIMITED_PRISMATIC_RANGE`.
        mj_qpos_index: ``mj_data.qpos[mj_qpos_index]`` is q (nv,).
        mj_dof_index: ``mj_data.qvel[mj_dof_index]`` is q̇ (nv,) (also qacc, qfrc_*).
        pin_q_index: Index of each joint's (first) entry in Pinocchio's configuration.
        tolerance: Relative tolerance of the agreement check.
        torque_scale: Largest |τ| [N·m] over the check states (scale of the tolerance).
        max_torque_mismatch: Measured max |τ_Pinocchio − τ_MuJoCo| [N·m] at load.
        velocity_limits: Largest speed (nv,) [rad/s or m/s] the file states (URDF
            ``<limit velocity>``); ``inf`` where it states none (or 0).
        locked_joints: Movable joints of the file that are locked (not controlled).
        locked_posture: Position of each locked joint [rad or m], same order.
        notes: What the loader changed in the description to make it usable (e.g. a
            URDF's dry friction dropped), one sentence each.
        frictionloss: Dry-friction torque f_c (nv,) [N·m or N] of the plant (MuJoCo's
            ``frictionloss``, a soft constraint); the regressor's ``JOINT.coulomb``.
        coulomb_velocity: Smoothing speed v_s [rad/s or m/s] of the Coulomb column
            ``f_c tanh(q̇/v_s)`` (:mod:`arm_clac.robot.friction`).
        friction: The measured mismatch of MuJoCo's friction against that column
            (``None`` without dry friction).
        home: The file's home keyframe (key ``home``, else the first) at the controlled
            joints (nv,) [rad or m]; ``None`` when the file has no keyframe.
        file_format: ``"URDF"`` or ``"MJCF"``, as the loader read it from the root
            element; ``""`` for models built in memory.
    """

    path: Path | None
    mj_model: mujoco.MjModel
    pin_model: pin.Model
    joint_names: tuple[str, ...]
    joint_types: tuple[str, ...]
    nq: int
    nv: int
    gravity: np.ndarray
    damping: np.ndarray
    armature: np.ndarray
    effort_limits: np.ndarray
    joint_ranges: np.ndarray
    mj_qpos_index: np.ndarray
    mj_dof_index: np.ndarray
    pin_q_index: np.ndarray
    tolerance: float
    torque_scale: float
    max_torque_mismatch: float
    _continuous: np.ndarray = dataclasses.field(repr=False)
    velocity_limits: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    locked_joints: tuple[str, ...] = ()
    locked_posture: tuple[float, ...] = ()
    notes: tuple[str, ...] = ()
    frictionloss: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    coulomb_velocity: float = DEFAULT_COULOMB_VELOCITY
    friction: FrictionMismatch | None = None
    home: np.ndarray | None = None
    file_format: str = ""

    @classmethod
    def from_models(
        cls,
        mj_model: mujoco.MjModel,
        pin_model: pin.Model,
        *,
        path: str | Path | None = None,
        tolerance: float = DEFAULT_TOLERANCE,
        n_check: int = DEFAULT_CHECK_STATES,
        coulomb_velocity: float = DEFAULT_COULOMB_VELOCITY,
    ) -> RobotModel:
        """Pair an already built MuJoCo and Pinocchio model and check that they agree.

        Nothing is copied between the two (unlike :func:`load_robot`, which copies
        MuJoCo's gravity and armature into Pinocchio), so a mismatched pair is refused.
        Dry friction (MuJoCo's ``frictionloss``) is measured against the Coulomb column
        (:func:`~arm_clac.robot.friction.measure_friction`) and must agree where MuJoCo's
        is saturated (:func:`~arm_clac.robot.friction.check_friction`).

        Args:
            mj_model: Plant with one unit-gear joint motor per joint of ``pin_model``, in
                Pinocchio's joint order. Stored as given (contacts are disabled in place).
            pin_model: Model whose joints (names) are exactly MuJoCo's.
            path: File the models came from, for messages.
            tolerance: Relative tolerance: refuse when max|Δτ| > tolerance · torque_scale.
            n_check: Number of random states (fixed seed :data:`CHECK_SEED`).
            coulomb_velocity: Smoothing speed v_s [rad/s or m/s] of the Coulomb column.

        Returns:
            The checked robot model.

        Raises:
            ModelError: unsupported joints or features, wrong actuators, or disagreement.
        """
        where = str(path) if path is not None else "robot"
        if not (tolerance > 0 and math.isfinite(tolerance)):
            raise ModelError(f"{where}: tolerance must be a finite number > 0, got {tolerance!r}")
        if n_check < 1:
            raise ModelError(f"{where}: n_check must be >= 1, got {n_check}")
        if not (coulomb_velocity > 0 and math.isfinite(coulomb_velocity)):
            raise ModelError(
                f"{where}: coulomb_velocity must be a finite number > 0, got {coulomb_velocity!r}"
            )
        names, types, pin_q, mj_qpos, mj_dof = _match_joints(mj_model, pin_model, where)
        _check_actuators(mj_model, names, where)
        _refuse_unsupported(mj_model, names, mj_dof, where)
        _check_mass_matrix(pin_model, names, where)
        mj_model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)

        nv = len(names)
        jnt_ids = [mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names]
        ranges = np.empty((nv, 2))
        effort = np.full(nv, np.inf)
        for i, (jid, kind) in enumerate(zip(jnt_ids, types, strict=True)):
            if mj_model.jnt_limited[jid]:
                ranges[i] = mj_model.jnt_range[jid]
            elif kind == "prismatic":
                ranges[i] = UNLIMITED_PRISMATIC_RANGE
            else:
                ranges[i] = UNLIMITED_REVOLUTE_RANGE
            if mj_model.jnt_actfrclimited[jid]:
                effort[i] = np.max(np.abs(mj_model.jnt_actfrcrange[jid]))

        robot = cls(
            path=Path(path) if path is not None else None,
            mj_model=mj_model,
            pin_model=pin_model,
            joint_names=names,
            joint_types=types,
            nq=int(pin_model.nq),
            nv=nv,
            gravity=_readonly(_mj_gravity(mj_model)),
            damping=_readonly(np.array(pin_model.damping, dtype=float)),
            armature=_readonly(np.array(mj_model.dof_armature[mj_dof], dtype=float)),
            effort_limits=_readonly(effort),
            joint_ranges=_readonly(ranges),
            mj_qpos_index=_readonly(mj_qpos),
            mj_dof_index=_readonly(mj_dof),
            pin_q_index=_readonly(pin_q),
            tolerance=float(tolerance),
            torque_scale=math.nan,
            max_torque_mismatch=math.nan,
            _continuous=_readonly(np.array([t == "continuous" for t in types])),
            velocity_limits=_readonly(_velocity_limits(pin_model, nv)),
            frictionloss=_readonly(np.array(mj_model.dof_frictionloss[mj_dof], dtype=float)),
            coulomb_velocity=float(coulomb_velocity),
        )
        mismatch, scale, worst = _measure_agreement(robot, n_check)
        if not mismatch <= tolerance * scale:
            raise ModelError(_explain_mismatch(robot, where, mismatch, scale, worst))
        friction = None
        if robot.frictionloss.any():
            friction = measure_friction(robot, coulomb_velocity)
            check_friction(friction, where)
        return dataclasses.replace(
            robot, torque_scale=scale, max_torque_mismatch=mismatch, friction=friction
        )

    @property
    def has_continuous_joints(self) -> bool:
        """Whether Pinocchio's configuration differs from q (some joint is a cos/sin pair)."""
        return bool(self._continuous.any())

    def pin_configuration(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio configuration (nq,) of the joint positions ``q`` (nv,).

        Revolute and prismatic joints copy their entry; a continuous joint at angle
        ``q_i`` becomes the pair ``(cos q_i, sin q_i)``. Without continuous joints this
        returns ``q`` itself (no copy).
        """
        q = np.asarray(q, dtype=float)
        if not self._continuous.any():
            return q
        out = np.empty(self.nq)
        out[self.pin_q_index] = np.where(self._continuous, np.cos(q), q)
        out[self.pin_q_index[self._continuous] + 1] = np.sin(q[self._continuous])
        return out

    def joint_positions(self, pin_q: np.ndarray) -> np.ndarray:
        """Joint positions q (nv,) of a Pinocchio configuration; inverts :meth:`pin_configuration`.

        A continuous joint's angle is ``atan2(sin, cos)`` in (−π, π].
        """
        pin_q = np.asarray(pin_q, dtype=float)
        q = pin_q[self.pin_q_index].copy()
        idx = self.pin_q_index[self._continuous]
        q[self._continuous] = np.arctan2(pin_q[idx + 1], pin_q[idx])
        return q

    def read_state(self, mj_data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions and velocities ``(q, q̇)``, each (nv,), from MuJoCo data."""
        return mj_data.qpos[self.mj_qpos_index], mj_data.qvel[self.mj_dof_index]

    def write_state(self, mj_data: mujoco.MjData, q: np.ndarray, qd: np.ndarray) -> None:
        """Set MuJoCo's joint positions and velocities from ``q``, ``q̇`` (nv,)."""
        mj_data.qpos[self.mj_qpos_index] = q
        mj_data.qvel[self.mj_dof_index] = qd

    def sample_states(
        self, n: int, seed: int = CHECK_SEED
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Random states ``(q, q̇, q̈)``, each (n, nv): q uniform in :attr:`joint_ranges`.

        Velocities and accelerations are uniform in ±:data:`CHECK_VELOCITY` and
        ±:data:`CHECK_ACCELERATION`. Deterministic for a given ``seed``.
        """
        rng = np.random.default_rng(seed)
        low, high = self.joint_ranges[:, 0], self.joint_ranges[:, 1]
        q = rng.uniform(low, high, size=(n, self.nv))
        qd = rng.uniform(-CHECK_VELOCITY, CHECK_VELOCITY, size=(n, self.nv))
        qdd = rng.uniform(-CHECK_ACCELERATION, CHECK_ACCELERATION, size=(n, self.nv))
        return q, qd, qdd

    def inverse_dynamics_mujoco(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """τ (nv,) from MuJoCo's ``mj_inverse``, constraints (contacts, limits, equalities) off.

        ``τ = M(q) q̈ + C(q, q̇) q̇ + g(q) + D q̇`` as MuJoCo computes it; a reference for
        tests and the load-time check, not for the control loop (it allocates).
        """
        model, data = constraint_free(self.mj_model)
        return mj_inverse(self, model, data, q, qd, qdd)

    def inverse_dynamics_pinocchio(
        self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
    ) -> np.ndarray:
        """τ (nv,) from Pinocchio: ``rnea(q, q̇, q̈) + D q̇`` (rnea ignores damping, adds armature)."""
        data = self.pin_model.createData()
        tau = pin.rnea(self.pin_model, data, self.pin_configuration(q), qd, qdd)
        return tau + self.damping * qd


def _velocity_limits(pin_model: pin.Model, nv: int) -> np.ndarray:
    """Pinocchio's velocity limits (nv,), ``inf`` where the file states none or 0."""
    limits = np.array(pin_model.velocityLimit, dtype=float).reshape(-1)
    if limits.size != nv:
        return np.full(nv, np.inf)
    return np.where((limits > 0) & np.isfinite(limits), limits, np.inf)


def _mj_gravity(mj_model: mujoco.MjModel) -> np.ndarray:
    if mj_model.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_GRAVITY):
        return np.zeros(3)
    return np.array(mj_model.opt.gravity, dtype=float)


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a)
    a.flags.writeable = False
    return a
