"""The contract every law implements: how θ̂ uses the memory's ``Z`` and ``W``.

A law holds the estimate θ̂ (its state, a (p,) float64 vector) and advances it once per
control period with its kernel ``step(theta, params, lre_state, lre_params, tracking)``:
``tracking`` is the (p,) Lyapunov term supplied by the plant's controller (with γ and its
sign), ``lre_state``/``lre_params`` are the memory's vectors (read through
:func:`arm_clac.memory.lre_views`: Z, W and the period's eigendecomposition). ``params`` is
the law's parameter vector ``[p, dt, <the law's own>]``.

Settings: ``[adaptive_law]`` holds the keys the laws share (γ of the tracking term, the
discretisation) and the composite law's gains; a law with settings of its own declares their
dataclass as ``Table`` and reads them from ``[adaptive_law.NAME]``
(:meth:`arm_clac.laws.AdaptiveLawConfig.settings`). A law may name a ``default_memory``
(then its name alone is a variant) and refuse a memory it cannot use (:meth:`Law.check_memory`)
or settings it cannot use with ``dt`` (:meth:`Law.check`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from arm_clac.config import check_choice, check_int_range, check_positive, check_settings
from arm_clac.errors import ConfigError
from arm_clac.memory import Memory

LAWS: dict[str, type[Law]] = {}
"""Law name → class (every registered law)."""


def register_law(cls: type[Law]) -> type[Law]:
    """Class decorator: make ``cls`` available by its ``name``."""
    LAWS[cls.name] = cls
    return cls


def check_law(name: str, field: str = "law") -> None:
    """Raise ConfigError unless ``name`` is a registered law."""
    check_choice(field, name, LAWS)


class Law:
    """Base class of the laws: θ̂, the parameter vector and the Python entry point.

    Args:
        n_params: p.
        dt: Control period [s].
        config: The law's settings (an instance of its ``Config``; default: defaults).
        theta_hat0: (p,) initial estimate θ̂(0) (default 0).

    Attributes:
        name: Registry name.
        Config: The dataclass of the law's settings (what the constructor takes).
        Table: The dataclass of its own table ``[adaptive_law.NAME]``; None: it has none.
        default_memory: The memory of the variant named by the law alone (``drem`` =
            ``uniform+drem``); None: the law must be paired explicitly (``MEMORY+LAW``).
        step_kernel: ``step(theta, params, lre_state, lre_params, tracking)``.
        frozen_basis: Whether the law can use a memory's frozen eigenbasis and Rayleigh
            quotients between decompositions (``estimator.eigen_period > 1``).
        learns: False for a bound, whose θ̂ never moves (left out of ``--variants all``).
        follows_plant: θ̂ is set to the plant's true θ whenever the plant switches (the
            ``oracle`` bound, :mod:`arm_clac.laws.bounds`).
        theta_hat: (p,) the estimate, updated in place (same array for the law's lifetime).
        params: ``[p, dt, *own_params()]``.
    """

    name: ClassVar[str]
    Config: ClassVar[type]
    Table: ClassVar[type | None] = None
    default_memory: ClassVar[str | None] = None
    step_kernel: ClassVar[Callable[..., None] | None] = None
    frozen_basis: ClassVar[bool] = True
    learns: ClassVar[bool] = True
    follows_plant: ClassVar[bool] = False

    def __init__(
        self,
        n_params: int,
        dt: float,
        config: Any = None,
        theta_hat0: np.ndarray | None = None,
    ) -> None:
        check_int_range("n_params", n_params, 1)
        check_positive("dt", dt)
        self.config = config if config is not None else self.Config()
        check_settings(f"{self.name} law", self.config, self.Config)
        self.check(self.config, float(dt))
        self.dt = float(dt)
        self.theta_hat = np.zeros(n_params)
        if theta_hat0 is not None:
            theta0 = np.asarray(theta_hat0, dtype=float)
            if theta0.shape != (n_params,):
                raise ConfigError(
                    f"theta_hat0 must have {n_params} entries, got shape {theta0.shape}"
                )
            if not np.all(np.isfinite(theta0)):
                raise ConfigError("theta_hat0 must be finite")
            self.theta_hat[:] = theta0
        own = [float(x) for x in self.own_params()]
        self.params = np.array([n_params, self.dt, *own])

    @classmethod
    def initial_estimate(
        cls, theta_hat0: np.ndarray | None, theta_true: np.ndarray | None
    ) -> np.ndarray | None:
        """θ̂(0) of a run whose plant has ``theta_true``: ``theta_hat0`` (a bound's own)."""
        return theta_hat0

    @classmethod
    def check(cls, config: Any, dt: float) -> None:
        """Refuse settings this law cannot use with ``dt`` (raise ConfigError naming the key)."""

    @classmethod
    def check_memory(cls, memory: type[Memory]) -> None:
        """Refuse a memory this law cannot use (raise ConfigError, one line); default: any."""

    def own_params(self) -> tuple[float, ...]:
        """The law's own entries of its parameter vector (after ``p, dt``)."""
        return ()

    @property
    def gamma(self) -> float:
        """γ, the adaptation gain the controller's tracking term carries."""
        return float(self.config.gamma)

    def step(self, tracking_term: np.ndarray, memory: Memory) -> np.ndarray:
        """Advance θ̂ by one period with the memory's current state; returns θ̂.

        Args:
            tracking_term: (p,) the Lyapunov term of θ̂' (with γ and the plant's sign).
            memory: The memory whose ``Z``, ``W`` and eigendecomposition are used (t_k).
        """
        step = type(self).step_kernel
        if step is None:
            raise NotImplementedError(f"law {self.name!r} has no step kernel")
        tracking = np.ascontiguousarray(tracking_term, dtype=float)
        step(self.theta_hat, self.params, memory.state, memory.params, tracking)
        return self.theta_hat
