"""Every config table and key as Markdown, read from the config dataclasses.

A config is a tree of frozen dataclasses (:mod:`arm_clac.config`); each documents its fields
in a Google-style ``Attributes:`` section. :func:`tables` walks the tree from a root class
(:class:`~arm_clac.comparison.ArmExperimentConfig`, Case B's, Case C's): a field whose type
is a dataclass is a sub-table, a tuple of dataclasses an array of tables, and the open
tables (``[estimator.NAME]``, ``[adaptive_law.NAME]``, ``[reference.KIND]``) list every
registered component's settings class. Each key gets its TOML type, its default (the
value in the default config, so a nested table shows the defaults of its parent) and the
meaning from the docstring. A key without a docstring entry, or an entry naming no key,
raises :class:`~arm_clac.errors.ArmClacError`: the reference cannot miss a key.
"""

from __future__ import annotations

import dataclasses
import inspect
import re
import types
import typing
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

from arm_clac.config import field_default
from arm_clac.errors import ArmClacError


@dataclass(frozen=True)
class Key:
    """One key of a table: its name, TOML type, default (as text) and meaning."""

    name: str
    type: str
    default: str
    meaning: str


@dataclass(frozen=True)
class Table:
    """One TOML table: its dotted name (``""``: the top level), summary and keys."""

    name: str
    summary: str
    keys: tuple[Key, ...]
    array: bool = False


def attribute_docs(cls: type) -> dict[str, str]:
    """Field name → its entry in the ``Attributes:`` sections of ``cls`` and its bases."""
    found: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        doc = inspect.cleandoc(klass.__dict__.get("__doc__") or "")
        found.update(_attributes(doc))
    return found


def _attributes(doc: str) -> dict[str, str]:
    """Parse a Google-style ``Attributes:`` section (entries indented 4, text beyond)."""
    out: dict[str, str] = {}
    inside, name = False, ""
    for line in doc.splitlines():
        if line.strip() == "Attributes:":
            inside = True
            continue
        if not inside:
            continue
        if line and not line.startswith(" "):
            inside = False  # the next section
            continue
        entry = re.match(r"^ {4}(\w+)(?: \(.*?\))?: ?(.*)$", line)
        if entry:
            name = entry.group(1)
            out[name] = entry.group(2).strip()
        elif line.startswith("      ") and name:
            out[name] += " " + line.strip()
    return out


def _summary(cls: type) -> str:
    """The first paragraph of the class docstring, on one line."""
    doc = inspect.cleandoc(cls.__doc__ or "")
    return markdown(" ".join(doc.split("\n\n")[0].split()))


def markdown(text: str) -> str:
    """Docstring markup as Markdown for a table cell.

    ````code```` becomes ```code```, ``:mod:`a.b``` becomes ```a.b```, and ``<``, ``>``
    outside code spans become entities (``runs/<experiment>`` is not an HTML tag).
    """
    text = re.sub(r":\w+:`~?([^`]+)`", r"`\1`", text)
    text = re.sub(r"``([^`]+)``", r"`\1`", text)
    parts = text.split("`")
    for i in range(0, len(parts), 2):  # the even parts lie outside code spans
        parts[i] = parts[i].replace("<", "&lt;").replace(">", "&gt;")
    return "`".join(parts)


def type_name(tp: Any) -> str:
    """A TOML-minded name of a field's annotation (``float``, ``array of str``, ``"a" | "b"``)."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        names = [type_name(a) for a in args if a is not type(None)]
        return " | ".join(names) + (" (optional)" if type(None) in args else "")
    if origin is typing.Literal:
        return " | ".join(f'"{a}"' if isinstance(a, str) else str(a) for a in args)
    if origin in (tuple, list):
        inner = [a for a in args if a is not Ellipsis]
        if origin is tuple and len(args) > 1 and args[1] is not Ellipsis:
            return f"array of {len(args)} " + type_name(args[0])
        return "array of " + (type_name(inner[0]) if inner else "values")
    if origin in (dict, Mapping) or tp is dict:
        return "table of " + (type_name(args[1]) if len(args) == 2 else "values")
    if tp is Any:
        return "any"
    return getattr(tp, "__name__", str(tp))


def toml_text(value: Any) -> str:
    """A default value as it would be written in TOML (``unset`` for None)."""
    if value is None:
        return "unset"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, tuple | list):
        return "[" + ", ".join(toml_text(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k} = {toml_text(v)}" for k, v in value.items()) + "}"
    return repr(value)


OpenTables = Mapping[tuple[type, str], Callable[[], Mapping[str, type]]]


def open_tables() -> dict[tuple[type, str], Callable[[], Mapping[str, type]]]:
    """The fields that hold one table per registered component, and their registries."""
    from arm_clac.laws import LAWS, AdaptiveLawConfig
    from arm_clac.memory import MEMORIES
    from arm_clac.reference import ReferenceConfig
    from arm_clac.reference.base import REFERENCES
    from arm_clac.variants import EstimatorConfig

    return {
        (EstimatorConfig, "memories"): lambda: {n: m.Config for n, m in sorted(MEMORIES.items())},
        (AdaptiveLawConfig, "laws"): lambda: {
            n: law.Table for n, law in sorted(LAWS.items()) if law.Table is not None
        },
        (ReferenceConfig, "kinds"): lambda: {n: k.Config for n, k in sorted(REFERENCES.items())},
    }


def _dataclass_in(tp: Any) -> tuple[type | None, bool]:
    """The dataclass a field's annotation holds (or None) and whether it is an array of it."""
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        return tp, False
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        for arg in args:
            found = _dataclass_in(arg)
            if found[0] is not None:
                return found
    if origin is tuple and args and dataclasses.is_dataclass(args[0]):
        return typing.cast(type, args[0]), True
    return None, False


