"""The cross-engine check: a MuJoCo plant and a Pinocchio model describe the same arm.

:meth:`RobotModel.from_models <arm_clac.robot.model.RobotModel.from_models>` pairs the two
engines only if their joints match **by name** (1-DoF joints of a fixed-base serial arm),
the plant has one unit-gear motor per joint, no force the regressor has no column for
(springs, gravity compensation, fluid forces) is present, armature and dry friction are
not negative, and the mass matrix is regular. Then the two engines are compared on random
states inside the joint ranges:

    τ_Pinocchio = RNEA(q, q̇, q̈) + D q̇        vs.        τ_MuJoCo = mj_inverse(q, q̇, q̈)

(Pinocchio's RNEA adds the armature ``a_j q̈_j`` from ``model.armature``; contacts, joint
limits, equality constraints and MuJoCo's dry friction — a constraint — disabled for the
comparison), and a pair that differs by more than ``tolerance · torque_scale`` is refused
with a message naming the likely cause (gravity, damping, armature, masses, or the joint
that differs most). The dry friction is compared on its own
(:mod:`arm_clac.robot.friction`).
"""

from __future__ import annotations

import copy
import math

import mujoco
import numpy as np
import pinocchio as pin

from arm_clac.errors import ModelError
from arm_clac.robot.pair import EnginePair

DEFAULT_TOLERANCE = 1e-9
"""Relative agreement required at load: ``max|Δτ| ≤ tolerance · torque_scale``."""

DEFAULT_CHECK_STATES = 200
"""Number of random states of the load-time agreement check."""

CHECK_SEED = 0
"""Seed of the load-time check (fixed: loading is deterministic)."""

CHECK_VELOCITY = 3.0
"""Joint velocities of the check are uniform in ±CHECK_VELOCITY [rad/s or m/s]."""

CHECK_ACCELERATION = 10.0
"""Joint accelerations of the check are uniform in ±CHECK_ACCELERATION [rad/s² or m/s²]."""

