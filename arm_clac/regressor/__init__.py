"""The Slotine–Li regressor of an arm, from Pinocchio, in three parameterisations.

Each parameterisation is one class (:data:`REGRESSORS`): ``standard`` (10 per body +
friction), ``base`` (identifiable combinations) and ``paper`` (Table IV, planar two-link
arm only). :func:`make_regressor` builds one by name.
"""

from __future__ import annotations

from arm_clac.config import check_choice
from arm_clac.regressor.base import INERTIAL_NAMES, Regressor
from arm_clac.regressor.paper import PAPER_NAMES, PaperRegressor
from arm_clac.regressor.standard import BaseRegressor, StandardRegressor
from arm_clac.robot import RobotModel

REGRESSORS: dict[str, type[Regressor]] = {
    cls.name: cls for cls in (BaseRegressor, PaperRegressor, StandardRegressor)
}
"""Parameterisation name → class."""

KINDS = tuple(sorted(REGRESSORS))
"""Available parameterisations."""


def make_regressor(robot: RobotModel, kind: str = "standard") -> Regressor:
    """The regressor of ``robot`` in parameterisation ``kind``.

    Args:
        robot: A loaded, checked robot model (:func:`arm_clac.robot.load_robot`).
        kind: A key of :data:`REGRESSORS`.

    Returns:
        The regressor; ``theta_true`` holds the model's own parameters.

    Raises:
        ConfigError: unknown ``kind``, or ``paper`` for an arm that is not the paper's.
    """
    check_choice("regressor kind", kind, REGRESSORS)
    return REGRESSORS[kind](robot)


__all__ = [
    "INERTIAL_NAMES",
    "KINDS",
    "PAPER_NAMES",
    "REGRESSORS",
    "BaseRegressor",
    "PaperRegressor",
    "Regressor",
    "StandardRegressor",
    "make_regressor",
]
