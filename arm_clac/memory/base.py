"""The contract every memory implements: how the LRE ``Z = W θ`` accumulates and forgets.

The state vector and the kernels every memory shares (accumulate, the eigendecomposition,
the rank) are in :mod:`arm_clac.memory.lre`; this module holds the :class:`Memory` base class,
the registry and the checks.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from arm_clac.config import check_choice, check_int_range, check_positive, check_settings
from arm_clac.errors import ConfigError
from arm_clac.memory.lre import (
    base_size,
    extra,
    lre_views,
    project_unexcited,
)
from arm_clac.trace import SignalSpec


@dataclass(frozen=True)
class NoSettings:
    """A memory without settings of its own."""


MEMORIES: dict[str, type[Memory]] = {}
"""Memory name → class (every registered memory)."""


def register_memory(cls: type[Memory]) -> type[Memory]:
    """Class decorator: make ``cls`` available by its ``name`` (configs, ``--variants``)."""
    MEMORIES[cls.name] = cls
    return cls


class Memory:
    """Base class of the memories: the state vector, its views and the Python entry points.

    Args:
        n_params: p, the number of parameters (length of θ).
        dt: Sampling period [s]; each step advances the LRE by ``dt``.
        config: The memory's own settings (an instance of its ``Config``; default: defaults).
        rank_threshold: ε, the "threshold of effective excitation richness": eigenvalues
            ``λ < ε`` span the unexcited subspace N[W] (paper eq. proj-unexcited).
        n_outputs: m, the columns of every regressor Φ (p, m) the memory will be stepped
            with (the arm's controlled joints; a memory that stores samples needs it).
        eigen_period: N, W's eigendecomposition is recomputed every N periods (1: every
            period; N > 1 only for a memory with ``frozen_basis``).

    Attributes:
        name: Registry name.
        Config: The dataclass of the memory's own settings (its ``[estimator.NAME]`` table).
        step_kernel: ``step(state, params, phi, dz)``, the kernel of one period.
        frozen_basis: Whether the memory can run with ``eigen_period > 1``.
        state: The state vector (see the module docstring).
        params: The parameter vector ``[p, dt, ε, N, *own_params()]``.
        W: (p, p) read-only view of the excitation matrix W (symmetric PSD).
        Z: (p,) read-only view of the LRE vector Z (``Z = W θ`` for exact data).
        eigenvalues: (p,) read-only view of W's eigenvalues, ascending (0 at first); between
            two decompositions (N > 1) the Rayleigh quotients in the frozen basis, unordered.
        eigenvectors: (p, p) read-only view of W's orthonormal eigenvectors (column k
            for λ_k).
        unexcited_mask: (p,) read-only view: 1.0 where ``λ < ε`` (unexcited), else 0.0.
    """

    name: ClassVar[str]
    Config: ClassVar[type] = NoSettings
    step_kernel: ClassVar[Callable[..., None] | None] = None
    frozen_basis: ClassVar[bool] = False

    def __init__(
        self,
        n_params: int,
        dt: float,
        config: Any = None,
        rank_threshold: float = 0.01,
        n_outputs: int = 1,
        eigen_period: int = 1,
    ) -> None:
        check_eigen_period(eigen_period)
        if eigen_period > 1 and not self.frozen_basis:
            raise ConfigError(refusal(f"the {self.name} memory", eigen_period))
        check_int_range("n_params", n_params, 1)
        check_int_range("n_outputs", n_outputs, 1)
        check_positive("dt", dt)
        check_positive("estimator.rank_threshold", rank_threshold)
        self.config = config if config is not None else self.Config()
        check_settings(f"{self.name} memory", self.config, self.Config)
        self.n_params, self.n_outputs = n_params, n_outputs
        self.dt = float(dt)
        self.rank_threshold = float(rank_threshold)
        self.check(self.config, self.dt, self.rank_threshold)
        own = [float(x) for x in self.own_params()]
        self.params = np.array([n_params, self.dt, self.rank_threshold, eigen_period, *own])
        self.state = np.zeros(base_size(n_params) + self.extra_size(n_params, n_outputs))
        self._w, self._z, self._lam, self._v, self._mask, self._counters = lre_views(
            self.state, self.params
        )
        self._v[:, :] = np.eye(n_params)
        self._mask[:] = 1.0
        self.reset_extra(extra(self.state, self.params))
        self.W, self.Z, self.eigenvalues, self.eigenvectors, self.unexcited_mask = (
            _read_only(a) for a in (self._w, self._z, self._lam, self._v, self._mask)
        )

    # -- what a memory defines ------------------------------------------------------------

    @classmethod
    def check(cls, config: Any, dt: float, rank_threshold: float) -> None:
        """Refuse settings this memory cannot use with ``dt`` and ε (raise ConfigError)."""

    @staticmethod
    def check_rank_kept(rank_threshold: float, floor: float, key: str, what: str) -> None:
        """Refuse ``ε ≥ floor``: ``what`` (forgetting, attenuation) could lower the rank."""
        if rank_threshold >= floor:
            raise ConfigError(
                f"estimator.rank_threshold must be < estimator.{key} (= {floor!r}) so that "
                f"{what} never lowers the rank, got {rank_threshold!r}"
            )

    @classmethod
    def check_rate(cls, rate: float, dt: float) -> None:
        """Refuse ``β dt ≥ 1`` for ``estimator.NAME.forgetting_rate``.

        One Euler step of forgetting would remove all of a direction, or more (W would lose
        positive semidefiniteness).
        """
        if rate * dt >= 1.0:
            raise ConfigError(
                f"estimator.{cls.name}.forgetting_rate·dt must be < 1, got "
                f"{rate!r}·{dt!r} = {rate * dt!r}"
            )

    def own_params(self) -> tuple[float, ...]:
        """The memory's own entries of the parameter vector (after ``p, dt, ε``)."""
        return ()

    def extra_size(self, p: int, m: int) -> int:
        """Number of the memory's own state entries for ``p`` parameters, ``m`` outputs.

        Called once, from ``__init__``, with ``self.config`` and ``self.dt`` already set.
        """
        return 0

    def reset_extra(self, own: np.ndarray) -> None:
        """Initial values of the memory's own state entries (default 0)."""

    def signals(self) -> list[tuple[SignalSpec, np.ndarray]]:
        """What the memory keeps that is worth seeing: ``(spec, view into the state)`` pairs.

        The arm loop records each view's value at every sample, beside the common signals
        (e.g. a stack's size, a forgetting factor). Default: none.
        """
        return []

    def events(self) -> dict[str, float]:
        """Named instants [s] of the run so far to mark in the recording (default none)."""
        return {}

    # -- state ----------------------------------------------------------------------------

    @property
    def rank(self) -> int:
        """Number of eigenvalues ``≥ ε``."""
        return int(self._counters[0])

    @property
    def steps(self) -> int:
        """Number of steps taken."""
        return int(self._counters[1])

    @property
    def unexcited_projector(self) -> np.ndarray:
        """(p, p) W⊥: the orthogonal projector onto N[W] (zero when rank W = p)."""
        return (self._v * self._mask) @ self._v.T

    def project_unexcited(self, vector: np.ndarray) -> np.ndarray:
        """``W⊥ v``: projection of a (p,) vector on the unexcited subspace N[W]."""
        return project_unexcited(self._v, self._mask, np.asarray(vector, dtype=float))

    def project_excited(self, vector: np.ndarray) -> np.ndarray:
        """``(I − W⊥) v``: projection of a (p,) vector on the excited subspace R[W]."""
        x = np.asarray(vector, dtype=float)
        return x - self.project_unexcited(x)

    # -- stepping -------------------------------------------------------------------------

    def step(self, regressor: np.ndarray, output: np.ndarray | float) -> None:
        """Advance one period with the sample ``(Φ, y)`` held over it (``dz = dt Φ y``).

        Args:
            regressor: (p, m) regressor Φ (or (p,) for a scalar output).
            output: (m,) output y (or a scalar), with ``y = Φᵀ θ`` for exact data.
        """
        phi = _as_matrix(regressor, self.n_params)
        self.step_increment(phi, self.dt * (phi @ np.atleast_1d(np.asarray(output, float))))

    def step_increment(self, regressor: np.ndarray, z_increment: np.ndarray) -> None:
        """Advance one period with an already integrated increment of Z's information term.

        ``Z ← Z + z_increment − forgetting``, ``W ← W + dt Φ Φᵀ − forgetting``. With Remark
        1's "integration by substitution" (:func:`arm_clac.filters.substitution_increment`)
        no ẋ is ever needed.

        Args:
            regressor: (p, m) regressor Φ (or (p,)).
            z_increment: (p,) increment of Z's information term over the period.
        """
        phi = _as_matrix(regressor, self.n_params)
        dz = np.ascontiguousarray(z_increment, dtype=float)
        if dz.shape != (self.n_params,):
            raise ValueError(f"Z increment must have shape ({self.n_params},), got {dz.shape}")
        step = type(self).step_kernel
        if step is None:
            raise NotImplementedError(f"memory {self.name!r} has no step kernel")
        step(self.state, self.params, phi, dz)


def _read_only(array: np.ndarray) -> np.ndarray:
    view = array.view()
    view.flags.writeable = False
    return view


def _as_matrix(regressor: np.ndarray, p: int) -> np.ndarray:
    phi = np.asarray(regressor, dtype=float)
    if phi.ndim == 1:
        phi = phi.reshape(-1, 1)
    if phi.ndim != 2 or phi.shape[0] != p:
        raise ValueError(f"regressor must have shape ({p},) or ({p}, m), got {phi.shape}")
    return np.ascontiguousarray(phi)


def check_eigen_period(value: object) -> None:
    """Refuse an ``estimator.eigen_period`` that is not a whole number ≥ 1."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ConfigError(f"estimator.eigen_period must be a whole number >= 1, got {value!r}")


def refusal(what: str, eigen_period: int) -> str:
    """The one line refusing ``eigen_period > 1`` for a component that needs W's exact eigh."""
    return (
        f"estimator.eigen_period must be 1 for {what} (it needs the exact eigendecomposition "
        f"of W every period), got {eigen_period!r}"
    )


def check_memory(name: str, field: str = "variant") -> None:
    """Raise ConfigError unless ``name`` is a registered memory."""
    check_choice(field, name, MEMORIES)
