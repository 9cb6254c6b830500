"""Several controllers on one task, written as one comparison: :func:`compare`.

``compare({"slotine_li": SlotineLi(), "spectral": "spectral"}, "case_a", out="runs/x")``
runs each entry on a fresh plant of the same config and writes what ``arm-clac compare``
writes (:func:`arm_clac.comparison.run_comparison`, the same writer): ``metrics.json``,
``config.toml``, ``<experiment>.rrd`` (a tab per run, the usual layout) and the figures.

An entry's value is

- a variant name (``"spectral"``, ``"oracle"``, ``"my_pkg.ctrl:SlotineLi"``, a registered
  controller), run under that same name (its key must equal it);
- a controller class (built without arguments) or instance, run through the env
  (:func:`arm_clac.env.variant.run_external`) under its key, which must be an identifier
  and no memory's, law's or other controller's name. For the run its class is registered
  under the key (:func:`arm_clac.controllers.register_controller`), and unregistered after;
  the written ``config.toml`` names it by the key, so it reruns from the CLI only with a
  plugin that registers that name (and then as its class built without arguments, not
  the instance's settings).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from arm_clac.comparison import ArmExperimentConfig, run_comparison, with_overrides
from arm_clac.comparison.config import resolve_config
from arm_clac.controllers import CONTROLLERS, register_controller
from arm_clac.errors import ConfigError


def compare(
    controllers: Mapping[str, Any],
    config: str | Path | ArmExperimentConfig = "case_a",
    *,
    out: str | Path,
    overrides: Mapping[str, Any] | None = None,
    seed: int | None = None,
    overwrite: bool = False,
    jobs: int = 1,
    progress: bool = False,
) -> dict[str, Any]:
    """Run ``controllers`` on ``config`` and write one comparison into the folder ``out``.

    Args:
        controllers: Run name → a variant name, a controller class or an instance (in
            the order of the tables and tabs).
        config: A shipped config's name, a TOML path or a config (as :func:`load`).
        out: Output folder (absent or empty unless ``overwrite``).
        overrides: Dotted-path config changes, e.g. ``{"simulation.duration": 5.0}``.
        seed: Replaces the reference's and the noise scenario's seed (as :func:`load`).
        overwrite: Replace a non-empty ``out``.
        jobs: Worker processes (forked) for the runs; 1 runs them one after the other.
        progress: Progress bars on stderr (when it is a terminal).

    Returns:
        The object written to ``metrics.json`` (its ``runs``: one per entry; a
        controller that raised or returned a bad τ is ``"failed"`` with the reason).

    Raises:
        ConfigError: an empty mapping, a bad name or value, a bad config (one line).
    """
    if not controllers:
        raise ConfigError("compare: controllers must name at least one controller")
    instances: dict[str, Any] = {}
    classes: dict[str, type] = {}
    for name, value in controllers.items():
        if isinstance(value, str):
            if value != name:
                raise ConfigError(
                    f"compare: variant {value!r} runs under its own name: give {value!r}: "
                    f"{value!r}, not {name!r}: {value!r}"
                )
        elif isinstance(value, type):
            classes[name] = value
        else:
            instances[name] = value
            classes[name] = type(value)
    base = resolve_config(config, seed)
    added = [name for name in classes if name not in CONTROLLERS]
    try:
        for name, cls in classes.items():
            register_controller(name, cls)
        cfg = with_overrides(base, **dict(overrides or {}), variants=list(controllers))
        data, _ = run_comparison(
            cfg, Path(out), overwrite=overwrite, progress=progress, jobs=jobs,
            controllers=instances,
        )  # fmt: skip
    finally:
        for name in added:
            CONTROLLERS.pop(name, None)
    return data
