"""No import circle inside ``arm_clac/``: the lower module never imports the upper one.

The graph is built from the source with :mod:`ast`, not by importing, so an import Python
happens to tolerate today (a function-level one, one under ``if TYPE_CHECKING:``) still
counts: it ties the lower module to the upper one all the same, and the next edit that
moves it to the top of the file breaks the import. The rules, each what Python itself
executes:

* Every ``import`` and ``from ... import ...`` counts, wherever it stands: module level,
  inside a function or class, under ``if TYPE_CHECKING:``. Relative imports are resolved
  against the importing module's package.
* ``import a.b.c`` is an edge to ``a.b.c`` only. Python initialises the parents ``a`` and
  ``a.b`` first, but a submodule imported by its dotted path never reads the parent's
  namespace, so a package whose ``__init__`` re-exports its submodules is no circle by
  itself.
* ``from a.b import c`` is an edge to the submodule ``a.b.c`` when there is one; otherwise
  ``c`` is a name read from ``a.b``'s namespace, and the edge goes to ``a.b`` (for a package,
  its ``__init__``), not to the submodule that happens to define ``c``: the name is only
  there once ``__init__`` has run, and ``__init__`` imports its submodules. So
  ``from arm_clac.recorder import entity_name`` inside ``recorder/arm.py`` is a circle
  (``recorder/__init__`` imports ``writer``, which imports ``arm``), and so is one anywhere
  outside the package if ``__init__`` leads back to the importer.
* A package is the node of its ``__init__.py``; imports of modules outside ``arm_clac`` are
  dropped.

A circle is a strongly connected component of more than one module; the test names cycles
through every module of each, with the file and line of every import on them.
"""

from __future__ import annotations

import ast
import itertools
from collections.abc import Mapping, Set
from pathlib import Path

import arm_clac

PACKAGE_DIR = Path(arm_clac.__file__).resolve().parent

Graph = dict[str, dict[str, int]]
"""Module → {imported module: line of the first such import}."""


def module_names(root: Path, package: str) -> dict[str, Path]:
    """Dotted name → file of every module under ``root`` (a package: its ``__init__.py``)."""
    names: dict[str, Path] = {}
    for path in sorted(root.rglob("*.py")):
        parts = path.relative_to(root).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        names[".".join((package, *parts))] = path
    return names


def _imported(node: ast.AST, here: str, is_package: bool, known: Set[str]) -> list[str]:
    """The modules of ``known`` that the import statement ``node`` in ``here`` imports."""
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names if alias.name in known]
    if not isinstance(node, ast.ImportFrom):
        return []
    if node.level:
        # The package ``from . import`` is relative to: the module's own package, or the
        # package itself for an __init__; each further dot goes one package up.
        parts = here.split(".")
        base = parts if is_package else parts[:-1]
        base = base[: len(base) - (node.level - 1)]
        source = ".".join([*base, *([node.module] if node.module else [])])
    else:
        source = node.module or ""
    found = []
    for alias in node.names:
        submodule = f"{source}.{alias.name}"
        if submodule in known:
            found.append(submodule)
        elif source in known:
            found.append(source)
    return found


def import_graph(modules: Mapping[str, Path]) -> Graph:
    """The import graph of ``modules`` (dotted name → file), by the rules of the docstring."""
    graph: Graph = {}
    known = set(modules)
    for name, path in modules.items():
        edges: dict[str, int] = {}
        tree = ast.parse(path.read_text(), filename=str(path))
        is_package = path.name == "__init__.py"
        for node in ast.walk(tree):
            for target in _imported(node, name, is_package, known):
                if target != name:
                    line = getattr(node, "lineno", 0)
                    edges[target] = min(edges.get(target, line), line)
        graph[name] = edges
    return graph


def strongly_connected(graph: Graph) -> list[list[str]]:
    """The strongly connected components of ``graph`` (Tarjan), each sorted, in name order."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, {}):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            components.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(components)


def shortest_cycle(graph: Graph, component: list[str], start: str) -> list[str]:
    """A shortest cycle through ``start`` inside ``component`` (``start`` first and last)."""
    members = set(component)
    parent: dict[str, str] = {}
    frontier = [start]
    while frontier:
        following = []
        for v in frontier:
            for w in sorted(graph[v]):
                if w == start:
                    path = [v]
                    while path[-1] != start:
                        path.append(parent[path[-1]])
                    return [*reversed(path), start]
                if w in members and w not in parent:
                    parent[w] = v
                    following.append(w)
        frontier = following
    raise ValueError(f"{start} is on no cycle inside {component}")


def circles(graph: Graph, modules: Mapping[str, Path], root: Path) -> list[str]:
    """One line per import circle, ``a (a.py:12) -> b (b.py:3) -> a``, files under ``root``.

    Every module of a strongly connected component is on at least one of the lines: a
    shortest cycle through its first module, then through the first one not yet named.
    """
    found = []
    for component in strongly_connected(graph):
        named: set[str] = set()
        for start in component if len(component) > 1 else ():
            if start in named:
                continue
            cycle = shortest_cycle(graph, component, start)
            named.update(cycle)
            steps = [
                f"{v} ({modules[v].relative_to(root).as_posix()}:{graph[v][w]})"
                for v, w in itertools.pairwise(cycle)
            ]
            found.append(" -> ".join([*steps, cycle[-1]]))
    return found


def test_no_import_circle_in_the_package() -> None:
    modules = module_names(PACKAGE_DIR, "arm_clac")
    found = circles(import_graph(modules), modules, PACKAGE_DIR.parent)
    assert not found, "import circles in arm_clac/:\n" + "\n".join(found)


def _write(root: Path, files: Mapping[str, str]) -> dict[str, Path]:
    for relative, text in files.items():
        path = root / "pkg" / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return module_names(root / "pkg", "pkg")


def test_the_rules_find_each_kind_of_circle(tmp_path: Path) -> None:
    # The checker itself, on a made-up package with one circle of each kind the rules name.
    modules = _write(
        tmp_path,
        {
            "__init__.py": "",
            # A function-level import back up, as recorder/arm.py had.
            "low.py": "def f():\n    from pkg.high import g\n",
            "high.py": "from pkg.low import f\n",
            # An import under TYPE_CHECKING, as robot/crosscheck.py had.
            "typed.py": "import typing\nif typing.TYPE_CHECKING:\n    from .user import U\n",
            "user.py": "from . import typed\n",
            # A name read through a package whose __init__ imports the reader.
            "sub/__init__.py": "from pkg.sub.a import name\nfrom pkg.sub.b import other\n",
            "sub/a.py": "name = 1\n",
            "sub/b.py": "from pkg.sub import name\nother = name\n",
            # No circles: the dotted path to a sibling, and a relative import of a sibling.
            "ok/__init__.py": "from pkg.ok.x import x\n",
            "ok/x.py": "import pkg.ok.y\nfrom .z import z\nx = 1\n",
            "ok/y.py": "",
            "ok/z.py": "z = 1\n",
        },
    )
    graph = import_graph(modules)
    assert graph["pkg.user"] == {"pkg.typed": 1}
    assert graph["pkg.ok.x"] == {"pkg.ok.y": 1, "pkg.ok.z": 2}
    found = circles(graph, modules, tmp_path)
    assert [line.split(" ")[0] for line in found] == ["pkg.high", "pkg.sub", "pkg.typed"]
    assert found[0] == "pkg.high (pkg/high.py:1) -> pkg.low (pkg/low.py:2) -> pkg.high"
