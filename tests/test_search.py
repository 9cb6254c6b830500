"""``tune.sampler = "tpe"`` (arm_clac.sweep.search): seeded, batched, the same on any backend."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
from test_sweep import TUNE

from arm_clac.cli import main
from arm_clac.metrics import WALL_CLOCK_FIELDS
from arm_clac.sweep import tune as tune_module

TPE = TUNE.replace('variants = ["uniform"', 'variants = ["none", "uniform"').replace(
    "trials = 2", 'sampler = "tpe"\ntrials_per_dimension = 2'
)
"""test_sweep's tuning study (0.5 s runs, one tune seed, two test seeds) searched by TPE."""


def _table(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    return [{k: v for k, v in r.items() if k.split(".")[0] not in WALL_CLOCK_FIELDS} for r in rows]


def test_tpe_gives_the_same_tables_on_local_and_ray(tmp_path: Path) -> None:
    path = tmp_path / "tpe.toml"
    path.write_text(TPE)
    local, ray = tmp_path / "local", tmp_path / "ray"
    flags = ["--jobs", "2", "--quiet"]
    assert main(["sweep", str(path), "--out", str(local), *flags]) == 0
    assert main(["sweep", str(path), "--out", str(ray), "--backend", "ray", *flags]) == 0
    assert (ray / "tuning.csv").read_text() == (local / "tuning.csv").read_text()
    assert _table(ray / "summary.csv") == _table(local / "summary.csv")
    assert _table(ray / "results.csv") == _table(local / "results.csv")
    tuning = _table(local / "tuning.csv")
    # trials_per_dimension = 2: uniform has one dimension, spectral two, none nothing.
    counts = {v: sum(r["variant"] == v for r in tuning) for v in ("none", "uniform", "spectral")}
    assert counts == {"none": 1, "uniform": 2, "spectral": 4}
    # The search asks for new settings (not one repeated), within the space.
    sigma = [float(r["estimator.spectral.sigma_min"]) for r in tuning if r["variant"] == "spectral"]
    assert len(set(sigma)) == 4 and all(1.0 <= s <= 20.0 for s in sigma)


def test_a_sampler_that_is_not_installed_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(tune_module.importlib.util, "find_spec", lambda name: None)
    path = tmp_path / "tpe.toml"
    path.write_text(TPE)
    assert main(["sweep", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "needs Optuna" in err and "arm_clac[tune]" in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ('sampler = "tpe"', "unknown tune.sampler 'grid'"),
        ("trials_per_dimension = 2", "not both"),
    ],
)
def test_bad_search_keys_are_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], change: str, message: str
) -> None:
    text = (
        TPE.replace('sampler = "tpe"', 'sampler = "grid"')
        if "sampler" in change
        else (TPE.replace(change, f"{change}\ntrials = 3"))
    )
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["sweep", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
