"""A sweep's folder: the resolved sweep file, one folder per finished run, the tables.

Layout of ``DIR``::

    sweep.toml            the resolved sweep file (its base config inlined; runnable)
    runs/<run>/           metrics.json, config.toml (+ recording, figures if turned on)
    results.csv, results.parquet, summary.csv, statistics.csv, tuning.csv, figures/*.png
    sessions.csv          one row per invocation: its wall and CPU time (sweep.sessions)

Each run's folder is staged and renamed into place when the run ends
(:func:`~arm_clac.outputs.staged_output`), so an interrupted sweep leaves only whole
runs, which ``--resume`` keeps. A failed run writes no folder (it is retried on resume).
The tables and figures are written at the end, each file through a temporary name.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from arm_clac.config import dump_toml, to_mapping
from arm_clac.errors import OutputError
from arm_clac.outputs import check_output_dir, staged_output
from arm_clac.sweep.spec import SweepSpec
from arm_clac.sweep.task import RunOutcome

RUNS = "runs"
"""Sub-folder of the per-run outputs."""


class SweepStore:
    """The folder ``out`` of one sweep."""

    def __init__(self, out: Path) -> None:
        self.out = out

    def open(self, spec: SweepSpec, overwrite: bool, resume: bool) -> None:
        """Prepare ``out``: refuse a non-empty one unless ``overwrite`` (cleared) or ``resume``.

        Raises:
            OutputError: ``out`` cannot be used (see :func:`~arm_clac.outputs.check_output_dir`).
        """
        out = self.out
        check_output_dir(out, overwrite or resume)
        if resume and out.exists() and any(out.iterdir()) and not (out / "sweep.toml").is_file():
            raise OutputError(f"--out {out}: not a sweep folder (no sweep.toml) to --resume")
        try:
            if overwrite and not resume and out.exists():
                for child in out.iterdir():  # the folder itself stays: it is what is locked
                    if child.is_dir() and not child.is_symlink():
                        shutil.rmtree(child)
                    else:
                        child.unlink()
            (out / RUNS).mkdir(parents=True, exist_ok=True)
            self.write_text("sweep.toml", resolved_sweep(spec))
        except OSError as exc:
            raise OutputError(f"--out {out}: cannot write: {exc.strerror or exc}") from None

    def check_resumable(self, planned: Iterable[str]) -> None:
        """Refuse to ``--resume`` a folder none of whose finished runs is ``planned``.

        A run's key hashes its whole config, so runs written by another arm_clac version
        (a new setting) or another sweep file are never reused: resuming would run the
        whole sweep again beside them. (A ``tpe`` search plans nothing ahead: no check.)

        Raises:
            OutputError: runs are finished in the folder and none is planned.
        """
        runs = self.out / RUNS
        finished = {p.parent.name for p in runs.glob("*/metrics.json")} if runs.is_dir() else set()
        keys = set(planned)
        if finished and keys and not finished & keys:
            raise OutputError(
                f"--out {self.out}: none of its {len(finished)} finished runs is one this sweep "
                "plans (written by another arm_clac version, or from another sweep file); "
                "resume with the version and file that wrote them, or use another --out"
            )

    def done(self, key: str) -> bool:
        """Whether run ``key`` finished in this folder (a resumed sweep skips it)."""
        return (self.out / RUNS / key / "metrics.json").is_file()

    def save(self, key: str, outcome: RunOutcome) -> None:
        """Write a finished run's files into ``runs/<key>`` (whole, or not at all)."""
        if not outcome.ok:
            return
        with staged_output(self.out / RUNS / key, overwrite=True) as stage:
            for name, content in outcome.files.items():
                path = stage / name
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_bytes(content)

    def metrics(self, key: str) -> dict[str, Any]:
        """The run object of ``runs/<key>/metrics.json`` (its one variant)."""
        data = json.loads((self.out / RUNS / key / "metrics.json").read_text())
        (run,) = data["runs"].values()
        return dict(run)

    def write_text(self, name: str, text: str) -> None:
        """Write ``out/name`` through a temporary file (never half-written)."""
        self.write_with(name, lambda p: p.write_text(text))

    def write_with(self, name: str, write: Any) -> None:
        """``write(tmp_path)``, then rename it to ``out/name``."""
        target = self.out / name
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = target.with_name(f".{target.name}.tmp-{os.getpid()}")
        try:
            write(tmp)
            tmp.replace(target)
        finally:
            tmp.unlink(missing_ok=True)


def resolved_sweep(spec: SweepSpec) -> str:
    """The sweep file with its base config inlined and its variants listed (TOML)."""
    data: dict[str, Any] = {"variants": list(spec.variants)}
    if spec.fixed:
        data["set"] = dict(spec.fixed)
    if spec.grid:
        data["grid"] = dict(spec.grid)
    if spec.zipped:
        data["zip"] = dict(spec.zipped)
    if spec.tune is not None:
        t = spec.tune
        data["tune"] = {
            **_objectives(t.objectives),
            **({"trials_per_dimension": t.trials_per_dimension} if t.trials_per_dimension
               else {"trials": t.trials}),
            **({"sampler": t.sampler} if t.sampler != "random" else {}), "seed": t.seed,
            "seed_key": t.seed_key,
            "tune_seeds": list(t.tune_seeds), "test_seeds": list(t.test_seeds),
            "space": {
                v: {k: _dimension_table(d) for k, d in dims.items()} for v, dims in t.space.items()
            },
        }  # fmt: skip
    data["base"] = to_mapping(spec.base)
    return dump_toml(_quoted(data))


def _objectives(objectives: tuple[tuple[str, ...], ...]) -> dict[str, Any]:
    """``metric = NAME`` for one single-metric objective, else ``objectives = [...]``."""
    if len(objectives) == 1 and len(objectives[0]) == 1:
        return {"metric": objectives[0][0]}
    return {"objectives": [o[0] if len(o) == 1 else list(o) for o in objectives]}


def _dimension_table(dim: Any) -> dict[str, Any]:
    if dim.values:
        return {"values": list(dim.values)}
    return {"low": dim.low, "high": dim.high, "log": dim.log, "integer": dim.integer,
            "step": dim.step}  # fmt: skip


def _quoted(data: dict[str, Any]) -> dict[str, Any]:
    """Dotted keys of the sweep's tables quoted, so TOML reads them back as one key each."""
    out: dict[str, Any] = {}
    for section, table in data.items():
        if section in ("set", "grid", "zip"):
            out[section] = {f'"{k}"': v for k, v in table.items()}
        elif section == "tune":
            space = {
                v: {f'"{k}"': d for k, d in dims.items()} for v, dims in table["space"].items()
            }
            out[section] = {**table, "space": space}
        else:
            out[section] = table
    return out
