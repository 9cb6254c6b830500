"""External controllers as variants: ``module:Class`` and registered names in the CLI, sweeps and
``arm_clac.env.compare``, with the outputs of a built-in variant and failed runs of their own.

The controllers are written into a folder outside the repository (``my_ctrls/ctrl.py``), as a
user would. Runs are short (0.3 s of Case A): the tests are that the rows, tabs and figures are
there and that failures are one line each; the metrics of a run through the comparison equal
those of the same controller driven through the env alone (the same arithmetic: 1e-12
relative, only the wall clock differs).
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pytest

from arm_clac import env as arm_env
from arm_clac.cli import main
from arm_clac.comparison import load_config, with_overrides
from arm_clac.controllers import CONTROLLERS
from arm_clac.metrics import WALL_CLOCK_FIELDS
from arm_clac.paths import experiment
from arm_clac.recorder import read_recording

if TYPE_CHECKING:
    from conftest import PluginSandbox

DURATION = "0.3"

CONTROLLER = '''
import numpy as np

from arm_clac.controllers import register_controller


class Damped:
    """τ = −20 e − 5 ė; reports θ̂ = θ + 0.1 and W = I."""

    def reset(self, env):
        self.env = env
        self.W = np.eye(len(env.param_names))

    def step(self, timestep):
        o = timestep.observation
        self.env.report(self.env.theta + 0.1, self.W)
        return -20.0 * (o["q"] - o["q_ref"]) - 5.0 * (o["qd"] - o["qd_ref"])


class Raises(Damped):
    def step(self, timestep):
        if timestep.observation["time"] >= 0.1:
            raise RuntimeError("lost the plot")
        return super().step(timestep)


class WrongShape(Damped):
    def step(self, timestep):
        return np.zeros(3)


class NaNs(Damped):
    def step(self, timestep):
        tau = super().step(timestep)
        return tau * np.nan if timestep.observation["time"] >= 0.05 else tau


class NoW(Damped):
    """Reports θ̂ but keeps no W."""

    def step(self, timestep):
        o = timestep.observation
        self.env.report(self.env.theta + 0.1)
        return -20.0 * (o["q"] - o["q_ref"]) - 5.0 * (o["qd"] - o["qd_ref"])


class NoStep:
    def reset(self, env):
        pass


register_controller("damped", Damped)
'''


@pytest.fixture
def user(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, plugin_sandbox: PluginSandbox) -> Path:
    """A folder outside the repository holding ``my_ctrls/ctrl.py``, the current folder."""
    folder = tmp_path / "user"
    (folder / "my_ctrls").mkdir(parents=True)
    (folder / "my_ctrls" / "ctrl.py").write_text(CONTROLLER)
    monkeypatch.chdir(folder)
    plugin_sandbox.forget("my_ctrls", CONTROLLERS, "damped")
    return folder


def _runs(out: Path) -> dict[str, dict[str, object]]:
    return json.loads((out / "metrics.json").read_text())["runs"]  # type: ignore[no-any-return]


def _case_a(out: Path, variants: str, *flags: str) -> int:
    return main(["case-a", "--variants", variants, "--duration", DURATION, "--quiet",
                 "--out", str(out), *flags])  # fmt: skip


def _has_the_usual_outputs(out: Path, name: str, variants: list[str]) -> None:
    files = {p.name for p in out.iterdir()}
    assert {"metrics.json", "config.toml", f"{name}.rrd", f"{name}_eigenvalues.png"} <= files
    assert {f"{name}_{v}.png" for v in variants} <= files
    runs = read_recording(out / f"{name}.rrd")
    assert list(runs) == variants
    metrics = _runs(out)
    for v in variants:
        assert runs[v]["q"].values.shape[0] == int(metrics[v]["steps"]) + 1  # type: ignore[call-overload]
        assert runs[v].arm is not None


def test_an_external_variant_is_a_run_of_case_a(user: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert _case_a(out, "my_ctrls.ctrl:Damped,pd") == 0
    _has_the_usual_outputs(out, "case_a", ["my_ctrls.ctrl:Damped", "pd"])
    run = _runs(out)["my_ctrls.ctrl:Damped"]
    assert run["status"] == "ok" and run["loop"] == "env" and run["steps"] == 300
    theta = np.array(run["theta_true"])
    np.testing.assert_allclose(run["theta_hat_final"], theta + 0.1, rtol=1e-12)  # reported
    assert run["rank_final"] == len(theta)  # W = I ≥ ε: every direction excited
    assert run["parameter_error_final"] == pytest.approx(0.1 * np.sqrt(len(theta)), rel=1e-12)
    recorded = read_recording(out / "case_a.rrd")["my_ctrls.ctrl:Damped"]
    np.testing.assert_allclose(recorded["theta_hat"].values[-1], theta + 0.1, rtol=1e-12)
    assert np.all(recorded["eigenvalues"].values == 1.0)
    # The same controller through the env alone: the same metrics (one arithmetic).
    config = with_overrides(load_config(experiment("case_a.toml")),
                            **{"simulation.duration": float(DURATION)})  # fmt: skip
    env = arm_env.load(config)
    from my_ctrls.ctrl import Damped  # type: ignore[import-not-found]

    arm_env.drive(env, Damped())
    alone = env.metrics().to_dict()
    for key in ("rms_tracking_error", "rms_tracking_error_last_half", "parameter_error_final"):
        assert run[key] == pytest.approx(alone[key], rel=1e-12, abs=0.0), key


def test_a_controller_that_reports_no_w_has_no_rank_eigenvalues_or_split(
    user: Path, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    assert _case_a(out, "my_ctrls.ctrl:NoW") == 0
    run = _runs(out)["my_ctrls.ctrl:NoW"]
    theta = np.array(run["theta_true"])
    assert run["parameter_error_final"] == pytest.approx(0.1 * np.sqrt(len(theta)), rel=1e-12)
    assert run["rank_final"] is None  # undefined, not 0
    for key in ("eigenvalue_min_final", "excited_parameter_error_final",
                "unexcited_parameter_error_final"):  # fmt: skip
        assert run[key] is None or np.isnan(run[key]), key  # (NaN is written as null)
    recorded = read_recording(out / "case_a.rrd")["my_ctrls.ctrl:NoW"]
    for signal in ("eigenvalues", "rank", "param_error"):
        assert np.isnan(recorded[signal].values).all(), signal


def test_a_registered_controller_runs_through_a_plugin_and_reruns(
    user: Path, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    assert _case_a(out, "damped", "--plugin", "my_ctrls.ctrl") == 0
    assert _runs(out)["damped"]["status"] == "ok"
    CONTROLLERS.pop("damped")
    del sys.modules["my_ctrls.ctrl"]
    again = tmp_path / "again"  # the resolved config names the plugin: it reruns alone
    assert main(["run", str(out / "config.toml"), "--quiet", "--out", str(again)]) == 0
    assert (
        _runs(again)["damped"]["rms_tracking_error"] == _runs(out)["damped"]["rms_tracking_error"]
    )


def test_an_external_variant_is_a_run_of_compare(user: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    flags = ["--duration", DURATION, "--variants", "my_ctrls.ctrl:Damped", "--quiet"]
    assert main(["compare", "two_link_arm.xml", *flags, "--out", str(out)]) == 0
    (name,) = {p.stem for p in out.glob("*.rrd")}
    _has_the_usual_outputs(out, name, ["my_ctrls.ctrl:Damped"])


def test_failed_controllers_are_one_line_each_and_the_other_runs_are_kept(
    user: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    bad = ["my_ctrls.ctrl:Raises", "my_ctrls.ctrl:WrongShape", "my_ctrls.ctrl:NaNs"]
    assert _case_a(out, ",".join([*bad, "my_ctrls.ctrl:Damped"]), "--jobs", "1") == 3
    lines = capsys.readouterr().err.splitlines()
    assert lines == [
        "arm-clac case-a: run 'my_ctrls.ctrl:Raises' failed: controller "
        "'my_ctrls.ctrl:Raises': step() raised RuntimeError: lost the plot at t = 0.1 s",
        "arm-clac case-a: run 'my_ctrls.ctrl:WrongShape' failed: controller "
        "'my_ctrls.ctrl:WrongShape': step() returned τ of shape (3,) at t = 0 s, expected (2,)",
        "arm-clac case-a: run 'my_ctrls.ctrl:NaNs' failed: controller 'my_ctrls.ctrl:NaNs': "
        "step() returned a non-finite τ [nan, nan] at t = 0.05 s",
    ]
    runs = _runs(out)
    assert [runs[v]["status"] for v in bad] == ["failed"] * 3
    assert runs["my_ctrls.ctrl:Damped"]["status"] == "ok"
    _has_the_usual_outputs(out, "case_a", ["my_ctrls.ctrl:Damped"])


@pytest.mark.parametrize(
    ("variant", "message"),
    [
        ("my_ctrls.nope:X",
         "controller 'my_ctrls.nope:X': cannot import 'my_ctrls.nope': ModuleNotFoundError"),
        ("my_ctrls.ctrl:Missing",
         "controller 'my_ctrls.ctrl:Missing': module 'my_ctrls.ctrl' has no class 'Missing'"),
        ("my_ctrls.ctrl:NoStep",
         "controller 'my_ctrls.ctrl:NoStep': class 'NoStep' has no step() method"),
        ("damped", "unknown variant 'damped'"),  # registered only by the plugin
    ],
)  # fmt: skip
def test_a_bad_controller_is_one_line_and_writes_nothing(
    user: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], variant: str, message: str
) -> None:
    out = tmp_path / "out"
    assert _case_a(out, f"{variant},pd") == 2
    err = capsys.readouterr().err
    assert err.startswith(f"arm-clac case-a: error: {message}") and err.count("\n") == 1
    assert not out.exists()


def test_bench_sends_an_external_variant_to_its_controller_option(
    user: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["bench", "--variants", "my_ctrls.ctrl:Damped", "--duration", "0.05"]) == 2
    err = capsys.readouterr().err
    assert err == (
        "arm-clac bench: error: --variants: 'my_ctrls.ctrl:Damped' is an external controller: "
        "time it with --controller my_ctrls.ctrl:Damped\n"
    )


SWEEP = """
base = "case_a.toml"
plugins = ["my_ctrls.ctrl"]
variants = ["damped", "my_ctrls.ctrl:Damped"]
[set]
"simulation.duration" = 0.3
"""


def _sweep_rows(out: Path) -> list[dict[str, str]]:
    with (out / "results.csv").open(newline="") as f:
        return [
            {k: v for k, v in r.items() if k not in WALL_CLOCK_FIELDS} for r in csv.DictReader(f)
        ]


def test_a_sweep_runs_external_variants_in_forked_and_ray_workers(
    user: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (user / "sweep.toml").write_text(SWEEP)
    local, ray = tmp_path / "local", tmp_path / "ray"
    assert main(["sweep", "sweep.toml", "--jobs", "2", "--quiet", "--out", str(local)]) == 0
    rows = _sweep_rows(local)
    assert [(r["variant"], r["status"]) for r in rows] == [
        ("damped", "ok"), ("my_ctrls.ctrl:Damped", "ok"),
    ]  # fmt: skip
    assert rows[0]["rms_tracking_error"] == rows[1]["rms_tracking_error"]  # one controller
    # Ray workers are other interpreters: they import the controller's module from the
    # folder the driver found it in, carried with each run.
    monkeypatch.chdir(tmp_path)
    flags = ["--backend", "ray", "--jobs", "2", "--quiet", "--out", str(ray)]
    assert main(["sweep", str(user / "sweep.toml"), *flags]) == 0
    assert _sweep_rows(ray) == rows


def test_env_compare_writes_one_comparison(
    user: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.syspath_prepend(str(user))
    from my_ctrls.ctrl import Damped, Raises

    out = tmp_path / "out"
    data = arm_env.compare(
        {"mine": Damped(), "by_class": Raises, "pd": "pd"}, "case_a", out=out,
        overrides={"simulation.duration": float(DURATION)},
    )  # fmt: skip
    assert list(data["runs"]) == ["mine", "by_class", "pd"]
    assert [r["status"] for r in data["runs"].values()] == ["ok", "failed", "ok"]
    _has_the_usual_outputs(out, "case_a", ["mine", "pd"])
    assert "mine" not in CONTROLLERS and "by_class" not in CONTROLLERS  # registered for the run
    assert json.loads((out / "metrics.json").read_text())["runs"]["mine"]["loop"] == "env"
