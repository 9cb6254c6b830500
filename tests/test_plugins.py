"""Plugins: the memory recipe of ``docs/ARCHITECTURE.md``, copied into a folder outside the
repository, runs compiled from the CLI (``--plugin``), in sweeps through ``plugins`` (forked
workers and Ray), and through an entry point of an installed package.

The recipe is read from the page itself, so the page and the test cannot drift apart. The
registry is global: every test here removes what its plugin registered, and the plugin's
modules from ``sys.modules``. Runs are short (0.2 s simulated): the test is that they run,
compiled, and agree across paths; the tracking figures are checked elsewhere.
"""

from __future__ import annotations

import csv
import json
import re
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import pytest

from arm_clac.cli import main
from arm_clac.memory import MEMORIES
from arm_clac.metrics import WALL_CLOCK_FIELDS

if TYPE_CHECKING:
    from conftest import PluginSandbox

ROOT = Path(__file__).resolve().parent.parent
DURATION = "0.2"


def recipe() -> str:
    """The code block of "To add a memory, write this one file"."""
    text = (ROOT / "docs" / "ARCHITECTURE.md").read_text()
    block = re.search(r"```python\n(# my_memories/constant\.py\n.*?)```", text, re.S)
    assert block is not None, "the recipe's code block is gone from docs/ARCHITECTURE.md"
    return block.group(1)


def write_recipe(folder: Path) -> Path:
    """``folder/my_memories/constant.py``, the recipe as a user copies it."""
    package = folder / "my_memories"
    package.mkdir(parents=True)
    (package / "constant.py").write_text(recipe())
    return folder


@pytest.fixture(autouse=True)
def clean_registry(plugin_sandbox: PluginSandbox) -> None:
    """Each test starts without the plugin and leaves nothing of it behind."""
    plugin_sandbox.forget("my_memories", MEMORIES, "constant")


def _metrics(out: Path) -> dict[str, dict[str, object]]:
    return json.loads((out / "metrics.json").read_text())["runs"]  # type: ignore[no-any-return]


def _case_a(out: Path, *flags: str) -> int:
    return main(
        ["case-a", "--variants", "constant,spectral", "--duration", DURATION, "--quiet",
         "--out", str(out), *flags]
    )  # fmt: skip


