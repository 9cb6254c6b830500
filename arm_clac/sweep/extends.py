"""``extends``: a sweep file that starts from another sweep file and changes some of it.

``extends = "study_case_a.toml"`` (a path relative to the sweep file or the working
folder, or a shipped experiment) reads that file first — itself perhaps extending another
— and lays this file's keys over it:

- ``base``, ``variants``, ``plugins``: this file's value, when it gives one, replaces the
  other's;
- ``[set]`` and ``[grid]``: merged key by key; a dotted key this file gives in ``[set]``,
  ``[grid]`` or ``[zip]`` is dropped from every section of the other file, so this file
  may move a key from one section to another;
- ``[zip]``: this file's ``[zip]``, when it has one, replaces the other's whole (its lists
  are paired element by element, so a partial merge would rarely keep one length);
- ``[tune]``: merged key by key; ``metric`` and ``objectives`` replace each other, as do
  ``trials`` and ``trials_per_dimension``; ``[tune.space.VARIANT]`` replaces that
  variant's table whole.

The result is an ordinary sweep file's data, validated as one
(:func:`arm_clac.sweep.spec.parse_sweep`). A sweep writes it resolved (``sweep.toml``), so
its output folder does not depend on the files it came from.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from arm_clac.config import load_toml
from arm_clac.errors import ConfigError
from arm_clac.paths import experiment_file

KEYED = ("set", "grid", "zip")
"""The sections whose dotted keys this file may move between."""

EXCLUSIVE = (("metric", "objectives"), ("trials", "trials_per_dimension"))
"""Pairs of ``[tune]`` keys of which a file gives one: each replaces the other."""


def resolve_extends(data: Mapping[str, Any], path: Path) -> dict[str, Any]:
    """The sweep file ``data`` read from ``path`` with its ``extends`` chain laid out.

    Raises:
        ConfigError: An ``extends`` that is not a string, names no file, or closes a
            cycle (one line naming the files).
    """
    return _resolve(dict(data), path, (path.resolve(),))


def _resolve(data: dict[str, Any], path: Path, chain: tuple[Path, ...]) -> dict[str, Any]:
    if "extends" not in data:
        return data
    value = data.pop("extends")
    if not isinstance(value, str) or not value:
        raise ConfigError(f"extends must name a sweep file, got {value!r}")
    found = experiment_file(value, path)
    if found.resolve() in chain:
        names = " → ".join(p.name for p in (*chain, found))
        raise ConfigError(f"extends closes a cycle: {names}")
    try:
        parent = _resolve(load_toml(found), found, (*chain, found.resolve()))
    except ConfigError as exc:
        raise ConfigError(f"extends {value!r}: {exc}") from None
    return merge(_anchored(parent, found), data)


def _anchored(parent: dict[str, Any], found: Path) -> dict[str, Any]:
    """The parent with a ``base`` file beside it named by its full path (as it meant it)."""
    base = parent.get("base")
    if isinstance(base, str) and (found.parent / base).is_file():
        return {**parent, "base": str((found.parent / base).resolve())}
    return parent


def merge(parent: Mapping[str, Any], child: Mapping[str, Any]) -> dict[str, Any]:
    """``child`` laid over ``parent`` by the rules of this module (neither is changed)."""
    out = {k: v for k, v in parent.items() if k not in (*KEYED, "tune")}
    out.update({k: v for k, v in child.items() if k not in (*KEYED, "tune")})
    moved = {key for section in KEYED for key in _dotted(child, section)}
    for section in KEYED:
        kept = {k: v for k, v in _dotted(parent, section).items() if k not in moved}
        if section == "zip" and section in child:
            kept = {}
        merged = {**kept, **_dotted(child, section)}
        if merged:
            out[section] = merged
    if "tune" in parent or "tune" in child:
        out["tune"] = _merge_tune(_table(parent, "tune"), _table(child, "tune"))
    return out


def _merge_tune(parent: Mapping[str, Any], child: Mapping[str, Any]) -> dict[str, Any]:
    out = {k: v for k, v in parent.items() if k != "space"}
    for pair in EXCLUSIVE:
        if any(k in child for k in pair):
            for k in pair:
                out.pop(k, None)
    out.update({k: v for k, v in child.items() if k != "space"})
    space = {**_table(parent, "space"), **_table(child, "space")}
    if space:
        out["space"] = space
    return out


def _table(data: Mapping[str, Any], section: str) -> Mapping[str, Any]:
    table = data.get(section, {})
    if not isinstance(table, Mapping):
        raise ConfigError(f"[{section}] must be a table")
    return table


def flatten(table: Mapping[str, Any], prefix: str = "", lists: bool = False) -> dict[str, Any]:
    """Nested tables → dotted keys. With ``lists``, stop at the first list (a grid axis)."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        dotted = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, Mapping) and (lists or value):
            out.update(flatten(value, dotted, lists))
        else:
            out[dotted] = value
    return out


def _dotted(data: Mapping[str, Any], section: str) -> dict[str, Any]:
    """``[section]`` as dotted key → value (as :mod:`arm_clac.sweep.spec` reads it)."""
    return flatten(_table(data, section), lists=section != "set")
