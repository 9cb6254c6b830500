"""One sweep at a time per ``--out`` (``arm_clac.sweep.lock``), and ``sessions.csv``.

A second sweep on a folder another one is writing is refused in one line and changes
nothing; every invocation appends its cost to ``sessions.csv``, so a study run over
several sessions with ``--resume`` states what it took in all.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from arm_clac.cli import main
from arm_clac.sweep.lock import folder_lock
from arm_clac.sweep.sessions import COLUMNS, read_sessions

SWEEP = """
base = "case_a.toml"
variants = ["spectral"]
[set]
"simulation.duration" = 0.2
[grid]
"adaptive_law.discretisation" = ["explicit", "semi-implicit"]
"""


@pytest.fixture
def sweep_file(tmp_path: Path) -> Path:
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP)
    return path


def _snapshot(out: Path) -> dict[str, bytes]:
    return {str(p.relative_to(out)): p.read_bytes() for p in out.rglob("*") if p.is_file()}


@pytest.mark.parametrize("flag", ["--resume", "--overwrite"])
def test_a_second_sweep_on_a_held_folder_is_refused_and_changes_nothing(
    sweep_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], flag: str
) -> None:
    out = tmp_path / "out"
    assert main(["sweep", str(sweep_file), "--out", str(out), "--quiet"]) == 0
    before = _snapshot(out)
    capsys.readouterr()
    with folder_lock(out):  # as a running sweep holds it
        assert main(["sweep", str(sweep_file), "--out", str(out), flag, "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "another arm-clac sweep is writing it" in err[0], err
    assert _snapshot(out) == before


def test_the_lock_is_held_across_processes_and_released_at_exit(tmp_path: Path) -> None:
    """A lock another process holds refuses; once that process ends, it is free again."""
    out = tmp_path / "held"
    code = (
        "import sys, time; from pathlib import Path; from arm_clac.sweep.lock import folder_lock\n"
        "with folder_lock(Path(sys.argv[1])):\n"
        "    print('held', flush=True); time.sleep(60)\n"
    )
    child = subprocess.Popen(
        [sys.executable, "-c", code, str(out)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert child.stdout is not None and child.stdout.readline().strip() == "held"
        with pytest.raises(Exception, match="another arm-clac sweep is writing it"):
            with folder_lock(out):
                pass
    finally:
        child.kill()
        child.wait()
    with folder_lock(out):  # released by the kernel when the holder died
        pass


def test_every_invocation_appends_its_cost(
    sweep_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main(["sweep", str(sweep_file), "--out", str(out), "--quiet"]) == 0
    assert main(["sweep", str(sweep_file), "--out", str(out), "--resume", "--quiet"]) == 0
    rows = read_sessions(out)
    assert [tuple(r) for r in rows] == [COLUMNS, COLUMNS]
    assert [(r["ended"], r["runs_run"], r["runs_total"]) for r in rows] == [
        ("done", "2", "2"),
        ("done", "0", "2"),
    ]
    first, second = (float(r["wall_s"]) for r in rows)
    assert first > 0 and second >= 0
    assert float(rows[0]["cpu_s"]) > 0  # the forked runs are counted
    assert main(["report", str(out), "--out", str(tmp_path / "page")]) == 0
    page = (tmp_path / "page" / "report.md").read_text()
    assert "Cost: 2 invocations of `arm-clac sweep` (0 stopped), which ran 2 runs in " in page
    capsys.readouterr()
    good = (out / "sessions.csv").read_text()
    (out / "sessions.csv").write_text(good.replace(",done,", ",done,x", 1))
    assert main(["report", str(out), "--out", str(tmp_path / "bad")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "sessions.csv: line 2:" in err[0], err
    assert not (tmp_path / "bad").exists()
    (out / "sessions.csv").write_text(good)
    assert main(["sweep", str(sweep_file), "--out", str(out), "--overwrite", "--quiet"]) == 0
    assert len(read_sessions(out)) == 1  # --overwrite starts the folder afresh
