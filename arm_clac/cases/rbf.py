"""The RBF network of Case C (eq. RBFNN, eq. compactform) and its ideal weights θ*.

RBF network (eq. RBFNN): ``ψ_j ≈ φ_jᵀ θ_j*`` with ``p_j = 5`` Gaussians
``φ_{j,l} = exp(−(s − μ_l)²/η²)`` per subsystem, centres ``μ = −4, −2, 0, 2, 4``, width
``η = 4`` (the paper's ``/η²``, no factor 2). The argument ``s`` (``rbf_input``):

* ``"own_state"`` (default): ``φ_j(x_j)``. ψ_j of §IV-C depends on ``x_j`` only and the
  paper's centres are scalars, so this is the network the simulation describes.
* ``"leading_states"``: ``φ_j(x̄_j)``, ``x̄_j = [x1 … x_j]``, as eq. RBFNN is written, with
  the scalar centres read as points ``μ_l·1_j`` on the diagonal:
  ``φ_{j,l}(x̄_j) = Π_{i≤j} exp(−(x_i − μ_l)²/η²)``.

Compact form (eq. compactform): ``ẋ = F(x, u) + Φ(x)ᵀ θ* + Δ``, ``F = [x2, x3, u]``,
``Φ = blockdiag(φ1, φ2, φ3)`` of shape (15, 3) (column j holds φ_j in rows 5j … 5j+4),
``θ* = [θ1*; θ2*; θ3*]``.

**θ_true.** The network has no true weights. The metrics' ``theta_true`` is the
least-squares best fit ``θ_j* = argmin Σ_g (φ_j(s_g)ᵀθ_j − ψ_j(s_g))²`` over a uniform grid
of ``ideal_weight_grid`` points per axis on the compact set ``Ω = ideal_weight_interval``
(per state; ``Ω^j`` for ``"leading_states"``), i.e. eq. RBFNN's optimal weights with δ_j
the residual. The Gaussians overlap heavily, so θ* is large and ill-determined along weak
directions; the primary estimation metric is therefore ``psi_estimation_rms``: the RMS of
``ψ̂_j − ψ_j`` along the trajectory over ``t ≥ t_end/2``, per subsystem.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Literal, NamedTuple

import numpy as np

N_STATES = 3
"""n, the order of the plant."""

RbfInput = Literal["own_state", "leading_states"]

THETA_TRUE_DEFINITION = (
    "least-squares best-fit RBF weights of psi_j on a uniform grid over the compact set "
    "ideal_weight_interval (per state; its j-th power for rbf_input='leading_states'); "
    "the network has no true weights, psi_estimation_rms is the primary estimation metric"
)


def unknown_function(j: int, s: np.ndarray | float) -> np.ndarray:
    """ψ_j of §IV-C evaluated at ``s = x_j`` (vectorised; ``j`` is 0-based).

    ``ψ1 = 0.1 s² + 0.5 sin s``, ``ψ2 = 0.1 s² + 0.5 cos s``, ``ψ3 = 0.1 s² + 0.5 sin s``.
    """
    s = np.asarray(s, dtype=float)
    trig = np.cos(s) if j == 1 else np.sin(s)
    return 0.1 * s * s + 0.5 * trig


def rbf_features(
    x: np.ndarray,
    centres: np.ndarray,
    width: float,
    rbf_input: RbfInput = "own_state",
    out: np.ndarray | None = None,
) -> np.ndarray:
    """The RBF regressors φ_j of every subsystem, as rows (eq. RBFNN).

    ``own_state``: ``φ_{j,l} = exp(−(x_j − μ_l)²/η²)``; ``leading_states``:
    ``φ_{j,l}(x̄_j) = exp(−‖x̄_j − μ_l 1_j‖²/η²) = Π_{i≤j} exp(−(x_i − μ_l)²/η²)``.

    Args:
        x: (n,) state, or (..., n) states.
        centres: (p_j,) centres μ_l.
        width: η.
        rbf_input: Argument of φ_j (see the module docstring).
        out: Optional preallocated (n, p_j) array for a single state (no allocation).

    Returns:
        (n, p_j) array (``(..., n, p_j)`` for stacked states), row j = φ_j.
    """
    d = np.asarray(x, dtype=float)[..., :, None] - centres
    if out is None:
        out = np.empty(d.shape)
    np.multiply(d, d, out=out)
    out *= -1.0 / (width * width)
    np.exp(out, out=out)
    if rbf_input == "leading_states":
        np.cumprod(out, axis=-2, out=out)
    return out


def block_regressor(features: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``Φ = blockdiag(φ1, …, φn)`` (eq. compactform), (n p_j, n): column j holds φ_j.

    Args:
        features: (n, p_j) rows φ_j (from :func:`rbf_features`).
        out: Optional preallocated (n p_j, n) array whose off-block entries are zero.

    Returns:
        Φ, so that ``Φᵀθ = [φ1ᵀθ1, …, φnᵀθn]`` and ``Φ z = [φ1 z1; …; φn zn]``.
    """
    n, pj = features.shape
    if out is None:
        out = np.zeros((n * pj, n))
    np.put(out, _block_index(n, pj), features)
    return out


@functools.cache
def _block_index(n: int, pj: int) -> np.ndarray:
    """Flat indices of Φ[j p_j + l, j] in a C-ordered (n p_j, n) array, row-major in (j, l)."""
    row = np.arange(n * pj)
    return row * n + row // pj


class IdealWeights(NamedTuple):
    """θ* of the metrics and how well it fits.

    Attributes:
        theta: (n p_j,) least-squares weights on the grid over Ω.
        fit_rms: (n,) RMS of ``φ_jᵀθ_j* − ψ_j`` on that grid (the δ_j of eq. RBFNN).
        fit_max: (n,) max ``|φ_jᵀθ_j* − ψ_j|`` on that grid.
    """

    theta: np.ndarray
    fit_rms: np.ndarray
    fit_max: np.ndarray


def ideal_weights(
    centres: Sequence[float],
    width: float,
    rbf_input: RbfInput,
    interval: tuple[float, float],
    grid_points: int,
) -> IdealWeights:
    """θ* = least-squares RBF weights of ψ_j on a uniform grid over Ω (see the module).

    For ``own_state`` the grid is ``grid_points`` points on Ω; for ``leading_states`` it is
    their j-fold product (φ_j depends on x̄_j, ψ_j on its last entry).

    Args:
        centres: Centres μ_l of the Gaussians of every subsystem.
        width: Width η of every Gaussian.
        rbf_input: Argument of φ_j (see the module docstring).
        interval: Ω = [lo, hi] per state.
        grid_points: Grid points per axis.
    """
    lo, hi = interval
    axis = np.linspace(lo, hi, grid_points)
    mu = np.asarray(centres, dtype=float)
    theta, rms, worst = [], [], []
    for j in range(N_STATES):
        dims = 1 if rbf_input == "own_state" else j + 1
        grid = np.stack(np.meshgrid(*([axis] * dims), indexing="ij"), axis=-1).reshape(-1, dims)
        gauss = rbf_features(grid, mu, width)  # (G, dims, p_j)
        basis = np.prod(gauss, axis=1)
        target = unknown_function(j, grid[:, -1])
        th, *_ = np.linalg.lstsq(basis, target, rcond=None)
        resid = basis @ th - target
        theta.append(th)
        rms.append(float(np.sqrt(np.mean(resid * resid))))
        worst.append(float(np.abs(resid).max()))
    return IdealWeights(np.concatenate(theta), np.array(rms), np.array(worst))
