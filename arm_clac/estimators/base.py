"""The contract every linear-regression-equation (LRE) variant implements.

An LRE collects the excitation of a regression ``y = Φᵀ θ`` (``Φ``: (p, m) regressor,
``y``: (m,) output, ``θ``: (p,) unknown parameters) into the pair (paper §II-B)::

    Z(t) = W(t) θ,        Ż = Φ y − (forgetting of Z),   Ẇ = Φ Φᵀ − (forgetting of W),

with ``Z(0) = 0``, ``W(0) = 0``. The variants differ only in the forgetting term, which is
applied to Z and W *consistently*, so that ``Z − W θ`` stays at round-off whenever every
sample is exact (``y = Φᵀ θ``).

Contract of a variant (a subclass of :class:`LinearRegressionEquation`):

* It advances one sampling period ``dt`` per call of :meth:`~LinearRegressionEquation.step`
  (sample ``(Φ_k, y_k)``, information ``dt·Φ_k y_k``) or
  :meth:`~LinearRegressionEquation.step_increment` (an already integrated Z increment, e.g.
  Remark 1's "integration by substitution"; see :func:`arm_clac.filters.substitution_increment`).
  Both discretise the ODEs by forward Euler with the sample held over the period.
* It implements ``_forget(regressor)``: subtract the forgetting of the period from ``W`` and
  ``Z`` in place, using the eigendecomposition of the *current* ``W`` (attributes
  ``eigenvalues``, ``eigenvectors``). It must never divide by an eigenvalue that may be
  zero. It may implement ``_after_decomposition()`` for changes that act on the freshly
  decomposed ``W`` (periodic attenuation).
* After every step ``W`` is exactly symmetric (``W == W.T`` bit for bit) and exactly one
  ``np.linalg.eigh(W)`` has been computed. That decomposition is shared by everything that
  needs it: the next step's forgetting, ``rank``, the unexcited projector ``W⊥``, the
  projections, :meth:`~LinearRegressionEquation.solve_shifted` (semi-implicit parameter
  update) and logging. No other eigendecomposition of W is computed.

Repeated eigenvalues need no grouping: the forgetting factor depends on the eigenvalue only,
so applying it eigenvector by eigenvector equals applying it through the spectral projector
``E_k`` of each distinct eigenvalue (paper Lemma 1).

The estimator is plain NumPy: it never imports MuJoCo, Pinocchio or Rerun.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from arm_clac.config import check_int_range, check_nonnegative, check_positive
from arm_clac.errors import ConfigError


@dataclass(frozen=True)
class EstimatorConfig:
    """Parameters of the LRE variants (defaults: the paper's Case A/B values).

    Every field is validated whatever the variant, so a config file stays valid when the
    variant is switched.

    Attributes:
        sigma_min: σ_min of the spectral forgetting factor: directions with ``λ ≤ σ_min``
            are never forgotten (paper eq. forgetting). Units of W.
        sigma_max: σ_max: eigenvalues at or above it are forgotten at the full rate
            ``λ_max(Φ Φᵀ)``, which keeps them ≤ σ_max (Theorem 1 (ii)). Units of W.
        forgetting_rate: β of the ``uniform`` variant [1/s] (paper Case A.II: β = 5).
        eta: η of the ``periodic`` variant (Remark 3): the cap on every eigenvalue at each
            attenuation instant. Not set by the paper; default σ_max's value.
        attenuation_period: Δt of the ``periodic`` variant [s], attenuation instants
            ``T_i = i Δt``. Not set by the paper; default 1 s.
        rank_threshold: ε, the "threshold of effective excitation richness": eigenvalues
            ``λ < ε`` span the unexcited subspace N[W] (paper eq. proj-unexcited).
        noise_floor: Spectral variant only (paper Remark 7): the composite term of the
            adaptive law uses the weights ``s_k = 0`` for directions with ``λ_k`` below
            this floor and ``s_k = 1`` otherwise (:mod:`arm_clac.adaptive_law`). Units
            of W; 0 (default): off, every direction used.
    """

    sigma_min: float = 5.0
    sigma_max: float = 10.0
    forgetting_rate: float = 5.0
    eta: float = 10.0
    attenuation_period: float = 1.0
    rank_threshold: float = 0.01
    noise_floor: float = 0.0

    def __post_init__(self) -> None:
        check_positive("estimator.sigma_min", self.sigma_min)
        check_positive("estimator.sigma_max", self.sigma_max)
        if self.sigma_min >= self.sigma_max:
            raise ConfigError(
                f"estimator.sigma_min must be < estimator.sigma_max, got sigma_min="
                f"{self.sigma_min!r} >= sigma_max={self.sigma_max!r}"
            )
        check_positive("estimator.forgetting_rate", self.forgetting_rate)
        check_positive("estimator.eta", self.eta)
        check_positive("estimator.attenuation_period", self.attenuation_period)
        check_positive("estimator.rank_threshold", self.rank_threshold)
        if self.rank_threshold >= self.sigma_min:
            raise ConfigError(
                f"estimator.rank_threshold must be < estimator.sigma_min (= {self.sigma_min!r}) "
                f"so that forgetting never lowers the rank, got {self.rank_threshold!r}"
            )
        check_nonnegative("estimator.noise_floor", self.noise_floor)
        if self.noise_floor >= self.sigma_max:
            raise ConfigError(
                f"estimator.noise_floor must be < estimator.sigma_max (= {self.sigma_max!r}) "
                f"so that some direction is used, got {self.noise_floor!r}"
            )
        if self.rank_threshold >= self.eta:
            raise ConfigError(
                f"estimator.rank_threshold must be < estimator.eta (= {self.eta!r}) so that "
                f"attenuation never lowers the rank, got {self.rank_threshold!r}"
            )


class LinearRegressionEquation(abc.ABC):
    """Base class of the LRE variants: state ``Z``, ``W`` and the shared eigendecomposition.

    Args:
        n_params: p, the number of parameters (length of θ).
        dt: Sampling period [s]; each step advances the LRE by ``dt``.
        config: Variant parameters; defaults to :class:`EstimatorConfig`.

    Attributes:
        name: Registry name of the variant.
        n_params: p.
        dt: Sampling period [s].
        config: The :class:`EstimatorConfig`.
        steps: Number of steps taken.
        eigenvalues: (p,) eigenvalues of the current ``W``, ascending (from the step's
            single ``eigh``; exactly 0 before the first step).
        eigenvectors: (p, p) orthonormal eigenvectors of ``W``, column ``k`` for
            ``eigenvalues[k]``.
        rank: Number of eigenvalues ``≥ ε`` (``config.rank_threshold``).
    """

    name: ClassVar[str]

    def __init__(self, n_params: int, dt: float, config: EstimatorConfig | None = None) -> None:
        check_int_range("n_params", n_params, 1)
        check_positive("dt", dt)
        self.n_params = n_params
        self.dt = float(dt)
        self.config = config if config is not None else EstimatorConfig()
        if not isinstance(self.config, EstimatorConfig):
            raise ConfigError(
                f"config must be an EstimatorConfig, got {type(self.config).__name__}"
            )
        self._check_config()
        self._W = np.zeros((n_params, n_params))
        self._Z = np.zeros(n_params)
        self._W_view = self._W.view()
        self._W_view.flags.writeable = False
        self._Z_view = self._Z.view()
        self._Z_view.flags.writeable = False
        self.steps = 0
        self.eigenvalues = np.zeros(n_params)
        self.eigenvectors = np.eye(n_params)
        self._unexcited_mask = np.ones(n_params)
        self.rank = 0
        self._scratch = np.empty((n_params, n_params))

    def _check_config(self) -> None:  # noqa: B027 - optional hook, most variants need none
        """Refuse parameters this variant cannot use with ``dt`` (raise ConfigError)."""

    # -- state ---------------------------------------------------------------------------

    @property
    def Z(self) -> np.ndarray:
        """(p,) read-only view of the LRE vector Z (``Z = W θ`` for exact data)."""
        return self._Z_view

    @property
    def W(self) -> np.ndarray:
        """(p, p) read-only view of the excitation matrix W (symmetric PSD)."""
        return self._W_view

    @property
    def excitation_matrix(self) -> np.ndarray:
        """Alias of :attr:`W`."""
        return self._W_view

    @property
    def unexcited_mask(self) -> np.ndarray:
        """(p,) 1.0 where ``eigenvalues < ε`` (unexcited direction), else 0.0."""
        return self._unexcited_mask

    @property
    def unexcited_projector(self) -> np.ndarray:
        """(p, p) W⊥: orthogonal projector onto N[W] = span{eigenvectors with λ < ε}.

        Zero when ``rank == p`` (paper eq. proj-unexcited). Computed on access from the
        step's eigendecomposition; prefer :meth:`project_unexcited` in a loop.
        """
        v = self.eigenvectors
        return (v * self._unexcited_mask) @ v.T

    @property
    def excited_projector(self) -> np.ndarray:
        """(p, p) orthogonal projector onto the excited subspace R[W] (``I − W⊥``)."""
        v = self.eigenvectors
        return (v * (1.0 - self._unexcited_mask)) @ v.T

    def project_unexcited(self, vector: np.ndarray) -> np.ndarray:
        """``W⊥ v``: projection of a (p,) vector on the unexcited subspace N[W]."""
        if self.rank == self.n_params:
            return np.zeros_like(vector, dtype=float)
        v = self.eigenvectors
        return v @ (self._unexcited_mask * (v.T @ vector))

    def project_excited(self, vector: np.ndarray) -> np.ndarray:
        """``(I − W⊥) v``: projection of a (p,) vector on the excited subspace R[W]."""
        if self.rank == self.n_params:
            return np.array(vector, dtype=float)
        return vector - self.project_unexcited(vector)

    def solve_shifted(self, scale: float, rhs: np.ndarray) -> np.ndarray:
        """Solve ``(I + scale·W) x = rhs`` with the step's eigendecomposition.

        ``x = V diag(1 / (1 + scale·λ)) Vᵀ rhs``; no factorisation is computed. Used by the
        semi-implicit parameter update (``scale = dt γ k_θ ≥ 0``).

        Args:
            scale: Non-negative factor on W.
            rhs: (p,) right-hand side.

        Returns:
            (p,) solution.
        """
        v = self.eigenvectors
        return v @ ((v.T @ rhs) / (1.0 + scale * self.eigenvalues))

    def set_state(
        self,
        w: np.ndarray,
        z: np.ndarray,
        eigenvalues: np.ndarray,
        eigenvectors: np.ndarray,
        steps: int,
    ) -> None:
        """Put the LRE in a state computed elsewhere (e.g. by the compiled loop).

        Args:
            w: (p, p) symmetric W.
            z: (p,) Z.
            eigenvalues: (p,) ascending eigenvalues of ``w`` (its single ``eigh``).
            eigenvectors: (p, p) the matching eigenvectors (columns).
            steps: Steps taken.
        """
        p = self.n_params
        self._W[:] = w
        self._Z[:] = z
        self.eigenvalues = np.array(eigenvalues, dtype=float).reshape(p)
        self.eigenvectors = np.array(eigenvectors, dtype=float).reshape(p, p)
        self.steps = int(steps)
        n_unexcited = int(np.searchsorted(self.eigenvalues, self.config.rank_threshold))
        mask = np.zeros(p)
        mask[:n_unexcited] = 1.0
        self._unexcited_mask = mask
        self.rank = p - n_unexcited

    # -- stepping ------------------------------------------------------------------------

    def step(self, regressor: np.ndarray, output: np.ndarray | float) -> None:
        """Advance one period with the sample ``(Φ, y)`` held over it.

        ``Z ← Z + dt Φ y − forgetting``, ``W ← W + dt Φ Φᵀ − forgetting`` (paper eqs. Z, W,
        forward Euler).

        Args:
            regressor: (p, m) regressor Φ (or (p,) for a scalar output).
            output: (m,) output y (or a scalar), with ``y = Φᵀ θ`` for exact data.
        """
        phi = np.asarray(regressor, dtype=float)
        self._advance(phi, self.dt * (phi @ output) if phi.ndim == 2 else self.dt * phi * output)

    def step_increment(self, regressor: np.ndarray, z_increment: np.ndarray) -> None:
        """Advance one period with an already integrated increment of Z.

        ``Z ← Z + z_increment − forgetting``, ``W ← W + dt Φ Φᵀ − forgetting``. With
        Remark 1's "integration by substitution", ``z_increment = Φ(x_k)[(x_{k+1} − x_k) −
        (f(x_k) + u_k) dt]`` (see :func:`arm_clac.filters.substitution_increment`), so no
        ẋ is ever needed.

        Args:
            regressor: (p, m) regressor Φ(x_k) (or (p,)).
            z_increment: (p,) increment of Z's information term over the period.
        """
        self._advance(np.asarray(regressor, dtype=float), np.asarray(z_increment, dtype=float))

    def _advance(self, phi: np.ndarray, dz: np.ndarray) -> None:
        p = self.n_params
        if phi.shape[0] != p or phi.ndim > 2:
            raise ValueError(f"regressor must have shape ({p},) or ({p}, m), got {phi.shape}")
        if dz.shape != (p,):
            raise ValueError(f"Z increment must have shape ({p},), got {dz.shape}")
        self._forget(phi)
        w, z, tmp = self._W, self._Z, self._scratch
        if phi.ndim == 1:
            np.outer(phi, phi, out=tmp)
        else:
            np.matmul(phi, phi.T, out=tmp)
        tmp *= self.dt
        w += tmp
        z += dz
        # Exact symmetry: (a + b)/2 is the same float as (b + a)/2.
        np.add(w, w.T, out=tmp)
        np.multiply(tmp, 0.5, out=w)
        self.steps += 1
        self._decompose()
        self._after_decomposition()

    def _decompose(self) -> None:
        """The step's single eigendecomposition of W, and everything derived from it."""
        self.eigenvalues, self.eigenvectors = np.linalg.eigh(self._W)
        self._update_masks()

    def _update_masks(self) -> None:
        # eigh returns ascending eigenvalues: the unexcited ones (λ < ε) come first.
        n_unexcited = int(np.searchsorted(self.eigenvalues, self.config.rank_threshold))
        if n_unexcited != self.n_params - self.rank:  # the mask changes with the rank only
            mask = np.zeros(self.n_params)
            mask[:n_unexcited] = 1.0
            self._unexcited_mask = mask
        self.rank = self.n_params - n_unexcited

    @abc.abstractmethod
    def _forget(self, regressor: np.ndarray) -> None:
        """Subtract this period's forgetting from ``self._W`` and ``self._Z`` in place."""

    def _after_decomposition(self) -> None:  # noqa: B027 - optional hook
        """Hook run after the step's eigendecomposition (default: nothing)."""


