"""Every shipped experiment file loads: a run config validates, a sweep file expands.

This catches a shipped file that no other test reads (the arm panels, the quick cuts, the
Panda task files) going stale when a key is renamed or a value's rules change. A sweep
file is expanded as ``arm-clac sweep`` does before it runs anything, which also prepares
each arm once (loads it, fits the reference, derives the gains). Not here: the five
studies (``test_sweep.py::test_shipped_studies_are_valid`` expands them) and the Panda
tasks study's thirds (``test_sweep.py`` plans them against the whole), Case B and
Case C, which have their own config types (``test_case_b.py``, ``test_case_c.py``). A
file with ``example-robot-data:`` models is skipped where that optional extra is not
installed (``pip install ".[robots]"``).
"""

from __future__ import annotations

import importlib.metadata
import tomllib
from pathlib import Path

import pytest

from arm_clac.comparison import load_config
from arm_clac.errors import ConfigError
from arm_clac.paths import experiments_dir
from arm_clac.sweep.extends import resolve_extends
from arm_clac.sweep.runner import prepare_sweep
from arm_clac.sweep.spec import load_sweep

ELSEWHERE = {
    "case_b.toml",
    "case_c.toml",
    "study_case_a.toml",
    "study_payload.toml",
    "study_tasks.toml",
    "study_tasks_panda.toml",
    "study_tasks_panda_point_to_point.toml",  # the thirds: test_sweep.py plans them too
    "study_tasks_panda_pick_and_place.toml",
    "study_tasks_panda_intermittent.toml",
    "study_noise.toml",
}
FILES = sorted(p.name for p in experiments_dir().glob("*.toml") if p.name not in ELSEWHERE)


def _text(path: Path) -> str:
    """The file with its ``extends`` chain laid out as the sweep reads it, as text."""
    return str(resolve_extends(tomllib.loads(path.read_text()), path))


def _robots_installed() -> bool:
    try:
        importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return False
    return True


def _is_sweep(path: Path) -> bool:
    data = tomllib.loads(path.read_text())
    return "base" in data or "extends" in data


def test_the_list_is_the_shipped_files() -> None:
    assert len(FILES) >= 20 and "arms_panel_rank.toml" in FILES and "case_a.toml" in FILES
    # The panels that extend arms_panel.toml inherit its example-robot-data arms.
    assert "example-robot-data:" in _text(experiments_dir() / "arms_panel_rank.toml")


@pytest.mark.parametrize("name", FILES)
def test_shipped_file_loads(name: str) -> None:
    path = experiments_dir() / name
    if "example-robot-data:" in _text(path) and not _robots_installed():
        pytest.skip("example-robot-data is not installed (optional extra: pip install '.[robots]')")
    if _is_sweep(path):
        prepared = prepare_sweep(load_sweep(path))
        assert prepared.total > 0 and prepared.first
    else:
        assert load_config(path).variants


def test_a_stale_key_fails_the_check(tmp_path: Path) -> None:
    stale = tmp_path / "stale.toml"  # a sweep over a renamed key of the intermittent task
    stale.write_text(
        'base = "case_a.toml"\nvariants = ["spectral"]\n[set]\n'
        '"reference.kind" = "intermittent"\n"reference.intermittent.rest" = 4.0\n'
    )
    with pytest.raises(ConfigError, match="rest"):
        prepare_sweep(load_sweep(stale))