def tables(
    cls: type, name: str = "", default: Any = None, opened: OpenTables | None = None
) -> Iterator[Table]:
    """Every table of the config class ``cls`` (named ``name``), depth first.

    Args:
        cls: A config dataclass.
        name: Its dotted table name (``""`` for a root).
        default: The instance whose values are the defaults (None: ``cls()``, or the
            class defaults of a table that has no default instance).
        opened: The open tables (default: :func:`open_tables`).

    Raises:
        ArmClacError: a key without a docstring entry, or an entry that names no key.
    """
    opened = open_tables() if opened is None else opened
    if default is None:
        try:
            default = cls()
        except TypeError:  # a table whose keys are required (e.g. one sinusoid)
            default = None
    docs = attribute_docs(cls)
    hints = typing.get_type_hints(cls)
    fields = [f for f in dataclasses.fields(cls) if f.init]
    where = f"[{name}]" if name else f"the top level of {cls.__name__}"
    missing = [f.name for f in fields if not docs.get(f.name)]
    if missing:
        raise ArmClacError(
            f"{cls.__module__}.{cls.__name__}: key {missing[0]!r} of {where} has no entry in "
            "the class docstring's Attributes: section (every config key must say what it means)"
        )
    stale = sorted(set(docs) - {f.name for f in fields})
    if stale:
        raise ArmClacError(
            f"{cls.__module__}.{cls.__name__}: the Attributes: entry {stale[0]!r} names no key "
            f"of {where}"
        )
    keys: list[Key] = []
    below: list[Iterator[Table]] = []
    for f in fields:
        value = getattr(default, f.name) if default is not None else field_default(f)
        dotted = f"{name}.{f.name}" if name else f.name
        registry = opened.get((cls, f.name))
        if registry is not None:
            for sub, sub_cls in registry().items():
                sub_default = value.get(sub) if isinstance(value, Mapping) else None
                below.append(tables(sub_cls, f"{name}.{sub}", sub_default, opened))
            continue
        inner, array = _dataclass_in(hints[f.name])
        if inner is not None and not array:
            below.append(tables(inner, dotted, value, opened))
            continue
        if inner is not None:
            below.append(_array_tables(inner, dotted, opened))
            text = f"array of `[[{dotted}]]` tables (below)"
        else:
            text = type_name(hints[f.name])
        keys.append(Key(f.name, text, toml_text(value), markdown(docs[f.name])))
    yield Table(name, _summary(cls), tuple(keys))
    for iterator in below:
        yield from iterator


def _array_tables(cls: type, name: str, opened: OpenTables) -> Iterator[Table]:
    """The tables of an array of tables ``[[name]]``."""
    for table in tables(cls, name, None, opened):
        yield dataclasses.replace(table, array=table.name == name) if table.name == name else table


def table_section(table: Table, level: str = "###") -> list[str]:
    """One table as a Markdown heading, its summary and a row per key."""
    title = f"[[{table.name}]]" if table.array else f"[{table.name}]" if table.name else "top level"
    lines = [f"{level} `{title}`" if table.name else f"{level} Top-level keys", "", table.summary]
    if not table.keys:
        return [*lines, "", "Only sub-tables (below).", ""]
    lines += ["", "| key | type | default | meaning |", "|---|---|---|---|"]
    for key in table.keys:
        cells = [f"`{key.name}`", key.type, f"`{key.default}`", key.meaning]
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return [*lines, ""]


ROOTS: tuple[tuple[str, str, str], ...] = (
    (
        "Arm comparisons",
        "arm_clac.comparison:ArmExperimentConfig",
        "`arm-clac case-a`, `compare`, `run` on a comparison file, `sweep` (its `base`), "
        "`arm_clac.env.load`; e.g. `experiments/case_a.toml`.",
    ),
    (
        "Case B",
        "arm_clac.cases.case_b.config:CaseBConfig",
        "`arm-clac case-b`, `experiments/case_b.toml`.",
    ),
    (
        "Case C",
        "arm_clac.cases.case_c.config:CaseCConfig",
        "`arm-clac case-c`, `experiments/case_c.toml`.",
    ),
)
"""The root config classes: a title, ``module:Class`` and who reads it."""


def settings_page() -> str:
    """The page ``reference/config.md``: every table and key of every root config.

    Raises:
        ArmClacError: a key without a docstring entry (naming the class and the key).
    """
    import importlib

    lines = [
        "# Configuration",
        "",
        "Generated from the config dataclasses when the site is built: every TOML table and",
        "key, its type, its default and what it means (the field's entry in its class's",
        "docstring). `--set KEY=VALUE` and the sweep file's `[set]`/`[grid]`/`[zip]` take the",
        "same dotted keys. A key that no component reads is refused with one line naming it.",
        "",
    ]
    for title, target, readers in ROOTS:
        module, _, attr = target.partition(":")
        cls = getattr(importlib.import_module(module), attr)
        lines += [f"## {title}", "", f"Read by {readers}", ""]
        for table in tables(cls):
            lines += table_section(table)
    return "\n".join(lines)
