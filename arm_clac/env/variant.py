"""An external controller as one run of a comparison: driven through the env, recorded as a trace.

:func:`run_external` drives a controller (``module:Class``, a registered name, or an
instance) through :class:`~arm_clac.env.ArmEnv` like :func:`arm_clac.env.drive`, and
records every sample into the loop's trace layout (:func:`arm_clac.simulation.
arm_signal_specs`, written by the loop's own :func:`arm_clac.period.record_sample`), so that
the comparison writer (:func:`arm_clac.comparison.outputs.write_outputs`) draws its tab,
figures and metrics as a built-in variant's; the metrics are the loop's
(:func:`arm_clac.comparison.result.variant_result`).

Per sample k: q, q_r, e (the plant's), τ_k (the controller's), θ̂_k and λ(W_k) as the
controller last reported them (``env.report``; θ̂ = 0 before), rank W and ``‖θ̃_e‖,
‖θ̃_u‖`` on that W's eigenbasis. Until the controller reports a W (one that keeps none never
does), λ(W), rank W and the θ̃ split are NaN: undefined, left blank in the viewer and ``—``
in the tables, not 0; ``‖θ̃‖`` itself is defined. Ĥ and H are left NaN: they are the
composite controller's ``Y(q, q̇, v, v̇)`` products, and an external controller's v, v̇ are
its own.

A **failed run** (status ``"failed"``, one line naming the controller, the other runs
kept): its construction, ``reset`` or ``step`` raises, or ``step`` returns a τ that is not
an (n,) array of finite numbers. The env alone ends an episode on a NaN τ as a divergence
(:mod:`arm_clac.env.environment`); as a variant, a NaN τ is the controller's fault, not a
state of the plant, and is refused before the env sees it. A finite τ beyond
``divergence.torque_bound``, or a plant that goes unstable, is a divergence as for any run.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import dm_env
import numpy as np

from arm_clac.comparison.result import (
    FailedVariant,
    VariantResult,
    run_signal_specs,
    variant_result,
)
from arm_clac.comparison.setup import ArmSetup
from arm_clac.controllers import controller_class
from arm_clac.env.environment import ArmEnv
from arm_clac.metrics import RunMetrics
from arm_clac.period import record_pose, record_sample
from arm_clac.plugins import first_line
from arm_clac.recorder.live import LiveStream, LiveTarget
from arm_clac.simulation import ClosedLoopResult, Divergence, allocate_records
from arm_clac.trace import Trace


class ControllerFailure(Exception):
    """An external controller's run cannot go on (the message is its failed-run line)."""


def run_external(
    setup: ArmSetup,
    variant: str,
    controller: Any = None,
    progress: Callable[[float], None] | None = None,
    live: LiveTarget | None = None,
) -> VariantResult | FailedVariant:
    """One run of an external controller on a fresh env; a failure is a ``"failed"`` run.

    Args:
        setup: The comparison.
        variant: The run's name (``module:Class`` or a registered name: the class is
            built from it unless ``controller`` is given).
        controller: An object with ``reset(env)`` and ``step(timestep)`` to run instead.
        progress: Called now and then with the fraction of the run done.
        live: Stream the run's samples to that viewer while it runs (about every 1 %).
    """
    env = ArmEnv(setup, variant)
    start = time.perf_counter()
    try:
        ctrl = controller if controller is not None else _build(variant)
        recorder = _drive(env, ctrl, variant, progress, live)
    except ControllerFailure as exc:
        return FailedVariant(variant, RunMetrics.failed(str(exc)))
    wall = time.perf_counter() - start
    div = env.record.divergence
    result = ClosedLoopResult(
        recorder.trace(), recorder.points[: env.record.count].copy(),
        None if div is None else Divergence(*div), wall, "env", None,
    )  # fmt: skip
    w = env.record.W
    return variant_result(setup, variant, env.reference, result, w, {"controller": variant})


def _build(variant: str) -> Any:
    cls = controller_class(variant)
    try:
        return cls()
    except Exception as exc:
        raise ControllerFailure(
            f"controller {variant!r}: {cls.__name__}() raised {first_line(exc)}"
        ) from None


