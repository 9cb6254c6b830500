"""Figures: panels, overlays, events, decimation, errors — headless PNGs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from arm_clac.errors import ConfigError, OutputError
from arm_clac.figures import (
    Panel,
    comparison_figure,
    decimate,
    plot_comparison,
    plot_run,
    run_figure,
)
from arm_clac.trace import SignalSpec, Trace, TraceBuffer

DT = 1e-3
N = 20001  # a 20 s run at 1 kHz
SWITCH = 2 * np.pi
SPECS = (
    SignalSpec("q", ("q1", "q2"), "rad"),
    SignalSpec("q_ref", ("q1_ref", "q2_ref"), "rad"),
    SignalSpec("tau", ("tau1", "tau2"), "N·m"),
    SignalSpec("eigenvalues", tuple(f"lambda{i}" for i in range(7))),
)
PANELS = (
    Panel(("q",), reference=("q_ref",), title="joint angles"),
    Panel("tau"),
    Panel("eigenvalues", components=(0, 6), log_scale=True, ylabel="λ(W)"),
)
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _trace(n: int, seed: int) -> Trace:
    t = np.arange(N) * DT
    rng = np.random.default_rng(seed)
    buf = TraceBuffer(DT, N, SPECS)
    buf["q_ref"][:] = np.c_[np.sin(t), np.cos(t)]
    buf["q"][:] = buf["q_ref"] + 0.01 * rng.standard_normal((N, 2))
    buf["tau"][:] = np.c_[np.sin(3 * t), np.cos(2 * t)]
    buf["eigenvalues"][:] = np.exp(np.outer(t, np.linspace(-1, 1, 7)))
    return buf.finish(n, events={"switch": SWITCH})


@pytest.fixture(scope="module")
def runs() -> dict[str, Trace]:
    return {"none": _trace(9001, 0), "uniform": _trace(N, 1), "spectral": _trace(N, 2)}


def test_plot_run_writes_a_png_with_one_axes_per_panel(tmp_path: Path, runs) -> None:
    trace = runs["spectral"]
    fig = run_figure(trace, PANELS, "Case A.III")
    axes = fig.get_axes()
    assert len(axes) == len(PANELS)
    q_ax, tau_ax, eig_ax = axes
    styles = [(line.get_label(), line.get_linestyle()) for line in q_ax.lines if line.get_label()]
    assert ("q1", "-") in styles and ("q1_ref", "--") in styles
    assert eig_ax.get_yscale() == "log"
    assert eig_ax.get_ylabel() == "λ(W)" and tau_ax.get_ylabel() == "tau [N·m]"
    assert [line.get_label() for line in eig_ax.lines if not line.get_label().startswith("_")] == [
        "lambda0",
        "lambda6",
    ]
    for ax in axes:  # the event is a vertical line at its time in every panel
        assert any(np.all(np.asarray(line.get_xdata()) == SWITCH) for line in ax.lines)
        for line in ax.lines:
            assert len(line.get_xdata()) <= 4000
    path = tmp_path / "run.png"
    plot_run(path, trace, PANELS, "Case A.III")
    assert path.read_bytes()[:8] == PNG_MAGIC
    assert path.stat().st_size > 10_000


def test_plot_run_two_columns_keeps_one_axes_per_panel(tmp_path: Path, runs) -> None:
    panels = (*PANELS, Panel("q", components=(1,)), Panel("tau", legend=False))
    fig = run_figure(runs["uniform"], panels, "five panels")
    assert len(fig.get_axes()) == 5


def test_plot_comparison_overlays_runs(tmp_path: Path, runs) -> None:
    fig = comparison_figure(runs, "q", reference="q_ref")
    axes = fig.get_axes()
    assert len(axes) == 2
    for ax in axes:
        labels = [line.get_label() for line in ax.lines]
        assert labels[:4] == ["none", "uniform", "spectral", "q_ref"]
        ref = ax.lines[3]
        assert ref.get_xdata()[-1] == pytest.approx((N - 1) * DT)  # from the longest run
    norm = comparison_figure(runs, "q", norm=True, log_scale=True)
    assert len(norm.get_axes()) == 1 and norm.get_axes()[0].get_yscale() == "log"
    path = tmp_path / "cmp.png"
    plot_comparison(path, runs, "tau", components=[1])
    assert path.read_bytes()[:8] == PNG_MAGIC


def test_decimate_keeps_extremes_and_ends() -> None:
    rng = np.random.default_rng(0)
    y = rng.standard_normal(N)
    y[12345], y[777] = 50.0, -50.0
    y[5000:5010] = np.nan
    idx = decimate(y, 4000)
    assert len(idx) <= 4000
    assert idx[0] == 0 and idx[-1] == N - 1
    assert 12345 in idx and 777 in idx
    assert np.all(np.diff(idx) > 0)
    np.testing.assert_array_equal(decimate(y[:100], 4000), np.arange(100))


@pytest.mark.parametrize(
    ("panel", "fragment"),
    [
        (Panel("tau_hat"), "unknown signal 'tau_hat'; choose from: q, q_ref, tau, eigenvalues"),
        (Panel("q", components=(2,)), "components [2] out of range for width 2"),
        (Panel("q", reference="nope"), "unknown signal 'nope'"),
    ],
)
def test_bad_panel_is_a_config_error(runs, panel: Panel, fragment: str) -> None:
    with pytest.raises(ConfigError) as info:
        run_figure(runs["none"], [panel], "x")
    assert fragment in str(info.value)


def test_panel_checks_and_normalises() -> None:
    assert Panel("q").signals == ("q",)
    with pytest.raises(ConfigError, match="components must be >= 0"):
        Panel("q", components=(-1,))
    with pytest.raises(ConfigError, match="at least one signal"):
        Panel(())


def test_missing_output_folder_is_an_output_error(tmp_path: Path, runs) -> None:
    with pytest.raises(OutputError, match="does not exist"):
        plot_run(tmp_path / "no" / "x.png", runs["none"], PANELS[:1], "x")
    with pytest.raises(ConfigError, match="no run has the reference signal 'x'"):
        comparison_figure(runs, "q", reference="x")
