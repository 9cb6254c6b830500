"""Loading a robot description: an MJCF or URDF file into MuJoCo and Pinocchio.

:func:`load_robot` reads an MJCF or URDF file into both engines, locks the joints that
are not controlled and returns a :class:`~arm_clac.robot.model.RobotModel` checked to
agree (see :mod:`arm_clac.robot.crosscheck`).

What the plant is:

* one unit-gear ``motor`` actuator per controlled joint, in arm_clac's joint order
  (``ctrl[i]`` is the torque [N·m] or force [N] on joint ``i``); actuators the file
  defines are replaced. Motors have no ctrl or force range, so torques are only clamped
  where the file states an effort limit: the joint's ``actuatorfrcrange`` (MJCF) or
  ``<limit effort>`` (URDF, mapped to it by MuJoCo), reported in ``effort_limits``;
* contacts disabled (``mjDSBL_CONTACT``); joint limits the file states are kept;
* viscous friction is joint damping; armature, MJCF dry friction (``frictionloss``),
  springs, gravity compensation and fluid forces are refused, since the regressor has
  no column for them. A URDF's ``<dynamics friction>`` (which MuJoCo would map to
  ``frictionloss``, a soft constraint that no ``f·sign(q̇)`` column reproduces) is
  dropped from the plant and reported in :attr:`RobotModel.notes`;
* the controlled joints are chosen by name; every other joint is *locked* at a posture
  (removed from both engines: the child body is re-placed at the locked angle in
  MuJoCo, ``buildReducedModel`` in Pinocchio). By default mimic joints (URDF
  ``<mimic>``, MJCF joint equalities: gripper fingers) are locked and all others
  controlled. Any remaining equality constraint (a closed chain or a joint coupling)
  is refused, as are floating bases and joints that are not 1-DoF, and a model whose
  mass matrix is singular (movable links without ``<inertial>``).
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from arm_clac.errors import ModelError
from arm_clac.robot.crosscheck import (
    DEFAULT_CHECK_STATES,
    DEFAULT_TOLERANCE,
    _check_mass_matrix,
    _joint_kind,
)
from arm_clac.robot.model import RobotModel, _mj_gravity


def load_robot(
    path: str | Path,
    *,
    joints: Sequence[str] | None = None,
    locked_posture: Mapping[str, float] | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
    n_check: int = DEFAULT_CHECK_STATES,
) -> RobotModel:
    """Load an MJCF or URDF arm into MuJoCo and Pinocchio and check that they agree.

    The format is read from the root element (``<mujoco>``: MJCF, ``<robot>``: URDF),
    not the file name.

    * URDF: Pinocchio reads the file (``buildModelFromUrdf``); MuJoCo parses it with
      ``MjSpec.from_file`` and its mesh geoms and mesh assets are deleted before
      compiling (masses and inertias come from ``<inertial>``), so missing, DAE or
      ``package://`` meshes do not matter. Gravity may be given in a ``<mujoco><option
      gravity>`` extension (MuJoCo's default is 9.81 m/s²). ``<dynamics friction>`` is
      dropped (see :attr:`RobotModel.notes`); a root link named ``world`` is the world.
    * MJCF: MuJoCo reads the file; Pinocchio via ``buildModelFromMJCF``.

    In both cases the file's actuators are replaced by one unit-gear motor per joint
    and MuJoCo's gravity is copied into Pinocchio (which otherwise uses 9.81 m/s²).

    Args:
        path: The robot description (MJCF ``.xml`` or URDF).
        joints: Names of the joints to control; the others are locked at
            ``locked_posture`` (removed from MuJoCo's tree, ``buildReducedModel`` in
            Pinocchio). ``None``: every movable joint that is not a mimic joint. The
            order is always the model's tree order.
        locked_posture: Position [rad or m] of locked joints, by name. A locked joint
            not named here is locked at 0, or at the middle of its range when 0 is
            outside it.
        tolerance: Relative agreement required: ``max|Δτ| ≤ tolerance · torque_scale``.
        n_check: Number of random states of the agreement check.

    Returns:
        The checked robot model.

    Raises:
        ModelError: missing, malformed or unknown file; no movable joint; unknown,
            mimic or unsupported joints; a closed chain or coupling; movable links
            without inertia; the engines disagree.
    """
    p = Path(path)
    if not p.is_file():
        raise ModelError(f"{p}: no such robot description file")
    kind, root = _file_kind(p)
    try:
        spec = mujoco.MjSpec.from_file(str(p))
    except Exception as exc:  # MuJoCo raises ValueError; keep any parser failure one line
        raise ModelError(f"{p}: MuJoCo cannot parse the {kind}: {_one_line(exc)}") from None
    if not [j for j in spec.joints if j.type != mujoco.mjtJoint.mjJNT_FREE]:
        raise ModelError(f"{p}: the model has no movable joint")
    notes: list[str] = []
    if kind == "URDF":
        for geom in list(spec.geoms):
            if geom.type == mujoco.mjtGeom.mjGEOM_MESH:
                spec.delete(geom)
        for mesh in list(spec.meshes):
            spec.delete(mesh)
        for joint in spec.joints:
            if joint.frictionloss != 0:
                notes.append(
                    f"joint {joint.name!r}: dry friction {joint.frictionloss:g} (URDF <dynamics "
                    "friction>) dropped: the regressor has no Coulomb-friction column"
                )
                joint.frictionloss = 0.0
    try:
        pin_model = (
            pin.buildModelFromUrdf(str(p)) if kind == "URDF" else pin.buildModelFromMJCF(str(p))
        )
    except Exception as exc:  # Pinocchio raises ValueError/RuntimeError
        raise ModelError(f"{p}: Pinocchio cannot load the {kind}: {_one_line(exc)}") from None

    movable = [pin_model.names[i] for i in range(1, pin_model.njoints)]
    if not movable:
        raise ModelError(f"{p}: the model has no movable joint")
    for i in range(1, pin_model.njoints):
        _joint_kind(pin_model, i, str(p))
    mimic = _urdf_mimic_joints(root) if kind == "URDF" else _mjcf_mimic_joints(spec)
    selected = _select_joints(joints, movable, mimic, p)
    locked = [name for name in movable if name not in selected]
    posture = _locked_posture(pin_model, locked, locked_posture or {}, p)
    if locked:
        pin_model = _lock_joints(spec, pin_model, posture, p)
    names = [pin_model.names[i] for i in range(1, pin_model.njoints)]
    _refuse_equalities(spec, p)
    _check_mass_matrix(pin_model, tuple(names), str(p))  # before MuJoCo's terser refusal

    for actuator in list(spec.actuators):
        spec.delete(actuator)
    for key in list(spec.keys):
        spec.delete(key)
    spec_joints = {j.name for j in spec.joints}
    for name in names:
        if name not in spec_joints:
            raise ModelError(f"{p}: joint {name!r} is in Pinocchio's model but not in MuJoCo's")
        motor = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        motor.gear[0] = 1.0
        motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        motor.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE
    mj_model = _compile(spec, kind, p)
    pin_model.gravity = pin.Motion(np.concatenate([_mj_gravity(mj_model), np.zeros(3)]))
    robot = RobotModel.from_models(
        mj_model, pin_model, path=p, tolerance=tolerance, n_check=n_check
    )
    return dataclasses.replace(
        robot,
        locked_joints=tuple(posture),
        locked_posture=tuple(float(v) for v in posture.values()),
        notes=tuple(notes),
    )


# -- helpers ---------------------------------------------------------------------------


def _file_kind(p: Path) -> tuple[str, ET.Element]:
    try:
        root = ET.parse(p).getroot()
    except ET.ParseError as exc:
        raise ModelError(f"{p}: malformed XML: {_one_line(exc)}") from None
    except OSError as exc:
        raise ModelError(f"{p}: cannot read: {exc.strerror}") from None
    if root.tag == "robot":
        return "URDF", root
    if root.tag == "mujoco":
        return "MJCF", root
    raise ModelError(
        f"{p}: neither URDF (<robot>) nor MJCF (<mujoco>): the root element is <{root.tag}>"
    )


def _compile(spec: mujoco.MjSpec, kind: str, p: Path) -> mujoco.MjModel:
    try:
        return spec.compile()
    except Exception as exc:
        text = _one_line(exc)
        if "mass and inertia of moving bodies" in text:
            raise ModelError(
                f"{p}: a movable link has no mass or inertia ({text}); give every link "
                "below a joint an <inertial> with mass > 0"
            ) from None
        raise ModelError(f"{p}: MuJoCo cannot compile the {kind}: {text}") from None


def _urdf_mimic_joints(root: ET.Element) -> dict[str, str]:
    """``{mimic joint: the joint it follows}`` from a URDF's ``<mimic>`` elements."""
    out = {}
    for joint in root.iter("joint"):
        m = joint.find("mimic")
        if m is not None and joint.get("name"):
            out[str(joint.get("name"))] = str(m.get("joint", ""))
    return out


def _mjcf_mimic_joints(spec: mujoco.MjSpec) -> dict[str, str]:
    """``{joint1: joint2}`` of an MJCF's joint equalities (joint1 follows joint2)."""
    return {
        e.name1: e.name2
        for e in spec.equalities
        if e.type == mujoco.mjtEq.mjEQ_JOINT and e.name1 and e.name2
    }


def _select_joints(
    joints: Sequence[str] | None, movable: list[str], mimic: dict[str, str], p: Path
) -> list[str]:
    """The controlled joints: the requested ones (checked), else every non-mimic joint."""
    if joints is None:
        chosen = [name for name in movable if name not in mimic]
        if not chosen:
            raise ModelError(f"{p}: every movable joint is a mimic joint")
        return chosen
    joints = tuple(joints)
    unknown = [j for j in joints if j not in movable]
    if unknown:
        raise ModelError(f"{p}: unknown joint {unknown[0]!r}; movable joints: {', '.join(movable)}")
    if not joints:
        raise ModelError(f"{p}: joints selects no joint; movable joints: {', '.join(movable)}")
    coupled = [j for j in joints if j in mimic]
    if coupled:
        j = coupled[0]
        raise ModelError(
            f"{p}: joint {j!r} mimics {mimic[j]!r} (a coupled joint, e.g. a gripper finger) and "
            "cannot be controlled on its own; leave it out of joints (it is then locked)"
        )
    return [name for name in movable if name in joints]


def _locked_posture(
    pin_model: pin.Model, locked: list[str], given: Mapping[str, float], p: Path
) -> dict[str, float]:
    """Position of every locked joint: as given, else 0, else the middle of its range."""
    unknown = sorted(set(given) - set(locked))
    if unknown:
        raise ModelError(
            f"{p}: locked_posture names {unknown[0]!r}, which is not a locked joint; locked "
            f"joints: {', '.join(locked) or '(none)'}"
        )
    out = {}
    for name in locked:
        i = pin_model.getJointId(name)
        idx = pin_model.idx_qs[i]
        low, high = pin_model.lowerPositionLimit[idx], pin_model.upperPositionLimit[idx]
        bounded = pin_model.nqs[i] == 1 and np.isfinite(low) and np.isfinite(high) and low < high
        if name in given:
            value = float(given[name])
            if not math.isfinite(value) or (bounded and not low <= value <= high):
                raise ModelError(
                    f"{p}: locked_posture of joint {name!r} is {value!r}, outside its range "
                    f"[{low:g}, {high:g}]"
                )
        elif bounded and not low <= 0.0 <= high:
            value = 0.5 * (low + high)
        else:
            value = 0.0
        out[name] = value
    return out


def _lock_joints(
    spec: mujoco.MjSpec, pin_model: pin.Model, posture: dict[str, float], p: Path
) -> pin.Model:
    """Remove the locked joints from both engines at their posture; return Pinocchio's."""
    probe = _compile(spec, "model", p)  # resolved body frames, joint anchors and axes
    q_ref = pin.neutral(pin_model)
    for name, value in posture.items():
        i = pin_model.getJointId(name)
        idx = pin_model.idx_qs[i]
        if pin_model.nqs[i] == 2:  # continuous: (cos, sin)
            q_ref[idx], q_ref[idx + 1] = math.cos(value), math.sin(value)
        else:
            q_ref[idx] = value
        _place_locked_body(spec, probe, name, value, p)
    for eq in list(spec.equalities):
        if eq.type == mujoco.mjtEq.mjEQ_JOINT and (eq.name1 in posture or eq.name2 in posture):
            spec.delete(eq)  # a mimic coupling of a locked joint
    ids = [pin_model.getJointId(name) for name in posture]
    return pin.buildReducedModel(pin_model, ids, q_ref)


def _place_locked_body(
    spec: mujoco.MjSpec, probe: mujoco.MjModel, name: str, value: float, p: Path
) -> None:
    """Delete joint ``name`` from ``spec`` and move its body to where ``value`` put it.

    A hinge at anchor ``c`` with axis ``a`` (body frame) turned by ``θ = value − ref``
    moves the body frame by ``T(c) R(a, θ) T(−c)``; a slide by ``(value − ref) a``:
    ``pos ← pos + R_b (c − R c)`` (hinge) or ``pos + R_b a d`` (slide), ``quat ← quat ⊗ q``.
    """
    joint = spec.joint(name)
    body = joint.parent
    jid = mujoco.mj_name2id(probe, mujoco.mjtObj.mjOBJ_JOINT, name)
    bid = int(probe.jnt_bodyid[jid])
    if int(probe.body_jntadr[bid]) != jid and value != 0.0:
        raise ModelError(
            f"{p}: cannot lock joint {name!r} at {value:g}: it is not the first joint of its "
            "body; lock it at 0 or control it"
        )
    if body.frame is not None and value != 0.0:
        raise ModelError(
            f"{p}: cannot lock joint {name!r} at {value:g}: its body sits in a <frame>"
        )
    pos = np.array(probe.body_pos[bid], dtype=float)
    quat = np.array(probe.body_quat[bid], dtype=float)
    anchor = np.array(probe.jnt_pos[jid], dtype=float)
    axis = np.array(probe.jnt_axis[jid], dtype=float)
    shift = value - float(probe.qpos0[probe.jnt_qposadr[jid]])
    rot_flat = np.zeros(9)
    mujoco.mju_quat2Mat(rot_flat, quat)
    rot_b = rot_flat.reshape(3, 3)
    if probe.jnt_type[jid] == mujoco.mjtJoint.mjJNT_SLIDE:
        pos = pos + rot_b @ (axis * shift)
    else:
        dq = np.zeros(4)
        mujoco.mju_axisAngle2Quat(dq, axis, shift)
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, dq)
        pos = pos + rot_b @ (anchor - rot.reshape(3, 3) @ anchor)
        new = np.zeros(4)
        mujoco.mju_mulQuat(new, quat, dq)
        quat = new
    if value != 0.0:
        body.pos = pos
        body.quat = quat
        body.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT
    spec.delete(joint)


def _refuse_equalities(spec: mujoco.MjSpec, p: Path) -> None:
    """Refuse the equality constraints left: closed chains and couplings of controlled joints."""
    for k, eq in enumerate(spec.equalities):
        label = repr(eq.name) if eq.name else f"#{k}"
        what = mujoco.mjtEq(eq.type).name.removeprefix("mjEQ_").lower()
        if eq.type == mujoco.mjtEq.mjEQ_JOINT:
            raise ModelError(
                f"{p}: equality {label} ({what}) couples joint {eq.name1!r} to {eq.name2!r}: "
                "arm_clac controls independent joints; leave the coupled one out of joints"
            )
        raise ModelError(
            f"{p}: equality {label} ({what}, between {eq.name1!r} and {eq.name2!r}) closes a "
            "kinematic loop: arm_clac handles open serial chains only"
        )


def _one_line(exc: BaseException) -> str:
    """The exception's message on one line (Pinocchio's: only the part after "message:")."""
    text = str(exc)
    if "message:" in text:  # Pinocchio prefixes file, function and line of its C++ source
        text = text.rsplit("message:", 1)[1]
    return " ".join(text.split()) or type(exc).__name__
