"""``arm-clac sweep``: a grid of runs, equal to the runs made alone, on both backends.

The sweeps here are short (0.5 s of simulated time per run) on the paper's arm. The Ray
backend starts a local Ray of two CPUs without a dashboard; it needs the ``ray`` extra,
which the README's test command installs.
"""

from __future__ import annotations

import csv
import json
import os
import signal
from pathlib import Path

import pytest

from arm_clac.cli import main
from arm_clac.comparison import load_config, with_overrides
from arm_clac.config import dump_toml, to_mapping
from arm_clac.metrics import WALL_CLOCK_FIELDS
from arm_clac.paths import experiment
from arm_clac.sweep import backends
from arm_clac.sweep.runner import prepare_sweep
from arm_clac.sweep.spec import load_sweep
from arm_clac.sweep.store import SweepStore

GRID = """
base = "case_a.toml"
variants = ["uniform", "spectral"]
[set]
"simulation.duration" = 0.5
[grid]
"estimator.uniform.forgetting_rate" = [1.0, 5.0]
"adaptive_law.discretisation" = ["explicit", "semi-implicit"]
"""

TUNE = """
base = "case_a.toml"
variants = ["uniform", "spectral"]
[set]
"simulation.duration" = 0.5
"reference.kind" = "sinusoids"
[tune]
trials = 2
seed = 3
tune_seeds = [0]
test_seeds = [5, 6]
[tune.space.uniform]
"estimator.uniform.forgetting_rate" = { low = 0.5, high = 20.0, log = true }
[tune.space.spectral]
"estimator.spectral.sigma_min" = { low = 1.0, high = 20.0, log = true }
"estimator.spectral.sigma_max" = { low = 1.0, high = 20.0, log = true }
"""

TIMING = {*WALL_CLOCK_FIELDS}


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _rows(out: Path) -> list[dict[str, str]]:
    with (out / "results.csv").open(newline="") as f:
        return list(csv.DictReader(f))


def _untimed(rows: list[dict[str, str]]) -> list[dict[str, str]]:
    return [{k: v for k, v in r.items() if k not in TIMING} for r in rows]


