"""The file's actuators: what their replacement by unit-gear torque motors keeps and refuses.

arm_clac drives every controlled joint with one unit-gear motor (``ctrl`` = torque), so the
actuators a file defines are replaced (:func:`arm_clac.robot.load_robot`). What survives is
each actuator's *effort limit*, as a joint torque range [N·m or N] (gear ``g``):

* ``forcerange`` (``forcelimited``): ``g · forcerange`` — any actuator, servos included;
* else a motor (fixed gain ``k``, no bias, no dynamics) with ``ctrlrange``:
  ``g · k · ctrlrange``;
* intersected with the joint's own ``actuatorfrcrange``.

The limit becomes the joint's ``actuatorfrcrange`` in the plant, so MuJoCo clamps the
motor's torque to it (:attr:`RobotModel.effort_limits`). Position and velocity servos
(``<position>``, ``<velocity>``, ``<general biastype="affine">``) are replaced like
motors, with a note. Refused, since no joint torque command reproduces them: a tendon,
site, body or slider-crank transmission, or muscle dynamics, on a controlled joint.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np

from arm_clac.errors import ModelError

_JOINT_TRN = (int(mujoco.mjtTrn.mjTRN_JOINT), int(mujoco.mjtTrn.mjTRN_JOINTINPARENT))


def actuator_limits(
    probe: mujoco.MjModel, controlled: Sequence[str], p: Path
) -> tuple[dict[str, tuple[float, float]], list[str]]:
    """Effort range [N·m or N] per controlled joint from the file's actuators, and notes.

    Args:
        probe: The file compiled as it is (actuators, tendons and all joints).
        controlled: Names of the controlled joints.
        p: The file, for messages.

    Returns:
        ``{joint: (low, high)}`` for the joints with a limit, and one note per replaced
        servo, geared motor or limited motor of a controlled joint.

    Raises:
        ModelError: a tendon, site, body or slider-crank transmission, or a muscle, acts
            on a controlled joint.
    """
    jid = {mujoco.mj_name2id(probe, mujoco.mjtObj.mjOBJ_JOINT, n): n for n in controlled}
    limits: dict[str, tuple[float, float]] = {}
    notes = []
    for i in range(probe.nu):
        label = mujoco.mj_id2name(probe, mujoco.mjtObj.mjOBJ_ACTUATOR, i) or f"#{i}"
        trn = int(probe.actuator_trntype[i])
        moved = _moved_joints(probe, i)
        hit = [jid[j] for j in moved if j in jid]
        if not hit:
            continue
        what = mujoco.mjtTrn(trn).name.removeprefix("mjTRN_").lower()
        if trn not in _JOINT_TRN:
            raise ModelError(
                f"{p}: actuator {label!r} drives controlled joint {hit[0]!r} through a {what} "
                "transmission; allowed: joint actuators (or leave the joint out of joints)"
            )
        if _is_muscle(probe, i):
            raise ModelError(
                f"{p}: actuator {label!r} on controlled joint {hit[0]!r} is a muscle; allowed: "
                "motors and position/velocity servos (replaced by torque motors)"
            )
        name = hit[0]
        gear = float(probe.actuator_gear[i, 0])
        span = _effort_span(probe, i, gear)
        if span is not None:
            low, high = limits.get(name, (0.0, 0.0))
            limits[name] = (low + span[0], high + span[1])
        servo = probe.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_AFFINE
        if servo or span is not None or gear != 1.0:
            kind = "position/velocity servo" if servo else "motor"
            kept = f"effort limit [{span[0]:g}, {span[1]:g}] kept" if span else "no effort limit"
            notes.append(
                f"actuator {label!r} ({kind}, gear {gear:g}) on joint {name!r} replaced by a "
                f"unit-gear torque motor; {kept}"
            )
    for jnt, name in jid.items():
        if probe.jnt_actfrclimited[jnt]:
            own = tuple(float(x) for x in probe.jnt_actfrcrange[jnt])
            low, high = limits.get(name, (-np.inf, np.inf))
            limits[name] = (max(low, own[0]), min(high, own[1]))
    return limits, notes


def apply_limits(spec: mujoco.MjSpec, limits: dict[str, tuple[float, float]]) -> None:
    """Write each limit into the joint's ``actuatorfrcrange`` (MuJoCo clamps the motor to it)."""
    for joint in spec.joints:
        if joint.name in limits:
            joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
            joint.actfrcrange = np.array(limits[joint.name], dtype=float)


def _effort_span(probe: mujoco.MjModel, i: int, gear: float) -> tuple[float, float] | None:
    """Joint torque range of actuator ``i``: ``g·forcerange``, or ``g·k·ctrlrange`` of a motor."""
    motor = (
        probe.actuator_gaintype[i] == mujoco.mjtGain.mjGAIN_FIXED
        and probe.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_NONE
        and probe.actuator_dyntype[i] == mujoco.mjtDyn.mjDYN_NONE
    )
    if probe.actuator_forcelimited[i]:
        ends = gear * np.asarray(probe.actuator_forcerange[i], dtype=float)
    elif motor and probe.actuator_ctrllimited[i]:
        ends = gear * probe.actuator_gainprm[i, 0] * np.asarray(probe.actuator_ctrlrange[i])
    else:
        return None
    return float(ends.min()), float(ends.max())


def _is_muscle(probe: mujoco.MjModel, i: int) -> bool:
    return (
        probe.actuator_dyntype[i] == mujoco.mjtDyn.mjDYN_MUSCLE
        or probe.actuator_gaintype[i] == mujoco.mjtGain.mjGAIN_MUSCLE
        or probe.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_MUSCLE
    )


def _moved_joints(probe: mujoco.MjModel, i: int) -> list[int]:
    """Joint ids actuator ``i`` moves: its joint, its tendon's, or all (site, body)."""
    trn, target = int(probe.actuator_trntype[i]), int(probe.actuator_trnid[i, 0])
    if trn in _JOINT_TRN:
        return [target]
    if trn == mujoco.mjtTrn.mjTRN_TENDON:
        return tendon_joints(probe, target)
    return list(range(probe.njnt))


def tendon_joints(probe: mujoco.MjModel, t: int) -> list[int]:
    """Joint ids a tendon wraps (fixed tendons; a spatial tendon moves every joint)."""
    adr, num = int(probe.tendon_adr[t]), int(probe.tendon_num[t])
    kinds = probe.wrap_type[adr : adr + num]
    if np.all(kinds == mujoco.mjtWrap.mjWRAP_JOINT):
        return [int(j) for j in probe.wrap_objid[adr : adr + num]]
    return list(range(probe.njnt))
