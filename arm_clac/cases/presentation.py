"""Presentation of a scenario: the extra recording views and figure panels it adds.

Kept out of :mod:`arm_clac.scenarios` so the scenarios hold no viewer or figure layout
(and never import :mod:`arm_clac.figures`).
"""

from __future__ import annotations

from arm_clac.figures import Panel
from arm_clac.scenarios import ScenarioPlan


def scenario_views(plan: ScenarioPlan) -> tuple[tuple[str, ...], ...]:
    """Extra recording views: measured vs true q, the disturbance.

    Args:
        plan: The comparison's scenario.

    Returns:
        The overlay views (signal names drawn together) the scenario adds to a recording.
    """
    views: list[tuple[str, ...]] = []
    if plan.config.noise is not None:
        views.append(("q_measured", "q"))
    if plan.config.disturbance is not None:
        views.append(("disturbance",))
    return tuple(views)


def scenario_figure_panels(plan: ScenarioPlan) -> list[Panel]:
    """Extra figure panels: the disturbance torque.

    Args:
        plan: The comparison's scenario.

    Returns:
        The panels the scenario adds to each run's figure.
    """
    if plan.config.disturbance is None:
        return []
    return [Panel(("disturbance",), title="disturbance torque d")]


__all__ = ["scenario_figure_panels", "scenario_views"]
