"""External controllers as variants: ``module:Class`` or a short name a plugin registered.

A variant that is not a memory or law (:mod:`arm_clac.variants`) may name a controller
written outside arm_clac, an object with ``reset(env)`` and ``step(timestep) -> τ``
(:class:`arm_clac.env.Controller`) whose class is built without arguments:

- ``my_pkg.ctrl:SlotineLi``: the module is imported (the current folder first on
  ``sys.path``, as plugins are) and the class taken from it;
- ``slotine_li``: a name a plugin module registered with
  ``register_controller("slotine_li", SlotineLi)`` (``--plugin``, ``plugins = [...]`` or an
  entry point, :mod:`arm_clac.plugins`).

Either is resolved when the config is validated: a module that does not import, a missing
class or a class without ``reset``/``step`` is a :class:`~arm_clac.errors.ConfigError`
naming it (one line, exit status 2 from the CLI, before anything is written). Such a
variant runs through :mod:`arm_clac.env` (:func:`arm_clac.env.variant.run_external`).
"""

from __future__ import annotations

import sys

from arm_clac.errors import ConfigError
from arm_clac.plugins import load_plugins

CONTROLLERS: dict[str, type] = {}
"""Short name → controller class (:func:`register_controller`)."""


def register_controller(name: str, cls: type) -> type:
    """Make ``cls`` a variant named ``name`` (``--variants name``); returns ``cls``.

    Raises:
        ConfigError: ``name`` is not an identifier, is a memory's or a law's name, or is
            taken by another class; ``cls`` lacks ``reset`` or ``step``.
    """
    from arm_clac.laws import LAWS
    from arm_clac.memory import MEMORIES

    if not name.isidentifier():
        raise ConfigError(f"register_controller: name must be an identifier, got {name!r}")
    if name in MEMORIES or name in LAWS:
        raise ConfigError(f"register_controller: {name!r} is already a memory or a law")
    if CONTROLLERS.get(name, cls) is not cls:
        raise ConfigError(f"register_controller: {name!r} is already {CONTROLLERS[name]!r}")
    _check_methods(cls, f"controller {name!r}")
    CONTROLLERS[name] = cls
    return cls


def is_controller(variant: str) -> bool:
    """Whether ``variant`` names an external controller (``module:Class`` or registered)."""
    return ":" in variant or variant in CONTROLLERS


def controller_class(variant: str) -> type:
    """The class of an external controller variant (imported for ``module:Class``).

    Raises:
        ConfigError: not ``module:Class`` nor registered, a module that does not import,
            a missing class, a class without ``reset()`` or ``step()``.
    """
    if ":" not in variant:
        found = CONTROLLERS.get(variant)
        if found is None:
            raise ConfigError(
                f"controller {variant!r} must be module:Class (e.g. my_pkg.ctrl:SlotineLi) "
                "or a name registered with register_controller"
            )
        return found
    module, _, name = variant.partition(":")
    parts = module.split(".")
    if not all(p.isidentifier() for p in parts) or not name.isidentifier():
        raise ConfigError(
            f"controller {variant!r} must be module:Class (e.g. my_pkg.ctrl:SlotineLi)"
        )
    load_plugins([module], f"controller {variant!r}")
    cls = getattr(sys.modules[module], name, None)
    if not isinstance(cls, type):
        raise ConfigError(f"controller {variant!r}: module {module!r} has no class {name!r}")
    _check_methods(cls, f"controller {variant!r}")
    return cls


def _check_methods(cls: type, what: str) -> None:
    for method in ("reset", "step"):
        if not callable(getattr(cls, method, None)):
            raise ConfigError(f"{what}: class {cls.__name__!r} has no {method}() method")
