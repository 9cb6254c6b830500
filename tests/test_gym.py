"""Gymnasium through Shimmy (the optional extra ``gym``; skipped where it is not installed).

Gymnasium's own ``check_env`` passes on Case A's env, and an episode of zero torques ends
truncated after ``duration / dt`` steps with the env's reward.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

pytest.importorskip("shimmy", reason="the gym extra: pip install 'arm_clac[gym]'")

from gymnasium.utils.env_checker import check_env

from arm_clac import env as arm_env
from arm_clac.comparison import load_config, with_overrides
from arm_clac.env.gym import to_gymnasium
from arm_clac.paths import experiment


def _genv():
    config = with_overrides(load_config(experiment("case_a.toml")), **{"simulation.duration": 0.01})
    return to_gymnasium(arm_env.load(config))


def test_gymnasium_check_env_passes() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # its advice on unbounded Box spaces
        check_env(_genv(), skip_render_check=True)


def test_an_episode_ends_truncated_with_the_env_reward() -> None:
    genv = _genv()
    obs, _ = genv.reset(seed=0)
    assert list(obs)[:3] == ["time", "q", "qd"]
    steps = 0
    while True:
        obs, reward, terminated, truncated, _ = genv.step(np.zeros(2))
        steps += 1
        e = obs["q"] - obs["q_ref"]
        assert reward == -float(e @ e) * 0.001
        if terminated or truncated:
            break
    assert (steps, terminated, truncated) == (10, False, True)
