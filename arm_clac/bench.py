"""Speed of the 1 kHz closed loop, measured against the floor of its unavoidable work.

Three figures per arm, each a real-time factor ``RTF = simulated seconds / wall seconds``:

* **bare loop** — per step only what any implementation must do: one ``mj_step``, three
  ``pinocchio.computeJointTorqueRegressor`` calls (two for ``Y(q, q̇, v, v̇)``, one for
  the regression sample) and one LAPACK eigendecomposition of a p×p symmetric matrix,
  called the cheapest way available: from compiled code (:func:`compiled_eigh`, the routine
  ``numpy.linalg.eigh`` calls, without its ~5 µs of Python overhead). The same floor with
  ``numpy.linalg.eigh`` is reported as ``bare_numpy_rtf``, and the wall time of each of
  the three terms per step [µs] as ``bare_terms_us`` (which one bounds a large arm);
* **closed loop** — :func:`arm_clac.comparison.run_variant` for each variant, recording
  into the preallocated trace but writing nothing (the period that ran, ``compiled`` or
  ``python``, is reported; one untimed warm-up run per variant first loads the compiled
  kernels);
* **recorded** — the closed loop plus the common metrics and the Rerun recording of the
  run (as ``arm-clac case-a`` writes it, at its ``output.signal_rate``, figures excluded).

With ``end_to_end``, :func:`end_to_end` also times ``arm-clac case-a`` as a whole process
[s]: first with an empty kernel cache (the first run after installing, compiling every
kernel), then warm.

With ``estimator.eigen_period = N`` (``--eigen-period``) the floor's eigendecomposition
runs every N-th step, as the memories' does, and ``bare_terms_us["eigh"]`` is its cost per
step (the decomposition's cost / N).

``overhead_ratio = bare_rtf / rtf`` is the cost of a step relative to the floor. Every
figure is the median of ``repeat`` runs (with min and max). Timings live here, never in
a test.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pinocchio as pin

from arm_clac.comparison import ArmExperimentConfig, prepare, run_variant, with_overrides
from arm_clac.comparison.recording import setup_rate
from arm_clac.config import check_int_range, check_positive
from arm_clac.controllers import is_controller
from arm_clac.errors import ConfigError
from arm_clac.jit import kernel
from arm_clac.metrics import write_metrics
from arm_clac.recorder import ArmGeometry, write_recording
from arm_clac.robot import RobotModel


@dataclass(frozen=True)
class Timing:
    """Median, min and max of repeated real-time factors."""

    median: float
    minimum: float
    maximum: float

    @classmethod
    def of(cls, values: list[float]) -> Timing:
        """Summarise a list of real-time factors."""
        return cls(statistics.median(values), min(values), max(values))


@dataclass(frozen=True)
class VariantBench:
    """Speed of one variant's loop.

    Attributes:
        loop: RTF of the closed loop without writing anything.
        recorded: RTF including metrics and the Rerun recording.
        recording_share: Share of the recorded run's wall time spent writing outputs.
        reached: Simulated seconds actually reached (a diverged run stops early).
        status: ``"ok"`` or ``"diverged"``.
        loop_kind: The period that ran: ``"compiled"`` or ``"python"``.
    """

    loop: Timing
    recorded: Timing
    recording_share: float
    reached: float
    status: str
    loop_kind: str = "compiled"


@dataclass(frozen=True)
class BenchResult:
    """Everything ``arm-clac bench`` measured."""

    robot: str
    regressor: str
    n_params: int
    regression: str
    duration: float
    repeat: int
    eigen_period: int
    bare: Timing
    bare_numpy: Timing
    bare_terms: dict[str, float] = field(default_factory=dict)
    variants: dict[str, VariantBench] = field(default_factory=dict)
    end_to_end: dict[str, Timing] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The ``--json`` object."""
        return {
            "robot": self.robot,
            "regressor": self.regressor,
            "regression": self.regression,
            "n_params": self.n_params,
            "duration": self.duration,
            "repeat": self.repeat,
            "eigen_period": self.eigen_period,
            "bare_rtf": self.bare.median,
            "bare_rtf_min": self.bare.minimum,
            "bare_rtf_max": self.bare.maximum,
            "bare_numpy_rtf": self.bare_numpy.median,
            "bare_terms_us": dict(self.bare_terms),
            "runs": {
                name: {
                    "rtf": v.loop.median,
                    "rtf_min": v.loop.minimum,
                    "rtf_max": v.loop.maximum,
                    "rtf_recorded": v.recorded.median,
                    "overhead_ratio": self.bare.median / v.loop.median,
                    "recording_share": v.recording_share,
                    "reached": v.reached,
                    "status": v.status,
                    "loop": v.loop_kind,
                }
                for name, v in self.variants.items()
            },
            "case_a_seconds": {k: vars(v) for k, v in self.end_to_end.items()},
        }


