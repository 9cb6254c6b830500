"""Run directories: refuse to clobber, write atomically, never leave half-written output.

Outputs are written into a hidden staging folder beside the target and renamed into
place only when the run finished, so an interrupted or refused run leaves nothing behind.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from arm_clac.errors import OutputError


def default_run_dir(experiment: str, root: Path | None = None) -> Path:
    """A fresh timestamped folder name under ``runs/``: ``runs/<experiment>-YYYYmmdd-HHMMSS``."""
    base = (root or Path("runs")) / f"{experiment}-{time.strftime('%Y%m%d-%H%M%S')}"
    candidate, i = base, 1
    while candidate.exists():
        candidate = base.with_name(f"{base.name}-{i}")
        i += 1
    return candidate


def check_output_dir(out: Path, overwrite: bool) -> None:
    """Refuse an output folder that cannot or must not be written, before any work starts.

    Raises:
        OutputError: ``out`` is a file, is a non-empty folder (without ``overwrite``), is
            the working folder or one of its parents, or lies below a file or an
            unwritable folder.
    """
    resolved = out.resolve()
    cwd = Path.cwd().resolve()
    if resolved == cwd or resolved in cwd.parents:
        raise OutputError(
            f"--out {out}: is the working folder or one of its parents; name a new folder"
        )
    if out.exists():
        if not out.is_dir():
            raise OutputError(f"--out {out}: exists and is not a directory")
        if any(out.iterdir()) and not overwrite:
            raise OutputError(
                f"--out {out}: directory exists and is not empty; pass --overwrite to replace it"
            )
    ancestor = out.parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise OutputError(f"--out {out}: {ancestor} is not a directory")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise OutputError(f"--out {out}: {ancestor} is not writable")


@contextmanager
def staged_output(out: Path, overwrite: bool) -> Iterator[Path]:
    """Yield a staging folder; on success it replaces ``out``, on failure it is removed.

    The staging folder is a hidden sibling of ``out`` (a symbolic link ``out`` is followed).
    An existing ``out`` (with ``overwrite``) is moved aside, the stage renamed into place,
    and only then the old folder deleted, so a failure never leaves ``out`` half-written.
    """
    check_output_dir(out, overwrite)
    target = out.resolve()
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        stage = target.parent / f".{target.name}.partial-{os.getpid()}"
        if stage.exists():
            shutil.rmtree(stage)
        stage.mkdir()
    except OSError as exc:
        raise OutputError(f"--out {out}: cannot create: {exc.strerror}") from None
    try:
        yield stage
        old = target.parent / f".{target.name}.old-{os.getpid()}"
        if target.exists():
            target.rename(old)
        try:
            stage.rename(target)
        except OSError:
            if old.exists():
                old.rename(target)
            raise
        shutil.rmtree(old, ignore_errors=True)
    except OSError as exc:
        shutil.rmtree(stage, ignore_errors=True)
        raise OutputError(f"--out {out}: cannot write: {exc.strerror or exc}") from None
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise


def jsonable(obj: Any) -> Any:
    """Convert NumPy values and non-finite floats (→ ``null``) for strict JSON."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return jsonable(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def write_json(path: Path, data: Any) -> None:
    """Write ``data`` as indented, strict JSON (no NaN)."""
    path.write_text(json.dumps(jsonable(data), indent=2, allow_nan=False) + "\n")
