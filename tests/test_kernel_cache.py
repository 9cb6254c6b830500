"""The on-disk cache of the compiled kernels must follow edits of the kernels they call.

Numba caches a kernel under the contents of the file that defines it. A kernel that calls a
kernel of another file (``arm_clac.memory.none.step`` calls ``arm_clac.memory.base.accumulate``)
would keep, in its own cache entry, the callee as it was compiled then; ``arm_clac.jit``
therefore keeps one cache folder per version of the package's sources. The check runs on a
copy of the package, so the package's own caches are never touched.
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
    base = package / "memory" / "base.py"
    text = base.read_text()
    doubled = text.replace("w[i, j] += step * total", "w[i, j] += 2.0 * step * total")
    assert doubled != text, "add_information() changed: update this test's edit"
    base.write_text(doubled)
    assert w_after_one_step() == 2.0  # none.step must now run the edited add_information()
