"""``extends``: a sweep file laid over another (arm_clac.sweep.extends).

Checked through ``load_sweep`` (what ``arm-clac sweep`` reads) and, for bad input, through
the command line: one line, exit 2, nothing written.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from arm_clac.cli import main
from arm_clac.paths import experiment
from arm_clac.sweep.runner import prepare_sweep
from arm_clac.sweep.spec import load_sweep

PARENT = """
base = "case_a.toml"
variants = ["periodic", "spectral"]
[set]
"simulation.duration" = 0.5
"reference.kind" = "sinusoids"
[grid]
"adaptive_law.discretisation" = ["explicit", "semi-implicit"]
"controller.k_q" = [5.0, 10.0]
[zip]
"estimator.rank_threshold" = [0.01, 0.02]
"adaptive_law.k_theta" = [10.0, 5.0]
[tune]
objectives = ["rms_tracking_error", "rms_tracking_error_last_half"]
trials = 4
tune_seeds = [0]
test_seeds = [5, 6]
[tune.space.periodic]
"estimator.periodic.eta" = { low = 1.0, high = 100.0, log = true }
[tune.space.spectral]
"estimator.spectral.sigma_min" = { low = 1.0, high = 50.0, log = true }
"estimator.spectral.sigma_max" = { low = 1.0, high = 50.0, log = true }
"""


def _write(folder: Path, name: str, text: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(text)
    return path


def test_a_child_changes_only_what_it_names(tmp_path: Path) -> None:
    _write(tmp_path, "parent.toml", PARENT)
    child = _write(
        tmp_path,
        "child.toml",
        'extends = "parent.toml"\n'
        '[set]\n"controller.k_q" = 7.0\n'  # moved from the parent's [grid]
        '[zip]\n"estimator.rank_threshold" = [0.03, 0.04, 0.05]\n'  # replaces the whole [zip]
        '[tune]\nmetric = "parameter_error_final"\n'  # replaces objectives
        "trials_per_dimension = 3\n"  # replaces trials
        '[tune.space.spectral]\n"estimator.spectral.sigma_max" = { low = 2.0, high = 4.0 }\n',
    )
    spec = load_sweep(child)
    assert spec.variants == ("periodic", "spectral")
    assert spec.fixed == {
        "simulation.duration": 0.5,
        "reference.kind": "sinusoids",
        "controller.k_q": 7.0,
    }
    assert spec.grid == {"adaptive_law.discretisation": ["explicit", "semi-implicit"]}
    assert spec.zipped == {"estimator.rank_threshold": [0.03, 0.04, 0.05]}
    tune = spec.tune
    assert tune is not None
    assert tune.objectives == (("parameter_error_final",),)
    assert (tune.trials_per_dimension, tune.test_seeds) == (3, (5, 6))
    assert set(tune.space["periodic"]) == {"estimator.periodic.eta"}
    assert set(tune.space["spectral"]) == {"estimator.spectral.sigma_max"}  # replaced whole


def test_a_child_that_changes_nothing_plans_the_same_runs(tmp_path: Path) -> None:
    parent = _write(tmp_path, "parent.toml", PARENT)
    child = _write(tmp_path / "elsewhere", "child.toml", f'extends = "{parent}"\n')
    a, b = (prepare_sweep(load_sweep(p)) for p in (parent, child))
    assert b.total == a.total and b.plan.points == a.plan.points
    assert [r.key for r in b.first] == [r.key for r in a.first]  # hashes of the configs


def test_a_base_beside_the_parent_is_found_from_a_child_elsewhere(tmp_path: Path) -> None:
    base = experiment("case_a.toml").read_text().replace("duration = 20.0", "duration = 3.0")
    assert "duration = 3.0" in base
    _write(tmp_path / "lib", "my_base.toml", base)
    _write(tmp_path / "lib", "parent.toml", 'base = "my_base.toml"\nvariants = ["spectral"]\n')
    child = _write(tmp_path / "study", "child.toml", 'extends = "../lib/parent.toml"\n')
    assert load_sweep(child).base.simulation.duration == 3.0


def test_a_shipped_study_is_extended_by_name(tmp_path: Path) -> None:
    child = _write(tmp_path, "quick.toml", 'extends = "study_tasks.toml"\n[tune]\ntrials = 1\n')
    spec, shipped = load_sweep(child), load_sweep(experiment("study_tasks.toml"))
    assert spec.tune is not None and shipped.tune is not None
    assert spec.tune.trials == 1 and spec.tune.space == shipped.tune.space
    assert (spec.fixed, spec.grid) == (shipped.fixed, shipped.grid)


@pytest.mark.parametrize(
    ("files", "message"),
    [
        ({"a.toml": 'extends = "nowhere.toml"\n'}, "no shipped experiment 'nowhere.toml'"),
        ({"a.toml": "extends = 3\n"}, "extends must name a sweep file, got 3"),
        (
            {"a.toml": 'extends = "b.toml"\n', "b.toml": 'extends = "a.toml"\n'},
            "extends closes a cycle: a.toml → b.toml → a.toml",
        ),
        (
            {"a.toml": 'extends = "b.toml"\n', "b.toml": 'base = "case_a.toml"\n[bogus]\n'},
            "unknown key 'bogus'",
        ),
        (
            {"a.toml": 'extends = "b.toml"\n', "b.toml": "base = [\n"},
            "b.toml: malformed TOML",
        ),
    ],
)
def test_a_bad_extends_is_one_line_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], files: dict[str, str], message: str
) -> None:
    for name, text in files.items():
        _write(tmp_path, name, text)
    out = tmp_path / "out"
    assert main(["sweep", str(tmp_path / "a.toml"), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert not out.exists()
