"""One robot arm in two engines: the MuJoCo plant and the Pinocchio model, checked to agree.

:mod:`~arm_clac.robot.loading` reads a file into both engines (:func:`load_robot`),
:mod:`~arm_clac.robot.model` holds the pair (:class:`RobotModel`) and
:mod:`~arm_clac.robot.crosscheck` checks that they agree (on an
:class:`~arm_clac.robot.pair.EnginePair`, the part of the model the checks read).
"""

from arm_clac.robot.loading import load_robot
from arm_clac.robot.model import RobotModel

__all__ = ["RobotModel", "load_robot"]
