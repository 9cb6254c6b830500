"""One run of a sweep, as a worker makes it: a resolved config in, its files out.

:func:`execute_run` is what both backends call, in a forked child or a Ray worker. It
takes only the resolved config's TOML text (plain, picklable; the worker loads the arm
from the paths in it) and makes the run through the same path as ``arm-clac run``
(:func:`~arm_clac.comparison.run_comparison`) into a temporary folder, returning that
folder's files as bytes: the driver writes them into ``runs/<key>``, so a Ray worker on
another machine needs no shared disk. A run that raises becomes a ``"failed"`` outcome
with the reason, so the sweep goes on.
"""

from __future__ import annotations

import tempfile
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from arm_clac.metrics import RunMetrics


@dataclass(frozen=True)
class RunOutcome:
    """What a worker sends back.

    Attributes:
        metrics: The run's object of ``metrics.json`` (``RunMetrics.to_dict`` form).
        files: Relative path → content of every file the run wrote (empty when failed).
    """

    metrics: dict[str, Any]
    files: dict[str, bytes] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when the run produced its outputs (status ``ok`` or ``diverged``)."""
        return bool(self.files)


def failed(reason: str) -> RunOutcome:
    """The outcome of a run that produced nothing."""
    return RunOutcome(RunMetrics.failed(reason).to_dict())


def execute_run(config_text: str, plugin_path: Sequence[str] = ()) -> RunOutcome:
    """Run one resolved single-variant config; return its metrics and files.

    ``plugin_path``: folders to put on ``sys.path`` before the config's ``plugins`` are
    imported (a Ray worker's; a forked one has the driver's already).
    """
    from arm_clac.comparison import ArmExperimentConfig, run_comparison
    from arm_clac.config import from_mapping
    from arm_clac.plugins import extend_path

    try:
        extend_path(plugin_path)
        config = from_mapping(ArmExperimentConfig, tomllib.loads(config_text))
        with tempfile.TemporaryDirectory(prefix="arm_clac_sweep_") as tmp:
            out = Path(tmp) / "run"
            data, _ = run_comparison(config, out)
            files = {
                p.relative_to(out).as_posix(): p.read_bytes()
                for p in sorted(out.rglob("*"))
                if p.is_file()
            }
    except Exception as exc:  # a failed run is a row with its reason; the sweep goes on
        return failed(f"{type(exc).__name__}: {exc}")
    (variant,) = config.variants
    return RunOutcome(data["runs"][variant], files)


WARM_UP_DURATION = 0.01
"""Simulated seconds of a warm-up run [s]."""


def warm_up(config_texts: list[str]) -> None:
    """Load the compiled kernels of these runs into this process before it forks workers.

    One run of :data:`WARM_UP_DURATION` per distinct variant, arm and parameterisation,
    without scenario, derived gains, recording or figures, its result discarded (runs are
    pure functions of their configs, so this changes no result); each forked worker then
    starts with the kernels in memory instead of loading them from Numba's disk cache
    (about 0.4 s per run).
    """
    from arm_clac.config import dump_toml

    seen = set()
    for text in config_texts:
        data = tomllib.loads(text)
        robot = data.get("robot", {})
        kind = (tuple(data.get("variants", ())), robot.get("model"), robot.get("regressor"))
        if kind in seen:
            continue
        seen.add(kind)
        data.setdefault("simulation", {})["duration"] = WARM_UP_DURATION
        data.pop("scenario", None)
        data["tuning"] = {**data.get("tuning", {}), "auto": False}
        # No recording: Rerun's threads must not start in a process that forks workers.
        data["output"] = {**data.get("output", {}), "recording": False, "figures": False}
        execute_run(dump_toml(data))
