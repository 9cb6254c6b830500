"""``--resume`` into a folder whose finished runs this sweep does not plan is refused.

A run's key hashes its whole config: a sweep file (or an arm_clac version) that changes any
setting plans other keys, so resuming would rerun everything beside the old runs.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from arm_clac.cli import main

SWEEP = """
base = "case_a.toml"
variants = ["spectral"]
[set]
"simulation.duration" = {duration}
[grid]
"adaptive_law.discretisation" = ["explicit", "semi-implicit"]
"""


def _sweep(tmp_path: Path, duration: float) -> Path:
    path = tmp_path / f"sweep_{duration:g}.toml"
    path.write_text(SWEEP.format(duration=duration))
    return path


def test_a_resume_that_would_reuse_no_run_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main(["sweep", str(_sweep(tmp_path, 0.2)), "--out", str(out), "--quiet"]) == 0
    written = (out / "sweep.toml").read_text()
    runs = sorted(p.name for p in (out / "runs").iterdir())
    assert len(runs) == 2
    capsys.readouterr()

    other = _sweep(tmp_path, 0.3)  # every run's config differs, so every key does
    assert main(["sweep", str(other), "--out", str(out), "--resume", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "none of its 2 finished runs is one this sweep plans" in err
    assert (out / "sweep.toml").read_text() == written  # nothing overwritten
    assert sorted(p.name for p in (out / "runs").iterdir()) == runs

    same = _sweep(tmp_path, 0.2)  # the same file: everything is reused
    assert main(["sweep", str(same), "--out", str(out), "--resume", "--quiet"]) == 0
    assert "(2 runs, 0 run now)" in capsys.readouterr().out
