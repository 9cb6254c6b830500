"""Typed, validated configuration: checks for single values and TOML → frozen dataclasses.

Every experiment setting is a frozen dataclass whose ``__post_init__`` validates its
fields with the ``check_*`` helpers below, so a bad value raises
:class:`~arm_clac.errors.ConfigError` naming the field and the valid range, whether it
came from a keyword argument, a CLI flag or a TOML file.

:func:`from_mapping` builds such a dataclass from a (TOML) mapping: unknown keys and wrong
types are refused with the dotted path of the offending key.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import tomllib
import types
import typing
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

from arm_clac.errors import ConfigError

T = TypeVar("T")


def check_settings(component: str, settings: Any, cls: type) -> None:
    """Require ``settings`` to be an instance of ``cls`` (a component's settings dataclass)."""
    if not isinstance(settings, cls):
        raise ConfigError(f"the {component} takes a {cls.__name__}, got {type(settings).__name__}")


def check_positive(name: str, value: float) -> None:
    """Require a finite ``value > 0``."""
    if not _is_number(value) or not math.isfinite(value) or value <= 0:
        raise ConfigError(f"{name} must be a finite number > 0, got {value!r}")


def check_nonnegative(name: str, value: float) -> None:
    """Require a finite ``value >= 0``."""
    if not _is_number(value) or not math.isfinite(value) or value < 0:
        raise ConfigError(f"{name} must be a finite number >= 0, got {value!r}")


def check_finite(name: str, value: float) -> None:
    """Require a finite number."""
    if not _is_number(value) or not math.isfinite(value):
        raise ConfigError(f"{name} must be a finite number, got {value!r}")


def check_choice(name: str, value: str, choices: Iterable[str]) -> None:
    """Require ``value`` to be one of ``choices``."""
    allowed = sorted(choices)
    if value not in allowed:
        raise ConfigError(f"unknown {name} {value!r}; choose one of: {', '.join(allowed)}")


MAX_STEPS = 20_000_000
"""Most control periods one run may have (5.5 h at 1 kHz): its trace is preallocated."""


def check_steps(duration: float, dt: float) -> None:
    """Refuse a run of more than :data:`MAX_STEPS` periods (its trace would not fit)."""
    steps = duration / dt
    if not steps <= MAX_STEPS:
        raise ConfigError(
            f"duration/dt = {steps:.3g} control periods; at most {MAX_STEPS:g} per run "
            f"(the trace is preallocated): shorten duration or lengthen dt"
        )


def check_int_range(name: str, value: int, low: int, high: int | None = None) -> None:
    """Require an integer ``low <= value <= high`` (``high=None``: no upper bound)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{name} must be an integer, got {value!r}")
    if value < low or (high is not None and value > high):
        upper = "∞" if high is None else str(high)
        raise ConfigError(f"{name} must be in [{low}, {upper}], got {value}")


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file, turning a missing file or a syntax error into :class:`ConfigError`."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{p}: no such config file")
    try:
        with p.open("rb") as f:
            return tomllib.load(f)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: malformed TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{p}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read: {exc.strerror}") from None


def from_mapping(cls: type[T], data: Mapping[str, Any], where: str = "") -> T:
    """Build the frozen dataclass ``cls`` from ``data``, checking keys and types.

    Args:
        cls: A dataclass type. Nested dataclass fields are built recursively from tables.
        data: The mapping (e.g. a parsed TOML table).
        where: Dotted prefix for error messages (e.g. ``"case_a.toml: controller"``).

    Returns:
        The dataclass instance; its own ``__post_init__`` then validates the values.

    Raises:
        ConfigError: an unknown key, a value of the wrong type, or an invalid value.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where or cls.__name__}: expected a table, got {type(data).__name__}")
    custom = getattr(cls, "from_table", None)
    if custom is not None:  # a table whose keys are not fixed (e.g. one sub-table per memory)
        return custom(data, where or cls.__name__)  # type: ignore[no-any-return]
    return from_fields(cls, data, where)


def from_fields(cls: type[T], data: Mapping[str, Any], where: str = "") -> T:
    """:func:`from_mapping` by ``cls``'s fields alone (what a ``from_table`` may call)."""
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}  # type: ignore[arg-type]
    unknown = sorted(set(data) - set(fields))
    if unknown:
        prefix = f"{where}." if where else ""
        raise ConfigError(
            f"unknown key '{prefix}{unknown[0]}'; allowed keys: {', '.join(sorted(fields))}"
        )
    kwargs = {}
    for key, value in data.items():
        path = f"{where}.{key}" if where else key
        default = field_default(fields[key])
        if dataclasses.is_dataclass(default) and isinstance(value, Mapping):
            # A partial table keeps the other keys of this field's own default (e.g. Case B's
            # law gains), not those of the nested class.
            value = {**to_mapping(default), **value}
        kwargs[key] = _convert(hints[key], value, path)
    try:
        return cls(**kwargs)
    except TypeError as exc:  # a required field is missing
        raise ConfigError(f"{where or cls.__name__}: {exc}") from None


def field_default(f: dataclasses.Field[Any]) -> Any:
    """The default value of a dataclass field (None when it has none)."""
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return None


def convert_value(tp: Any, value: Any, path: str) -> Any:
    """Convert a TOML value to the annotated type ``tp`` (for a ``from_table`` hook).

    Raises:
        ConfigError: a value of the wrong type, naming ``path``.
    """
    return _convert(tp, value, path)


