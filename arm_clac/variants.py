"""Variants: a memory paired with a law, named ``MEMORY`` or ``MEMORY+LAW``, and their settings.

A variant name such as ``spectral`` stands for that memory with the default law
(:data:`arm_clac.laws.DEFAULT_LAW`, the composite law); ``uniform+composite`` names the pair
explicitly, so any registered memory can be paired with any registered law that accepts it
(:meth:`arm_clac.laws.Law.check_memory`). A law with a ``default_memory`` may be named alone:
``drem`` is ``uniform+drem``.

Settings: ``[estimator]`` holds ``rank_threshold`` (ε, shared by every memory: it defines
rank W and W⊥), ``eigen_period`` (N: W's eigendecomposition every N periods) and one table
per memory, ``[estimator.NAME]`` (its ``Config``); the law's
settings are ``[adaptive_law]`` (shared keys and the composite law's gains) and
``[adaptive_law.NAME]`` for a law with its own (:class:`arm_clac.laws.AdaptiveLawConfig`).
A table of a memory (or law) that the comparison does not run is validated and kept, so
``--variants`` can switch to it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from arm_clac.config import check_choice, check_positive, from_mapping, to_mapping
from arm_clac.controllers import controller_class, is_controller
from arm_clac.errors import ConfigError
from arm_clac.laws import DEFAULT_LAW, LAWS, AdaptiveLawConfig, Law, check_law
from arm_clac.memory import MEMORIES, Memory, check_memory
from arm_clac.memory.base import check_eigen_period, refusal


@dataclass(frozen=True)
class EstimatorConfig:
    """``[estimator]``: ε and the memories' own settings (defaults: the paper's values).

    Attributes:
        rank_threshold: ε, the "threshold of effective excitation richness": eigenvalues
            ``λ < ε`` span the unexcited subspace N[W] (paper eq. proj-unexcited).
        memories: Memory name → its settings (an instance of its ``Config``), from the
            tables ``[estimator.NAME]``; a memory without a table uses its defaults.
        eigen_period: N, whole periods between two eigendecompositions of W (1: every
            period, the exact path). With N > 1 the memories and laws that support it run
            with the frozen eigenbasis in between (:mod:`arm_clac.memory.lre`).
    """

    rank_threshold: float = 0.01
    memories: Mapping[str, Any] = field(default_factory=dict)
    eigen_period: int = 1

    def __post_init__(self) -> None:
        check_positive("estimator.rank_threshold", self.rank_threshold)
        check_eigen_period(self.eigen_period)
        for name, settings in self.memories.items():
            check_memory(name, "estimator table")
            if not isinstance(settings, MEMORIES[name].Config):
                raise ConfigError(
                    f"estimator.{name} must be a {MEMORIES[name].Config.__name__}, "
                    f"got {type(settings).__name__}"
                )

    def settings(self, memory: str) -> Any:
        """The settings of ``memory`` (its table, else its defaults)."""
        check_memory(memory, "memory")
        found = self.memories.get(memory)
        return found if found is not None else MEMORIES[memory].Config()

    def replace(self, **changes: Any) -> EstimatorConfig:
        """A copy with ``rank_threshold``, ``eigen_period`` and/or memory settings replaced."""
        memories = dict(self.memories)
        threshold = changes.pop("rank_threshold", self.rank_threshold)
        period = changes.pop("eigen_period", self.eigen_period)
        memories.update(changes)
        return EstimatorConfig(threshold, memories, period)

    @classmethod
    def from_table(cls, data: Mapping[str, Any], where: str) -> EstimatorConfig:
        """Parse ``[estimator]``: ``rank_threshold``, ``eigen_period``, one table per memory."""
        allowed = ["rank_threshold", "eigen_period", *sorted(MEMORIES)]
        memories: dict[str, Any] = {}
        for key, value in data.items():
            if key in ("rank_threshold", "eigen_period"):
                continue
            if key not in MEMORIES:
                raise ConfigError(
                    f"unknown key '{where}.{key}'; allowed keys: {', '.join(allowed)} "
                    f"(each memory's settings are its own table, e.g. [{where}.spectral])"
                )
            memories[key] = from_mapping(MEMORIES[key].Config, value, f"{where}.{key}")
        threshold = data.get("rank_threshold", cls.rank_threshold)
        if isinstance(threshold, bool) or not isinstance(threshold, int | float):
            raise ConfigError(f"{where}.rank_threshold must be a number, got {threshold!r}")
        period = data.get("eigen_period", cls.eigen_period)
        if isinstance(period, float) and period.is_integer() and period >= 1:
            period = int(period)  # a sweep's 5.0 is 5
        check_eigen_period(period)
        return cls(float(threshold), memories, period)

    def to_table(self) -> dict[str, Any]:
        """The ``[estimator]`` table (resolved config)."""
        out: dict[str, Any] = {"rank_threshold": self.rank_threshold}
        if self.eigen_period != 1:  # the exact path's resolved config stays as it was
            out["eigen_period"] = self.eigen_period
        for name in sorted(self.memories):
            out[name] = to_mapping(self.memories[name])
        return out


def parse_variant(name: str) -> tuple[str, str]:
    """``(memory, law)`` of a variant name ``MEMORY``, ``LAW`` or ``MEMORY+LAW``.

    ``MEMORY`` alone uses the default law; ``LAW`` alone (a registered law with a
    ``default_memory``, not a memory's name) uses that memory.

    Raises:
        ConfigError: an unknown memory or law (naming the registered ones), or a law the
            memory cannot be used with.
    """
    memory, plus, law = name.partition("+")
    if not plus and memory not in MEMORIES and memory in _solo_laws():
        memory, law = LAWS[memory].default_memory or "", memory
    if plus:
        check_memory(memory, "variant")
    else:
        check_choice("variant", memory, [*MEMORIES, *_solo_laws()])
    law = law or DEFAULT_LAW
    check_law(law, "law")
    LAWS[law].check_memory(MEMORIES[memory])
    return memory, law


def _solo_laws() -> list[str]:
    """Laws that name a variant alone (those with a ``default_memory``)."""
    return [name for name, cls in LAWS.items() if cls.default_memory is not None]


def all_variants() -> list[str]:
    """The paper's three memories, every other registered memory, then the solo laws.

    The estimators only: the bounds (laws that do not learn, ``pd``, ``oracle``) are named
    explicitly.
    """
    paper = [name for name in ("none", "uniform", "spectral") if name in MEMORIES]
    memories = paper + [name for name in MEMORIES if name not in paper]
    return memories + [law for law in _solo_laws() if law not in MEMORIES and LAWS[law].learns]


def check_variant(
    name: str,
    estimator: EstimatorConfig | None = None,
    dt: float | None = None,
    law: AdaptiveLawConfig | None = None,
) -> None:
    """Refuse an unknown variant or a law paired with a memory it cannot use.

    With ``dt``, also settings its memory (``estimator``) or its law (``law``) cannot use.
    An external controller (``module:Class`` or a registered name,
    :mod:`arm_clac.controllers`) is resolved: its module imported, its class checked.
    """
    if is_controller(name):
        controller_class(name)
        return
    memory, law_name = parse_variant(name)
    law_cls = LAWS[law_name]
    if estimator is not None and estimator.eigen_period > 1:
        parts = ((f"the {memory} memory", MEMORIES[memory]), (f"the {law_name} law", law_cls))
        for what, cls in parts:
            if not cls.frozen_basis:
                raise ConfigError(f"variant {name!r}: " + refusal(what, estimator.eigen_period))
    if estimator is not None and dt is not None:
        MEMORIES[memory].check(estimator.settings(memory), dt, estimator.rank_threshold)
    if law is not None and dt is not None and isinstance(law, law_cls.Config):
        law_cls.check(law, dt)


def build_estimator(
    variant: str,
    n_params: int,
    dt: float,
    estimator: EstimatorConfig,
    law: AdaptiveLawConfig,
    theta_hat0: np.ndarray | None = None,
    n_outputs: int = 1,
    theta_true: np.ndarray | None = None,
) -> tuple[Memory, Law]:
    """The memory and the law of ``variant`` for ``n_params`` parameters.

    Args:
        variant: ``MEMORY`` or ``MEMORY+LAW``.
        n_params: p.
        dt: Sampling period [s].
        estimator: ε and the memories' settings.
        law: The law's settings (``[adaptive_law]``).
        theta_hat0: (p,) initial estimate (default 0).
        n_outputs: m, the columns of the regressor Φ (p, m) the memory is stepped with.
        theta_true: (p,) the plant's θ, which a bound's θ̂(0) may need
            (:meth:`~arm_clac.laws.Law.initial_estimate`; ``oracle`` requires it).
    """
    memory_name, law_name = parse_variant(variant)
    memory = MEMORIES[memory_name](
        n_params,
        dt,
        estimator.settings(memory_name),
        estimator.rank_threshold,
        n_outputs,
        estimator.eigen_period,
    )
    law_cls = LAWS[law_name]
    if not law_cls.frozen_basis and estimator.eigen_period > 1:
        raise ConfigError(refusal(f"the {law_name} law", estimator.eigen_period))
    law_settings = law if isinstance(law, law_cls.Config) else law_cls.Config()
    theta_hat0 = law_cls.initial_estimate(theta_hat0, theta_true)
    return memory, law_cls(n_params, dt, law_settings, theta_hat0)
