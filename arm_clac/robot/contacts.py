"""Contacts between the arm's own geoms: off by default (``robot.self_collision``).

The arm-only benchmark models ``τ = M q̈ + C q̇ + g + D q̇`` and nothing else; a contact
force between two links of the arm is a disturbance the regressor cannot represent (and
on public URDFs, whose collision boxes often overlap at rest, one that acts from the first
step). :class:`~arm_clac.robot.model.RobotModel` is therefore built with MuJoCo's
contacts disabled (``mjDSBL_CONTACT``); :func:`contact_notes` says so in ``model_notes``
when the arm has at least two geoms that could touch, or turns contacts back on with
``self_collision`` (MuJoCo's default filter then applies: contype/conaffinity, never a
body with its parent).
"""

from __future__ import annotations

import mujoco
import numpy as np

_CONTACT = int(mujoco.mjtDisableBit.mjDSBL_CONTACT)


def colliding_geoms(mj_model: mujoco.MjModel) -> int:
    """How many geoms can take part in a contact (``contype`` or ``conaffinity`` ≠ 0)."""
    return int(np.count_nonzero((mj_model.geom_contype != 0) | (mj_model.geom_conaffinity != 0)))


def contact_notes(mj_model: mujoco.MjModel, self_collision: bool) -> list[str]:
    """Apply ``self_collision`` to ``mj_model`` (in place) and return its note (or none).

    Args:
        mj_model: The plant, contacts disabled (as :class:`RobotModel` builds it).
        self_collision: Turn contacts between the arm's own geoms back on.
    """
    count = colliding_geoms(mj_model)
    if self_collision:
        mj_model.opt.disableflags &= ~_CONTACT
        return [
            f"contacts between the arm's own geoms simulated ({count} geoms can collide, "
            "robot.self_collision = true); the regressor does not model contact forces"
        ]
    mj_model.opt.disableflags |= _CONTACT
    if count < 2:
        return []
    return [
        f"contacts between the arm's own geoms disabled ({count} geoms could collide; "
        "robot.self_collision = false, the arm-only benchmark's default)"
    ]
