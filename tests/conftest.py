"""Fixtures shared by the test modules."""

from __future__ import annotations

import signal
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import pytest

from arm_clac import plugins


@pytest.fixture(autouse=True)
def sigint_as_from_a_terminal() -> Iterator[None]:
    """Every test runs with Python's own SIGINT handler, as when started from a terminal.

    A suite started in the background (``pytest &`` in a script, some CI runners) inherits
    SIGINT ignored, and so would every process it starts (an ignored signal survives
    ``exec``): the tests of Ctrl-C, and the viewer they stop with SIGINT, would then test
    something else (measured: 4 tests failed so, each passes with this fixture).
    """
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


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
