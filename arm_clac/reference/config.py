"""``[reference]``: which kind, the settings every kind shares, one table per kind.

``kind`` names a registered kind (:data:`~arm_clac.reference.base.REFERENCES`); its own
settings are the table ``[reference.KIND]`` (a kind without a table uses its defaults). A
table of a kind the run does not use is validated and kept, so a sweep can switch
``reference.kind``. The shared keys: ``seed`` (every seeded draw of every kind),
``moving_joints`` (the others hold their posture) and the bounds a generic reference keeps
to (``margin``, ``velocity_fraction``, ``default_velocity``, ``max_acceleration``;
:func:`~arm_clac.reference.base.bounds`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from arm_clac.config import (
    check_int_range,
    check_positive,
    convert_value,
    from_mapping,
    to_mapping,
)
from arm_clac.errors import ConfigError
from arm_clac.reference.base import REFERENCES, ArmInfo, JointLimits, check_kind, joint_index
from arm_clac.reference.task import Task

SHARED = {
    "kind": str,
    "seed": int,
    "moving_joints": tuple[str, ...] | None,
    "margin": float,
    "velocity_fraction": float,
    "default_velocity": float,
    "max_acceleration": float,
}
"""The keys of ``[reference]`` itself (besides one table per kind) and their types."""


@dataclass(frozen=True)
class ReferenceConfig:
    """Which reference to follow.

    Attributes:
        kind: A registered kind (``paper``, ``sinusoids``, ``point_to_point``,
            ``pick_and_place``, ``intermittent``, ``file``, ``excitation``).
        seed: Seed of every draw of the reference (frequencies, waypoints, durations).
        moving_joints: Joints that follow the reference; the others hold ``q_r(0)``.
            None: all.
        margin: Fraction of the half-range kept free at each end, in [0, 1).
        velocity_fraction: Fraction of the file's velocity limit used, in (0, 1].
        default_velocity: Speed bound where the file has none [rad/s or m/s].
        max_acceleration: Acceleration bound [rad/s² or m/s²].
        kinds: Kind name → its settings (an instance of its ``Config``), from the tables
            ``[reference.KIND]``.
    """

    kind: str = "paper"
    seed: int = 0
    moving_joints: tuple[str, ...] | None = None
    margin: float = 0.2
    velocity_fraction: float = 0.5
    default_velocity: float = 2.0
    max_acceleration: float = 4.0
    kinds: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_kind(self.kind)
        check_int_range("reference.seed", self.seed, 0)
        if self.seed != 0 and not REFERENCES[self.kind].seeded:
            raise ConfigError(
                f"reference.seed applies to seeded kinds only; kind '{self.kind}' draws nothing"
            )
        for name in ("default_velocity", "max_acceleration"):
            check_positive(f"reference.{name}", getattr(self, name))
        if not (_number(self.margin) and 0.0 <= self.margin < 1.0):
            raise ConfigError(f"reference.margin must be in [0, 1), got {self.margin!r}")
        if not (_number(self.velocity_fraction) and 0.0 < self.velocity_fraction <= 1.0):
            raise ConfigError(
                f"reference.velocity_fraction must be in (0, 1], got {self.velocity_fraction!r}"
            )
        if self.moving_joints is not None and not self.moving_joints:
            raise ConfigError("reference.moving_joints must name at least one joint")
        for name, settings in self.kinds.items():
            check_kind(name, "reference table")
            if not isinstance(settings, REFERENCES[name].Config):
                raise ConfigError(
                    f"reference.{name} must be a {REFERENCES[name].Config.__name__}, "
                    f"got {type(settings).__name__}"
                )

    def settings(self, kind: str | None = None) -> Any:
        """The settings of ``kind`` (default: this config's kind; its table, else defaults)."""
        kind = kind or self.kind
        check_kind(kind)
        found = self.kinds.get(kind)
        return found if found is not None else REFERENCES[kind].Config()

    def with_settings(self, kind: str, settings: Any) -> ReferenceConfig:
        """A copy with ``kind``'s table replaced by ``settings``."""
        return replace(self, kinds={**self.kinds, kind: settings})

    @property
    def mjcf_only(self) -> bool:
        """True when the kind needs an MJCF arm (it composes a payload)."""
        return REFERENCES[self.kind].mjcf_only

    @classmethod
    def from_table(cls, data: Mapping[str, Any], where: str) -> ReferenceConfig:
        """Parse ``[reference]``: the shared keys and one table per registered kind."""
        kinds: dict[str, Any] = {}
        shared: dict[str, Any] = {}
        for key, value in data.items():
            if key in SHARED:
                shared[key] = convert_value(SHARED[key], value, f"{where}.{key}")
            elif key in REFERENCES:
                kinds[key] = from_mapping(REFERENCES[key].Config, value, f"{where}.{key}")
            else:
                allowed = [*SHARED, *sorted(REFERENCES)]
                raise ConfigError(
                    f"unknown key '{where}.{key}'; allowed keys: {', '.join(allowed)} "
                    f"(each kind's settings are its own table, e.g. [{where}.sinusoids])"
                )
        return cls(**shared, kinds=kinds)

    def to_table(self) -> dict[str, Any]:
        """The ``[reference]`` table (resolved config; None values left out)."""
        out: dict[str, Any] = {
            key: to_mapping(getattr(self, key)) for key in SHARED if getattr(self, key) is not None
        }
        for name in sorted(self.kinds):
            out[name] = _drop_none(to_mapping(self.kinds[name]))
        return out

    def build(self, arm: ArmInfo) -> Task:
        """The reference of this config on ``arm`` (phases over ``[0, arm.duration]``).

        Raises:
            ConfigError: the kind does not fit the arm, or its path would leave the bounds.
        """
        if self.mjcf_only and not arm.mjcf:
            raise ConfigError(
                f"reference.kind '{self.kind}' needs an MJCF robot.model (the payload is "
                "composed with dm_control.mjcf); this arm is not MJCF"
            )
        task: Task = REFERENCES[self.kind].build(self.settings(), self, arm)
        if self.moving_joints is None:
            return task
        moving = np.zeros(arm.n, dtype=bool)
        for j in self.moving_joints:
            moving[joint_index(arm.joint_names, j, "reference.moving_joints")] = True
        return replace(task, moving=moving)


def simple_arm(n: int, limits: JointLimits | None = None) -> ArmInfo:
    """An :class:`ArmInfo` for ``n`` joints named ``j0..`` (tests, tools)."""
    if limits is None:
        inf = np.full(n, np.inf)
        limits = JointLimits(-np.pi * np.ones(n), np.pi * np.ones(n), inf, np.zeros(n, bool),
                             np.zeros(n, bool))  # fmt: skip
    return ArmInfo(tuple(f"j{i}" for i in range(n)), limits)


def _drop_none(data: Any) -> Any:
    if isinstance(data, dict):
        return {k: _drop_none(v) for k, v in data.items() if v is not None}
    return data


def _number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
