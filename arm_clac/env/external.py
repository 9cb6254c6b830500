"""Controllers written outside arm_clac, named ``module:Class``, and their timing on an env.

A controller class has ``reset(env)`` and ``step(timestep) -> τ``
(:class:`arm_clac.env.Controller`) and a constructor without arguments.
:func:`load_controller` imports it (:mod:`arm_clac.controllers`: the current folder first
on ``sys.path``, as plugins; a registered short name also serves); a module that does not
import or a missing class is a :class:`~arm_clac.errors.ConfigError` naming it.
:func:`time_controller` measures what ``arm-clac bench --controller`` reports.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import dm_env
import mujoco
import numpy as np

from arm_clac.controllers import controller_class
from arm_clac.env.environment import ArmEnv


class ZeroTorque:
    """The trivial controller: τ = 0 (times the environment alone)."""

    def reset(self, env: ArmEnv) -> None:
        """Keep one zero vector."""
        self.tau = np.zeros(len(env.joint_names))

    def step(self, timestep: dm_env.TimeStep) -> np.ndarray:
        """τ = 0 [N·m]."""
        return self.tau


def load_controller(spec: str) -> type:
    """The class named by ``spec``: ``module:Class`` or a registered name.

    Raises:
        ConfigError: not ``module:Class``, a module that does not import, a missing class
            (:func:`arm_clac.controllers.controller_class`).
    """
    return controller_class(spec)


@dataclass(frozen=True)
class ControllerTiming:
    """``arm-clac bench --controller``: one episode's speed through the env.

    Attributes:
        controller: ``module:Class``.
        steps: Control periods per episode.
        real_time_factor: Simulated / wall seconds of the controller's episode (best of
            the repeats).
        zero_real_time_factor: The same with :class:`ZeroTorque` (the env alone).
        bare_step_us: Wall µs per period of the bare plant (``mj_step`` alone).
        env_overhead_us: The env's µs per period beyond the bare plant (zero controller).
        controller_us: The controller's µs per period beyond the zero controller.
    """

    controller: str
    steps: int
    real_time_factor: float
    zero_real_time_factor: float
    bare_step_us: float
    env_overhead_us: float
    controller_us: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return dict(self.__dict__)

    def format(self) -> str:
        """The report's lines."""
        return "\n".join([
            f"controller {self.controller} through arm_clac.env ({self.steps} steps, best run)",
            f"  RTF {self.real_time_factor:.1f} (zero torque: {self.zero_real_time_factor:.1f})",
            f"  bare mj_step {self.bare_step_us:.1f} µs/step; env overhead "
            f"{self.env_overhead_us:.1f} µs/step; controller {self.controller_us:.1f} µs/step",
        ])  # fmt: skip


def time_controller(env: ArmEnv, spec: str, repeat: int) -> ControllerTiming:
    """Best-of-``repeat`` wall time of an episode of ``spec``, of ZeroTorque, of bare steps."""
    from arm_clac.env import drive

    cls = load_controller(spec)
    steps = env.setup.config.simulation.n_steps

    def episode(controller: Any) -> float:
        start = time.perf_counter()
        drive(env, controller)
        return time.perf_counter() - start

    own = min(episode(cls()) for _ in range(repeat))
    zero = min(episode(ZeroTorque()) for _ in range(repeat))
    m = env.physics.model
    d = mujoco.MjData(m)
    bare = []
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(m, d)
        bare.append(time.perf_counter() - start)
    duration = steps * env.dt
    per = 1e6 / steps
    return ControllerTiming(
        spec, steps, duration / own, duration / zero, min(bare) * per,
        (zero - min(bare)) * per, (own - zero) * per,
    )  # fmt: skip
