"""Products for the per-period kernels: loops, and BLAS for large products.

Numba's ``@`` and ``a[:] = b`` compile BLAS wrappers and shape-error formatting into every
caller (seconds of first-run compilation); :func:`matmul` calls BLAS above
:data:`BLAS_WORK` multiply-adds (the last bits may then differ).
"""

from __future__ import annotations

import numpy as np

from arm_clac.jit import kernel

BLAS_WORK = 4096
"""Multiply-adds of a product above which BLAS is called."""


@kernel
def dot(x: np.ndarray, y: np.ndarray) -> float:
    """``x @ y`` for two (k,) vectors."""
    total = 0.0
    for i in range(x.shape[0]):
        total += x[i] * y[i]
    return total


@kernel
def matvec(a: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``a @ x`` for an (m, k) matrix (any layout) and a (k,) vector."""
    m, k = a.shape
    out = np.empty(m)
    for i in range(m):
        total = 0.0
        for j in range(k):
            total += a[i, j] * x[j]
        out[i] = total
    return out


@kernel
def matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` for (m, k) and (k, n) matrices (any layout)."""
    m, k = a.shape
    n = b.shape[1]
    contiguous = (a.flags.c_contiguous or a.flags.f_contiguous) and (
        b.flags.c_contiguous or b.flags.f_contiguous
    )
    if m * k * n > BLAS_WORK and contiguous:
        return a @ b
    out = np.empty((m, n))
    matmul_into(out, a, b)
    return out


@kernel
def matmul_into(out: np.ndarray, a: np.ndarray, b: np.ndarray) -> None:
    """``out[:, :] = a @ b`` for (m, k) and (k, n) matrices (any layout), as loops."""
    for i in range(out.shape[0]):
        for c in range(out.shape[1]):
            out[i, c] = 0.0
        for j in range(a.shape[1]):
            aij = a[i, j]
            for c in range(out.shape[1]):
                out[i, c] += aij * b[j, c]
