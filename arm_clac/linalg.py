"""Matrix products for the per-period kernels: plain loops when small, BLAS when large.

A BLAS call from compiled code costs ~0.2 µs of overhead, many times the arithmetic of a
7×7 product; above :data:`BLAS_WORK` multiply-adds the BLAS routine is faster. Both compute
the same products (the summation order, hence the last bits, may differ).
"""

from __future__ import annotations

import numpy as np

from arm_clac.jit import kernel

BLAS_WORK = 4096
"""Multiply-adds of a product above which BLAS is called."""


@kernel
def matvec(a: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``a @ x`` for an (m, k) matrix (any layout) and a (k,) vector."""
    m, k = a.shape
    if m * k > BLAS_WORK and (a.flags.c_contiguous or a.flags.f_contiguous):
        return a @ x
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
    out = np.zeros((m, n))
    for i in range(m):
        for j in range(k):
            aij = a[i, j]
            for c in range(n):
                out[i, c] += aij * b[j, c]
    return out
