"""A run's scenario hooks and its task's plant switches: what the loop and the env both apply."""

from __future__ import annotations

import math
from dataclasses import replace

from arm_clac.comparison.setup import ArmSetup
from arm_clac.reference import Task
from arm_clac.scenarios import ScenarioHooks
from arm_clac.scenarios.payload import PlantSwitch


def task_switches(setup: ArmSetup, reference: Task) -> tuple[PlantSwitch, ...]:
    """The plant switches of the task's payload: attach (composed plant), release (nominal)."""
    if setup.carried is None or setup.theta_carried is None:
        return ()
    dt = setup.config.simulation.dt
    out = []
    for attach, release in reference.carry:
        out.append(
            PlantSwitch(round(attach / dt), setup.carried.mj_model, setup.theta_carried, attach)
        )
        if math.isfinite(release):
            out.append(
                PlantSwitch(round(release / dt), setup.robot.mj_model, setup.theta_true, release)
            )
    return tuple(out)


def run_hooks(
    setup: ArmSetup, reference: Task
) -> tuple[ScenarioHooks | None, tuple[PlantSwitch, ...], dict[str, float]]:
    """A run's scenario hooks (fresh sources), its task's plant switches and its events."""
    plan = setup.scenario
    hooks = plan.hooks() if plan else None
    carry = task_switches(setup, reference)
    if carry:
        hooks = replace(hooks or ScenarioHooks(), task_switches=carry)
    return hooks, carry, {**reference.events, **(plan.events() if plan else {})}
