"""Plugins: user modules imported before a config is validated, so they can register components.

A plugin is a Python module whose import registers memories (``register_memory``), laws
(``register_law``), regressors, reference kinds (``register_reference``) or anything else
a config names. Three ways to load one, all before the config that uses it is read:

- the config key ``plugins = ["my_memories.constant"]`` (top level of an arm comparison
  or of a sweep file), kept in the resolved ``config.toml``, so every sweep worker, forked
  or Ray, imports the same modules before it reads its run's config;
- the CLI option ``--plugin MODULE`` (repeatable), added to the config's list;
- an installed distribution's entry point in the group :data:`ENTRY_POINT_GROUP`
  (``[project.entry-points."arm_clac.plugins"] mine = "my_pkg.memories"``), loaded once per
  process, the first time any plugin list is loaded.

Module names are looked up on ``sys.path`` with the current folder first (as
``python -m`` does). A module that does not import is a :class:`~arm_clac.errors.ConfigError`
naming it (one line, exit status 2 from the CLI). The folders the plugins were found in
(:func:`search_path`) go with a sweep's run to a Ray worker, which puts them on its
``sys.path`` before importing them (on a cluster they must exist on every node).
"""

from __future__ import annotations

import contextlib
import importlib
import os
import sys
from collections.abc import Iterable, Iterator, Sequence
from importlib import metadata
from pathlib import Path

from arm_clac.errors import ConfigError

ENTRY_POINT_GROUP = "arm_clac.plugins"
"""The entry-point group through which an installed package registers its components."""

_entry_points_loaded = False
_search_path: list[str] = []


def check_plugin_list(value: object, where: str) -> tuple[str, ...]:
    """``value`` as a tuple of module names, or a ConfigError naming ``where``."""
    if isinstance(value, str) or not isinstance(value, Sequence):
        raise ConfigError(f"{where} must be a list of module names, got {value!r}")
    for name in value:
        if not isinstance(name, str) or not all(p.isidentifier() for p in name.split(".")):
            raise ConfigError(f"{where} must be a list of module names (a.b.c), got {name!r}")
    return tuple(value)


def load_plugins(modules: Iterable[str], where: str = "plugins") -> None:
    """Import the installed entry points (once), then each of ``modules`` (each once).

    Raises:
        ConfigError: a module or an entry point that does not import (naming it, and
            ``where``: the key or flag that named it).
    """
    load_entry_points()
    for name in modules:
        if name in sys.modules:
            continue
        with _current_folder_on_path():
            module = _import(name, f"{where}: cannot import {name!r}")
        _remember_root(name, getattr(module, "__file__", None))


def load_entry_points() -> None:
    """Load every entry point of :data:`ENTRY_POINT_GROUP` the first time this is called."""
    global _entry_points_loaded
    if _entry_points_loaded:
        return
    _entry_points_loaded = True
    for point in metadata.entry_points(group=ENTRY_POINT_GROUP):
        try:
            point.load()
        except Exception as exc:  # a broken plugin package: one line naming it
            raise ConfigError(
                f"entry point {point.name!r} of {ENTRY_POINT_GROUP} ({point.value}): "
                f"cannot import: {first_line(exc)}"
            ) from None


def search_path() -> list[str]:
    """The folders the plugins of this process were imported from (for remote workers)."""
    return list(_search_path)


def extend_path(folders: Iterable[str]) -> None:
    """Put ``folders`` (a driver's :func:`search_path`) on ``sys.path``, if not there yet."""
    for folder in folders:
        if folder not in sys.path:
            sys.path.append(folder)


def _import(name: str, message: str) -> object:
    try:
        return importlib.import_module(name)
    except Exception as exc:  # ImportError, or the module raised: one line naming it
        raise ConfigError(f"{message}: {first_line(exc)}") from None


def first_line(exc: BaseException) -> str:
    """``Type: the first line of its message`` (a one-line error naming what was raised)."""
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


@contextlib.contextmanager
def _current_folder_on_path() -> Iterator[None]:
    """``sys.path`` with the current folder first, for the duration of an import."""
    here = os.getcwd()
    added = here not in sys.path and "" not in sys.path
    if added:
        sys.path.insert(0, here)
    try:
        yield
    finally:
        if added:
            sys.path.remove(here)


def _remember_root(name: str, file: str | None) -> None:
    """Keep the folder on ``sys.path`` that holds the top-level package of ``name``."""
    if file is None:
        return
    path = Path(file).resolve()
    depth = name.count(".") + (1 if path.name == "__init__.py" else 0)
    root = str(path.parents[depth])
    if root not in _search_path:
        _search_path.append(root)
    if root not in sys.path:  # imported from the current folder: keep it importable
        sys.path.append(root)
