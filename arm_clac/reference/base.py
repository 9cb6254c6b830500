"""The contract every reference kind implements, the arm it is built for, and its registry.

A reference gives ``q_r(t)``, ``q̇_r(t)`` and ``q̈_r(t)`` for many times at once
(:meth:`Reference.evaluate_many`: the loop evaluates a chunk of periods per call, never one
period in Python) and declares its **phases**: time intervals of one kind each
(:data:`PHASE_KINDS`: ``move``, ``dwell``, ``hold``, ``burst``, ``carry``) and its named
instants (``events``).

A kind is one module: its settings dataclass (the table ``[reference.KIND]``) and a
builder ``build(settings, common, arm) -> Reference``, registered with
:func:`register_reference`. The builder gets the arm as an :class:`ArmInfo` (joint names,
:class:`JointLimits`, keyframes, dt and the run's duration) and the settings shared by every
kind (:class:`SharedSettings`, which :class:`~arm_clac.reference.config.ReferenceConfig`
is: the seed and the limits a generic reference keeps to). This module imports no other
module of the package: the config and the kinds import it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, NamedTuple, Protocol

import numpy as np

from arm_clac.config import check_choice
from arm_clac.errors import ConfigError

PHASE_KINDS = ("move", "dwell", "hold", "burst", "carry")
"""What a phase can be: moving between waypoints, dwelling at one, holding the posture,
a burst of excitation, carrying a payload (a dwell or move with the payload attached)."""

STILL_KINDS = ("dwell", "hold")
"""Phases without excitation: does the memory keep what it learnt over them?"""


class Phase(NamedTuple):
    """One phase: ``kind`` over ``[start, stop)`` [s]."""

    kind: str
    start: float
    stop: float


class Reference(Protocol):
    """A joint reference q_r(t), evaluated at many times at once."""

    @property
    def n(self) -> int:
        """Number of joints."""
        ...

    def evaluate_many(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(T, n) q_r, q̇_r, q̈_r at each of ``times`` [s]."""
        ...


class JointLimits(NamedTuple):
    """What a generic reference must respect, per controlled joint (all (n,) arrays).

    Attributes:
        low: Lower position bound [rad or m] (the joint limit, or a sampling range).
        high: Upper position bound [rad or m].
        velocity: Largest speed [rad/s or m/s] (``inf``: none stated).
        prismatic: True where the joint is prismatic (lengths, not angles).
        limited: True where ``low``/``high`` are joint limits of the file.
    """

    low: np.ndarray
    high: np.ndarray
    velocity: np.ndarray
    prismatic: np.ndarray
    limited: np.ndarray


@dataclass(frozen=True)
class ArmInfo:
    """What a reference kind may know about the arm and the run it is built for.

    Attributes:
        joint_names: The controlled joints, in order.
        limits: Their bounds.
        dt: Control period [s].
        duration: Length of the run [s].
        home: The file's home keyframe at the controlled joints, or None.
        keyframes: MJCF keyframe name → (n,) positions of the controlled joints.
        mjcf: True when the arm was loaded from an MJCF file.
        dynamics: The loaded robot (an :class:`arm_clac.robot.RobotModel`), for a kind that
            designs its path from the arm's dynamics (``excitation``); None: not given.
    """

    joint_names: tuple[str, ...]
    limits: JointLimits
    dt: float = 0.001
    duration: float = math.inf
    home: np.ndarray | None = None
    keyframes: Mapping[str, np.ndarray] = field(default_factory=dict)
    mjcf: bool = False
    dynamics: Any = None

    @property
    def n(self) -> int:
        """Number of controlled joints."""
        return len(self.joint_names)


@dataclass(frozen=True)
class Bounds:
    """The bounds a generic reference keeps to, per joint (all (n,) arrays).

    ``low``/``high``: the positions kept (the range shrunk by the margin at each end);
    ``velocity`` and ``acceleration``: the largest |q̇_r| and |q̈_r| allowed.
    """

    low: np.ndarray
    high: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


