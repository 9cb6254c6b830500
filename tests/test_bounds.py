"""The bounds ``pd`` (θ̂ ≡ 0) and ``oracle`` (θ̂ ≡ θ): variants like any other.

Case A at 3 s (the ordering of the 20 s table of docs/concepts/bounds.md already holds there: PD's
error does not shrink, the estimators' do within the first seconds). The oracle's θ̂ is
the plant's θ exactly (a copy, so its parameter error is 0.0, not round-off), and it
follows a payload switch at once.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from arm_clac.cli import main
from arm_clac.comparison import load_config, prepare, run_variant, with_overrides
from arm_clac.paths import experiment
from arm_clac.variants import all_variants, parse_variant

DURATION = 3.0


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict[str, object]]:
    out = tmp_path_factory.mktemp("bounds") / "out"
    flags = ["--duration", str(DURATION), "--quiet", "--out", str(out)]
    assert main(["case-a", "--variants", "pd,none,uniform,spectral,oracle", *flags]) == 0
    return json.loads((out / "metrics.json").read_text())["runs"]  # type: ignore[no-any-return]


def test_pd_tracks_worse_than_every_estimator_that_converges(
    runs: dict[str, dict[str, object]],
) -> None:
    pd = runs["pd"]
    assert pd["status"] == "ok"
    converged = [v for v in ("none", "uniform", "spectral") if runs[v]["status"] == "ok"]
    assert converged  # the test would otherwise check nothing
    for name in (*converged, "oracle"):
        for key in ("rms_tracking_error", "rms_tracking_error_last_half"):
            assert float(pd[key]) > float(runs[name][key]), (name, key)  # type: ignore[arg-type]


def test_the_bounds_know_nothing_and_everything(runs: dict[str, dict[str, object]]) -> None:
    assert runs["oracle"]["parameter_error_final"] == 0.0
    setup = prepare(load_config(experiment("case_a.toml")))
    assert runs["pd"]["parameter_error_final"] == pytest.approx(
        float(np.linalg.norm(setup.theta_true)), rel=1e-12
    )  # θ̂ = 0 exactly: only the norm's round-off


def test_pd_ignores_the_initial_estimate_and_the_oracle_follows_a_switch() -> None:
    config = with_overrides(
        load_config(experiment("case_a_payload.toml")),
        **{"simulation.duration": 0.3, "scenario.payload.time": 0.1,
           "initial.theta_hat0": [1.0] * 7},
    )  # fmt: skip
    setup = prepare(config)
    pd = run_variant(setup, "pd").result.trace
    assert np.all(pd["theta_hat"] == 0.0)
    oracle = run_variant(setup, "oracle").result.trace
    switch = round(0.1 / config.simulation.dt)
    np.testing.assert_array_equal(oracle["theta_hat"][:switch], oracle["theta_true"][:switch])
    np.testing.assert_array_equal(oracle["theta_hat"][switch:], oracle["theta_true"][switch:])
    assert not np.array_equal(oracle["theta_true"][0], oracle["theta_true"][-1])


def test_the_bounds_are_named_not_in_all() -> None:
    assert not {"pd", "oracle"} & set(all_variants())  # --variants all: the estimators
    assert parse_variant("pd") == ("none", "pd")
    assert parse_variant("spectral+oracle") == ("spectral", "oracle")
