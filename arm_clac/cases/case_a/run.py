"""Running an arm comparison: each variant on a fresh plant, controller, memory and law."""

from __future__ import annotations

import multiprocessing as mp
import os
import sys
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass

import numpy as np

from arm_clac.cases.case_a.setup import ArmSetup
from arm_clac.controller import CompositeLearningController
from arm_clac.metrics import RunMetrics, summarize_run
from arm_clac.simulation import ClosedLoopResult, arm_signal_specs, run_closed_loop
from arm_clac.variants import build_estimator


@dataclass(frozen=True)
class VariantResult:
    """One variant's run: its closed-loop result and its metrics."""

    variant: str
    result: ClosedLoopResult
    metrics: RunMetrics


def run_variant(
    setup: ArmSetup, variant: str, progress: Callable[[float], None] | None = None
) -> VariantResult:
    """Run one LRE variant on a fresh plant, controller, memory and law."""
    cfg = setup.config
    dt = cfg.simulation.dt
    p = len(setup.theta_true)
    memory, law = build_estimator(
        variant, p, dt, cfg.estimator, cfg.adaptive_law, setup.theta_hat0, setup.robot.nv
    )
    plan = setup.scenario
    controller = CompositeLearningController(
        setup.regressor, setup.reference(), memory, law, cfg.controller, dt
    )
    robot = setup.robot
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
        arm_signal_specs(robot.joint_names, setup.param_names)
        + [spec for spec, _ in memory.signals()]
        + (plan.signal_specs(robot.joint_names, setup.param_names) if plan else []),
        progress,
        events={**cfg.reference.events, **(plan.events() if plan else {})},
        scenario=plan.hooks() if plan else None,
    )
    trace = result.trace
    div = result.divergence
    theta_final = trace["theta_true"][-1] if "theta_true" in trace.signals else setup.theta_true
    metrics = summarize_run(
        time=trace.time,
        tracking_error=trace["error"],
        eigenvalues=trace["eigenvalues"],
        excitation_matrix_final=np.array(memory.W),
        theta_true=setup.theta_true if plan is None else plan.theta_after,
        theta_hat_final=trace["theta_hat"][-1],
        threshold=cfg.estimator.rank_threshold,
        wall_time=result.wall_time,
        divergence_time=None if div is None else div.time,
        divergence_reason=None if div is None else div.reason,
        extra={
            "variant": variant,
            "loop": result.loop,
            "loop_reason": result.loop_reason,
            "max_step_growth": controller.max_step_growth,
            "steps": len(trace) - 1,
            "saturated_samples": int(
                np.sum(np.any(np.abs(trace["tau"]) > robot.effort_limits, axis=1))
            ),
            # ‖Z − W θ‖ of the final LRE: round-off when every sample was exact.
            "lre_residual_final": float(np.linalg.norm(memory.Z - memory.W @ theta_final)),
        },
    )
    if plan is not None:
        metrics.extra["scenario"] = plan.run_metrics(trace, diverged=div is not None)
    return VariantResult(variant, result, metrics)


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


_WORKER_SETUP: ArmSetup | None = None
"""The comparison a worker process of :func:`run_variants` runs (set once per worker)."""


def _init_worker(setup: ArmSetup) -> None:
    global _WORKER_SETUP
    _WORKER_SETUP = setup


def _run_in_worker(variant: str) -> VariantResult:
    if _WORKER_SETUP is None:  # pragma: no cover - the initializer always runs first
        raise RuntimeError("worker has no comparison to run")
    return run_variant(_WORKER_SETUP, variant)


def default_jobs(n_variants: int) -> int:
    """Worker processes used by default: one per variant, at most one per CPU core."""
    return max(1, min(n_variants, os.cpu_count() or 1))


def run_variants(
    setup: ArmSetup, *, jobs: int = 1, progress: bool = False
) -> dict[str, VariantResult]:
    """Run every variant of ``setup``, in ``jobs`` worker processes when ``jobs > 1``.

    Each variant is a pure function of the setup, so the results do not depend on
    ``jobs`` (only the wall-clock fields do: parallel runs share the machine). Workers
    are forked, inheriting the loaded arm; on platforms without ``fork`` the variants run
    one after the other.
    """
    variants = setup.config.variants
    if jobs <= 1 or len(variants) <= 1 or "fork" not in mp.get_all_start_methods():
        return {v: run_variant(setup, v, Progress(v, progress)) for v in variants}
    results: dict[str, VariantResult] = {}
    with ProcessPoolExecutor(
        max_workers=min(jobs, len(variants)),
        mp_context=mp.get_context("fork"),
        initializer=_init_worker,
        initargs=(setup,),
    ) as pool:
        futures = {pool.submit(_run_in_worker, v): v for v in variants}
        for future in as_completed(futures):
            result = future.result()
            results[result.variant] = result
            if progress and sys.stderr.isatty():
                sys.stderr.write(f"{result.variant:<12} done ({result.metrics.status})\n")
    return {v: results[v] for v in variants}
