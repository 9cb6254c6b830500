"""Case A's command line: bad flags and files, output folders, ``run``, ``--jobs``, limits.

Each refusal is one line on stderr with exit status 2 and nothing written.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from case_a_runs import untimed_case_a

from arm_clac.cli import main


@pytest.mark.parametrize(
    ("flags", "fragment"),
    [
        (["--variants", "none,spectal"], "unknown variant 'spectal'"),
        (["--variants", "spectral+fancy"], "unknown law 'fancy'"),
        (["--regressor", "fancy"], "robot.regressor"),
        (["--update", "implicit"], "adaptive_law.discretisation"),
        (["--duration", "-1"], "--duration"),
        (["--set", "estimator.uniform.forgeting_rate=1"], "unknown key 'estimator.uniform.forg"),
        (["--set", "estimator.uniform.forgetting_rate=2000"], "forgetting_rate·dt must be < 1"),
    ],
)
def test_bad_flags_are_refused(
    flags: list[str], fragment: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main(["case-a", "--out", str(out), "--quiet", *flags]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0]
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("experiment = 'case_a'\n[simulation\nduration = 1\n", "malformed TOML"),
        ("[simulation]\nduraton = 1.0\n", "unknown key 'simulation.duraton'"),
        ("[simulation]\nduration = 'long'\n", "simulation.duration must be a number"),
        (
            "[estimator.spectral]\nsigma_min = 10.0\nsigma_max = 5.0\n",
            "estimator.spectral.sigma_min must be < estimator.spectral.sigma_max",
        ),
        ("[estimator.uniform]\nforgetting_rate = 2000.0\n", "forgetting_rate·dt must be < 1"),
        (
            "variants = ['periodic']\n[estimator.periodic]\neta = 0.001\n",
            "estimator.rank_threshold must be < estimator.periodic.eta",
        ),
        ("[estimator.spectral]\nsigmamax = 5.0\n", "unknown key 'estimator.spectral.sigmamax'"),
        ("[simulation]\nduration = -3.0\n", "simulation.duration must be a finite number > 0"),
        ("variants = ['none', 'spectral', 'none']\n", "variants must not repeat"),
        ("[initial]\nq0 = [0.0]\n", "initial.q0 must have 2 entries"),
        # A table of an unknown memory.
        ("[estimator.xyz]\nrate = 1.0\n", "unknown key 'estimator.xyz'"),
        # The flat keys of before the restructuring: each memory's settings are its table.
        ("[estimator]\nsigma_min = 1.0\n", "unknown key 'estimator.sigma_min'"),
        ("[estimator]\nforgetting_rate = 5.0\n", "unknown key 'estimator.forgetting_rate'"),
        # There is one loop: simulation.loop is gone.
        ("[simulation]\nloop = 'reference'\n", "unknown key 'simulation.loop'"),
        # The flat keys of before the reference package: each kind's settings are its table.
        ("[reference]\nkind = 'paper'\nharmonics = 5\n", "unknown key 'reference.harmonics'"),
        ("[reference.paper]\nswitch = 1.0\n", "unknown key 'reference.paper.switch'"),
        ("[reference]\nkind = 'spline'\n", "unknown reference.kind 'spline'"),
    ],
)
def test_bad_config_files_are_refused(
    text: str, fragment: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    out = tmp_path / "out"
    assert main(["case-a", "--config", str(cfg), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("arm-clac case-a: error: "), err
    assert "bad.toml: " in err[0] and fragment in err[0], err  # names the file, then the key
    assert not out.exists()


def test_existing_output_is_never_overwritten(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert main(["case-a", "--out", str(out), "--quiet", "--duration", "0.01"]) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]


def test_unwritable_output_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["case-a", "--out", str(blocker / "sub"), "--quiet", "--duration", "0.01"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a directory" in err[0]


def test_cli_subprocess_prints_table_and_exit_code(tmp_path: Path) -> None:
    out = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, "-m", "arm_clac", "case-a", "--out", str(out), "--duration", "0.5"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert "spectral" in proc.stdout and "λmax(W)" in proc.stdout
    assert "Traceback" not in proc.stderr


def test_run_command_runs_an_arm_config(tmp_path: Path) -> None:
    from arm_clac.paths import experiment

    text = experiment("case_a.toml").read_text().replace("duration = 20.0", "duration = 0.2")
    cfg = tmp_path / "short.toml"
    cfg.write_text(text.replace('experiment = "case_a"', 'experiment = "short_a"'))
    out = tmp_path / "out"
    assert main(["run", str(cfg), "--out", str(out), "--quiet"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["experiment"] == "short_a" and metrics["duration"] == 0.2
    assert (out / "short_a.rrd").is_file()


def test_run_command_runs_case_b(tmp_path: Path) -> None:
    from arm_clac.paths import experiment

    text = experiment("case_b.toml").read_text().replace("duration = 40.0", "duration = 0.5")
    cfg = tmp_path / "b.toml"
    cfg.write_text(text)
    out = tmp_path / "out"
    assert main(["run", str(cfg), "--out", str(out), "--quiet"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["experiment"] == "case_b" and set(metrics["runs"]) == {"B.I", "B.II"}


def test_run_command_runs_case_c(tmp_path: Path) -> None:
    from arm_clac.paths import experiment

    cfg = tmp_path / "c.toml"
    text = experiment("case_c.toml").read_text()
    cfg.write_text(text.replace("duration = 20.0", "duration = 0.5"))
    out = tmp_path / "out"
    assert main(["run", str(cfg), "--out", str(out), "--quiet"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["experiment"] == "case_c" and set(metrics["runs"]) == {"C.I", "C.II"}
    assert metrics["duration"] == 0.5


def test_parallel_variants_give_the_same_results(tmp_path: Path) -> None:
    results = []
    for jobs in ("1", "2"):
        flags = ["--duration", "1", "--jobs", jobs, "--variants", "none,uniform,spectral"]
        results.append(untimed_case_a(tmp_path / f"j{jobs}", *flags))
    assert results[0] == results[1]
    assert list(results[1]["runs"]) == ["none", "uniform", "spectral"]


def test_bad_jobs_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["case-a", "--out", str(tmp_path / "o"), "--jobs", "0", "--quiet"]) == 2
    assert "--jobs" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["case-a", "--duration", "1e12"], "control periods; at most"),
        (["case-b", "--duration", "1e300"], "control periods; at most"),
        (["case-c", "--set", "dt=1e-300"], "control periods; at most"),
    ],
)
def test_runs_too_long_to_preallocate_are_refused(
    argv: list[str], fragment: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([*argv, "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0]
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("content", "fragment"),
    [
        (b"\xff\xfe", "not UTF-8 text"),
        (b'experiment = "case_x"\n', "has no [robot] table"),
    ],
)
def test_run_refuses_unreadable_or_unknown_configs(
    content: bytes, fragment: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_bytes(content)
    assert main(["run", str(cfg), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0]
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("command", ["case-a", "run"])
def test_errors_found_with_the_arm_name_the_config_file(
    command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A k_q of the wrong length is only known once the arm is loaded; the file is named."""
    from arm_clac.paths import experiment

    text = experiment("case_a.toml").read_text()
    lines = [
        "k_q = [1.0, 2.0, 3.0]" if line.startswith("k_q = ") else line for line in text.splitlines()
    ]
    cfg = tmp_path / "three_gains.toml"
    cfg.write_text("\n".join(lines) + "\n")
    args = ["case-a", "--config", str(cfg)] if command == "case-a" else ["run", str(cfg)]
    assert main([*args, "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "three_gains.toml: controller.k_q must have 2 entries, got 3" in err[0]
    assert not (tmp_path / "o").exists()


def test_set_overrides_a_key_of_case_a(tmp_path: Path) -> None:
    out = tmp_path / "out"
    flags = ["--variants", "uniform", "--duration", "0.2", "--quiet"]
    assert (
        main(["case-a", "--out", str(out), *flags, "--set", "estimator.uniform.forgetting_rate=1"])
        == 0
    )
    resolved = tomllib.loads((out / "config.toml").read_text())
    assert resolved["estimator"]["uniform"]["forgetting_rate"] == 1.0
