"""The engine pair: what the load-time checks read of a robot, as a structural type.

:class:`~arm_clac.robot.model.RobotModel` builds itself by running the checks of
:mod:`~arm_clac.robot.crosscheck` and :mod:`~arm_clac.robot.friction` on itself, so those
checks cannot import it (the model module imports them). They take an :class:`EnginePair`
instead: the MuJoCo plant, the Pinocchio model, the joint indexing between them and the
few methods the checks call. ``RobotModel`` has all of them (mypy checks it where
``from_models`` hands itself to the checks); nothing else needs to implement it.
"""

from __future__ import annotations

from typing import Protocol

import mujoco
import numpy as np
import pinocchio as pin


class EnginePair(Protocol):
    """A MuJoCo plant and a Pinocchio model of one arm, joints matched by name.

    The attributes are :class:`~arm_clac.robot.model.RobotModel`'s, with its units and
    shapes (vectors (nv,) in :attr:`joint_names` order).
    """

    @property
    def mj_model(self) -> mujoco.MjModel:
        """The MuJoCo plant."""
        ...

    @property
    def pin_model(self) -> pin.Model:
        """The Pinocchio model."""
        ...

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Controlled joints, in Pinocchio's (tree) order."""
        ...

    @property
    def nv(self) -> int:
        """Number of joints."""
        ...

    @property
    def gravity(self) -> np.ndarray:
        """Gravity (3,) [m/s²], MuJoCo's."""
        ...

    @property
    def damping(self) -> np.ndarray:
        """Viscous friction D [N·m·s/rad or N·s/m], Pinocchio's."""
        ...

    @property
    def armature(self) -> np.ndarray:
        """Rotor inertia a [kg·m² or kg], MuJoCo's."""
        ...

    @property
    def frictionloss(self) -> np.ndarray:
        """Dry-friction torque f_c [N·m or N], MuJoCo's."""
        ...

    @property
    def mj_qpos_index(self) -> np.ndarray:
        """``mj_data.qpos[mj_qpos_index]`` is q."""
        ...

    @property
    def mj_dof_index(self) -> np.ndarray:
        """``mj_data.qvel[mj_dof_index]`` is q̇ (also qacc, qfrc_*)."""
        ...

    @property
    def tolerance(self) -> float:
        """Relative tolerance of the agreement check."""
        ...

    def pin_configuration(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio configuration (nq,) of the joint positions ``q``."""
        ...

    def write_state(self, mj_data: mujoco.MjData, q: np.ndarray, qd: np.ndarray) -> None:
        """Set MuJoCo's joint positions and velocities from ``q``, ``q̇``."""
        ...

    def sample_states(self, n: int, seed: int = ...) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Random states ``(q, q̇, q̈)``, each (n, nv), deterministic for a given ``seed``."""
        ...

    def inverse_dynamics_pinocchio(
        self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
    ) -> np.ndarray:
        """τ (nv,) from Pinocchio: ``rnea(q, q̇, q̈) + D q̇``."""
        ...
