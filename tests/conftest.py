"""Fixtures shared by the test modules."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import pytest

from arm_clac import plugins


@dataclass
class PluginSandbox:
    """What a test's user plugins leave behind, removed at its end (see :func:`plugin_sandbox`)."""

    packages: list[str] = field(default_factory=list)
    entries: list[tuple[dict[str, Any], str]] = field(default_factory=list)

    def forget(self, package: str, registry: dict[str, Any], *names: str) -> None:
        """At the end, drop ``package``'s modules and ``names`` from ``registry``."""
        self.packages.append(package)
        self.entries += [(registry, name) for name in names]


@pytest.fixture
def plugin_sandbox(monkeypatch: pytest.MonkeyPatch) -> Iterator[PluginSandbox]:
    """A test starts with no plugin loaded and leaves none behind (modules, names, sys.path)."""
    monkeypatch.setattr(plugins, "_entry_points_loaded", False)
    monkeypatch.setattr(plugins, "_search_path", [])
    path = list(sys.path)
    box = PluginSandbox()
    yield box
    for registry, name in box.entries:
        registry.pop(name, None)
    for package in box.packages:
        for module in [m for m in sys.modules if m == package or m.startswith(f"{package}.")]:
            del sys.modules[module]
    sys.path[:] = path
