"""The rotor inertia a description file omits: ``robot.rotor_inertia``.

A geared joint's motor adds its rotor inertia reflected through the gear, ``N² J_rotor``
[kg·m²], to the joint's own inertia. MuJoCo calls it armature and Pinocchio
``model.armature``; URDF has no field for it, so a URDF arm from a description package
is simulated as if its light wrist links were driven directly: the smallest ``M_jj`` of
SO-100's gripper and wrist roll is 2.2e-5 and 6.2e-5 kg·m². Menagerie's MJCF models of
the same arms state 0.1 kg·m² per joint (UR10e, SO-100, Panda).

``robot.rotor_inertia`` gives it: a number [kg·m² or kg] for every controlled joint, or a
table by joint name. A joint whose file states a smaller armature is raised to it, in both
engines (a model change, one note per joint in ``model_notes``); a joint whose file states
more keeps the file's. The default, None, simulates the file as it is. The added armature
is part of the plant and of the true θ, and the regressor's ``JOINT.armature`` column
learns it like any armature a file states.

:func:`rotor_hint` is the one line ``inspect`` and ``compare`` print, and ``metrics.json``
keeps in ``model_hints``, for a URDF arm left without it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from arm_clac.config import check_nonnegative
from arm_clac.errors import ConfigError
from arm_clac.robot.model import RobotModel

ROTOR_REASON = "a model change: robot.rotor_inertia, the rotor inertia the file omits"
"""The why of the note a joint raised by ``robot.rotor_inertia`` gets."""


def check_rotor_inertia(value: float | Mapping[str, float] | None) -> None:
    """Refuse a value that is not None, a finite number ≥ 0 or a table of them, in one line.

    Raises:
        ConfigError: naming ``robot.rotor_inertia`` (and the joint) and what is allowed.
    """
    if value is None:
        return
    items = value.items() if isinstance(value, Mapping) else [("", value)]
    for name, x in items:
        check_nonnegative(f"robot.rotor_inertia.{name}" if name else "robot.rotor_inertia", x)


def rotor_armature(
    value: float | Mapping[str, float], joints: Sequence[str], model: str
) -> dict[str, float]:
    """The least armature ``robot.rotor_inertia`` asks of each controlled joint.

    Args:
        value: A number for every joint, or a table by joint name [kg·m² or kg].
        joints: The controlled joints of the loaded arm.
        model: The arm's file, for the message.

    Returns:
        ``{joint: least armature}``.

    Raises:
        ConfigError: a table names a joint that is not controlled.
    """
    if not isinstance(value, Mapping):
        return dict.fromkeys(joints, float(value))
    unknown = sorted(set(value) - set(joints))
    if unknown:
        raise ConfigError(
            f"robot.rotor_inertia: {unknown[0]!r} is not a controlled joint of {model}; "
            f"its controlled joints: {', '.join(joints)}"
        )
    return {name: float(x) for name, x in value.items()}


def rotor_hint(robot: RobotModel, rotor_inertia: float | Mapping[str, float] | None) -> str | None:
    """One line for a URDF arm with a controlled joint of zero armature, else None.

    URDF has no field for a motor's reflected rotor inertia ``N² J_rotor`` [kg·m²], so such
    a joint's link is driven directly; ``robot.rotor_inertia`` adds it. (The armature the
    loader's damping rule adds to some joints does not answer the hint.)

    Args:
        robot: The loaded arm (its ``file_format`` and controlled joints' ``armature``).
        rotor_inertia: ``robot.rotor_inertia`` (None: unset).
    """
    if rotor_inertia is not None or robot.file_format != "URDF" or np.all(robot.armature > 0):
        return None
    return (
        "the file states no rotor inertia (URDF has no field for it): each link is driven "
        "without its motor's N²J; a geared arm's is given with --rotor-inertia KG_M2 "
        "(a model change; Menagerie's UR10e, SO-100 and Panda state 0.1 kg·m²)"
    )
