"""Compiled kernels: one decorator for every per-period step, and their composition.

Every piece of per-period arithmetic (a memory's forgetting, a law's update, a filter, the
controller's torque) is written once, as a function over NumPy arrays decorated with
:func:`kernel` (Numba's ``njit``, cached on disk). The Python classes call their kernel; the
closed loop calls a few *compositions* of them (:func:`compose`), so one control period costs
three compiled calls however many components it has.

**Composition.** A template is an ordinary Python function whose free names (*slots*) are
bound to kernels by :func:`compose` (e.g. the learning step with ``memory_step`` bound to the
spectral memory's kernel). Numba cannot cache a closure over other compiled functions across
processes, so :func:`compose` writes the template's source with its slot bindings into a
small generated module in :func:`cache_dir` and compiles that module's copy, which Numba
caches like any file. The generated file's name and contents include a hash of every bound
kernel's source file and of this package's sources, so a change to either recompiles.

**Cache.** Numba's cache of these kernels lives in :func:`cache_dir` ``/numba/<key>``, one
folder per :func:`_package_fingerprint`: a hash of this package's sources, of the folder it
is installed in and of the Python, NumPy, Numba and llvmlite versions, so that installs,
versions and environments sharing one cache folder never read each other's entries (inside
it Numba keys each function's entries by its source file's path and contents, signature and
CPU). Numba names the symbols and environments of a compiled function with a per-process
counter: two processes numbered alike, one compiling a kernel that a composition written by
the other already holds, left an entry whose environment a later process shared with the
composition's, missing the constants its Python entry reads (``'descr' is NULL``). The
counter therefore starts at a random value in each process (:func:`_distinct_symbol_names`),
and an entry that fails to load or holds another signature is recompiled
(:class:`_CheckedCache`).

**Python path.** A slot may also be bound to a plain Python callable (a component without a
kernel, or a subclass that overrides a Python method the kernel would bypass:
:func:`python_overrides`). The template then runs uncompiled, calling the same kernels one by
one: same results, slower. Set ``NUMBA_DISABLE_JIT=1`` to run every kernel as Python (to
debug one with ``pdb``).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.util
import inspect
import itertools
import os
import platform
import secrets
import sys
import tempfile
import types
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal, TypeVar

import llvmlite
import numba
import numpy
from numba import config, njit
from numba.core import sigutils
from numba.core.bytecode import FunctionIdentity
from numba.core.caching import FunctionCache
from numba.core.registry import CPUDispatcher

F = TypeVar("F", bound=Callable[..., Any])

PACKAGE_DIR = Path(__file__).resolve().parent

_UID_BITS = 56
"""Width of the random start of Numba's function counter (a process compiles < 2^20)."""


def _distinct_symbol_names() -> None:
    """Start Numba's function counter at a random value, in this process and each fork.

    Numba mangles the counter's value into the names of a compiled function's symbols and
    of its environment (the constants its Python entry reads, e.g. the dtype of a returned
    array). An environment loaded from the cache is shared by name with every other entry
    naming it, so two processes that number their compilations alike write entries that a
    third process mixes up; from random starts, two processes share no number (the chance
    is ~ n² / 2^56 for n compilations).
    """
    FunctionIdentity._unique_ids = itertools.count(1 + secrets.randbits(_UID_BITS))


_distinct_symbol_names()
os.register_at_fork(after_in_child=_distinct_symbol_names)


class _CheckedCache(FunctionCache):  # type: ignore[misc]
    """Numba's cache of one function, where an entry that does not fit is recompiled.

    An entry that fails to load, or that holds another signature than the index says (two
    writers of one index may each number a new entry alike), is a miss: the function is
    compiled and the entry rewritten.
    """

    def load_overload(self, sig: Any, target_context: Any) -> Any:
        try:
            cres = super().load_overload(sig, target_context)
        except Exception:  # any entry that cannot be read is a miss, never an error
            return None
        if cres is not None and tuple(cres.signature.args) != sigutils.normalize_signature(sig)[0]:
            return None
        return cres


