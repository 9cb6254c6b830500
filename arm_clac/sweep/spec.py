"""The sweep file: parse and validate ``base``, ``variants``, ``[set]``, ``[grid]``, ``[zip]``.

A sweep file names an arm-comparison config (``base``: a shipped experiment such as
``"case_a.toml"``, a path relative to the sweep file or the working folder, or — in the
resolved sweep file a sweep writes — the whole config as a table) and the dotted config
keys to change:

- ``[set]``: fixed overrides, ``"simulation.duration" = 20.0``;
- ``[grid]``: the cartesian product of lists, ``"estimator.uniform.forgetting_rate" = [1, 5]``;
- ``[zip]``: lists of one length paired element by element (σ_min with σ_max);
- ``variants``: the variants each point runs (default: the base's; ``"all"`` allowed);
- ``[tune]``: a tuning study (:mod:`arm_clac.sweep.tune`);
- ``plugins``: modules imported before the base is read, added to its ``plugins``
  (:mod:`arm_clac.plugins`), so that every run's config carries them to its worker;
- ``extends``: another sweep file this one starts from (:mod:`arm_clac.sweep.extends`).

Keys may be written quoted (``"simulation.duration"``) or as nested tables; both mean the
same dotted key. Every key and value is checked against the config schema when the plan
is built (:mod:`arm_clac.sweep.plan`), before anything runs or is written.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from arm_clac.comparison import ArmExperimentConfig, load_config, with_overrides
from arm_clac.config import from_mapping, load_toml
from arm_clac.errors import ConfigError
from arm_clac.paths import experiment_file
from arm_clac.plugins import check_plugin_list, load_plugins
from arm_clac.sweep.extends import flatten, resolve_extends
from arm_clac.sweep.tune import TuneSpec, parse_tune
from arm_clac.variants import all_variants, check_variant

TOP_KEYS = ("base", "extends", "grid", "plugins", "set", "tune", "variants", "zip")
"""The keys a sweep file may have."""

SEED_SUFFIX = "seed"
"""Swept keys whose last part ends with this are seeds: summaries aggregate over them."""

TUNED_BY_AUTO = (
    "controller.k_q",
    "adaptive_law.gamma",
    "adaptive_law.k_theta",
    "estimator.rank_threshold",
    "estimator.spectral.sigma_min",
    "estimator.spectral.sigma_max",
    "estimator.periodic.eta",
)
"""Keys that ``tuning.auto = true`` replaces with values derived from the arm."""


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep file (its keys, not yet the configs of its runs).

    Attributes:
        name: The sweep file's name (prefix of its errors).
        base: The base arm-comparison config.
        variants: The variants every point runs.
        fixed: ``[set]``: dotted key → value.
        grid: ``[grid]``: dotted key → non-empty list (cartesian product).
        zipped: ``[zip]``: dotted key → list, all of one length (paired).
        tune: ``[tune]``, or None.
    """

    name: str
    base: ArmExperimentConfig
    variants: tuple[str, ...]
    fixed: dict[str, Any]
    grid: dict[str, list[Any]]
    zipped: dict[str, list[Any]]
    tune: TuneSpec | None

    @property
    def swept_keys(self) -> tuple[str, ...]:
        """The columns of the swept keys: grid, zip, then the tuned keys."""
        tuned = self.tune.keys if self.tune is not None else ()
        return (*self.grid, *self.zipped, *tuned)


def is_seed_key(key: str) -> bool:
    """True for a seed-like dotted key (``reference.seed``, ``scenario.noise.seed``)."""
    return key.rsplit(".", 1)[-1].endswith(SEED_SUFFIX)


def load_sweep(path: Path, plugins: Sequence[str] = ()) -> SweepSpec:
    """Read and validate a sweep file (everything but the configs of its runs).

    ``plugins``: modules (``--plugin``) added to the file's ``plugins``.

    Raises:
        ConfigError: one line naming the file and the offending key.
    """
    data = load_toml(path)
    try:
        data = resolve_extends(data, path)
        if plugins:
            data["plugins"] = [*data.get("plugins", ()), *plugins]
        return parse_sweep(data, path)
    except ConfigError as exc:
        raise ConfigError(f"{path.name}: {exc}") from None