def regressor_gram_max_eigenvalue(regressor: np.ndarray) -> float:
    """``λ_max(Φ Φᵀ)`` of a (p,) or (p, m) regressor, via the smaller Gram matrix.

    ``λ_max(Φ Φᵀ) = λ_max(Φᵀ Φ)``; for ``min(p, m) ≤ 3`` a closed form of the largest
    eigenvalue of that Gram matrix is used (no decomposition), else ``eigvalsh``. This is
    the *regressor's* Gram matrix, not W: it costs no eigendecomposition of W.

    Returns:
        The largest eigenvalue (≥ 0).
    """
    phi = regressor
    if phi.ndim == 1:
        return float(phi @ phi)
    gram = phi.T @ phi if phi.shape[1] <= phi.shape[0] else phi @ phi.T
    size = gram.shape[0]
    if size == 1:
        return float(gram[0, 0])
    if size == 2:
        a, b, c = float(gram[0, 0]), float(gram[0, 1]), float(gram[1, 1])
        return 0.5 * (a + c) + math.hypot(0.5 * (a - c), b)
    if size == 3:
        return _symmetric3_max_eigenvalue(gram)
    return float(np.linalg.eigvalsh(gram)[-1])


def _symmetric3_max_eigenvalue(a: np.ndarray) -> float:
    """Largest eigenvalue of a symmetric 3×3 matrix (trigonometric closed form, Smith 1961)."""
    a00, a01, a02 = float(a[0, 0]), float(a[0, 1]), float(a[0, 2])
    a11, a12, a22 = float(a[1, 1]), float(a[1, 2]), float(a[2, 2])
    off = a01 * a01 + a02 * a02 + a12 * a12
    q = (a00 + a11 + a22) / 3.0
    d0, d1, d2 = a00 - q, a11 - q, a22 - q
    p2 = d0 * d0 + d1 * d1 + d2 * d2 + 2.0 * off
    if p2 <= 1e-300 or off <= 1e-32 * p2:
        return max(a00, a11, a22)
    p = math.sqrt(p2 / 6.0)
    # det((A − qI)/p) / 2, clamped against round-off to [−1, 1]
    det = d0 * (d1 * d2 - a12 * a12) - a01 * (a01 * d2 - a12 * a02) + a02 * (a01 * a12 - d1 * a02)
    r = min(1.0, max(-1.0, det / (2.0 * p * p * p)))
    return q + 2.0 * p * math.cos(math.acos(r) / 3.0)
