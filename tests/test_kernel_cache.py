"""The on-disk cache of the compiled kernels: it follows edits, and is safe to share.

Numba caches a kernel under the contents of the file that defines it. A kernel that calls a
kernel of another file (``arm_clac.memory.none.step`` calls ``arm_clac.memory.lre.accumulate``)
would keep, in its own cache entry, the callee as it was compiled then; ``arm_clac.jit``
therefore keeps one cache folder per version of the package's sources. One cache folder is
also filled by many processes, installs and writers at once; the entries one of them writes
must load, or be recompiled, in every other (``arm_clac.jit``'s "Cache"). Each check runs
on copies of the package in new processes with their own cache folder, so the package's own
caches are never touched.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import arm_clac

PROBE = (
    "import numpy as np\n"
    "from arm_clac.memory import make_memory\n"
    "m = make_memory('none', 1, 1.0)\n"
    "m.step_increment(np.array([[1.0]]), np.zeros(1))\n"
    "print(m.W[0, 0])\n"
)
"""W after one period of Φ = 1 with dt = 1: ``dt Φ Φᵀ = 1`` (``accumulate``)."""


def test_editing_a_called_kernel_changes_its_cached_callers(tmp_path: Path) -> None:
    package = tmp_path / "arm_clac"
    shutil.copytree(
        Path(arm_clac.__file__).parent, package, ignore=shutil.ignore_patterns("__pycache__")
    )
    env = {**os.environ, "PYTHONPATH": str(tmp_path), "ARM_CLAC_CACHE_DIR": str(tmp_path / "c")}
    for name in ("NUMBA_CACHE_DIR", "NUMBA_DISABLE_JIT"):
        env.pop(name, None)

    def w_after_one_step() -> float:
        proc = subprocess.run(
            [sys.executable, "-c", PROBE],
            env=env,
            cwd=tmp_path,
            capture_output=True,
            text=True,
            check=True,
        )
        return float(proc.stdout)

    assert w_after_one_step() == 1.0  # compiles and caches every kernel of the copy
    base = package / "memory" / "lre.py"
    text = base.read_text()
    doubled = text.replace("w[i, j] += step * total", "w[i, j] += 2.0 * step * total")
    assert doubled != text, "add_information() changed: update this test's edit"
    base.write_text(doubled)
    assert w_after_one_step() == 2.0  # none.step must now run the edited add_information()


SHARED_PROBE = """
import sys
import numpy as np
from arm_clac.jit import compose
from arm_clac.memory import project_unexcited


def template(v, mask, x):
    return unexcited(v, mask, x)


dtype = sys.argv[2] if len(sys.argv) > 2 else "float64"
v, mask, x = np.eye(2, dtype=dtype), np.array([1, 0], dtype=dtype), np.array([3, 4], dtype=dtype)
steps = {
    "py": lambda: project_unexcited(v, mask, x),
    "loop": lambda: compose(template, unexcited=project_unexcited)(v, mask, x),
}
for step in sys.argv[1].split(","):
    print(step, *steps[step]())
"""
"""Calls ``project_unexcited`` (from Python: ``py``; compiled inside a composition: ``loop``)
in the order given. With V = I, mask = (1, 0): ``W⊥ x = (x₀, 0) = (3, 0)``."""


def _copy_package(folder: Path) -> Path:
    shutil.copytree(
        Path(arm_clac.__file__).parent,
        folder / "arm_clac",
        ignore=shutil.ignore_patterns("__pycache__"),
    )
    return folder


def _run_probe(install: Path, cache: Path, steps: str, dtype: str = "float64") -> list[str]:
    """The probe's lines, run as a new process of the package copy in ``install``."""
    (install / "probe.py").write_text(SHARED_PROBE)
    env = {**os.environ, "PYTHONPATH": str(install), "ARM_CLAC_CACHE_DIR": str(cache)}
    for name in ("NUMBA_CACHE_DIR", "NUMBA_DISABLE_JIT"):
        env.pop(name, None)
    proc = subprocess.run(
        [sys.executable, "probe.py", steps, dtype],
        env=env,
        cwd=install,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout.split("\n")[:-1]


EXPECTED = ["loop 3.0 0.0", "py 3.0 0.0"]
"""``W⊥ x`` of the probe: exact (one product by 1.0 and sums with 0.0)."""


def _entries(cache: Path, function: str) -> list[Path]:
    return sorted(cache.glob(f"numba/*/*/{function}-*"))


def test_a_kernel_recompiled_beside_a_cached_composition_loads_in_a_later_process(
    tmp_path: Path,
) -> None:
    """An entry of ``project_unexcited`` lost (two writers of its index) and recompiled by a
    process that loaded the composition holding it first: each process once numbered its
    compilations alike, so the new entry shared the composition's environment by name and a
    third process read a constant past its end (``'descr' is NULL``)."""
    install, cache = _copy_package(tmp_path / "install"), tmp_path / "cache"
    assert _run_probe(install, cache, "py,loop")[::-1] == EXPECTED
    lost = _entries(cache, "lre.project_unexcited")
    assert len(lost) == 2, lost  # its index and its one data file
    for path in lost:
        path.unlink()
    assert _run_probe(install, cache, "loop,py") == EXPECTED  # recompiles project_unexcited
    assert _run_probe(install, cache, "loop,py") == EXPECTED  # loads both


def test_installs_sharing_a_cache_folder_do_not_mix_their_entries(tmp_path: Path) -> None:
    """A second install (another folder) of the same sources, run with the same cache."""
    first, second = _copy_package(tmp_path / "a"), _copy_package(tmp_path / "b")
    cache = tmp_path / "cache"
    assert _run_probe(first, cache, "py,loop")[::-1] == EXPECTED
    assert _run_probe(second, cache, "loop,py") == EXPECTED
    assert _run_probe(second, cache, "loop,py") == EXPECTED


def test_an_entry_holding_another_signature_is_recompiled(tmp_path: Path) -> None:
    """Two writers of one index each number their new entry 1: the index maps the float64
    signature to a data file holding the int64 one. It is recompiled, not run."""
    install = _copy_package(tmp_path / "install")
    ints, floats = tmp_path / "ints", tmp_path / "floats"
    assert _run_probe(install, ints, "py", "int64") == EXPECTED[1:]  # matvec returns float64
    assert _run_probe(install, floats, "py") == EXPECTED[1:]
    (int_data,) = (p for p in _entries(ints, "lre.project_unexcited") if p.suffix == ".nbc")
    (float_data,) = (p for p in _entries(floats, "lre.project_unexcited") if p.suffix == ".nbc")
    shutil.copyfile(int_data, float_data)
    assert _run_probe(install, floats, "py") == EXPECTED[1:]
