"""The signal rate of an arm comparison's recording, chosen before the first run.

``output.signal_rate`` is a rate f [Hz] (stride k = round(1/(f·dt))) or ``"auto"``: the
control rate (k = 1) while the estimated recording (:mod:`arm_clac.recorder.budget`) is
at most :data:`~arm_clac.recorder.budget.AUTO_BUDGET` bytes, else the smallest k that fits,
i.e. the largest rate 1/(k·dt), said in one line on stderr. The recording file, the live
stream and the overview all use it; ``metrics.json`` records it; metrics are computed
from the full-rate traces.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arm_clac.comparison.config import ArmExperimentConfig
from arm_clac.comparison.result import run_signal_specs
from arm_clac.comparison.setup import ArmSetup
from arm_clac.controllers import is_controller
from arm_clac.recorder.budget import AUTO_BUDGET, RunShape, auto_stride, estimate_bytes
from arm_clac.recorder.decimation import stride
from arm_clac.recorder.overview import OverviewPlot, error_plots, excitation_plots
from arm_clac.scenarios import ScenarioPlan
from arm_clac.variants import build_estimator


@dataclass(frozen=True)
class RecordingRate:
    """The rate a comparison records its signals at.

    Attributes:
        rate: Recorded rate 1/(k·dt) [Hz].
        stride: k, control steps between recorded samples.
        estimate: Estimated bytes of the recording at ``rate``.
        full: Estimated bytes at the control rate.
        auto: ``output.signal_rate`` was ``"auto"``.
    """

    rate: float
    stride: int
    estimate: float
    full: float
    auto: bool

    def note(self) -> str | None:
        """The line saying an ``"auto"`` rate is below the control rate (None: it is not)."""
        if not (self.auto and self.stride > 1):
            return None
        return (
            f"recording: signals at {self.rate:.4g} Hz (1 step in {self.stride}) to keep "
            f"the estimated {self.full / 1e6:.0f} MB under {AUTO_BUDGET / 1e6:.0f} MB "
            f"(≈ {self.estimate / 1e6:.0f} MB; set output.signal_rate to choose)"
        )

    def summary(self) -> str:
        """One line: the rate and the estimated size."""
        return (
            f"recording: signals at {self.rate:.4g} Hz"
            + (" (auto)" if self.auto else "")
            + f", estimated {self.estimate / 1e6:.1f} MB"
            + (f" ({self.full / 1e6:.1f} MB at the control rate)" if self.stride > 1 else "")
        )


def overview_plots() -> list[OverviewPlot]:
    """The overview's plots: ‖e‖, log10 ‖e‖, λ_min/λ_max(W), rank W, ‖θ̃_e‖, ‖θ̃_u‖."""
    return [
        *error_plots("error", "e", "rad"),
        *excitation_plots(),
        OverviewPlot("theta_e", "‖θ̃_e‖ (excited subspace)", "param_error", "first"),
        OverviewPlot("theta_u", "‖θ̃_u‖ (unexcited subspace)", "param_error", "last"),
    ]


def run_shapes(
    config: ArmExperimentConfig,
    joint_names: tuple[str, ...],
    param_names: tuple[str, ...],
    plan: ScenarioPlan | None = None,
    carries: bool = False,
) -> list[RunShape]:
    """What each variant's run puts in the recording (full-length runs, the 3-D pose).

    ``carries``: the task attaches and releases a payload (the plant's θ is recorded).
    """
    dt = config.simulation.dt
    n_overview = len(overview_plots())
    shapes = []
    for variant in config.variants:
        memory = None if is_controller(variant) else build_estimator(  # its signals only:
            variant, len(param_names), dt, config.estimator, config.adaptive_law,  # any θ
            n_outputs=len(joint_names), theta_true=np.zeros(len(param_names)),  # serves
        )[0]  # fmt: skip
        specs = run_signal_specs(joint_names, param_names, memory, plan, carries)
        shapes.append(
            RunShape(
                samples=config.simulation.n_steps + 1,
                scalars=sum(s.width for s in specs) + n_overview,
                entities=len(specs) + n_overview,
                pose_points=len(joint_names) + 1,
                pose_stride=stride(config.output.pose_rate, dt),
            )
        )
    return shapes


def recording_rate(
    config: ArmExperimentConfig,
    joint_names: tuple[str, ...],
    param_names: tuple[str, ...],
    plan: ScenarioPlan | None = None,
    carries: bool = False,
) -> RecordingRate:
    """The signal rate of ``config``'s recording and its estimated size."""
    dt = config.simulation.dt
    shapes = run_shapes(config, joint_names, param_names, plan, carries)
    auto = config.output.signal_rate == "auto"
    rate = config.output.signal_rate
    k = auto_stride(shapes) if rate == "auto" else stride(rate, dt)
    return RecordingRate(
        rate=1.0 / (k * dt),
        stride=k,
        estimate=estimate_bytes(shapes, k),
        full=estimate_bytes(shapes, 1),
        auto=auto,
    )


def setup_rate(setup: ArmSetup) -> RecordingRate:
    """:func:`recording_rate` of a prepared comparison."""
    return recording_rate(
        setup.config,
        setup.robot.joint_names,
        setup.param_names,
        setup.scenario,
        setup.carried is not None,
    )
