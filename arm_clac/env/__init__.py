"""Any arm comparison's task as a ``dm_env.Environment``, for controllers written elsewhere.

``arm_clac.env.load(config, *, seed=None)`` gives the :class:`ArmEnv` of an arm comparison
config: a shipped name (``"case_a"``), a TOML path, or an
:class:`~arm_clac.comparison.ArmExperimentConfig`. ``seed`` replaces ``reference.seed`` (of
a seeded kind) and the noise scenario's seed, when there is one. The environment follows
dm_control's conventions (``dm_env.specs``, ``TimeStep``, a ``physics`` attribute); what it
observes, rewards and ends on is in :mod:`arm_clac.env.environment`.

A controller is an object with ``reset(env)`` and ``step(timestep) -> τ``;
:func:`drive` runs one episode with it, handing it the LAST step too (its τ unused) so that
it can report the estimate of the final sample (``env.report(theta_hat, W)``).
:class:`~arm_clac.env.composite.CompositeController` is the built-in controller, run
through the environment with the loop's own compiled period.

:func:`compare` runs several controllers (instances, classes or variant names) on one
config and writes one comparison (metrics.json, the ``.rrd``, the figures) with the writer
of ``arm-clac compare`` (:mod:`arm_clac.env.comparison`); a controller named
``module:Class`` or registered (:func:`arm_clac.controllers.register_controller`) is a
variant of ``case-a``, ``compare``, ``run`` and ``sweep`` (:mod:`arm_clac.env.variant`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol

import dm_env

from arm_clac.comparison import ArmExperimentConfig, prepare
from arm_clac.comparison.config import resolve_config
from arm_clac.env.comparison import compare
from arm_clac.env.environment import ArmEnv

__all__ = ["ArmEnv", "Controller", "compare", "drive", "load"]


class Controller(Protocol):
    """What :func:`drive` (and a variant ``module:Class``) runs."""

    def reset(self, env: ArmEnv) -> None:
        """Start an episode on ``env`` (called after ``env.reset()``)."""

    def step(self, timestep: dm_env.TimeStep) -> Any:
        """τ (n,) [N·m] for this step's observation."""


def load(config: str | Path | ArmExperimentConfig, *, seed: int | None = None) -> ArmEnv:
    """The environment of an arm comparison config (validated; the arm loaded).

    Raises:
        ConfigError: an unknown name, a bad file or value (one line naming it).
    """
    return ArmEnv(prepare(resolve_config(config, seed)))


def drive(env: ArmEnv, controller: Controller) -> dm_env.TimeStep:
    """One episode of ``controller`` on ``env``; returns the LAST step."""
    timestep = env.reset()
    controller.reset(env)
    while True:
        action = controller.step(timestep)
        if timestep.last():
            return timestep
        timestep = env.step(action)
