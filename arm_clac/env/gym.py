"""The environment for Gymnasium users, converted by Shimmy (the optional extra ``gym``).

``pip install 'arm_clac[gym]'`` (``shimmy[dm-control]`` ≥ 2.1 and Gymnasium), then::

    from arm_clac.env import load
    from arm_clac.env.gym import to_gymnasium

    genv = to_gymnasium(load("case_a"))
    obs, info = genv.reset(seed=0)        # obs: a dict of float64 arrays, as the env's
    obs, reward, terminated, truncated, info = genv.step(action)

Shimmy's ``DmControlCompatibilityV0`` converts the specs (``Dict`` of ``Box`` observations,
a ``Box`` action in ± effort limits) and each TimeStep (``terminated``: a divergence,
discount 0; ``truncated``: the episode's end). Shimmy recognises only dm_control's own
environment classes, so :class:`ArmGymEnv` tells it which kind this one behaves as
(``composer``: seeding sets ``_random_state``, which the env does not use — its draws are
seeded by the config, :func:`arm_clac.env.load` ``seed=``). Rendering is not supported.
"""

from __future__ import annotations

from typing import Any

from shimmy.dm_control_compatibility import DmControlCompatibilityV0, EnvType

from arm_clac.env.environment import ArmEnv


class ArmGymEnv(DmControlCompatibilityV0):  # type: ignore[misc]
    """Shimmy's dm_control wrapper around an :class:`~arm_clac.env.ArmEnv`."""

    def _find_env_type(self, env: Any) -> EnvType:
        return EnvType.COMPOSER


def to_gymnasium(env: ArmEnv) -> ArmGymEnv:
    """``env`` as a ``gymnasium.Env`` (through Shimmy)."""
    return ArmGymEnv(env)