_REVOLUTE = frozenset(
    {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
)
_CONTINUOUS = frozenset(
    {"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned"}
)
_PRISMATIC = frozenset(
    {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}
)

JOINT_TYPES = ("revolute", "continuous", "prismatic")
"""Joint types arm_clac handles (1 DoF each); continuous = revolute without limits."""

MASS_MATRIX_TOLERANCE = 1e-12
"""``λ_min(M) ≤ MASS_MATRIX_TOLERANCE · λ_max(M)`` counts as a singular mass matrix."""

MASS_MATRIX_STATES = 20
"""Random configurations at which the mass matrix is checked at load."""

_UNSUPPORTED_JOINTS = {
    "JointModelFreeFlyer": "a floating base (free-flyer, 6 DoF): fix the root link to the "
    "world (URDF: no floating joint; MJCF: no <freejoint>)",
    "JointModelPlanar": "a planar joint (3 DoF)",
    "JointModelSpherical": "a ball joint (3 DoF)",
    "JointModelSphericalZYX": "a ball joint (3 DoF)",
    "JointModelTranslation": "a translation joint (3 DoF)",
    "JointModelMimic": "a mimic joint (coupled to another joint): leave it out of joints",
    "JointModelComposite": "a composite joint (several DoF in one body)",
}
"""Why a Pinocchio joint model is refused, for the messages."""


def _joint_kind(pin_model: pin.Model, i: int, where: str) -> str:
    """``"revolute"``, ``"continuous"`` or ``"prismatic"`` of Pinocchio joint ``i``, or refuse."""
    short = pin_model.joints[i].shortname()
    if short in _REVOLUTE:
        return "revolute"
    if short in _CONTINUOUS:
        return "continuous"
    if short in _PRISMATIC:
        return "prismatic"
    raise unsupported_joint(pin_model.names[i], short, where)


def negative_value(name: str, what: str, value: float, where: str) -> ModelError:
    """The one-line refusal of a negative armature or dry friction of joint ``name``."""
    return ModelError(f"{where}: joint {name!r} has {what} {value:g}; it must be >= 0")


def unsupported_joint(name: str, short: str, where: str) -> ModelError:
    """The one-line refusal of joint ``name`` of Pinocchio type ``short``."""
    why = _UNSUPPORTED_JOINTS.get(short, "not a 1-DoF joint")
    return ModelError(
        f"{where}: joint {name!r} is a {short}; supported: "
        f"{', '.join(JOINT_TYPES)} joints of a fixed-base serial arm, and this is {why}"
    )


def _match_joints(
    mj_model: mujoco.MjModel, pin_model: pin.Model, where: str
) -> tuple[tuple[str, ...], tuple[str, ...], np.ndarray, np.ndarray, np.ndarray]:
    """Joint names and types in Pinocchio order, with Pinocchio/MuJoCo index maps."""
    if pin_model.njoints <= 1 or mj_model.nv == 0:
        raise ModelError(f"{where}: the model has no movable joint")
    names, types, pin_q, mj_qpos, mj_dof = [], [], [], [], []
    for i in range(1, pin_model.njoints):
        name = pin_model.names[i]
        kind = _joint_kind(pin_model, i, where)
        mj_type = (
            mujoco.mjtJoint.mjJNT_SLIDE if kind == "prismatic" else mujoco.mjtJoint.mjJNT_HINGE
        )
        jid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            raise ModelError(f"{where}: joint {name!r} is in Pinocchio's model but not in MuJoCo's")
        if mj_model.jnt_type[jid] != mj_type:
            raise ModelError(
                f"{where}: joint {name!r} is {kind} in Pinocchio but "
                f"{mujoco.mjtJoint(mj_model.jnt_type[jid]).name} in MuJoCo"
            )
        names.append(name)
        types.append(kind)
        pin_q.append(pin_model.idx_qs[i])
        mj_qpos.append(mj_model.jnt_qposadr[jid])
        mj_dof.append(mj_model.jnt_dofadr[jid])
    if mj_model.nv != len(names):
        extra = sorted(
            {
                mujoco.mj_id2name(mj_model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"#{j}"
                for j in range(mj_model.njnt)
            }
            - set(names)
        )
        raise ModelError(f"{where}: MuJoCo has joints Pinocchio lacks: {', '.join(extra)}")
    as_int = lambda xs: np.array(xs, dtype=np.intp)  # noqa: E731
    return tuple(names), tuple(types), as_int(pin_q), as_int(mj_qpos), as_int(mj_dof)


def _check_actuators(mj_model: mujoco.MjModel, names: tuple[str, ...], where: str) -> None:
    if mj_model.nu != len(names):
        raise ModelError(
            f"{where}: the plant needs one motor per joint ({len(names)}), it has {mj_model.nu}"
        )
    for i, name in enumerate(names):
        target = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, name)
        ok = (
            mj_model.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT
            and mj_model.actuator_trnid[i, 0] == target
            and mj_model.actuator_gear[i, 0] == 1.0
            and mj_model.actuator_dyntype[i] == mujoco.mjtDyn.mjDYN_NONE
            and mj_model.actuator_gaintype[i] == mujoco.mjtGain.mjGAIN_FIXED
            and mj_model.actuator_gainprm[i, 0] == 1.0
            and mj_model.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_NONE
            and not mj_model.actuator_ctrllimited[i]
            and not mj_model.actuator_forcelimited[i]
        )
        if not ok:
            raise ModelError(
                f"{where}: actuator {i} must be an unlimited unit-gear motor on joint {name!r}"
            )


def _refuse_unsupported(
    mj_model: mujoco.MjModel,
    names: tuple[str, ...],
    mj_dof: np.ndarray,
    where: str,
) -> None:
    """Refuse the forces arm_clac's regressor has no column for, and negative ones."""
    negative = (
        ("armature (rotor inertia)", mj_model.dof_armature[mj_dof]),
        ("frictionloss (dry friction)", mj_model.dof_frictionloss[mj_dof]),
    )
    for what, values in negative:
        bad = np.flatnonzero(np.asarray(values) < 0)
        if bad.size:
            k = int(bad[0])
            raise negative_value(names[k], what, float(values[k]), where)
    stiffness = mj_model.jnt_stiffness[[mj_model.dof_jntid[d] for d in mj_dof]]
    bad = np.flatnonzero(stiffness != 0)
    if bad.size:
        k = int(bad[0])
        raise ModelError(
            f"{where}: joint {names[k]!r} has spring stiffness {stiffness[k]:g}; arm_clac models "
            "rigid bodies, armature, viscous damping and dry friction only — set it to 0"
        )
    if np.any(mj_model.body_gravcomp != 0):
        raise ModelError(f"{where}: gravity compensation (gravcomp) is not supported")
    if mj_model.opt.density != 0 or mj_model.opt.viscosity != 0:
        raise ModelError(f"{where}: fluid forces (option density/viscosity) are not supported")


def _check_mass_matrix(pin_model: pin.Model, names: tuple[str, ...], where: str) -> None:
    """Refuse a singular mass matrix M(q) (links below a joint with no mass or inertia).

    ``M`` (Pinocchio's ``crba``, upper triangle mirrored) is checked at the neutral
    configuration and :data:`MASS_MATRIX_STATES` random ones; the joint named is the
    largest component of the eigenvector of ``λ_min(M)``.
    """
    data = pin_model.createData()
    rng = np.random.default_rng(CHECK_SEED)
    configs = [pin.neutral(pin_model)]
    for _ in range(MASS_MATRIX_STATES):
        q = pin.neutral(pin_model)
        for i in range(1, pin_model.njoints):
            idx, nq = pin_model.idx_qs[i], pin_model.nqs[i]
            low, high = pin_model.lowerPositionLimit[idx], pin_model.upperPositionLimit[idx]
            if nq == 2:  # continuous: (cos, sin) of a random angle
                angle = rng.uniform(-math.pi, math.pi)
                q[idx], q[idx + 1] = math.cos(angle), math.sin(angle)
            elif nq == 1:
                finite = math.isfinite(low) and math.isfinite(high) and low < high
                q[idx] = rng.uniform(low, high) if finite else rng.uniform(-math.pi, math.pi)
        configs.append(q)
    for q in configs:
        m = pin.crba(pin_model, data, q)
        m = np.triu(m) + np.triu(m, 1).T
        values, vectors = np.linalg.eigh(m)
        if values[0] > MASS_MATRIX_TOLERANCE * max(values[-1], float(np.finfo(float).tiny)):
            continue
        j = int(np.argmax(np.abs(vectors[:, 0])))
        joint_id = pin_model.getJointId(names[j])
        links = [
            f.name for f in pin_model.frames if f.type == pin.BODY and f.parentJoint == joint_id
        ]
        link = f" (link {links[0]!r} and those below it)" if links else ""
        raise ModelError(
            f"{where}: the mass matrix is singular (λ_min(M) = {values[0]:.3g}): joint "
            f"{names[j]!r} moves no mass or inertia{link}; give every movable link an "
            "<inertial> with mass > 0 and a positive-definite inertia"
        )


def constraint_free(mj_model: mujoco.MjModel) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """A shallow copy of ``mj_model`` with every constraint disabled, and data for it."""
    model = copy.copy(mj_model)
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    return model, mujoco.MjData(model)


def mj_inverse(
    robot: EnginePair,
    model: mujoco.MjModel,
    data: mujoco.MjData,
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
) -> np.ndarray:
    """τ (nv,) [N·m or N] from ``mj_inverse`` of ``(model, data)`` (:func:`constraint_free`).

    Every other degree of freedom of the file at ``qpos0``, at rest.
    """
    data.qpos[:] = model.qpos0
    data.qvel[:] = 0.0
    data.qacc[:] = 0.0
    data.qpos[robot.mj_qpos_index] = q
    data.qvel[robot.mj_dof_index] = qd
    data.qacc[robot.mj_dof_index] = qdd
    mujoco.mj_inverse(model, data)
    return data.qfrc_inverse[robot.mj_dof_index].copy()


def _measure_agreement(robot: EnginePair, n: int) -> tuple[float, float, np.ndarray]:
    """Max |Δτ| [N·m], max |τ| [N·m] and the per-joint max |Δτ| over ``n`` states of ``robot``."""
    model, data = constraint_free(robot.mj_model)
    pdata = robot.pin_model.createData()
    worst = np.zeros(robot.nv)
    scale = 0.0
    for q, qd, qdd in zip(*robot.sample_states(n), strict=True):
        tau_mj = mj_inverse(robot, model, data, q, qd, qdd)
        tau_pin = pin.rnea(robot.pin_model, pdata, robot.pin_configuration(q), qd, qdd)
        tau_pin = tau_pin + robot.damping * qd
        worst = np.maximum(worst, np.abs(tau_pin - tau_mj))
        scale = max(scale, float(np.max(np.abs(tau_mj))))
    scale = max(scale, float(np.finfo(float).tiny))
    return float(worst.max()), scale, worst


def _explain_mismatch(
    robot: EnginePair, where: str, mismatch: float, scale: float, worst: np.ndarray
) -> str:
    j = int(np.argmax(worst))
    head = (
        f"{where}: MuJoCo and Pinocchio disagree: max |Δτ| = {mismatch:.3g} N·m > "
        f"{robot.tolerance:g} · {scale:.3g} N·m, largest at joint {robot.joint_names[j]!r}"
    )
    causes = []
    g_pin = np.asarray(robot.pin_model.gravity.linear, dtype=float)
    if np.max(np.abs(g_pin - robot.gravity)) > 1e-12:
        causes.append(
            f"gravity differs: MuJoCo {_fmt_vec(robot.gravity)} vs Pinocchio {_fmt_vec(g_pin)} m/s²"
        )
    d_mj = _mj_damping(robot.mj_model)[robot.mj_dof_index]
    diff = np.flatnonzero(np.abs(d_mj - robot.damping) > 1e-12)
    if diff.size:
        k = int(diff[0])
        causes.append(
            f"damping differs at joint {robot.joint_names[k]!r}: MuJoCo {d_mj[k]:g} vs "
            f"Pinocchio {robot.damping[k]:g} N·m·s"
        )
    a_pin = np.asarray(robot.pin_model.armature, dtype=float)
    diff = np.flatnonzero(np.abs(robot.armature - a_pin) > 1e-12)
    if diff.size:
        k = int(diff[0])
        causes.append(
            f"armature differs at joint {robot.joint_names[k]!r}: MuJoCo {robot.armature[k]:g} "
            f"vs Pinocchio {a_pin[k]:g} kg·m²"
        )
    m_mj = float(np.sum(robot.mj_model.body_mass))
    m_pin = float(sum(inertia.mass for inertia in robot.pin_model.inertias))
    if abs(m_mj - m_pin) > 1e-9 * max(1.0, m_mj):
        causes.append(
            f"total mass differs: MuJoCo {m_mj:g} vs Pinocchio {m_pin:g} kg (a body "
            "dropped? Pinocchio's MJCF parser skips bodies inside <frame>)"
        )
    if not causes:
        causes.append("inertial parameters or joint placements differ")
    return f"{head}; likely cause: {'; '.join(causes)}"


def _mj_damping(mj_model: mujoco.MjModel) -> np.ndarray:
    if mj_model.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_DAMPER):
        return np.zeros(mj_model.nv)
    return np.array(mj_model.dof_damping, dtype=float)


def _fmt_vec(v: np.ndarray) -> str:
    return "(" + ", ".join(f"{x:g}" for x in v) + ")"
