"""Running an arm comparison: each variant on a fresh plant, controller, memory and law.

An external controller runs through the env (:mod:`arm_clac.env.variant`); both kinds of
run end in :func:`arm_clac.comparison.result.variant_result`.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Mapping

import numpy as np

from arm_clac.comparison.hooks import run_hooks
from arm_clac.comparison.result import (
    FailedVariant,
    VariantResult,
    run_signal_specs,
    variant_result,
)
from arm_clac.comparison.setup import ArmSetup
from arm_clac.controller import CompositeLearningController
from arm_clac.controllers import is_controller
from arm_clac.metrics import RunMetrics
from arm_clac.recorder.live import LiveStream, LiveTarget
from arm_clac.simulation import run_closed_loop
from arm_clac.variants import build_estimator
from arm_clac.workers import Failure, can_fork, run_tasks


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
        # Imported here: importing arm_clac.env.variant initialises the arm_clac.env
        # package, whose __init__ imports arm_clac.comparison (this package).
        from arm_clac.env.variant import run_external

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