@pytest.fixture(scope="module")
def grid(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    tmp = tmp_path_factory.mktemp("grid")
    path = _write(tmp, "grid.toml", GRID)
    out = tmp / "local"
    assert main(["sweep", str(path), "--out", str(out), "--jobs", "2", "--quiet"]) == 0
    return path, out


def test_grid_writes_one_row_per_run(grid: tuple[Path, Path]) -> None:
    _, out = grid
    rows = _rows(out)
    assert len(rows) == 8
    head = list(rows[0])
    assert head[:6] == [
        "variant", "estimator.uniform.forgetting_rate", "adaptive_law.discretisation",
        "status", "divergence_time", "divergence_reason",
    ]  # fmt: skip
    assert {"rms_tracking_error", "parameter_error_final", "run"} <= set(head)
    assert {(r["variant"], r["estimator.uniform.forgetting_rate"],
             r["adaptive_law.discretisation"]) for r in rows} == {
        (v, b, d) for v in ("uniform", "spectral") for b in ("1.0", "5.0")
        for d in ("explicit", "semi-implicit")
    }  # fmt: skip
    assert all(r["status"] == "ok" for r in rows)
    for r in rows:  # per-run metrics.json; no recording or figures unless the sweep sets them
        assert sorted(p.name for p in (out / "runs" / r["run"]).iterdir()) == [
            "config.toml", "metrics.json",
        ]  # fmt: skip
    import pyarrow.parquet as pq

    table = pq.read_table(out / "results.parquet").to_pylist()
    assert [t["run"] for t in table] == [r["run"] for r in rows]
    assert [t["rms_tracking_error"] for t in table] == [
        float(r["rms_tracking_error"]) for r in rows
    ]
    summary = list(csv.DictReader((out / "summary.csv").open()))
    assert len(summary) == 8 and all(s["runs"] == "1" for s in summary)
    assert {p.name for p in (out / "figures").iterdir()} == {
        "box_rms_tracking_error.png", "box_parameter_error_final.png", "scatter.png",
    }  # fmt: skip
    # The resolved sweep file is itself a sweep file with the same runs.
    again = prepare_sweep(load_sweep(out / "sweep.toml"))
    assert [r.key for r in again.first] == [r["run"] for r in rows]


def test_row_equals_the_run_made_alone(grid: tuple[Path, Path], tmp_path: Path) -> None:
    _, out = grid
    row = next(
        r for r in _rows(out)
        if r["variant"] == "uniform" and r["adaptive_law.discretisation"] == "semi-implicit"
        and r["estimator.uniform.forgetting_rate"] == "1.0"
    )  # fmt: skip
    config = with_overrides(
        load_config(experiment("case_a.toml")),
        **{
            "variants": ["uniform"],
            "simulation.duration": 0.5,
            "estimator.uniform.forgetting_rate": 1.0,
            "adaptive_law.discretisation": "semi-implicit",
            "output.recording": False,
            "output.figures": False,
        },
    )
    path = _write(tmp_path, "alone.toml", dump_toml(to_mapping(config)))
    assert main(["run", str(path), "--out", str(tmp_path / "alone"), "--quiet"]) == 0
    alone = json.loads((tmp_path / "alone" / "metrics.json").read_text())["runs"]["uniform"]
    for key, value in alone.items():
        if key in TIMING or isinstance(value, list | dict) or key == "variant":
            continue
        assert row[key] == ("" if value is None else str(value)), key


def _same_on_ray(path: Path, out: Path, ray_out: Path) -> None:
    """Sweep ``path`` on a local Ray of two CPUs; its table equals the local one in ``out``."""
    flags = ["--backend", "ray", "--jobs", "2", "--quiet"]
    assert main(["sweep", str(path), "--out", str(ray_out), *flags]) == 0
    assert _untimed(_rows(ray_out)) == _untimed(_rows(out))


def test_ray_backend_gives_the_same_table(grid: tuple[Path, Path], tmp_path: Path) -> None:
    path, out = grid
    ray_out = tmp_path / "ray"
    _same_on_ray(path, out, ray_out)
    for r in _rows(out):
        local, remote = (folder / "runs" / r["run"] for folder in (out, ray_out))
        assert (local / "config.toml").read_text() == (remote / "config.toml").read_text()
        a, b = (json.loads((f / "metrics.json").read_text())["runs"] for f in (local, remote))
        for run in (*a.values(), *b.values()):
            for key in TIMING:
                run.pop(key)
        assert a == b


def test_resume_runs_only_the_missing_rows(
    grid: tuple[Path, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path, full = grid
    out = tmp_path / "resumed"
    saved: list[str] = []
    save = SweepStore.save

    def interrupted_after_three(self: SweepStore, key: str, outcome: object) -> None:
        if len(saved) == 3:
            raise KeyboardInterrupt
        save(self, key, outcome)  # type: ignore[arg-type]
        saved.append(key)

    monkeypatch.setattr(SweepStore, "save", interrupted_after_three)
    assert main(["sweep", str(path), "--out", str(out), "--jobs", "2", "--quiet"]) == 130
    assert not (out / "results.csv").exists()
    kept = sorted(p.name for p in (out / "runs").iterdir())
    assert kept == sorted(saved) and len(kept) == 3
    stamps = {k: (out / "runs" / k / "metrics.json").stat().st_mtime_ns for k in kept}
    monkeypatch.setattr(SweepStore, "save", save)
    ran: list[str] = []
    monkeypatch.setattr(
        SweepStore, "save", lambda self, key, outcome: (ran.append(key), save(self, key, outcome))
    )
    assert main(["sweep", str(path), "--out", str(out), "--resume", "--quiet"]) == 0
    everything = {r["run"] for r in _rows(full)}
    assert sorted(ran) == sorted(everything - set(kept))
    assert {k: (out / "runs" / k / "metrics.json").stat().st_mtime_ns for k in kept} == stamps
    assert _untimed(_rows(out)) == _untimed(_rows(full))


def test_a_killed_run_is_a_failed_row_and_the_sweep_goes_on(
    grid: tuple[Path, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path, full = grid
    out = tmp_path / "killed"
    execute = backends.execute_run

    def killed_once(text: str) -> object:
        if 'discretisation = "semi-implicit"' in text and "forgetting_rate = 1.0" in text:
            if '"uniform"' in text:
                os.kill(os.getpid(), signal.SIGKILL)
        return execute(text)

    monkeypatch.setattr(backends, "execute_run", killed_once)
    assert main(["sweep", str(path), "--out", str(out), "--jobs", "2", "--quiet"]) == 3
    rows = _rows(out)
    assert [r["status"] for r in rows].count("failed") == 1 and len(rows) == 8
    (bad,) = (r for r in rows if r["status"] == "failed")
    assert bad["variant"] == "uniform" and "SIGKILL" in bad["divergence_reason"]
    assert not (out / "runs" / bad["run"]).exists()
    monkeypatch.setattr(backends, "execute_run", execute)
    assert main(["sweep", str(path), "--out", str(out), "--resume", "--quiet"]) == 0
    assert _untimed(_rows(out)) == _untimed(_rows(full))


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ('[grid]\n"simulation.durration" = [1.0]\n', "unknown key 'simulation.durration'"),
        ('[grid]\n"simulation.duration" = ["long"]\n', "simulation.duration must be a number"),
        ('[set]\n"adaptive_law.discretisation" = 3\n', "adaptive_law.discretisation 3"),
        ('[grid]\n"simulation.duration" = []\n', "[grid] simulation.duration is an empty list"),
        ("[grid]\n", "[grid] is empty"),
        ('variants = ["unifrm"]\n', "unknown variant 'unifrm'"),
        ('[zip]\n"simulation.duration" = [1.0]\n"simulation.dt" = [0.001, 0.002]\n', "one length"),
        ("[tune]\ntrials = 2\ntune_seeds = [0]\ntest_seeds = [0]\n", "must be held out"),
        (  # refused once the arm is loaded, still before anything runs
            '[zip]\n"robot.model" = ["three_link_arm.urdf"]\n"robot.regressor" = ["base"]\n',
            "at robot.model = 'three_link_arm.urdf', robot.regressor = 'base': reference.kind",
        ),
    ],
)
def test_bad_sweep_file_is_one_line_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], body: str, message: str
) -> None:
    lines = body.splitlines(keepends=True)
    top = "".join(line for line in lines if line.startswith("variants"))
    rest = "".join(line for line in lines if not line.startswith("variants"))
    path = _write(tmp_path, "bad.toml", f'base = "case_a.toml"\n{top}{rest}')
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("arm-clac sweep: error: bad.toml: ")
    assert message in err
    assert not out.exists()


def test_ray_missing_is_an_install_hint(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(backends.importlib.util, "find_spec", lambda name: None)
    path = _write(tmp_path, "grid.toml", GRID)
    assert main(["sweep", str(path), "--backend", "ray", "--out", str(tmp_path / "o")]) == 2
    assert "pip install 'arm_clac[ray]'" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


@pytest.fixture(scope="module")
def tuned(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    tmp = tmp_path_factory.mktemp("tune")
    path = _write(tmp, "tune.toml", TUNE)
    out = tmp / "local"
    assert main(["sweep", str(path), "--out", str(out), "--quiet"]) == 0
    return path, out


def test_tuning_picks_on_tune_seeds_and_tests_on_others(tuned: tuple[Path, Path]) -> None:
    _, out = tuned
    rows = _rows(out)
    tune = [r for r in rows if r["phase"] == "tune"]
    test = [r for r in rows if r["phase"] == "test"]
    assert len(tune) == 4 and {r["reference.seed"] for r in tune} == {"0"}
    assert len(test) == 4 and {r["reference.seed"] for r in test} == {"5", "6"}
    scores = list(csv.DictReader((out / "tuning.csv").open()))
    assert len(scores) == 4
    for variant in ("uniform", "spectral"):
        mine = [s for s in scores if s["variant"] == variant]
        best = min(mine, key=lambda s: float(s["rms_tracking_error.score"]))
        assert [s["chosen"] for s in mine] == [str(s is best) for s in mine]
        runs = {r["trial"] for r in test if r["variant"] == variant}
        assert runs == {best["trial"]}
        keys = [k for k in best if k.startswith("estimator.")]
        for r in test:
            if r["variant"] == variant:
                assert all(r[k] == best[k] for k in keys)
    summary = list(csv.DictReader((out / "summary.csv").open()))
    assert [(s["variant"], s["runs"]) for s in summary] == [("uniform", "2"), ("spectral", "2")]


def test_ray_tuning_gives_the_same_tables(tuned: tuple[Path, Path], tmp_path: Path) -> None:
    path, out = tuned
    ray_out = tmp_path / "ray"
    _same_on_ray(path, out, ray_out)
    summaries = [list(csv.DictReader((f / "summary.csv").open())) for f in (out, ray_out)]
    a, b = (
        [{k: v for k, v in r.items() if k.split(".")[0] not in TIMING} for r in s]
        for s in summaries
    )
    assert a == b
    assert (ray_out / "tuning.csv").read_text() == (out / "tuning.csv").read_text()


@pytest.mark.parametrize(
    "name",
    [
        "study_case_a.toml",
        "study_payload.toml",
        "study_tasks.toml",
        "study_tasks_panda.toml",
        "study_noise.toml",
    ],
)
def test_shipped_studies_are_valid(name: str) -> None:
    prepared = prepare_sweep(load_sweep(experiment(name)))
    spec = prepared.spec
    assert spec.tune is not None and len(spec.tune.test_seeds) >= 10
    assert set(spec.tune.space) == set(spec.variants) - {"none"}
    assert prepared.total == len(prepared.first) + sum(
        len(prepared.plan.seeds(g, spec.tune.test_seeds)) for g in range(len(prepared.plan.points))
    ) * len(spec.variants) * len(spec.tune.objectives)


def test_the_thirds_of_the_panda_tasks_study_are_its_runs() -> None:
    """Each task's file plans the whole study's tune runs of that task, run for run."""
    whole = prepare_sweep(load_sweep(experiment("study_tasks_panda.toml")))
    tasks = ("point_to_point", "pick_and_place", "intermittent")
    parts = [prepare_sweep(load_sweep(experiment(f"study_tasks_panda_{t}.toml"))) for t in tasks]
    for task, part in zip(tasks, parts, strict=True):
        mine = [r for r in whole.first if r.values["reference.kind"] == task]
        assert [r.key for r in part.first] == [r.key for r in mine]
        assert [r.config_text for r in part.first] == [r.config_text for r in mine]
    assert sum(p.total for p in parts) == whole.total


def test_a_key_a_variant_does_not_read_does_not_multiply_its_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _write(
        tmp_path,
        "unread.toml",
        'base = "case_a.toml"\nvariants = ["uniform", "spectral"]\n[set]\n'
        '"simulation.duration" = 0.2\n[grid]\n'
        '"estimator.uniform.forgetting_rate" = [1.0, 2.0, 5.0]\n',
    )
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--quiet", "--jobs", "1"]) == 0
    assert "(6 runs, 4 run now)" in capsys.readouterr().out  # spectral ran once, not 3 times
    rows = _rows(out)
    spectral = [r for r in rows if r["variant"] == "spectral"]
    assert [r["estimator.uniform.forgetting_rate"] for r in spectral] == ["1.0", "2.0", "5.0"]
    assert len({r["run"] for r in spectral}) == 1
    assert len({r["run"] for r in rows if r["variant"] == "uniform"}) == 3
    # The key is still checked: a value no variant could take is refused.
    bad = _write(
        tmp_path,
        "bad.toml",
        'base = "case_a.toml"\nvariants = ["spectral"]\n[grid]\n'
        '"estimator.uniform.forgetting_rate" = [-1.0]\n',
    )
    assert main(["sweep", str(bad), "--out", str(tmp_path / "bad"), "--quiet"]) == 2
    assert "forgetting_rate" in capsys.readouterr().err


def test_objectives_break_ties_lexicographically() -> None:
    from arm_clac.sweep.summary import winners

    scores = {(0, "a", 0): (1.0, 0.5), (0, "a", 1): (1.0, 0.2), (0, "a", 2): (2.0, 0.1)}
    assert winners(scores) == {(0, "a"): 1}
    assert winners({(0, "a", 0): (1.0, 0.2), (0, "a", 1): (1.0, 0.2)}) == {(0, "a"): 0}


@pytest.mark.parametrize(
    ("tune", "message"),
    [
        ('objectives = ["rms_bogus"]', "unknown tune objective 'rms_bogus'"),
        (
            'objectives = [["rms_tracking_error", "rms_bogus"]]',
            "unknown tune objective 'rms_bogus'",
        ),
        ("objectives = []", "tune.objectives must be a non-empty list"),
        ('metric = "rms_tracking_error"\nobjectives = ["rms_tracking_error"]', "not both"),
        ('objectives = ["rms_tracking_error", "rms_tracking_error"]', "must not repeat"),
    ],
)
def test_a_bad_objective_is_one_line_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], tune: str, message: str
) -> None:
    text = TUNE.replace("[tune]\n", f"[tune]\n{tune}\n")
    path = _write(tmp_path, "bad.toml", text)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert not out.exists()
