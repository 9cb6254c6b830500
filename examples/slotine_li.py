"""The classic Slotine–Li adaptive controller with a gradient law, against arm_clac.env alone.

    e = q − q_r,  e_f = ė + k_f e,  v = q̇_r − k_f e,  v̇ = q̈_r − k_f ė
    τ = Y(q, q̇, v, v̇) θ̂ − k_q e_f,   θ̂' = −γ Yᵀ e_f   (explicit Euler over dt)

Compare it with the built-in spectral controller on Case A (20 s, ~1 min)::

    python examples/slotine_li.py [CONFIG] [--duration SECONDS]
    arm-clac case-a --plugin examples.slotine_li --variants slotine_li,spectral
    arm-clac case-a --variants examples.slotine_li:SlotineLi,spectral
"""

from __future__ import annotations

import argparse

import dm_env
import numpy as np

from arm_clac import env as arm_env
from arm_clac.controllers import register_controller
from arm_clac.env.composite import CompositeController


class SlotineLi:
    """Slotine & Li (1987) with the gains of Case A (k_q = 10, k_f = 3, γ = 5)."""

    def __init__(self, k_q: float = 10.0, k_f: float = 3.0, gamma: float = 5.0) -> None:
        self.k_q, self.k_f, self.gamma = k_q, k_f, gamma

    def reset(self, env: arm_env.ArmEnv) -> None:
        """θ̂(0) = 0."""
        self.env = env
        self.theta_hat = np.zeros(len(env.param_names))

    def step(self, timestep: dm_env.TimeStep) -> np.ndarray:
        """τ from this observation, then θ̂ one period on."""
        o = timestep.observation
        e, ed = o["q"] - o["q_ref"], o["qd"] - o["qd_ref"]
        ef = ed + self.k_f * e
        v, vd = o["qd_ref"] - self.k_f * e, o["qdd_ref"] - self.k_f * ed
        y = self.env.regressor(o["q"], o["qd"], v, vd)
        tau = y @ self.theta_hat - self.k_q * ef
        self.env.report(self.theta_hat)  # θ̂ of this sample (it keeps no W)
        self.theta_hat = self.theta_hat - self.env.dt * self.gamma * (y.T @ ef)
        return tau


register_controller("slotine_li", SlotineLi)  # a variant of the CLI through --plugin


def main() -> None:
    """Run both controllers on the config; print one line each."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", nargs="?", default="case_a")
    parser.add_argument("--duration", type=float)
    args = parser.parse_args()
    config = args.config
    if args.duration is not None:
        from arm_clac.comparison import load_config, with_overrides
        from arm_clac.paths import experiment

        config = with_overrides(
            load_config(experiment(f"{config}.toml")), **{"simulation.duration": args.duration}
        )
    print(f"{'controller':<12} {'status':<9} {'rms e':>9} {'rms e ½':>9} {'‖θ̃‖ end':>9}")
    for name, controller in (("slotine_li", SlotineLi()), ("spectral", CompositeController())):
        env = arm_env.load(config)
        arm_env.drive(env, controller)
        m = env.metrics()
        print(f"{name:<12} {m.status:<9} {m.rms_tracking_error:9.4g} "
              f"{m.rms_tracking_error_last_half:9.4g} {m.parameter_error_final:9.4g}")  # fmt: skip


if __name__ == "__main__":
    main()