def kernel(fn: F, inline: Literal["never", "always"] = "never") -> F:
    """Compile ``fn`` with Numba (``njit``, no fastmath), cached on disk.

    Numba keys a cached kernel by its own file only: a kernel would keep an old copy of the
    kernels it calls from other files. The cache of these kernels is therefore a folder per
    version of this package's sources, install folder and compiler (:func:`cache_dir`
    ``/numba/<key>``, :func:`_package_fingerprint`).
    """
    saved = config.CACHE_DIR  # type: ignore[attr-defined]
    config.CACHE_DIR = str(cache_dir() / "numba" / _package_fingerprint())  # type: ignore[attr-defined]
    try:
        dispatcher: Any = njit(cache=True, inline=inline)(fn)
        if is_compiled(dispatcher):  # not under NUMBA_DISABLE_JIT=1
            dispatcher._cache = _CheckedCache(fn)
        return dispatcher  # type: ignore[no-any-return]
    finally:
        config.CACHE_DIR = saved  # type: ignore[attr-defined]


def inlined(fn: F) -> F:
    """:func:`kernel` inlined into its callers (at Numba IR level), for small helpers.

    An inlined helper is compiled as part of each caller: no call, no reference counting of
    the views it returns, and no compilation of its own per argument layout.
    """
    return kernel(fn, inline="always")


def is_compiled(fn: object) -> bool:
    """True when ``fn`` is a Numba-compiled function (not when ``NUMBA_DISABLE_JIT=1``)."""
    return isinstance(fn, CPUDispatcher)


def cache_dir() -> Path:
    """Folder of the generated composition modules (and, beside them, Numba's cache).

    ``$ARM_CLAC_CACHE_DIR``, else ``$XDG_CACHE_HOME/arm_clac`` (default ``~/.cache``), else
    a folder in the system's temporary directory when that one is not writable.
    """
    home = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "arm_clac"
    temporary = Path(tempfile.gettempdir()) / "arm_clac"
    for folder in (os.environ.get("ARM_CLAC_CACHE_DIR"), home, temporary):
        if folder:
            with contextlib.suppress(OSError):
                Path(folder).mkdir(parents=True, exist_ok=True)
            if os.access(folder, os.W_OK):
                return Path(folder)
    raise OSError("no writable folder for arm_clac's compiled kernels")


@functools.cache
def _package_fingerprint() -> str:
    """Key of the kernel cache: a hash of what the compiled code depends on.

    Every source file of arm_clac (a change anywhere recompiles), the folder it is
    installed in (a composition holds the kernels of the install that compiled it) and
    the versions of Python, NumPy, Numba and llvmlite and the machine's architecture.
    """
    digest = hashlib.sha256()
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        digest.update(path.read_bytes())
    versions = (sys.version, numpy.__version__, numba.__version__, llvmlite.__version__)
    digest.update("\n".join((str(PACKAGE_DIR), platform.machine(), *versions)).encode())
    return digest.hexdigest()[:16]


def _describe(fn: Any) -> str:
    """``module.qualname sha`` of a bound kernel (its source file's hash)."""
    py = getattr(fn, "py_func", fn)
    try:
        source = Path(inspect.getsourcefile(py) or "").read_bytes()
    except (OSError, TypeError):
        source = repr(py).encode()
    return f"{py.__module__}.{py.__qualname__} {hashlib.sha256(source).hexdigest()[:16]}"


_COMPOSED: dict[tuple[Any, ...], Callable[..., Any]] = {}


