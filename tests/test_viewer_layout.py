"""The viewer layout as designed: overview plots, a tab per run, axes from finished runs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from arm_clac.recorder import ArmGeometry, read_recording, write_recording
from arm_clac.recorder.layout import read_layout
from arm_clac.recorder.overview import (
    OverviewPlot,
    error_plots,
    excitation_plots,
    parameters_markdown,
)
from arm_clac.trace import SignalSpec, Trace, TraceBuffer

DT = 1e-2
N = 501
N_DIV = 200  # the diverged run stops here, its error blown up
SPECS = (
    SignalSpec("error", ("j1", "j2"), "rad"),
    SignalSpec("eigenvalues", ("λ1", "λ2", "λ3")),
    SignalSpec("rank", ("rank",)),
    SignalSpec("param_error", ("excited", "unexcited")),
    SignalSpec("theta_hat", ("a very long base parameter", "kv1", "kv2")),
)
RUNS = ("interval_excitation", "none", "spectral")
OVERVIEW = [
    *error_plots("error", "e", "rad"),
    *excitation_plots(),
    OverviewPlot("theta_e", "‖θ̃_e‖", "param_error", "first"),
    OverviewPlot("theta_u", "‖θ̃_u‖", "param_error", "last"),
]


def _trace(scale: float, n: int, blow_up: bool = False) -> Trace:
    buf = TraceBuffer(DT, N, SPECS)
    t = np.arange(N) * DT
    buf["error"][:] = scale * np.exp(-t)[:, None] * np.array([1.0, 0.5])
    buf["eigenvalues"][:] = scale * np.outer(1 - np.exp(-t), [1.0, 2.0, 3.0])
    buf["rank"][:] = 3.0
    buf["param_error"][:] = scale * np.exp(-t)[:, None]
    buf["theta_hat"][:] = 1.0
    if blow_up:
        buf["error"][n - 5 : n] = 1e9  # the divergence
        buf["eigenvalues"][n - 5 : n] = 1e12
    return buf.finish(n, events={"payload switch": 2.0} if n == N else {})


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    runs = {
        "interval_excitation": _trace(1.0, N),
        "none": _trace(1.0, N_DIV, blow_up=True),
        "spectral": _trace(2.0, N),
    }
    chain = np.array([[0.0, 0.0, 0.0], [0.8, 0.0, 0.0], [1.6, 0.0, 0.0]])
    path = tmp_path_factory.mktemp("layout") / "cmp.rrd"
    write_recording(
        path,
        "arm_clac.test",
        runs,
        overlay=[("error",), ("eigenvalues",), ("theta_hat", "theta_true")],
        arm=ArmGeometry(points={r: np.repeat(chain[None], len(t), 0) for r, t in runs.items()}),
        static={"theta_true": np.ones(3)},
        overview=OVERVIEW,
        diverged={"none": (N_DIV - 1) * DT},
        documents={"summary": "table", "parameters": parameters_markdown(["a", "kv1", "kv2"])},
        labels={"theta_hat": ("θ̂1", "θ̂2", "θ̂3"), "theta_true": ("θ1", "θ2", "θ3")},
    )
    return path


def test_tabs_are_the_overview_then_one_per_run(recording: Path) -> None:
    tabs = read_layout(recording)
    assert [t.name for t in tabs] == ["overview", *RUNS]
    for tab, run in zip(tabs[1:], RUNS, strict=True):
        assert [v.name for v in tab.views] == [
            "error [rad]",
            "eigenvalues",
            "theta_hat vs theta_true",
        ]
        assert all(q.startswith(f"+ /{run}/") for v in tab.views for q in v.contents)


def test_overview_has_one_plot_per_quantity_then_arms_texts_and_events(recording: Path) -> None:
    overview = read_layout(recording)[0]
    names = [v.name for v in overview.views]
    assert names == [p.title for p in OVERVIEW] + [
        "arms (each run in its colour)",
        "summary",
        "parameters",
        "events",
    ]
    kinds = [v.kind for v in overview.views]
    assert kinds == ["TimeSeries"] * len(OVERVIEW) + [
        "3D",
        "TextDocument",
        "TextDocument",
        "TextLog",
    ]
    e_norm = overview.view("tracking ‖e‖ [rad]")
    assert e_norm.contents[:3] == [f"+ /{r}/overview/e_norm/**" for r in RUNS]
    assert "+ /marks/e_norm/**" in e_norm.contents  # the shared payload switch
    # One legend (colours are fixed per run, so the others need none).
    assert [v.legend_visible for v in overview.views[: len(OVERVIEW)]] == [True] + [False] * 6


def test_axis_ranges_come_from_the_runs_that_finished(recording: Path) -> None:
    overview = read_layout(recording)[0]
    lo, hi = overview.view("tracking ‖e‖ [rad]").y_range or (None, None)
    e_max = 2.0 * np.hypot(1.0, 0.5)  # spectral's ‖e(0)‖; the diverged 1e9 is ignored
    assert lo is not None and hi is not None
    assert e_max < hi < 1.1 * e_max and lo < 0.0
    lam = overview.view("λ_max(W)").y_range
    assert lam is not None and lam[1] < 7.0  # not the diverged run's 1e12
    assert overview.view("rank W").y_range == (0.0, 3.5)
    # The diverged run's own tab gets a robust range, not its blow-up.
    own = read_layout(recording)[2].view("error [rad]").y_range
    assert own is not None and own[1] < 10.0


def test_divergence_is_an_event_and_a_marker(recording: Path) -> None:
    runs = read_recording(recording)
    assert runs["none"].events["diverged"] == pytest.approx((N_DIV - 1) * DT)
    assert "diverged" not in runs["spectral"].events
    # Derived overview series are not signals of the run.
    assert "e_norm" not in runs["none"].signals
    assert runs["spectral"].labels["theta_hat"] == ("spectral: θ̂1", "spectral: θ̂2", "spectral: θ̂3")