def _convert(tp: Any, value: Any, path: str) -> Any:
    """Convert a TOML value to the annotated type ``tp`` or raise a ConfigError."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if dataclasses.is_dataclass(tp):
        return from_mapping(tp, value, path)  # type: ignore[arg-type]
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _convert(arg, value, path)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(errors[0] if errors else f"{path}: invalid value {value!r}")
    if origin is typing.Literal:
        if value not in args:
            raise ConfigError(
                f"unknown {path} {value!r}; choose one of: {', '.join(map(str, args))}"
            )
        return value
    if origin is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(f"{path} must be a table, got {type(value).__name__}")
        return {
            _convert(args[0], k, path): _convert(args[1], v, f"{path}.{k}")
            for k, v in value.items()
        }
    if origin in (tuple, list):
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{path} must be an array, got {type(value).__name__}")
        if origin is tuple and len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, f"{path}[{i}]") for i, v in enumerate(value))
        if origin is tuple:
            if len(value) != len(args):
                raise ConfigError(f"{path} must have {len(args)} entries, got {len(value)}")
            return tuple(
                _convert(a, v, f"{path}[{i}]")
                for i, (a, v) in enumerate(zip(args, value, strict=True))
            )
        return [_convert(args[0], v, f"{path}[{i}]") for i, v in enumerate(value)]
    if tp is float:
        if not _is_number(value):
            raise ConfigError(f"{path} must be a number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{path} must be an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{path} must be true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{path} must be a string, got {value!r}")
        return value
    if tp is Any:
        return value
    raise ConfigError(f"{path}: unsupported setting type {tp!r}")


def to_mapping(obj: Any) -> Any:
    """Turn a (nested) config dataclass back into plain dicts/lists (for the resolved config)."""
    if hasattr(obj, "to_table") and not isinstance(obj, type):
        return obj.to_table()
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return fields_to_mapping(obj)
    if isinstance(obj, tuple | list):
        return [to_mapping(v) for v in obj]
    if isinstance(obj, Mapping):
        return {k: to_mapping(v) for k, v in obj.items()}
    if isinstance(obj, Path):
        return str(obj)
    return obj


def fields_to_mapping(obj: Any) -> dict[str, Any]:
    """:func:`to_mapping` of a dataclass by its fields alone (what a ``to_table`` may call)."""
    return {f.name: to_mapping(getattr(obj, f.name)) for f in dataclasses.fields(obj)}


def dump_toml(data: Mapping[str, Any]) -> str:
    """Serialise a mapping of scalars, arrays and tables to TOML (for the resolved config).

    ``None`` values are written as comments since TOML has no null.
    """
    lines: list[str] = []
    _dump_table(data, [], lines)
    return "\n".join(lines).strip() + "\n"


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, Mapping):  # a table inside an array (e.g. scenario.disturbance.sinusoids)
        items = (f"{k} = {_toml_value(x)}" for k, x in v.items() if x is not None)
        return "{" + ", ".join(items) + "}"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _dump_table(data: Mapping[str, Any], prefix: list[str], lines: list[str]) -> None:
    scalars = {k: v for k, v in data.items() if not isinstance(v, Mapping)}
    tables = {k: v for k, v in data.items() if isinstance(v, Mapping)}
    if prefix and scalars:
        lines.append(f"\n[{'.'.join(prefix)}]")
    for k, v in scalars.items():
        lines.append(f"# {k} = (unset)" if v is None else f"{k} = {_toml_value(v)}")
    for k, v in tables.items():
        _dump_table(v, [*prefix, k], lines)


def _parse_toml_value(text: str) -> Any:
    """A ``--set`` value: a TOML literal (number, bool, array, quoted string) or a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_assignments(assignments: Sequence[str]) -> dict[str, Any]:
    """``--set KEY=VALUE`` items as ``{dotted KEY: value}``, in order (a later KEY wins).

    Raises:
        ConfigError: an assignment without ``=`` or with an empty key part.
    """
    out: dict[str, Any] = {}
    for item in assignments:
        key, sep, value = item.partition("=")
        if not sep or not all(key.strip().split(".")):
            raise ConfigError(f"--set expects KEY=VALUE with a dotted KEY, got {item!r}")
        out[key.strip()] = _parse_toml_value(value.strip())
    return out


def apply_overrides(data: dict[str, Any], assignments: Sequence[str]) -> dict[str, Any]:
    """Return a copy of ``data`` with each ``KEY=VALUE`` (dotted KEY) applied.

    Raises:
        ConfigError: an assignment without ``=`` or with an empty key part.
    """
    out = copy.deepcopy(data)
    for key, value in parse_assignments(assignments).items():
        set_dotted(out, key, value, "--set")
    return out


def set_dotted(data: dict[str, Any], key: str, value: Any, where: str) -> None:
    """Set the dotted ``key`` (``"simulation.duration"``) of the nested mapping ``data``.

    Missing tables on the way are created. ``where`` names the source in errors
    (``"--set"``, ``"sweep.toml: [grid]"``).

    Raises:
        ConfigError: an empty part of ``key``, or a part that is not a table.
    """
    parts = key.split(".")
    if not all(parts):
        raise ConfigError(f"{where} {key!r}: not a dotted key (empty part)")
    table = data
    for part in parts[:-1]:
        nxt = table.setdefault(part, {})
        if not isinstance(nxt, dict):
            raise ConfigError(f"{where} {key}: {part!r} is not a table")
        table = nxt
    table[parts[-1]] = value