def parse_sweep(data: Mapping[str, Any], path: Path) -> SweepSpec:
    """The :class:`SweepSpec` of a parsed sweep file read from ``path``."""
    unknown = sorted(set(data) - set(TOP_KEYS))
    if unknown:
        raise ConfigError(f"unknown key '{unknown[0]}'; allowed keys: {', '.join(TOP_KEYS)}")
    if "base" not in data:
        raise ConfigError("'base' is missing: name an experiment (e.g. \"case_a.toml\") or a file")
    plugins = check_plugin_list(data.get("plugins", ()), "plugins")
    load_plugins(plugins, "plugins")
    base = _base(data["base"], path)
    if plugins:
        base = with_overrides(base, plugins=plugins)
    variants = _variants(data.get("variants"), base)
    fixed = _table(data, "set", lists=False)
    grid = _axes(data, "grid")
    zipped = _axes(data, "zip")
    lengths = {len(v) for v in zipped.values()}
    if len(lengths) > 1:
        sizes = ", ".join(f"{k}: {len(v)}" for k, v in zipped.items())
        raise ConfigError(f"[zip] lists must have one length, got {sizes}")
    tune = parse_tune(data["tune"], variants) if "tune" in data else None
    seen: dict[str, str] = {}
    for section, keys in (
        ("set", fixed),
        ("grid", grid),
        ("zip", zipped),
        ("tune", tune.keys if tune else ()),
    ):
        for key in keys:
            if key == "variants" or key.startswith("variants."):
                raise ConfigError(f"[{section}] {key}: use the top-level 'variants' list")
            if key in seen and seen[key] != section:
                raise ConfigError(f"key '{key}' is in both [{seen[key]}] and [{section}]")
            seen[key] = section
    if tune is not None and tune.seed_key in seen:
        raise ConfigError(f"[tune] seed_key '{tune.seed_key}' is also in [{seen[tune.seed_key]}]")
    return SweepSpec(path.name, base, variants, fixed, grid, zipped, tune)


def _base(value: Any, path: Path) -> ArmExperimentConfig:
    """The base config: a table, a file beside the sweep file or here, or a shipped name."""
    if isinstance(value, Mapping):
        return from_mapping(ArmExperimentConfig, value, "base")
    if not isinstance(value, str) or not value:
        raise ConfigError(f"base must be an experiment name or a file path, got {value!r}")
    found = experiment_file(value, path)
    if "robot" not in load_toml(found):
        raise ConfigError(f"base {value!r}: {found.name} is not an arm comparison (no [robot])")
    return load_config(found)


def _variants(value: Any, base: ArmExperimentConfig) -> tuple[str, ...]:
    """``variants``: a list of names, ``"all"``, or absent (the base's)."""
    if value is None:
        return base.variants
    if value == "all":
        return tuple(all_variants())
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise ConfigError(f'variants must be a non-empty list of names or "all", got {value!r}')
    if len(set(value)) != len(value):
        raise ConfigError(f"variants must not repeat, got {value}")
    for name in value:
        check_variant(name)
    return tuple(value)


def _table(data: Mapping[str, Any], section: str, lists: bool) -> dict[str, Any]:
    """``[section]`` as dotted key → value."""
    table = data.get(section, {})
    if not isinstance(table, Mapping):
        raise ConfigError(f"[{section}] must be a table of dotted keys")
    return flatten(table, lists=lists)


def _axes(data: Mapping[str, Any], section: str) -> dict[str, list[Any]]:
    """``[grid]`` or ``[zip]``: dotted key → non-empty list."""
    axes = _table(data, section, lists=True)
    if section in data and not axes:
        raise ConfigError(f"[{section}] is empty: give at least one KEY = [values] or remove it")
    for key, values in axes.items():
        if not isinstance(values, list):
            raise ConfigError(f"[{section}] {key} must be a list of values, got {values!r}")
        if not values:
            raise ConfigError(f"[{section}] {key} is an empty list: give at least one value")
    return axes


def check_auto_tuning(auto: bool, keys: tuple[str, ...]) -> None:
    """Refuse to set a key that ``tuning.auto`` (when on) replaces: the sweep would be void."""
    if not auto:
        return
    for key in keys:
        if key in TUNED_BY_AUTO:
            raise ConfigError(
                f"{key} is derived from the arm when tuning.auto = true, so sweeping it "
                "changes nothing; set tuning.auto = false or sweep a tuning.* key"
            )
