"""Loading a robot description: an MJCF or URDF file into MuJoCo and Pinocchio.

:func:`load_robot` reads an MJCF or URDF file into both engines, locks the joints that
are not controlled and returns a :class:`~arm_clac.robot.model.RobotModel` checked to
agree (see :mod:`arm_clac.robot.crosscheck`).

What the plant is:

* one unit-gear ``motor`` actuator per controlled joint, in arm_clac's joint order
  (``ctrl[i]`` is the torque [N·m] or force [N] on joint ``i``); actuators the file
  defines are replaced (servos too, with a note). Motors have no ctrl or force range, so
  torques are only clamped where the file states an effort limit: the replaced
  actuators' (``forcerange``, a motor's ``ctrlrange × gear``: :mod:`arm_clac.robot.actuators`)
  and the joint's ``actuatorfrcrange`` (MJCF) or ``<limit effort>`` (URDF, mapped to it
  by MuJoCo), all written into the joint's ``actuatorfrcrange`` and reported in
  ``effort_limits``; tendon, site and muscle actuators on controlled joints are refused;
* contacts disabled (``mjDSBL_CONTACT``, noted in :attr:`RobotModel.notes` when the arm
  has geoms that could collide), unless ``self_collision``; joint limits the file states
  are kept;
* URDF inertias MuJoCo refuses (not positive definite, triangle inequality) repaired in
  both engines, one note each (:mod:`arm_clac.robot.inertia`);
* viscous friction is joint damping; armature is rotor inertia (copied into Pinocchio's
  ``model.armature``); an MJCF's dry friction (``frictionloss``) is kept, for the
  regressor's Coulomb column (:mod:`arm_clac.robot.friction`), unless
  ``friction="ignore"``. Springs, gravity compensation, fluid forces and negative
  armature or friction are refused. A URDF's ``<dynamics friction>`` is dropped from
  the plant and reported in :attr:`RobotModel.notes`;
* mesh geoms of a URDF, and those of an MJCF whose mesh file is missing, are dropped;
  the MJCF's ``home`` keyframe (else its first) is the default locked posture;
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
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from arm_clac.errors import ModelError
from arm_clac.robot.actuators import actuator_limits, apply_limits, tendon_joints
from arm_clac.robot.contacts import contact_notes
from arm_clac.robot.crosscheck import (
    DEFAULT_CHECK_STATES,
    DEFAULT_TOLERANCE,
    _check_mass_matrix,
    _joint_kind,
    negative_value,
    unsupported_joint,
)
from arm_clac.robot.damping import raise_armature
from arm_clac.robot.friction import DEFAULT_COULOMB_VELOCITY
from arm_clac.robot.inertia import moved_links, repair_urdf_inertias
from arm_clac.robot.locking import lock_joints, mjcf_mimic_joints, urdf_mimic_joints
from arm_clac.robot.locking import locked_posture as posture_of
from arm_clac.robot.model import RobotModel, _mj_gravity

_MJ_MULTI_DOF = {
    int(mujoco.mjtJoint.mjJNT_FREE): "JointModelFreeFlyer",
    int(mujoco.mjtJoint.mjJNT_BALL): "JointModelSpherical",
}
"""MuJoCo's multi-DoF joints and the Pinocchio joint models they become (for messages)."""

_ONE_DOF = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))

FRICTION_CHOICES = ("model", "ignore")
"""What :func:`load_robot` does with an MJCF's dry friction (``frictionloss``)."""