def _drive(
    env: ArmEnv,
    ctrl: Any,
    variant: str,
    progress: Callable[[float], None] | None,
    target: LiveTarget | None,
) -> _Recorder:
    """:func:`arm_clac.env.drive` with each τ checked and each sample recorded."""
    n_steps = env.setup.config.simulation.n_steps
    every = max(1, n_steps // 100)
    timestep = env.reset()
    recorder = _Recorder(env)
    live = LiveStream(target, variant, env.events) if target is not None else None
    call = "reset"
    try:
        ctrl.reset(env)
        call = "step"
        while True:
            k = env.sample
            tau = _checked(ctrl.step(timestep), len(env.joint_names), variant, k * env.dt)
            recorder.sample(timestep, tau)
            if timestep.last():
                break
            timestep = env.step(tau)
            if timestep.last() and timestep.discount == 0.0:  # diverged: sample k was its last
                break
            if k % every == 0:
                if progress is not None:
                    progress(k / n_steps)
                if live is not None:
                    live(recorder.buffer, k + 1)
    except ControllerFailure:
        raise
    except Exception as exc:  # the controller's own error: its run fails, the others go on
        t = round(env.sample * env.dt, 12)
        raise ControllerFailure(
            f"controller {variant!r}: {call}() raised {first_line(exc)} at t = {t:g} s"
        ) from None
    finally:
        if live is not None:
            live(recorder.buffer, min(env.record.count, len(recorder.buffer.step)))
            live.close()
    if progress is not None:
        progress(1.0)
    return recorder


def _checked(action: Any, n: int, variant: str, t: float) -> np.ndarray:
    """``action`` as an (n,) float array of finite numbers, else a ControllerFailure."""
    try:
        tau = np.asarray(action, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ControllerFailure(
            f"controller {variant!r}: step() returned no torque vector at t = {t:g} s "
            f"({first_line(exc)})"
        ) from None
    if tau.shape != (n,):
        raise ControllerFailure(
            f"controller {variant!r}: step() returned τ of shape {tau.shape} at t = {t:g} s, "
            f"expected ({n},)"
        )
    if not math.isfinite(float(tau @ tau)) and not np.isfinite(tau).all():  # (‖τ‖² overflows)
        raise ControllerFailure(
            f"controller {variant!r}: step() returned a non-finite τ {tau.tolist()} at t = {t:g} s"
        )
    return tau


class _Recorder:
    """The loop's trace rows and drawn points of an env episode (sample by sample)."""

    def __init__(self, env: ArmEnv) -> None:
        s = env.setup
        self.env = env
        n, p = len(env.joint_names), len(env.param_names)
        specs = run_signal_specs(env.joint_names, env.param_names, None, s.scenario, env.carries)
        robot = s.robot
        self.anchors = np.array([robot.mj_model.joint(j).id for j in robot.joint_names])
        self.buffer, self.points = allocate_records(s.config.simulation, specs, len(self.anchors))
        self.threshold = s.config.estimator.rank_threshold
        self.nan_y, self.nan_ef, self.zero_kq = np.full((n, p), np.nan), np.full(n, np.nan), (
            np.zeros(n)
        )  # fmt: skip
        self.w: np.ndarray | None = None  # the W last seen, its eigenbasis, mask, rank
        self.v, self.mask, self.rank = np.eye(p), np.ones(p), math.nan  # NaN: no W yet
        names = set(self.buffer.specs)
        self.keep = {name: name in names for name in ("theta_true", "q_measured", "disturbance")}

    def sample(self, timestep: dm_env.TimeStep, tau: np.ndarray) -> None:
        """Row k: the observation's q, q_r, e, this τ, the reported θ̂ and W."""
        env, rec, k = self.env, self.env.record, self.env.sample
        obs = timestep.observation
        lam = rec.eigenvalues[k]
        if rec.W is not self.w:  # a new report of W: its eigenbasis for the θ̃ split
            self.w = rec.W
            if np.isfinite(lam).all():
                self.v = np.linalg.eigh(rec.W)[1]
                self.mask = (lam < self.threshold).astype(float)
                self.rank = float(np.sum(lam >= self.threshold))
            else:  # none reported yet (NaN), or a non-finite one
                self.rank = math.nan
        record_sample(
            self.buffer.block[k], obs["q"], obs["q_ref"], obs["q"] - obs["q_ref"], self.nan_ef,
            tau, self.nan_y, self.zero_kq, rec.theta_hat[k], env.theta, lam, self.v, self.mask,
            self.rank, False,
        )  # fmt: skip
        if self.rank != self.rank:  # no W: the θ̃ split is undefined, not "all unexcited"
            self.buffer["param_error"][k] = math.nan
        tool, row = env.tool()
        d = env.physics.data
        record_pose(self.points[k], d.xanchor, self.anchors, tool, row)
        if self.keep["theta_true"]:
            self.buffer["theta_true"][k] = env.theta
        if self.keep["q_measured"]:
            self.buffer["q_measured"][k] = obs["q_measured"]
        if self.keep["disturbance"]:
            self.buffer["disturbance"][k] = env.disturbance()

    def trace(self) -> Trace:
        """The samples recorded (those before a divergence), with the events reached."""
        n = self.env.record.count
        reached = (n - 1) * self.env.dt
        events = {k: v for k, v in self.env.events.items() if v <= reached}
        return self.buffer.finish(n, events)
