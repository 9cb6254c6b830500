"""The contract every memory implements: how the LRE ``Z = W θ`` accumulates and forgets.

A memory collects the excitation of a regression ``y = Φᵀ θ`` (``Φ``: (p, m) regressor,
``y``: (m,) output, ``θ``: (p,) unknown parameters) into the pair (paper §II-B)::

    Z(t) = W(t) θ,        Ż = Φ y − (forgetting of Z),   Ẇ = Φ Φᵀ − (forgetting of W),

with ``Z(0) = 0``, ``W(0) = 0``. Memories differ only in the forgetting, which is applied to
Z and W *consistently*, so ``Z − W θ`` stays at round-off whenever every sample is exact.

**State.** One float64 vector per memory (cheap to pass to a compiled kernel), sliced by
:func:`lre_views` into W (p, p), Z (p), the eigenvalues λ (p, ascending) and eigenvectors V
(p, p) of W, the unexcited mask (p; 1 where ``λ < ε``) and two counters (rank, steps),
followed by the memory's own entries (:func:`extra`). Its parameters are one float64 vector
too: ``[p, dt, ε, N, <the memory's own>]``.

**Frozen eigenbasis** (``estimator.eigen_period = N > 1``, opt-in; N = 1 is the exact path
below, unchanged). The ``eigh`` runs every N periods only; in between V is kept and λ holds
the Rayleigh quotients ``λ_k = v_kᵀ W v_k`` (in the frozen basis W is no longer diagonal),
updated by each step's exact change of W (O(p² m) for the information, the forgetting's own
amount), so no O(p³) work is needed for them. W and Z are still updated every period; the
mask is ``λ_k < ε`` (λ unordered). A memory that supports it sets ``frozen_basis = True``.

**Step.** A memory's kernel ``step(state, params, phi, dz)`` advances one period ``dt`` with
the sample ``Φ`` held over it and the already integrated increment ``dz`` of Z's information
term (``dt Φ y``, or Remark 1's "integration by substitution"): it subtracts its forgetting
(computed from the eigendecomposition of the *current* W; it never divides by an eigenvalue
that may be zero), then calls :func:`accumulate` — ``W += dt Φ Φᵀ``, ``Z += dz`` (forward
Euler), W symmetrised exactly, and the period's single ``eigh`` — and may act on the fresh
decomposition afterwards (periodic attenuation). That one decomposition serves everything
that needs one: the next forgetting, the rank, W⊥, the law, the recording.

Repeated eigenvalues need no grouping: the forgetting depends on the eigenvalue only, so
applying it eigenvector by eigenvector equals applying it through the spectral projectors
``E_k`` of each distinct eigenvalue (paper Lemma 1). The memory is plain NumPy and Numba: it
never imports MuJoCo, Pinocchio or Rerun, so Cases A, B and C share it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from arm_clac.config import check_choice, check_int_range, check_positive, check_settings
from arm_clac.errors import ConfigError
from arm_clac.jit import inlined, kernel
from arm_clac.linalg import matvec
from arm_clac.trace import SignalSpec

BASE_PARAMS = 4
"""Entries of every memory's parameter vector before its own: ``p, dt, ε, N``.

N is ``estimator.eigen_period``: W's eigendecomposition is recomputed every N periods."""


@kernel
def base_size(p: int) -> int:
    """Length of the common part of a memory's state vector for ``p`` parameters."""
    return 2 * p * p + 3 * p + 2


@inlined
def lre_views(state: np.ndarray, params: np.ndarray) -> tuple[np.ndarray, ...]:
    """Views ``(W, Z, λ, V, mask, counters)`` of a memory's state vector (shared memory).

    ``counters[0]`` is rank W (eigenvalues ``≥ ε``), ``counters[1]`` the steps taken.
    """
    p = int(params[0])
    w = state[: p * p].reshape((p, p))
    z = state[p * p : p * p + p]
    lam = state[p * p + p : p * p + 2 * p]
    v = state[p * p + 2 * p : 2 * p * p + 2 * p].reshape((p, p))
    mask = state[2 * p * p + 2 * p : 2 * p * p + 3 * p]
    counters = state[2 * p * p + 3 * p : 2 * p * p + 3 * p + 2]
    return w, z, lam, v, mask, counters


@inlined
def extra(state: np.ndarray, params: np.ndarray) -> np.ndarray:
    """The memory's own entries of its state vector (after :func:`lre_views`')."""
    return state[base_size(int(params[0])) :]


