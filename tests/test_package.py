"""Package-level checks: exports, CLI plumbing, config parsing, staged outputs."""

from __future__ import annotations

import dataclasses
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

import arm_clac
from arm_clac.config import check_positive, dump_toml, from_mapping, to_mapping
from arm_clac.errors import ConfigError, OutputError
from arm_clac.outputs import check_output_dir, staged_output


def test_all_names_exist() -> None:
    for name in arm_clac.__all__:
        assert hasattr(arm_clac, name), name


def test_exports_are_the_registries() -> None:
    assert {"none", "periodic", "spectral", "uniform"} <= set(arm_clac.MEMORIES)
    assert arm_clac.LAWS["composite"] is arm_clac.CompositeAdaptiveLaw
    memory = arm_clac.make_memory("spectral", 3, 1e-3)
    assert isinstance(memory, arm_clac.Memory)
    memory, law = arm_clac.build_estimator(
        "uniform", 3, 1e-3, arm_clac.EstimatorConfig(), arm_clac.AdaptiveLawConfig()
    )
    assert type(memory) is arm_clac.MEMORIES["uniform"] and isinstance(law, arm_clac.Law)


@pytest.mark.parametrize(
    "module",
    [
        "arm_clac.estimators",
        "arm_clac.adaptive_law",
        "arm_clac.kernels",
        "arm_clac.kernel_numerics",
        "arm_clac.compiled_loop",
    ],
)
def test_second_implementations_are_gone(module: str) -> None:
    """One implementation of every component: the old modules do not come back."""
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module(module)


@dataclasses.dataclass(frozen=True)
class _Inner:
    gain: float = 1.0

    def __post_init__(self) -> None:
        check_positive("inner.gain", self.gain)


@dataclasses.dataclass(frozen=True)
class _Outer:
    name: str = "x"
    steps: int = 3
    values: tuple[float, ...] = (1.0, 2.0)
    inner: _Inner = dataclasses.field(default_factory=_Inner)


def test_from_mapping_builds_nested_dataclasses() -> None:
    cfg = from_mapping(_Outer, {"name": "y", "values": [3, 4.5], "inner": {"gain": 2}})
    assert cfg == _Outer(name="y", values=(3.0, 4.5), inner=_Inner(gain=2.0))
    assert from_mapping(_Outer, to_mapping(cfg)) == cfg


@pytest.mark.parametrize(
    ("data", "fragment"),
    [
        ({"nme": "y"}, "unknown key 'nme'"),
        ({"inner": {"gian": 1}}, "unknown key 'inner.gian'"),
        ({"steps": 1.5}, "steps must be an integer"),
        ({"name": 3}, "name must be a string"),
        ({"values": "abc"}, "values must be an array"),
        ({"inner": {"gain": -1}}, "inner.gain must be a finite number > 0"),
        ({"inner": {"gain": True}}, "inner.gain must be a number"),
    ],
)
def test_from_mapping_refuses_bad_input(data: dict, fragment: str) -> None:
    with pytest.raises(ConfigError, match=None) as info:
        from_mapping(_Outer, data)
    assert fragment in str(info.value)


def test_dump_toml_round_trips() -> None:
    import tomllib

    data = {"a": 1, "b": [1.5, 2.0], "t": {"x": "s", "y": True}, "n": None}
    assert tomllib.loads(dump_toml(data)) == {"a": 1, "b": [1.5, 2.0], "t": {"x": "s", "y": True}}


def test_staged_output_is_atomic(tmp_path: Path) -> None:
    out = tmp_path / "run"
    with pytest.raises(RuntimeError), staged_output(out, overwrite=False) as stage:
        (stage / "half.json").write_text("{}")
        raise RuntimeError("boom")
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []
    with staged_output(out, overwrite=False) as stage:
        (stage / "metrics.json").write_text("{}")
    assert (out / "metrics.json").is_file()
    with pytest.raises(OutputError, match="not empty"):
        check_output_dir(out, overwrite=False)
    with staged_output(out, overwrite=True) as stage:
        (stage / "other.json").write_text("{}")
    assert sorted(p.name for p in out.iterdir()) == ["other.json"]


def test_output_below_a_file_is_refused(tmp_path: Path) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(OutputError, match="not a directory"):
        check_output_dir(f / "sub", overwrite=False)


def test_cli_usage_error_is_one_line() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "arm_clac", "no-such-command"], capture_output=True, text=True
    )
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1


def test_working_folder_and_its_parents_are_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "keep").write_text("mine")
    monkeypatch.chdir(tmp_path)
    for out in (Path("."), Path(""), Path(".."), tmp_path):
        with pytest.raises(OutputError, match="working folder"):
            check_output_dir(out, overwrite=True)
    assert (tmp_path / "keep").read_text() == "mine"


def test_symlinked_output_is_followed(tmp_path: Path) -> None:
    real = tmp_path / "real"
    real.mkdir()
    link = tmp_path / "link"
    link.symlink_to(real)
    with staged_output(link, overwrite=False) as stage:
        (stage / "metrics.json").write_text("{}")
    assert (real / "metrics.json").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "real"]


def test_cli_refuses_dot_as_output(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "keep").write_text("mine")
    monkeypatch.chdir(tmp_path)
    from arm_clac.cli import main

    assert main(["case-b", "--duration", "0.01", "--out", ".", "--overwrite", "--quiet"]) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep"]