def test_the_recipe_runs_compiled_from_the_cli(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(write_recipe(tmp_path / "user"))
    assert _case_a(tmp_path / "out", "--plugin", "my_memories.constant") == 0
    runs = _metrics(tmp_path / "out")
    assert runs["constant"]["status"] == "ok"
    assert runs["constant"]["loop"] == "compiled"
    config = (tmp_path / "out" / "config.toml").read_text()
    assert 'plugins = ["my_memories.constant"]' in config  # the resolved config reruns alone
    MEMORIES.pop("constant")
    del sys.modules["my_memories.constant"]
    assert main(["run", str(tmp_path / "out" / "config.toml"), "--quiet",
                 "--out", str(tmp_path / "again")]) == 0  # fmt: skip
    assert _metrics(tmp_path / "again")["constant"]["steps"] == runs["constant"]["steps"]


def test_without_the_plugin_the_variant_is_unknown(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert _case_a(tmp_path / "out") == 2
    assert "unknown variant 'constant'" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("source", "expected"),
    [
        (None, "--plugin: cannot import 'my_memories.nope': ModuleNotFoundError"),
        ("raise RuntimeError('half-written plugin')\n",
         "--plugin: cannot import 'my_memories.nope': RuntimeError: half-written plugin"),
        ("def broken(:\n", "--plugin: cannot import 'my_memories.nope': SyntaxError"),
    ],
)  # fmt: skip
def test_a_plugin_that_does_not_import_is_one_line(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    source: str | None,
    expected: str,
) -> None:
    folder = write_recipe(tmp_path / "user")
    if source is not None:
        (folder / "my_memories" / "nope.py").write_text(source)
    monkeypatch.chdir(folder)
    assert _case_a(tmp_path / "out", "--plugin", "my_memories.nope") == 2
    err = capsys.readouterr().err
    assert err.startswith(f"arm-clac case-a: error: {expected}")
    assert err.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_a_config_plugin_that_does_not_import_names_the_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bad.toml"
    case_a = (ROOT / "experiments" / "case_a.toml").read_text()
    path.write_text('plugins = ["no_such_module"]\n' + case_a)
    assert main(["run", str(path), "--quiet", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "bad.toml: plugins: cannot import 'no_such_module'" in err
    assert err.count("\n") == 1


SWEEP = """
base = "case_a.toml"
plugins = ["my_memories.constant"]
variants = ["constant"]
[set]
"simulation.duration" = 0.2
[grid]
"estimator.constant.keep" = [0.99, 0.999]
"""


def _rows(out: Path) -> list[dict[str, str]]:
    with (out / "results.csv").open(newline="") as f:
        return [
            {k: v for k, v in r.items() if k not in WALL_CLOCK_FIELDS} for r in csv.DictReader(f)
        ]


def test_a_sweep_carries_the_plugins_to_forked_and_ray_workers(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    folder = write_recipe(tmp_path / "user")
    (folder / "sweep.toml").write_text(SWEEP)
    monkeypatch.chdir(folder)
    local, ray = tmp_path / "local", tmp_path / "ray"
    assert main(["sweep", "sweep.toml", "--jobs", "2", "--quiet", "--out", str(local)]) == 0
    rows = _rows(local)
    assert [r["status"] for r in rows] == ["ok", "ok"]
    assert {r["estimator.constant.keep"] for r in rows} == {"0.99", "0.999"}
    # The Ray workers are other interpreters: they find the plugin through the folders
    # the driver found it in, carried with each run.
    monkeypatch.chdir(tmp_path)
    flags = ["--backend", "ray", "--jobs", "2", "--quiet", "--out", str(ray)]
    assert main(["sweep", str(folder / "sweep.toml"), *flags]) == 0
    assert _rows(ray) == rows


ENTRY_POINTS = """[arm_clac.plugins]
constant = my_memories.constant
"""


def _installed(site: Path, entry_points: str) -> Path:
    """A package installed into ``site``: the recipe and a dist-info naming its entry point."""
    write_recipe(site)
    info = site / "my_memories_pkg-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: my-memories-pkg\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(entry_points)
    return site


def test_an_installed_package_registers_through_its_entry_point(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.syspath_prepend(str(_installed(tmp_path / "site", ENTRY_POINTS)))
    assert _case_a(tmp_path / "out") == 0  # no --plugin, no plugins key
    assert _metrics(tmp_path / "out")["constant"]["loop"] == "compiled"


def test_a_broken_entry_point_is_one_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    broken = "[arm_clac.plugins]\nconstant = my_memories.missing\n"
    monkeypatch.syspath_prepend(str(_installed(tmp_path / "site", broken)))
    assert _case_a(tmp_path / "out") == 2
    err = capsys.readouterr().err
    assert err.startswith(
        "arm-clac case-a: error: entry point 'constant' of arm_clac.plugins "
        "(my_memories.missing): cannot import: ModuleNotFoundError"
    )
    assert err.count("\n") == 1


REGRESSOR_PLUGIN = '''
from arm_clac.regressor import REGRESSORS, PaperRegressor


class PaperAgain(PaperRegressor):
    """The paper's parameterisation under another name."""


REGRESSORS["paper_again"] = PaperAgain
'''


def test_a_plugin_registers_a_regressor(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    folder = tmp_path / "user"
    (folder / "my_memories").mkdir(parents=True)
    (folder / "my_memories" / "regressor.py").write_text(REGRESSOR_PLUGIN)
    monkeypatch.chdir(folder)
    from arm_clac.regressor import REGRESSORS

    try:
        flags = ["--plugin", "my_memories.regressor", "--regressor", "paper_again"]
        assert main(["case-a", "--variants", "spectral", "--duration", DURATION, "--quiet",
                     "--out", str(tmp_path / "out"), *flags]) == 0  # fmt: skip
    finally:
        REGRESSORS.pop("paper_again", None)
    assert _metrics(tmp_path / "out")["spectral"]["status"] == "ok"
