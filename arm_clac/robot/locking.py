"""Locking joints: the uncontrolled joints of a file removed from both engines at a posture.

A locked joint is deleted from MuJoCo's spec with its child body re-placed where the
joint's position put it, and removed from Pinocchio's model by ``buildReducedModel``.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from arm_clac.errors import ModelError


def locked_posture(
    pin_model: pin.Model,
    locked: list[str],
    given: Mapping[str, float],
    home: Mapping[str, float],
    p: Path,
) -> dict[str, float]:
    """Position of every locked joint: as given, else home (in range), else 0, else mid-range."""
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
        elif name in home and (not bounded or low <= home[name] <= high):
            value = float(home[name])
        elif bounded and not low <= 0.0 <= high:
            value = 0.5 * (low + high)
        else:
            value = 0.0
        out[name] = value
    return out


def lock_joints(
    spec: mujoco.MjSpec,
    probe: mujoco.MjModel,
    pin_model: pin.Model,
    posture: dict[str, float],
    p: Path,
) -> pin.Model:
    """Remove the locked joints from both engines at their posture; return Pinocchio's.

    ``probe`` is ``spec`` compiled before any joint is removed (resolved body frames,
    joint anchors and axes).
    """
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


def urdf_mimic_joints(root: ET.Element) -> dict[str, str]:
    """``{mimic joint: the joint it follows}`` from a URDF's ``<mimic>`` elements."""
    out = {}
    for joint in root.iter("joint"):
        m = joint.find("mimic")
        if m is not None and joint.get("name"):
            out[str(joint.get("name"))] = str(m.get("joint", ""))
    return out


def mjcf_mimic_joints(spec: mujoco.MjSpec) -> dict[str, str]:
    """``{joint1: joint2}`` of an MJCF's joint equalities (joint1 follows joint2)."""
    return {
        e.name1: e.name2
        for e in spec.equalities
        if e.type == mujoco.mjtEq.mjEQ_JOINT and e.name1 and e.name2
    }
