"""Rotor inertia for joints whose own damping settles within one control period.

A joint j with viscous damping ``D_j`` [N·m·s/rad] and inertia ``M_jj`` [kg·m²] relaxes
with the time constant ``M_jj / D_j``. MuJoCo integrates joint damping implicitly, so the
plant stays stable at any ratio, but once ``dt D_j / M_jj`` passes about 1 the damping
settles within one control period ``dt``: the plant's step is ``(M + dt D)⁻¹`` rather than
the held-torque step the sampled controller assumes, and MuJoCo's forward acceleration (the
regression's measured q̈) is far from the acceleration it integrates. On TIAGo's arm
(``arm_7_joint``: ``M_jj`` = 4e-6 kg·m², ``D`` = 1 N·m·s/rad, so 250 per 1 ms period) even
the oracle θ̂ = θ tracks at 0.2 rad, and uniform forgetting diverges.

The URDF states the link inertia and the damping but not the motor's rotor inertia
reflected through its gear, which on a real arm dominates a light wrist link. So the
benchmark's default adds the armature that brings each joint's damping step down to
``robot.max_damping_step`` (default 0.2, the plant step's target of
:mod:`arm_clac.plant_step`)::

    a_j = a_j,file + max(0, dt D_j / h − min_q M_jj(q))        (h = max_damping_step)

with ``M_jj`` the file's inertia (its armature included) at the minimum over seeded random
postures. This is a model change; each joint so changed gets a note in ``model_notes``
naming its old and new armature, and ``robot.max_damping_step = inf`` keeps the file as it
is. The added armature is then part of the plant and of the true θ, and the regressor's
``JOINT.armature`` column learns it like any armature a file states.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from arm_clac.errors import ModelError
from arm_clac.robot.model import RobotModel

DEFAULT_MAX_DAMPING_STEP = 0.2
"""``dt D_j / M_jj`` a joint's damping may take per control period (the plant step's 0.2)."""

POSTURES = 64
"""Seeded random postures over which the smallest ``M_jj`` is taken."""


def damping_armature(robot: RobotModel, dt: float, max_damping_step: float) -> dict[str, float]:
    """The armature [kg·m² or kg] each joint needs so that ``dt D_j / M_jj ≤ h``.

    Args:
        robot: The loaded arm (its ``M`` includes the file's armature).
        dt: Control period [s].
        max_damping_step: ``h``; ``inf`` asks for nothing.

    Returns:
        ``{joint: new total armature}`` for the joints that need more than they have;
        empty when none does.
    """
    if math.isinf(max_damping_step) or not robot.damping.any():
        return {}
    q = robot.sample_states(POSTURES)[0]
    data = robot.pin_model.createData()
    smallest = np.full(robot.nv, np.inf)
    for posture in q:
        m = pin.crba(robot.pin_model, data, robot.pin_configuration(posture))
        np.minimum(smallest, np.diag(m), out=smallest)
    needed = dt * robot.damping / max_damping_step - smallest
    return {
        name: float(robot.armature[j] + needed[j])
        for j, name in enumerate(robot.joint_names)
        if robot.damping[j] > 0 and needed[j] > 0
    }


def raise_armature(
    spec: mujoco.MjSpec, least: Mapping[str, float], names: list[str], reason: str, p: Path
) -> list[str]:
    """Raise each named joint's armature in ``spec`` to ``least[name]``; a note per joint.

    Raises:
        ModelError: a name that is not one of the controlled ``names``.
    """
    unknown = sorted(set(least) - set(names))
    if unknown:
        raise ModelError(f"{p}: armature for {unknown[0]!r}, not a controlled joint")
    notes = []
    for joint in spec.joints:
        if joint.name in least and least[joint.name] > joint.armature:
            unit = "kg" if joint.type == mujoco.mjtJoint.mjJNT_SLIDE else "kg·m²"
            notes.append(
                f"joint {joint.name!r}: armature {joint.armature:g} → "
                f"{least[joint.name]:.3g} {unit} ({reason})"
            )
            joint.armature = least[joint.name]
    return notes


def armature_reason(dt: float, max_damping_step: float) -> str:
    """The note's why for the armature :func:`damping_armature` asks for."""
    return (
        f"a model change: the file's rotor inertia is missing or too small for its damping in "
        f"a {dt * 1e3:g} ms loop, now dt·D/M_jj ≤ {max_damping_step:g}; "
        "robot.max_damping_step = inf keeps the file's"
    )
