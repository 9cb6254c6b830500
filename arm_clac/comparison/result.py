"""One run's result: its trace, its metrics (built-in or external controller alike)."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from arm_clac.comparison.setup import ArmSetup
from arm_clac.memory import Memory
from arm_clac.metrics import RunMetrics, summarize_run
from arm_clac.reference import Task
from arm_clac.scenarios import ScenarioPlan
from arm_clac.simulation import ClosedLoopResult, arm_signal_specs
from arm_clac.task_metrics import phase_metrics, with_phase_lane
from arm_clac.trace import SignalSpec, Trace


@dataclass(frozen=True)
class VariantResult:
    """One variant's run: its closed-loop result and its metrics."""

    variant: str
    result: ClosedLoopResult
    metrics: RunMetrics


@dataclass(frozen=True)
class FailedVariant:
    """A variant whose worker process died: ``metrics.status == "failed"``, no result."""

    variant: str
    metrics: RunMetrics
    result: None = None


def run_signal_specs(
    joint_names: tuple[str, ...],
    param_names: tuple[str, ...],
    memory: Memory | None,
    plan: ScenarioPlan | None,
    carries: bool = False,
) -> list[SignalSpec]:
    """The signals a variant's run records: the arm's, its memory's, its scenario's.

    With ``carries`` (a task attaches and releases a payload), also the plant's true θ.
    ``memory`` None: an external controller's run (no memory signals).
    """
    return (
        arm_signal_specs(joint_names, param_names)
        + ([spec for spec, _ in memory.signals()] if memory is not None else [])
        + (plan.signal_specs(joint_names, param_names) if plan else [])
        + ([SignalSpec("theta_true", param_names, "", "true θ of the plant")] if carries else [])
    )


def final_theta(setup: ArmSetup, trace: Trace) -> np.ndarray:
    """(p,) the plant's θ at the end of a run: recorded (a carried payload), else the plan's."""
    if "theta_true" in trace.signals and setup.carried is not None:
        return np.asarray(trace["theta_true"][-1])
    return setup.theta_true if setup.scenario is None else setup.scenario.theta_after


def variant_result(
    setup: ArmSetup,
    variant: str,
    reference: Task,
    result: ClosedLoopResult,
    w_final: np.ndarray,
    extra: dict[str, Any],
) -> VariantResult:
    """A run's metrics from its trace (built-in or external controller alike).

    ``w_final``: (p, p) W at the last sample; ``extra``: the controller's own keys, after
    ``variant``, ``loop``, ``loop_reason``, ``steps`` and ``saturated_samples`` (the steps
    where some recorded |τ_i| exceeded its effort limit).
    """
    cfg, trace, div, plan = setup.config, result.trace, result.divergence, setup.scenario
    metrics = summarize_run(
        time=trace.time,
        tracking_error=trace["error"],
        eigenvalues=trace["eigenvalues"],
        excitation_matrix_final=w_final,
        theta_true=final_theta(setup, trace),
        theta_hat_final=trace["theta_hat"][-1],
        threshold=cfg.estimator.rank_threshold,
        wall_time=result.wall_time,
        divergence_time=None if div is None else div.time,
        divergence_reason=None if div is None else div.reason,
        extra={
            "variant": variant,
            "loop": result.loop,
            "loop_reason": result.loop_reason,
            "steps": len(trace) - 1,
            "saturated_samples": int(
                np.sum(np.any(np.abs(trace["tau"]) > setup.robot.effort_limits, axis=1))
            ),
            **extra,
        },
    )
    if plan is not None:
        metrics.extra["scenario"] = plan.run_metrics(trace, diverged=div is not None)
    metrics.extra["phases"] = {
        **phase_metrics(trace, reference.phases, cfg.estimator.rank_threshold),
        "task": setup.task_excitation(),
    }
    lane = with_phase_lane(trace, reference.phases)
    return VariantResult(
        variant, replace(result, trace=lane) if lane is not trace else result, metrics
    )