def load_robot(
    path: str | Path,
    *,
    joints: Sequence[str] | None = None,
    locked_posture: Mapping[str, float] | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
    n_check: int = DEFAULT_CHECK_STATES,
    friction: str = "model",
    coulomb_velocity: float = DEFAULT_COULOMB_VELOCITY,
    self_collision: bool = False,
    armature: Sequence[tuple[Mapping[str, float], str]] = (),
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
            not named here is locked at the home keyframe's position, else at 0, or at
            the middle of its range when 0 is
            outside it.
        tolerance: Relative agreement required: ``max|Δτ| ≤ tolerance · torque_scale``.
        n_check: Number of random states of the agreement check.
        friction: ``"model"``: an MJCF's ``frictionloss`` stays in the plant (and the
            regressor gets a Coulomb column); ``"ignore"``: it is dropped, with a note.
        coulomb_velocity: Smoothing speed v_s [rad/s or m/s] of the Coulomb column.
        self_collision: Simulate contacts between the arm's own geoms (MuJoCo's default
            filter: never between a body and its parent); False (default): contacts off,
            with a note when the arm has geoms that could collide.
        armature: Raises of the armature, in order: each a least armature [kg·m² or kg]
            of controlled joints by name, and the why of the note a joint raised by it
            gets (:mod:`arm_clac.robot.rotor`, :mod:`arm_clac.robot.damping`).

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
    if friction not in FRICTION_CHOICES:
        raise ModelError(f"friction must be one of {', '.join(FRICTION_CHOICES)}, got {friction!r}")
    kind, root = _file_kind(p)
    repairs = repair_urdf_inertias(root) if kind == "URDF" else []
    text = ET.tostring(root, encoding="unicode") if repairs else None  # both engines read it
    try:
        spec = mujoco.MjSpec.from_file(str(p)) if text is None else mujoco.MjSpec.from_string(text)
    except Exception as exc:  # MuJoCo raises ValueError; keep any parser failure one line
        raise ModelError(f"{p}: MuJoCo cannot parse the {kind}: {_one_line(exc)}") from None
    if not [j for j in spec.joints if j.type != mujoco.mjtJoint.mjJNT_FREE]:
        raise ModelError(f"{p}: the model has no movable joint")
    if kind == "MJCF":  # before Pinocchio, whose messages on these are less clear
        for joint in spec.joints:
            short = _MJ_MULTI_DOF.get(int(joint.type))
            if short is not None:
                raise unsupported_joint(joint.name, short, str(p))
            for what, value in (
                ("armature (rotor inertia)", joint.armature),
                ("frictionloss (dry friction)", joint.frictionloss),
            ):
                if value < 0:
                    raise negative_value(joint.name, what, value, str(p))
    notes = _drop_meshes(spec, kind, p)
    for joint in spec.joints:
        if joint.frictionloss != 0 and (kind == "URDF" or friction == "ignore"):
            source = "URDF <dynamics friction>" if kind == "URDF" else "frictionloss"
            why = "--friction ignore" if kind == "MJCF" else "URDF friction is not modelled"
            notes.append(
                f"joint {joint.name!r}: dry friction {joint.frictionloss:g} ({source}) "
                f"dropped from the plant ({why})"
            )
            joint.frictionloss = 0.0
    try:
        if text is not None:
            pin_model = pin.buildModelFromXML(text)
        elif kind == "URDF":
            pin_model = pin.buildModelFromUrdf(str(p))
        else:
            pin_model = pin.buildModelFromMJCF(str(p))
    except Exception as exc:  # Pinocchio raises ValueError/RuntimeError
        raise ModelError(f"{p}: Pinocchio cannot load the {kind}: {_one_line(exc)}") from None

    movable = [pin_model.names[i] for i in range(1, pin_model.njoints)]
    if not movable:
        raise ModelError(f"{p}: the model has no movable joint")
    for i in range(1, pin_model.njoints):
        _joint_kind(pin_model, i, str(p))
    mimic = urdf_mimic_joints(root) if kind == "URDF" else mjcf_mimic_joints(spec)
    selected = _select_joints(joints, movable, mimic, p)
    locked = [name for name in movable if name not in selected]
    moved = moved_links(root, selected) if repairs else set()
    notes += [repair.note(repair.link in moved) for repair in repairs]
    try:
        probe = _compile(spec, kind, p)  # the file as it is: actuators, tendons, keyframes
    except ModelError:
        _check_mass_matrix(pin_model, tuple(movable), str(p))  # the clearer message, if so
        raise
    home = _home_posture(probe)
    limits, actuator_notes = actuator_limits(probe, selected, p)
    notes += actuator_notes
    notes += _drop_tendons(spec, probe, selected, p)
    posture = posture_of(pin_model, locked, locked_posture or {}, home, p)
    if locked:
        pin_model = lock_joints(spec, probe, pin_model, posture, p)
    names = [pin_model.names[i] for i in range(1, pin_model.njoints)]
    _refuse_equalities(spec, p)
    _check_mass_matrix(pin_model, tuple(names), str(p))  # before MuJoCo's terser refusal

    for actuator in list(spec.actuators):
        spec.delete(actuator)
    for key in list(spec.keys):
        spec.delete(key)
    apply_limits(spec, limits)
    spec_joints = {j.name for j in spec.joints}
    for name in names:
        if name not in spec_joints:
            raise ModelError(f"{p}: joint {name!r} is in Pinocchio's model but not in MuJoCo's")
        motor = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        motor.gear[0] = 1.0
        motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        motor.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE
    for least, why in armature:
        notes += raise_armature(spec, least, names, why, p)
    mj_model = _compile(spec, kind, p)
    pin_model.gravity = pin.Motion(np.concatenate([_mj_gravity(mj_model), np.zeros(3)]))
    _copy_armature(mj_model, pin_model, names, p)
    robot = RobotModel.from_models(
        mj_model,
        pin_model,
        path=p,
        tolerance=tolerance,
        n_check=n_check,
        coulomb_velocity=coulomb_velocity,
    )
    notes += contact_notes(mj_model, self_collision)
    return dataclasses.replace(
        robot,
        locked_joints=tuple(posture),
        locked_posture=tuple(float(v) for v in posture.values()),
        notes=tuple(notes),
        home=None if not home else np.array([home.get(n, np.nan) for n in names]),
        file_format=kind,
    )