@kernel
def project_unexcited(v: np.ndarray, mask: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``W⊥ x = V diag(mask) Vᵀ x``: the part of ``x`` in the unexcited subspace N[W]."""
    return matvec(v, mask * matvec(v.T, x))


@kernel
def decompose(w: np.ndarray, lam: np.ndarray, v: np.ndarray) -> None:
    """The period's single ``eigh`` of W into λ (ascending) and V.

    LAPACK is not called on a non-finite W: λ and V become NaN (the loop stops on it).
    """
    p = w.shape[0]
    for i in range(p):
        for j in range(p):
            if not math.isfinite(w[i, j]):
                lam[:] = math.nan
                v[:, :] = math.nan
                return
    lam_new, v_new = np.linalg.eigh(w)
    for i in range(p):
        lam[i] = lam_new[i]
        for j in range(p):
            v[i, j] = v_new[i, j]


@kernel
def update_rank(lam: np.ndarray, mask: np.ndarray, counters: np.ndarray, threshold: float) -> None:
    """Rank and unexcited mask from the ascending eigenvalues (``λ < ε``: unexcited)."""
    n_unexcited = 0  # λ ascending (NaN, from a non-finite W, counts as excited)
    while n_unexcited < lam.shape[0] and lam[n_unexcited] < threshold:
        n_unexcited += 1
    for i in range(lam.shape[0]):
        mask[i] = 1.0 if i < n_unexcited else 0.0
    counters[0] = lam.shape[0] - n_unexcited


@kernel
def update_rank_unordered(
    lam: np.ndarray, mask: np.ndarray, counters: np.ndarray, threshold: float
) -> None:
    """Rank and unexcited mask from eigenvalue estimates in any order (``λ_k < ε``: unexcited)."""
    n_unexcited = 0
    for i in range(lam.shape[0]):
        mask[i] = 1.0 if lam[i] < threshold else 0.0
        n_unexcited += int(mask[i])
    counters[0] = lam.shape[0] - n_unexcited


@kernel
def track_information(lam: np.ndarray, v: np.ndarray, phi: np.ndarray, step: float) -> None:
    """``λ_k += step ‖Φᵀ v_k‖²``: the Rayleigh quotients ``v_kᵀ W v_k`` after ``W += step Φ Φᵀ``."""
    p, m = phi.shape
    for k in range(p):
        total = 0.0
        for r in range(m):
            projected = 0.0
            for i in range(p):
                projected += v[i, k] * phi[i, r]
            total += projected * projected
        lam[k] += step * total


@inlined
def decomposes(params: np.ndarray, counters: np.ndarray) -> bool:
    """Whether the step just counted recomputes W's eigendecomposition (steps 1, N + 1, …)."""
    period = params[3]
    return period == 1.0 or (counters[1] - 1.0) % period == 0.0


@inlined
def frozen(params: np.ndarray) -> bool:
    """Whether the memory runs with a frozen eigenbasis between decompositions (N > 1)."""
    return params[3] != 1.0


@kernel
def symmetrise(w: np.ndarray) -> None:
    """``W ← (W + Wᵀ)/2``, exactly symmetric (``(a + b)/2`` is the same float as ``(b + a)/2``)."""
    for i in range(w.shape[0]):
        for j in range(i + 1, w.shape[0]):
            mean = (w[i, j] + w[j, i]) * 0.5
            w[i, j] = mean
            w[j, i] = mean


@kernel
def add_information(
    w: np.ndarray, z: np.ndarray, phi: np.ndarray, dz: np.ndarray, step: float, sign: float
) -> None:
    """``W += step Φ Φᵀ``, ``Z += sign dz`` — one sample's information (no eigh).

    With ``step = −dt``, ``sign = −1`` it removes exactly (bit for bit) what ``step = dt``,
    ``sign = 1`` added for the same sample: ``(−dt)·x = −(dt·x)`` (a window's leaving sample).
    """
    p, m = phi.shape
    for i in range(p):
        for j in range(p):
            total = 0.0
            for r in range(m):
                total += phi[i, r] * phi[j, r]
            w[i, j] += step * total
        z[i] += sign * dz[i]


@kernel
def accumulate(state: np.ndarray, params: np.ndarray, phi: np.ndarray, dz: np.ndarray) -> None:
    """``W += dt Φ Φᵀ``, ``Z += dz``, W symmetrised, one step counted, then eigh and rank.

    With N > 1 (``params[3]``) the eigh runs on steps 1, N + 1, 2N + 1, …; in between V is
    kept and λ holds the Rayleigh quotients ``v_kᵀ W v_k`` (the forgetting updated them,
    :func:`track_information` adds the period's information), in no particular order.
    """
    w, z, lam, v, mask, counters = lre_views(state, params)
    add_information(w, z, phi, dz, params[1], 1.0)
    symmetrise(w)
    counters[1] += 1.0
    if decomposes(params, counters):
        decompose(w, lam, v)
        update_rank(lam, mask, counters, params[2])
    else:
        track_information(lam, v, phi, params[1])
        update_rank_unordered(lam, mask, counters, params[2])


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
