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
    ``W θ = W_ind (θ_ind + K θ_dep)``. The columns after the inertial ones (friction,
    armature) are kept: when pivoting leaves one dependent (the armature of a joint whose
    link inertia about the axis has the same column, e.g. the first joint), the kept
    columns are taken first and the inertial ones pivoted on what they leave, so the
    inertia joins the armature's base parameter (``joint1.armature + 1·joint1.Izz``).

    Args:
        w: (N, p_std) standard regressors stacked over random states.
        n_inertial: Number of inertial columns (the rest are friction, all kept).
        where: The robot's file, for messages.

    Raises:
        ModelError: a friction column is not identifiable, or the reconstruction fails.
    """
    n_std = w.shape[1]
    scale = np.linalg.norm(w, axis=0)
    live = np.flatnonzero(scale > RANK_TOLERANCE * scale.max())
    ws = w[:, live] / scale[live]
    kept = np.flatnonzero(live >= n_inertial)  # positions in `live` of the kept columns
    ind, dep, k = _pivoted(ws, np.zeros(0, dtype=np.intp))
    if not np.all(np.isin(kept, ind)):  # an armature column among the dependent ones
        ind, dep, k = _pivoted(ws, kept)
    k = k / scale[live[ind]][:, None] * scale[live[dep]][None, :]
    ind, dep = live[ind], live[dep]
    rank = ind.size
    k[np.abs(k) < RANK_TOLERANCE] = 0.0
    smap = np.zeros((rank, n_std))
    smap[np.arange(rank), ind] = 1.0
    smap[:, dep] = k
    order = np.argsort(ind)
    ind, smap = ind[order], smap[order]
    if not np.all(np.isin(np.arange(n_inertial, n_std), ind)):
        raise ModelError(
            f"base parameters of {where}: a friction or armature column is not identifiable"
        )
    theta = np.random.default_rng(IDENTIFICATION_SEED).standard_normal(n_std)
    err = np.max(np.abs(w[:, ind] @ (smap @ theta) - w @ theta))
    if err > 1e-9 * max(1.0, float(np.max(np.abs(w @ theta)))):
        raise ModelError(
            f"base parameters of {where}: reconstruction error {err:.3g}; "
            "the regressor is numerically ill-conditioned"
        )
    return ind.astype(np.intp), smap


def _pivoted(ws: np.ndarray, first: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Independent and dependent columns of ``ws`` and ``K`` with ``ws_dep = ws_ind K``.

    Pivoted QR (``ws P = Q R``, ``K = R11⁻¹ R12``); columns ``first`` are taken before
    pivoting (QR of ``[ws_first | ws_rest]`` with pivoting on the rest only).
    """
    import scipy.linalg  # here: importing scipy.linalg costs ~0.3 s at start-up

    rest = np.setdiff1d(np.arange(ws.shape[1]), first)
    residual, r1 = ws[:, rest], None
    if first.size:
        q1, r1 = np.linalg.qr(ws[:, first])
        residual = residual - q1 @ (q1.T @ residual)
    _, r, perm = scipy.linalg.qr(residual, mode="economic", pivoting=True)
    pivots = np.abs(np.diag(r))
    top = 1.0 if first.size else pivots[0]
    rank = int(np.sum(pivots > RANK_TOLERANCE * top))
    if r1 is not None and np.min(np.abs(np.diag(r1))) <= RANK_TOLERANCE:
        rank = -1  # the kept columns are dependent among themselves
    if rank < 0:
        return first, rest, np.zeros((first.size, rest.size))
    ind = np.concatenate([first, rest[perm[:rank]]]).astype(np.intp)
    dep = rest[perm[rank:]].astype(np.intp)
    if first.size:
        k = np.linalg.lstsq(ws[:, ind], ws[:, dep], rcond=None)[0]
    else:
        k = scipy.linalg.solve_triangular(r[:rank, :rank], r[:rank, rank:])
    return ind, dep, k


def combination_name(std_names: tuple[str, ...], row: np.ndarray, pivot: int) -> str:
    """``"shoulder.Iyy + 0.64·elbow.m"`` for a base parameter row."""
    terms = [std_names[pivot]]
    for j in np.flatnonzero(row):
        if j != pivot:
            c = float(row[j])
            sign = "-" if c < 0 else "+"
            terms.append(f"{sign} {abs(c):.4g}·{std_names[j]}")
    return " ".join(terms)
