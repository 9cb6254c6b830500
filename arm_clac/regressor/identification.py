"""Base (identifiable) parameters of a regressor: pivoted QR on stacked standard regressors."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from arm_clac.errors import ModelError
from arm_clac.regressor.base import IDENTIFICATION_SEED

RANK_TOLERANCE = 1e-9
"""A scaled pivot ``|R_kk| ≤ RANK_TOLERANCE · |R_00|`` counts as dependent."""


def identify_base(
    w: np.ndarray, n_inertial: int, where: Path | str | None
) -> tuple[np.ndarray, np.ndarray]:
    """Independent standard columns of ``w`` and the (r, p_std) map to the base parameters.

    With column scales ``s`` and ``W S⁻¹ P = Q R`` (pivoted QR), the dependent columns
    satisfy ``W_dep = W_ind K``, ``K = S_ind⁻¹ R11⁻¹ R12 S_dep``, hence
    ``W θ = W_ind (θ_ind + K θ_dep)``.

    Args:
        w: (N, p_std) standard regressors stacked over random states.
        n_inertial: Number of inertial columns (the rest are friction, all kept).
        where: The robot's file, for messages.

    Raises:
        ModelError: a friction column is not identifiable, or the reconstruction fails.
    """
    import scipy.linalg  # here: importing scipy.linalg costs ~0.3 s at start-up

    n_std = w.shape[1]
    scale = np.linalg.norm(w, axis=0)
    live = np.flatnonzero(scale > RANK_TOLERANCE * scale.max())
    ws = w[:, live] / scale[live]
    _, r, perm = scipy.linalg.qr(ws, mode="economic", pivoting=True)
    pivots = np.abs(np.diag(r))
    rank = int(np.sum(pivots > RANK_TOLERANCE * pivots[0]))
    ind, dep = live[perm[:rank]], live[perm[rank:]]
    k = scipy.linalg.solve_triangular(r[:rank, :rank], r[:rank, rank:])
    k = k / scale[ind][:, None] * scale[dep][None, :]
    k[np.abs(k) < RANK_TOLERANCE] = 0.0
    smap = np.zeros((rank, n_std))
    smap[np.arange(rank), ind] = 1.0
    smap[:, dep] = k
    order = np.argsort(ind)
    ind, smap = ind[order], smap[order]
    if not np.all(np.isin(np.arange(n_inertial, n_std), ind)):
        raise ModelError(f"base parameters of {where}: a friction column is not identifiable")
    theta = np.random.default_rng(IDENTIFICATION_SEED).standard_normal(n_std)
    err = np.max(np.abs(w[:, ind] @ (smap @ theta) - w @ theta))
    if err > 1e-9 * max(1.0, float(np.max(np.abs(w @ theta)))):
        raise ModelError(
            f"base parameters of {where}: reconstruction error {err:.3g}; "
            "the regressor is numerically ill-conditioned"
        )
    return ind.astype(np.intp), smap


def combination_name(std_names: tuple[str, ...], row: np.ndarray, pivot: int) -> str:
    """``"shoulder.Iyy + 0.64·elbow.m"`` for a base parameter row."""
    terms = [std_names[pivot]]
    for j in np.flatnonzero(row):
        if j != pivot:
            c = float(row[j])
            sign = "-" if c < 0 else "+"
            terms.append(f"{sign} {abs(c):.4g}·{std_names[j]}")
    return " ".join(terms)
