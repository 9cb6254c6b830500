"""One robot arm in two engines: the MuJoCo plant and the Pinocchio model, checked to agree."""

from arm_clac.robot.crosscheck import (
    CHECK_ACCELERATION,
    CHECK_SEED,
    CHECK_VELOCITY,
    DEFAULT_CHECK_STATES,
    DEFAULT_TOLERANCE,
    JOINT_TYPES,
    MASS_MATRIX_STATES,
    MASS_MATRIX_TOLERANCE,
)
from arm_clac.robot.loading import load_robot
from arm_clac.robot.model import (
    UNLIMITED_PRISMATIC_RANGE,
    UNLIMITED_REVOLUTE_RANGE,
    RobotModel,
)

__all__ = [
    "CHECK_ACCELERATION",
    "CHECK_SEED",
    "CHECK_VELOCITY",
    "DEFAULT_CHECK_STATES",
    "DEFAULT_TOLERANCE",
    "JOINT_TYPES",
    "MASS_MATRIX_STATES",
    "MASS_MATRIX_TOLERANCE",
    "UNLIMITED_PRISMATIC_RANGE",
    "UNLIMITED_REVOLUTE_RANGE",
    "RobotModel",
    "load_robot",
]