@kernel
def compiled_eigh(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """LAPACK's symmetric eigendecomposition called from compiled code."""
    return np.linalg.eigh(w)


BARE_TERMS = ("mj_step", "regressors", "eigh")
"""The terms of the floor, in the order of one step."""


@dataclass(frozen=True)
class BareLoop:
    """One run of the floor: its RTF and the wall time of each of its terms per step.

    Attributes:
        rtf: Simulated seconds per wall second of the whole loop.
        terms: Term → wall time per step [µs]: ``mj_step``, ``regressors`` (the three
            Pinocchio calls), ``eigh`` (the p×p decomposition). Each term is timed around
            its own calls, so the terms sum to slightly less than ``1e6 dt / rtf``.
    """

    rtf: float
    terms: dict[str, float]


def bare_loop(
    robot: RobotModel,
    n_params: int,
    duration: float,
    dt: float,
    *,
    numpy_eigh: bool = False,
    timed: bool = False,
    eigen_period: int = 1,
) -> BareLoop:
    """The floor: mj_step, three Pinocchio regressor calls, one p×p ``eigh`` every N steps.

    The arm is driven by a zero torque from a mid-range posture; the eigendecomposition is
    of a fixed symmetric positive definite p×p matrix, by :func:`compiled_eigh`
    (or ``numpy.linalg.eigh`` with ``numpy_eigh``). With ``timed``, each term is timed
    (four clock reads per step, so that run's own RTF is slightly lower; the floor's RTF
    comes from untimed runs). ``eigen_period`` N: the ``eigh`` runs on every N-th step.
    """
    m = robot.mj_model  # only stepped, never modified
    d = mujoco.MjData(m)
    model = robot.pin_model
    data = model.createData()
    rng = np.random.default_rng(0)
    a = rng.standard_normal((n_params, n_params))
    w = a @ a.T
    q_index, v_index = robot.mj_qpos_index, robot.mj_dof_index
    regressor = pin.computeJointTorqueRegressor
    convert = robot.pin_configuration
    n_steps = max(1, round(duration / dt))
    eigh = np.linalg.eigh if numpy_eigh else compiled_eigh
    eigh(w)  # load the compiled kernel before timing
    clock = time.perf_counter
    spent = [0.0, 0.0, 0.0]
    t0 = t1 = t2 = 0.0
    start = clock()
    for step in range(n_steps):
        if timed:
            t0 = clock()
        mujoco.mj_step(m, d)
        if timed:
            t1 = clock()
        q = convert(d.qpos[q_index])
        qd = d.qvel[v_index]
        qdd = d.qacc[v_index]
        regressor(model, data, q, qd, qdd)
        regressor(model, data, q, qd, qdd)
        regressor(model, data, q, qd, qdd)
        if timed:
            t2 = clock()
        if step % eigen_period == 0:
            eigh(w)
        if timed:
            spent[0] += t1 - t0
            spent[1] += t2 - t1
            spent[2] += clock() - t2
    rtf = n_steps * dt / (clock() - start)
    terms = dict(zip(BARE_TERMS, (1e6 * x / n_steps for x in spent), strict=True)) if timed else {}
    return BareLoop(rtf, terms)


def end_to_end(repeat: int) -> dict[str, Timing]:
    """Wall seconds of ``arm-clac case-a`` as a fresh process, ``repeat`` times each.

    ``first_run``: with an empty kernel cache (``$ARM_CLAC_CACHE_DIR`` a new folder), as the
    first run after installing; ``warm``: again with that cache.
    """
    seconds: dict[str, list[float]] = {"first_run": [], "warm": []}
    for _ in range(repeat):
        with tempfile.TemporaryDirectory(prefix="arm_clac_bench_") as tmp:
            env = {**os.environ, "ARM_CLAC_CACHE_DIR": str(Path(tmp) / "cache")}
            command = [sys.executable, "-m", "arm_clac", "case-a", "--out", f"{tmp}/out"]
            for times in seconds.values():
                start = time.perf_counter()
                subprocess.run([*command, "--overwrite"], env=env, check=True, capture_output=True)
                times.append(time.perf_counter() - start)
    return {k: Timing.of(v) for k, v in seconds.items()}


def run_bench(config: ArmExperimentConfig, repeat: int) -> BenchResult:
    """Measure the bare loop and every variant of ``config`` ``repeat`` times each."""
    check_int_range("--repeat", repeat, 1, 100)
    check_positive("--duration", config.simulation.duration)
    for variant in config.variants:
        if is_controller(variant):
            raise ConfigError(
                f"--variants: {variant!r} is an external controller: time it with "
                f"--controller {variant}"
            )
    setup = prepare(config)
    dt, duration = config.simulation.dt, config.simulation.duration
    p, n = len(setup.theta_true), config.estimator.eigen_period
    bare = Timing.of(
        [bare_loop(setup.robot, p, duration, dt, eigen_period=n).rtf for _ in range(repeat)]
    )
    timed = [
        bare_loop(setup.robot, p, duration, dt, timed=True, eigen_period=n) for _ in range(repeat)
    ]
    bare_terms = {t: statistics.median(f.terms[t] for f in timed) for t in BARE_TERMS}
    bare_numpy = Timing.of(
        [
            bare_loop(setup.robot, p, duration, dt, numpy_eigh=True, eigen_period=n).rtf
            for _ in range(repeat)
        ]
    )
    warm_up = prepare(with_overrides(config, **{"simulation.duration": min(duration, 0.05)}))
    result = BenchResult(
        robot=str(config.robot.model),
        regressor=config.robot.regressor,
        n_params=p,
        regression=config.controller.regression,
        duration=duration,
        repeat=repeat,
        eigen_period=n,
        bare=bare,
        bare_numpy=bare_numpy,
        bare_terms=bare_terms,
    )
    rate = setup_rate(setup).rate  # the rate the comparison records at
    with tempfile.TemporaryDirectory(prefix="arm_clac_bench_") as tmp:
        folder = Path(tmp)
        for variant in config.variants:
            loop, recorded, shares = [], [], []
            reached, status = 0.0, "ok"
            kind = run_variant(warm_up, variant).result.loop
            for _ in range(repeat):
                res = run_variant(setup, variant)
                trace = res.result.trace
                reached = float(trace.time[-1])
                status = res.metrics.status
                start = time.perf_counter()
                write_metrics(
                    folder / "metrics.json",
                    experiment="bench",
                    dt=dt,
                    duration=duration,
                    runs={variant: res.metrics},
                )
                write_recording(
                    folder / "bench.rrd",
                    "arm_clac_bench",
                    {variant: trace},
                    arm=ArmGeometry(points={variant: res.result.arm_points}),
                    static={}  # a plant switch records θ as a signal
                    if "theta_true" in trace.signals
                    else {"theta_true": setup.theta_true},
                    pose_rate=config.output.pose_rate,
                    signal_rate=rate,
                )
                writing = time.perf_counter() - start
                total = res.result.wall_time + writing
                loop.append(reached / res.result.wall_time)
                recorded.append(reached / total)
                shares.append(writing / total)
            result.variants[variant] = VariantBench(
                loop=Timing.of(loop),
                recorded=Timing.of(recorded),
                recording_share=statistics.median(shares),
                reached=reached,
                status=status,
                loop_kind=kind,
            )
    return result


def format_bench(result: BenchResult) -> str:
    """A plain-text table of a :class:`BenchResult`."""
    w = max([10, *(len(name) for name in result.variants)])  # the variant names' column
    lines = [
        f"robot {result.robot}, regressor {result.regressor} (p = {result.n_params}), "
        f"{result.regression} regression, "
        f"{result.duration:g} s simulated, median of {result.repeat}, "
        f"eigendecomposition every {result.eigen_period} period(s)",
        f"bare loop (mj_step + 3 Pinocchio regressors + eigh {result.n_params}x"
        f"{result.n_params} / {result.eigen_period}): RTF {result.bare.median:.1f} "
        f"[{result.bare.minimum:.1f}, {result.bare.maximum:.1f}] "
        f"(with numpy.linalg.eigh: {result.bare_numpy.median:.1f})",
        "floor per step: "
        + ", ".join(f"{name} {us:.1f} µs" for name, us in result.bare_terms.items())
        + (
            f" (largest: {max(result.bare_terms, key=result.bare_terms.__getitem__)})"
            if result.bare_terms
            else ""
        ),
        "",
        f"{'variant':<{w}} {'loop':<9} {'status':<9} {'RTF':>7} {'[min, max]':>15} "
        f"{'RTF rec.':>9} {'loop/bare':>9} {'rec. share':>10}",
    ]
    for name, v in result.variants.items():
        status = v.status if v.status == "ok" else f"div@{v.reached:.2f}s"
        lines.append(
            f"{name:<{w}} {v.loop_kind:<9} {status:<9} {v.loop.median:>7.1f} "
            f"{f'[{v.loop.minimum:.1f}, {v.loop.maximum:.1f}]':>15} {v.recorded.median:>9.1f} "
            f"{result.bare.median / v.loop.median:>9.2f} {100 * v.recording_share:>9.1f}%"
        )
    for name, t in result.end_to_end.items():
        label = "first run (empty kernel cache)" if name == "first_run" else "warm"
        lines.append(
            f"arm-clac case-a, {label}: {t.median:.1f} s [{t.minimum:.1f}, {t.maximum:.1f}]"
        )
    return "\n".join(lines)