def compose(template: Callable[..., Any], **slots: Callable[..., Any]) -> Callable[..., Any]:
    """``template`` with each free name in ``slots`` bound to the given function.

    When every slot is compiled, the result is compiled (cached across processes and
    memoised per process); otherwise it is the template run as Python.

    Args:
        template: A module-level function of this package whose free names include the
            slots (see :mod:`arm_clac.period`).
        slots: Name → kernel (or Python callable).

    Returns:
        The composed function.
    """
    key = (template, *sorted(slots.items(), key=lambda kv: kv[0]))
    if key in _COMPOSED:
        return _COMPOSED[key]
    compiled = all(is_compiled(fn) for fn in slots.values())
    namespace = {k: v for k, v in template.__globals__.items() if not k.startswith("__")}
    namespace.update(slots)
    namespace["__builtins__"] = template.__globals__["__builtins__"]
    if not compiled:  # cheap, and not memoised: its slots may hold a run's objects
        return types.FunctionType(template.__code__, namespace, template.__name__)
    header = "\n".join(
        [
            f'"""Generated by arm_clac.jit.compose: {template.__module__}.{template.__name__}.',
            "",
            "Slots (bound before compilation):",
            *(f"    {name} = {_describe(fn)}" for name, fn in sorted(slots.items())),
            f"Package sources: {_package_fingerprint()}",
            '"""',
            "",
        ]
    )
    text = header + inspect.getsource(template)
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    name = f"arm_clac_composed_{template.__name__}_{digest}"
    path = cache_dir() / "compositions" / f"{name}.py"
    if not path.is_file() or path.read_text() != text:
        path.parent.mkdir(parents=True, exist_ok=True)
        staging = path.with_name(f".{path.name}.{os.getpid()}")
        staging.write_text(text)
        os.replace(staging, path)  # atomic: concurrent workers write the same text
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:  # pragma: no cover - a file we just wrote
        raise ImportError(f"cannot load the generated module {path}")
    module = importlib.util.module_from_spec(spec)
    module.__dict__.update(namespace)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    module.__dict__.update(slots)  # the template's own module may define the slot names
    fn = kernel(getattr(module, template.__name__))
    _COMPOSED[key] = fn
    return fn


def bind(fn: Callable[..., Any], *args: Any) -> Callable[..., Any]:
    """The compiled entry point of ``fn`` for the types of ``args`` (``fn`` itself when Python).

    Calling a compiled function first matches the types of its arguments against its
    compiled signatures, ~0.1 µs per argument; a loop whose every call passes arguments of
    the same types (the same arrays, or fresh arrays of the same dtype, dimension and
    layout) may call the entry point of that signature directly. ``fn`` is compiled (or
    loaded from the cache) for the types of ``args`` if needed; it is not called.
    """
    if not is_compiled(fn):
        return fn
    dispatcher: Any = fn
    signature = tuple(dispatcher.typeof_pyval(a) for a in args)
    if signature not in dispatcher.overloads:
        dispatcher.compile(signature)
    return dispatcher.overloads[signature].entry_point  # type: ignore[no-any-return]


def python_overrides(obj: object, methods: tuple[str, ...], kernel_attr: str) -> list[str]:
    """Methods of ``obj`` in ``methods`` that a class more derived than the kernel's overrides.

    A compiled loop calls ``type(obj).<kernel_attr>`` directly; a subclass that overrides one
    of ``methods`` in Python but not the kernel would be bypassed by it. Such a component
    runs on the Python path instead (its methods are called).

    Returns:
        ``["Class.method", ...]``; empty when the kernel covers every method.
    """
    mro = type(obj).__mro__
    kernel_owner = next((c for c in mro if kernel_attr in c.__dict__), None)
    if kernel_owner is None or getattr(type(obj), kernel_attr) is None:
        return [f"{type(obj).__name__} has no kernel ({kernel_attr})"]
    out = []
    for method in methods:
        owner = next((c for c in mro if method in c.__dict__), None)
        if owner is not None and owner is not kernel_owner and issubclass(owner, kernel_owner):
            out.append(f"{owner.__name__}.{method}")
    return out