class SharedSettings(Protocol):
    """The settings of ``[reference]`` every kind shares (what a builder reads of them)."""

    @property
    def seed(self) -> int:
        """Seed of every draw of the reference."""
        ...

    @property
    def moving_joints(self) -> tuple[str, ...] | None:
        """Joints that follow the reference (None: all)."""
        ...

    @property
    def margin(self) -> float:
        """Fraction of the half-range kept free at each end."""
        ...

    @property
    def velocity_fraction(self) -> float:
        """Fraction of the file's velocity limit used."""
        ...

    @property
    def default_velocity(self) -> float:
        """Speed bound where the file has none [rad/s or m/s]."""
        ...

    @property
    def max_acceleration(self) -> float:
        """Acceleration bound [rad/s² or m/s²]."""
        ...


def bounds(limits: JointLimits, common: SharedSettings, margin: float | None = None) -> Bounds:
    """The :class:`Bounds` of ``limits`` under the shared settings of ``[reference]``.

    Positions: ``[low + m·r, high − m·r]`` with ``r`` the half-range and ``m`` the margin;
    speed: ``velocity_fraction · v_max`` (``default_velocity`` where the file has none);
    acceleration: ``max_acceleration`` on every joint.
    """
    m = common.margin if margin is None else margin
    low, high = np.asarray(limits.low, float), np.asarray(limits.high, float)
    half = 0.5 * (high - low)
    vel = np.asarray(limits.velocity, float)
    vel = np.where(np.isfinite(vel) & (vel > 0), vel, common.default_velocity)
    return Bounds(
        low=low + m * half,
        high=high - m * half,
        velocity=common.velocity_fraction * vel,
        acceleration=np.full(len(low), common.max_acceleration),
    )


Builder = Callable[[Any, Any, ArmInfo], Any]
"""``build(settings, common, arm)``: the kind's settings, the shared ``[reference]`` settings
(a :class:`~arm_clac.reference.config.ReferenceConfig`, a :class:`SharedSettings`), the arm."""


@dataclass(frozen=True)
class Kind:
    """A registered reference kind: its settings class and its builder.

    ``seeded``: whether ``[reference] seed`` changes it (a kind without draws refuses a
    seed, so a sweep runs it once per setting, not once per seed).
    """

    name: str
    Config: type
    build: Builder
    mjcf_only: bool = False
    seeded: bool = True


REFERENCES: dict[str, Kind] = {}
"""Registered reference kinds by name (``[reference] kind``)."""


def register_reference(
    name: str, config: type, *, mjcf_only: bool = False, seeded: bool = True
) -> Callable[[Builder], Builder]:
    """Register ``build`` as the builder of kind ``name`` with settings ``config``."""

    def wrap(build: Builder) -> Builder:
        REFERENCES[name] = Kind(name, config, build, mjcf_only, seeded)
        return build

    return wrap


def check_kind(name: str, where: str = "reference.kind") -> None:
    """Refuse an unregistered reference kind, naming the registered ones."""
    check_choice(where, name, sorted(REFERENCES))


def single_phase(duration: float, kind: str = "move") -> tuple[Phase, ...]:
    """One phase over the whole run (a persistently exciting reference)."""
    return (Phase(kind, 0.0, duration),)


def joint_index(names: tuple[str, ...], joint: str, where: str) -> int:
    """Index of ``joint`` among the controlled ``names``, or a one-line refusal."""
    if joint not in names:
        raise ConfigError(
            f"{where}: {joint!r} is not a controlled joint; joints: {', '.join(names)}"
        )
    return names.index(joint)


def finish_phases(phases: list[Phase], duration: float, tail: str = "hold") -> tuple[Phase, ...]:
    """``phases`` cut at ``duration``, with a ``tail`` phase from their end to ``duration``."""
    out = [Phase(k, a, min(b, duration)) for k, a, b in phases if a < duration]
    end = out[-1].stop if out else 0.0
    if end < duration and math.isfinite(duration):
        out.append(Phase(tail, end, duration))
    return tuple(out)


def phase_events(phases: tuple[Phase, ...]) -> dict[str, float]:
    """An event at each change of phase kind after t = 0, named ``KIND N``.

    ``N`` counts that kind's phases from 1.
    """
    counts: dict[str, int] = {}
    out: dict[str, float] = {}
    previous = ""
    for kind, start, _ in phases:
        if kind != previous:
            counts[kind] = counts.get(kind, 0) + 1
            if start > 0:
                out[f"{kind} {counts[kind]}"] = start
        previous = kind
    return out