# -- helpers ---------------------------------------------------------------------------


def _drop_meshes(spec: mujoco.MjSpec, kind: str, p: Path) -> list[str]:
    """Delete mesh geoms and assets: all of a URDF's, an MJCF's whose file is missing."""
    notes = []
    base = Path(spec.modelfiledir or p.parent) / (spec.meshdir or "")
    gone = set()
    for mesh in list(spec.meshes):
        if kind == "URDF" or not (mesh.file and (base / mesh.file).is_file()):
            gone.add(mesh.name)
            spec.delete(mesh)
    dropped = 0
    for geom in list(spec.geoms):
        if geom.type == mujoco.mjtGeom.mjGEOM_MESH and (kind == "URDF" or geom.meshname in gone):
            spec.delete(geom)
            dropped += 1
    if dropped and kind == "MJCF":
        notes.append(
            f"{dropped} mesh geom(s) dropped: their mesh files are missing (masses and "
            "inertias come from <inertial>)"
        )
    return notes


def _home_posture(probe: mujoco.MjModel) -> dict[str, float]:
    """Joint positions of the keyframe named ``home`` (else the first one), by joint name."""
    if probe.nkey == 0:
        return {}
    key = mujoco.mj_name2id(probe, mujoco.mjtObj.mjOBJ_KEY, "home")
    qpos = probe.key_qpos[max(key, 0)]
    out = {}
    for j in range(probe.njnt):
        if int(probe.jnt_type[j]) in _ONE_DOF:
            name = mujoco.mj_id2name(probe, mujoco.mjtObj.mjOBJ_JOINT, j)
            if name:
                out[name] = float(qpos[probe.jnt_qposadr[j]])
    return out


def _drop_tendons(
    spec: mujoco.MjSpec, probe: mujoco.MjModel, controlled: list[str], p: Path
) -> list[str]:
    """Delete tendons of locked joints only; refuse one on a controlled joint."""
    ids = {mujoco.mj_name2id(probe, mujoco.mjtObj.mjOBJ_JOINT, n) for n in controlled}
    notes = []
    for t, tendon in enumerate(list(spec.tendons)):
        label = tendon.name or f"#{t}"
        touched = set(tendon_joints(probe, t)) & ids
        if touched:
            joint = mujoco.mj_id2name(probe, mujoco.mjtObj.mjOBJ_JOINT, min(touched))
            raise ModelError(
                f"{p}: tendon {label!r} acts on controlled joint {joint!r}; tendons are not "
                "modelled: leave the joint out of joints"
            )
        spec.delete(tendon)
        notes.append(f"tendon {label!r} of locked joints dropped")
    return notes


def _copy_armature(
    mj_model: mujoco.MjModel, pin_model: pin.Model, names: list[str], p: Path
) -> None:
    """Pinocchio's ``model.armature`` ← MuJoCo's ``dof_armature``, joint by joint."""
    armature = np.array(pin_model.armature, dtype=float)
    for name in names:
        jid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid >= 0:
            armature[pin_model.idx_vs[pin_model.getJointId(name)]] = mj_model.dof_armature[
                mj_model.jnt_dofadr[jid]
            ]
    pin_model.armature = armature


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
