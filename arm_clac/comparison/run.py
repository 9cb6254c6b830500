"""Running an arm comparison: each variant on a fresh plant, controller, memory and law."""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from arm_clac.comparison.setup import ArmSetup
from arm_clac.controller import CompositeLearningController
from arm_clac.controllers import is_controller
from arm_clac.memory import Memory
from arm_clac.metrics import RunMetrics, summarize_run
from arm_clac.recorder.live import LiveStream, LiveTarget
from arm_clac.reference import Task
from arm_clac.scenarios import ScenarioHooks, ScenarioPlan
from arm_clac.scenarios.payload import PlantSwitch
from arm_clac.simulation import ClosedLoopResult, arm_signal_specs, run_closed_loop
from arm_clac.task_metrics import phase_metrics, with_phase_lane
from arm_clac.trace import SignalSpec, Trace
from arm_clac.variants import build_estimator
from arm_clac.workers import Failure, can_fork, run_tasks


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


def run_any(
    setup: ArmSetup,
    variant: str,
    progress: Callable[[float], None] | None = None,
    learn_first: bool = False,
    live: LiveTarget | None = None,
    controller: object | None = None,
) -> VariantResult | FailedVariant:
    """:func:`run_variant`, or an external controller's run through the env.

    An external controller (:mod:`arm_clac.controllers`; ``controller``: an instance to
    run under that name) runs through :func:`arm_clac.env.variant.run_external`; one that
    raises or returns a bad τ is a :class:`FailedVariant`.
    """
    if controller is not None or is_controller(variant):
        from arm_clac.env.variant import run_external  # the env builds on this module

        return run_external(setup, variant, controller, progress, live)
    return run_variant(setup, variant, progress, learn_first, live)


def run_variant(
    setup: ArmSetup,
    variant: str,
    progress: Callable[[float], None] | None = None,
    learn_first: bool = False,
    live: LiveTarget | None = None,
) -> VariantResult:
    """Run one LRE variant on a fresh plant, controller, memory and law.

    ``learn_first``: the order in which the period's kernels are compiled (see
    :func:`~arm_clac.simulation.run_closed_loop`); it does not change the results.
    ``live``: stream the run's samples to that viewer while it runs.
    """
    cfg = setup.config
    dt = cfg.simulation.dt
    p = len(setup.theta_true)
    memory, law = build_estimator(
        variant, p, dt, cfg.estimator, cfg.adaptive_law, setup.theta_hat0, setup.robot.nv,
        setup.theta_true,
    )  # fmt: skip
    plan = setup.scenario
    reference = setup.reference()
    controller = CompositeLearningController(
        setup.regressor, reference, memory, law, cfg.controller, dt
    )
    robot = setup.robot
    hooks, carry, events = run_hooks(setup, reference)
    stream = LiveStream(live, variant, events) if live is not None else None
    result = run_closed_loop(
        robot.mj_model,
        robot.mj_qpos_index,
        robot.mj_dof_index,
        np.array([robot.mj_model.joint(j).id for j in robot.joint_names]),
        controller,
        setup.theta_true,
        setup.q0,
        setup.qd0,
        cfg.simulation,
        cfg.divergence,
        run_signal_specs(robot.joint_names, setup.param_names, memory, plan, bool(carry)),
        progress,
        events=events,
        scenario=hooks,
        learn_first=learn_first,
        live=stream,
    )
    if stream is not None:
        stream.close()
    trace = result.trace
    theta_final = trace["theta_true"][-1] if "theta_true" in trace.signals else setup.theta_true
    return variant_result(
        setup, variant, reference, result, np.array(memory.W), {
            "max_step_growth": controller.max_step_growth,
            # ‖Z − W θ‖ of the final LRE: round-off when every sample was exact.
            "lre_residual_final": float(np.linalg.norm(memory.Z - memory.W @ theta_final)),
        },
    )  # fmt: skip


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


class Progress:
    """A one-line progress bar on stderr (silent when disabled or not a terminal)."""

    def __init__(self, label: str, enabled: bool) -> None:
        self.label = label
        self.enabled = enabled and sys.stderr.isatty()
        self._last = -1

    def __call__(self, fraction: float) -> None:
        """Show ``fraction`` ∈ [0, 1] done."""
        if not self.enabled:
            return
        pct = int(100 * fraction)
        if pct == self._last:
            return
        self._last = pct
        bar = "#" * (pct // 4)
        end = "\n" if pct >= 100 else ""
        sys.stderr.write(f"\r{self.label:<12} [{bar:<25}] {pct:3d}%{end}")
        sys.stderr.flush()


def default_jobs(n_variants: int) -> int:
    """Worker processes used by default: one per variant, at most one per CPU core."""
    return max(1, min(n_variants, os.cpu_count() or 1))


def run_variants(
    setup: ArmSetup,
    *,
    jobs: int = 1,
    progress: bool = False,
    live: LiveTarget | None = None,
    controllers: Mapping[str, object] | None = None,
) -> dict[str, VariantResult | FailedVariant]:
    """Run every variant of ``setup``, in ``jobs`` worker processes when ``jobs > 1``.

    ``controllers``: variant name → a controller instance to run under that name
    (:func:`arm_clac.env.compare`).

    Each variant is a pure function of the setup, so the results do not depend on
    ``jobs`` (only the wall-clock fields do: parallel runs share the machine). Each variant
    runs in its own forked process (:func:`arm_clac.workers.run_tasks`), inheriting the
    loaded arm: one that dies (killed, out of memory, a crash in a native library) is a
    ``"failed"`` result with the reason, and the others still finish. On platforms without
    ``fork`` the variants run one after the other.
    """
    variants = setup.config.variants
    own = dict(controllers or {})
    if jobs <= 1 or len(variants) <= 1 or not can_fork():
        done: dict[str, VariantResult | FailedVariant] = {
            v: run_any(setup, v, Progress(v, progress), live=live, controller=own.get(v))
            for v in variants
        }
        return done

    def report(variant: str, outcome: VariantResult | FailedVariant | Failure) -> None:
        if progress and sys.stderr.isatty():
            status = outcome.reason if isinstance(outcome, Failure) else outcome.metrics.status
            sys.stderr.write(f"{variant:<12} done ({status})\n")

    # The first tasks of the workers compile in opposite orders (see run_closed_loop).
    odd = {v: i % 2 == 1 for i, v in enumerate(variants)}
    outcomes = run_tasks(
        lambda v: run_any(setup, v, None, odd[v], live, own.get(v)), variants, jobs, report
    )
    return {
        v: FailedVariant(v, RunMetrics.failed(o.reason)) if isinstance(o, Failure) else o
        for v, o in zip(variants, outcomes, strict=True)
    }
