"""The built-in composite learning controller as a controller of :class:`~arm_clac.env.ArmEnv`.

Each step calls the loop's own compiled period (:class:`arm_clac.period.Period`): first
``learn`` for the period just simulated (the env's ``qdd`` and ``tau_applied`` are the q̈
and applied τ the loop reads from the plant), then ``errors`` and ``command`` on the new
observation (the measured q, q̇ under sensor noise), so that its τ, θ̂ and W are the
compiled run's (:func:`arm_clac.comparison.run_variant`). It reports θ̂ and W to the env.
A divergence of its estimate (‖θ̂‖ or W not finite) returns a NaN τ, which ends the episode.
"""

from __future__ import annotations

from typing import Any

import dm_env
import numpy as np

from arm_clac.controller import CompositeLearningController, errors
from arm_clac.env.environment import ArmEnv
from arm_clac.period import OK, PLANT_UNSTABLE, Period
from arm_clac.plant import BAD_WARNINGS
from arm_clac.variants import build_estimator


class CompositeController:
    """``τ = −k_q e_f + Y θ̂`` with the memory and law of ``variant`` (default spectral)."""

    def __init__(self, variant: str = "spectral") -> None:
        self.variant = variant

    def reset(self, env: ArmEnv) -> None:
        """A fresh memory, law and controller state for the env's config."""
        s = env.setup
        cfg = s.config
        n, p, dt = len(env.joint_names), len(env.param_names), env.dt
        memory, law = build_estimator(
            self.variant, p, dt, cfg.estimator, cfg.adaptive_law, s.theta_hat0, s.robot.nv,
            s.theta_true,
        )  # fmt: skip
        self.c = CompositeLearningController(
            s.regressor, s.reference(), memory, law, cfg.controller, dt
        )
        self.period = Period(self.c)
        self.env = env
        b = cfg.divergence
        self.squares = np.array([b.torque_bound, b.estimate_bound, b.velocity_bound]) ** 2
        # command() records a trace row and a pose; this controller keeps only the last.
        width = 6 * n + 2 * p + 3
        self.row = np.zeros((1, width + 64))
        self.points = np.zeros((1, 1, 3))
        self.anchors = np.zeros(0, dtype=np.int64)
        self.terms: Any = None
        self.momentum = self.period.regression == "momentum"

    def step(self, timestep: dm_env.TimeStep) -> np.ndarray:
        """Learn from the last period (after the first step), then τ for this observation."""
        c, reg, obs, env = self.c, self.c.regressor, timestep.observation, self.env
        law, mem = c.law, c.memory
        d = env.physics.data
        warn = d.warning.number
        if self.terms is not None:
            c.qdd[:] = obs["qdd"]
            c.tau_applied[:] = obs["tau_applied"]
            learn_terms = reg.momentum_terms if self.momentum else reg.learn_terms
            consts = reg.momentum_consts if self.momentum else reg.consts
            self.terms = learn_terms(c.q, c.qd, c.qdd, self.terms)
            status = self.period.learn(
                c.state, c.params, consts, self.terms, law.theta_hat, law.params, mem.state,
                mem.params, d.qvel, d.qacc, d.qfrc_actuator, env._vidx, False, warn,
                BAD_WARNINGS, self.squares,
            )  # fmt: skip
            if status not in (OK, PLANT_UNSTABLE):  # the env ends a plant failure itself
                return np.full(len(c.tau), np.nan)
        noisy = "q_measured" in obs
        c.q[:] = obs["q_measured"] if noisy else obs["q"]
        c.qd[:] = obs["qd_measured"] if noisy else obs["qd"]
        reference = (obs["q_ref"][None, :], obs["qd_ref"][None, :], obs["qdd_ref"][None, :])
        errors(c.state, c.params, reference, 0, d.qpos, d.qvel, env._qidx, env._vidx, False)
        self.terms = reg.command_terms(c.q, c.vd, c.w1, c.w2)
        self.period.command(
            c.state, c.params, reg.consts, self.terms, law.theta_hat, env.theta, mem.state,
            mem.params, self.row, 0, noisy, self.squares, self.points, d.xanchor, self.anchors,
            d.xpos, 0,
        )  # fmt: skip
        env.report(law.theta_hat, mem.W)
        return np.array(c.tau)
