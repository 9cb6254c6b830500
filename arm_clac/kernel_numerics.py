"""Compiled scalar and BLAS/LAPACK helpers that round exactly like Python and NumPy.

The kernels of :mod:`arm_clac.kernels` must reproduce the reference loop bit for bit:

* Python's ``math.hypot`` is not the C library's: :func:`py_hypot` is CPython's algorithm
  (3.10–3.11 ``vector_norm``), checked by :func:`hypot_matches_python`;
* Python's ``min``/``max`` and NumPy's ``minimum``/``maximum`` treat NaN differently:
  :func:`py_max`, :func:`py_min`, :func:`np_maximum`, :func:`np_minimum`;
* NumPy computes ``A @ A.T`` with BLAS ``dsyrk`` (a general ``dgemm`` can differ in the
  last bit): :func:`syrk`, through SciPy's BLAS;
* everything else (``@``, ``eigh``, ``eigvalsh``) is Numba's, which calls the same
  routines of SciPy's BLAS/LAPACK as NumPy calls of its own;
  :func:`linear_algebra_matches_numpy` checks that both libraries round alike here.
"""

from __future__ import annotations

import math

import llvmlite.binding as llvm
import numpy as np
from numba import njit, types
from numba.extending import get_cython_function_address

# BLAS dsyrk (Fortran interface) from SciPy, bound by symbol name so that the kernels
# calling it can be cached on disk (a ctypes pointer cannot).
llvm.add_symbol("arm_clac_dsyrk", get_cython_function_address("scipy.linalg.cython_blas", "dsyrk"))
_dsyrk = types.ExternalFunction("arm_clac_dsyrk", types.void(*(types.voidptr,) * 10))

_T27 = 134217729.0  # 2**27 + 1, Dekker's split constant


@njit(cache=True)
def py_max(a: float, b: float) -> float:
    """Python's ``max(a, b)``: ``b`` only if ``b > a`` (so a NaN ``a`` is returned)."""
    return b if b > a else a


@njit(cache=True)
def py_min(a: float, b: float) -> float:
    """Python's ``min(a, b)``: ``b`` only if ``b < a``."""
    return b if b < a else a


@njit(cache=True)
def np_maximum(a: float, b: float) -> float:
    """NumPy's ``maximum``: NaN if either is NaN."""
    if a != a:
        return a
    if b != b:
        return b
    return a if a >= b else b


@njit(cache=True)
def np_minimum(a: float, b: float) -> float:
    """NumPy's ``minimum``: NaN if either is NaN."""
    if a != a:
        return a
    if b != b:
        return b
    return a if a <= b else b


@njit(cache=True)
def py_hypot(x: float, y: float) -> float:
    """``math.hypot(x, y)`` exactly as CPython 3.10–3.11 compute it (``vector_norm``).

    ``√(x² + y²)`` scaled to [0.5, 1), with the squares split à la Dekker and summed with
    error compensation, then one Newton correction. The C library's ``hypot`` differs from
    it in ~0.1 % of the last bits.
    """
    ax, ay = abs(x), abs(y)
    if ax != ax or ay != ay:
        if math.isinf(ax) or math.isinf(ay):
            return math.inf
        return math.nan
    mx = ax if ax > ay else ay
    if math.isinf(mx):
        return mx
    if mx == 0.0:
        return mx
    _, max_e = math.frexp(mx)
    csum, frac1, frac2, frac3 = 1.0, 0.0, 0.0, 0.0
    if max_e >= -1023:
        scale = math.ldexp(1.0, -max_e)
        for i in range(2):
            v = ax if i == 0 else ay
            v *= scale
            t = v * _T27
            hi = t - (t - v)
            lo = v - hi
            s = hi * hi
            old = csum
            csum += s
            frac1 += (old - csum) + s
            s = 2.0 * hi * lo
            old = csum
            csum += s
            frac2 += (old - csum) + s
            frac3 += lo * lo
        h = math.sqrt(csum - 1.0 + (frac1 + frac2 + frac3))
        t = h * _T27
        hi = t - (t - h)
        lo = h - hi
        s = -hi * hi
        old = csum
        csum += s
        frac1 += (old - csum) + s
        s = -2.0 * hi * lo
        old = csum
        csum += s
        frac2 += (old - csum) + s
        s = -lo * lo
        old = csum
        csum += s
        frac3 += (old - csum) + s
        s = csum - 1.0 + (frac1 + frac2 + frac3)
        return (h + s / (2.0 * h)) / scale
    for i in range(2):
        v = (ax if i == 0 else ay) / mx
        v = v * v
        old = csum
        csum += v
        frac1 += (old - csum) + v
    return mx * math.sqrt(csum - 1.0 + frac1)


@njit(cache=True)
def _py_hypot_all(xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    out = np.empty(xs.shape[0])
    for i in range(xs.shape[0]):
        out[i] = py_hypot(xs[i], ys[i])
    return out


def hypot_matches_python(samples: int = 20000, seed: int = 0) -> bool:
    """True when :func:`py_hypot` equals ``math.hypot`` bit for bit on random and edge inputs."""
    rng = np.random.default_rng(seed)
    edge = [0.0, -0.0, 1e-310, 5e-324, 1e308, 1.0, 3.0, 4.0, math.inf, -math.inf, math.nan]
    xs = np.concatenate(
        [rng.standard_normal(samples) * 10.0 ** rng.integers(-8, 8, samples), np.repeat(edge, 11)]
    )
    ys = np.concatenate(
        [rng.standard_normal(samples) * 10.0 ** rng.integers(-8, 8, samples), np.tile(edge, 11)]
    )
    ref = np.array([math.hypot(a, b) for a, b in zip(xs.tolist(), ys.tolist(), strict=True)])
    return bool(np.array_equal(ref, _py_hypot_all(xs, ys), equal_nan=True))


@njit(cache=True)
def syrk(a: np.ndarray, out: np.ndarray, transpose: bool) -> None:
    """``out = a @ a.T`` (or ``a.T @ a``) as NumPy computes it for a C-contiguous ``a``.

    NumPy recognises ``a @ a.T`` and calls BLAS ``dsyrk`` for the upper triangle (row
    major), then mirrors it; a general product (``dgemm``) can differ in the last bit. The
    same ``dsyrk`` is called here through SciPy's BLAS (row-major upper = column-major
    lower, with the transposition flipped), and mirrored the same way.
    """
    rows, cols = a.shape
    size, inner = (cols, rows) if transpose else (rows, cols)
    flags = np.array([ord("L"), ord("N") if transpose else ord("T")], dtype=np.uint8)
    dims = np.array([size, inner, cols], dtype=np.int32)
    scalars = np.array([1.0, 0.0])
    _dsyrk(  # type: ignore[call-overload]  # a Numba external function
        flags[0:].ctypes,
        flags[1:].ctypes,
        dims[0:].ctypes,
        dims[1:].ctypes,
        scalars[0:].ctypes,
        a.ctypes,
        dims[2:].ctypes,
        scalars[1:].ctypes,
        out.ctypes,
        dims[0:].ctypes,
    )
    for i in range(size):
        for j in range(i + 1, size):
            out[j, i] = out[i, j]


@njit(cache=True)
def _products(
    a: np.ndarray, b: np.ndarray, x: np.ndarray, phi: np.ndarray
) -> tuple[np.ndarray, ...]:
    """The kinds of products the kernels compute, for :func:`linear_algebra_matches_numpy`."""
    m = a.shape[0]
    aat, ata = np.empty((m, m)), np.empty((phi.shape[1], phi.shape[1]))
    syrk(phi, aat, False)
    syrk(phi, ata, True)
    lam, vec = np.linalg.eigh(b)
    out = np.empty(m)
    np.dot(a.T, x, out)
    return (
        a @ x,
        x @ a,
        out,
        a @ b.T,
        np.array([np.dot(x, x)]),
        aat,
        ata,
        lam,
        vec,
        np.linalg.eigvalsh(phi.T @ phi),
    )


def linear_algebra_matches_numpy(seed: int = 0) -> bool:
    """True when the kernels' BLAS/LAPACK products equal NumPy's bit for bit here.

    The kernels call SciPy's BLAS/LAPACK and NumPy calls its own; with the wheels of
    PyPI both are the same OpenBLAS, but another build of either (MKL, a distribution's
    BLAS) may round differently. Checked on random inputs of the sizes arms have.
    """
    rng = np.random.default_rng(seed)
    for p in (2, 3, 7, 8, 18, 22, 42, 50):
        for m in (2, 3, 6, 7):
            a = rng.standard_normal((p, p))
            b = a @ a.T
            x, phi = rng.standard_normal(p), rng.standard_normal((p, m))
            gram = phi.T @ phi
            expected = (
                a @ x,
                x @ a,
                a.T @ x,
                a @ b.T,
                np.array([x @ x]),
                phi @ phi.T,
                gram,
                *np.linalg.eigh(b),
                np.linalg.eigvalsh(gram),
            )
            got = _products(a, b, x, phi)
            if not all(np.array_equal(e, g) for e, g in zip(expected, got, strict=True)):
                return False
    return True


@njit(cache=True)
def _symmetric3_max_eigenvalue(a: np.ndarray) -> float:
    """:func:`arm_clac.estimators.base._symmetric3_max_eigenvalue`, same operations."""
    a00, a01, a02 = a[0, 0], a[0, 1], a[0, 2]
    a11, a12, a22 = a[1, 1], a[1, 2], a[2, 2]
    off = a01 * a01 + a02 * a02 + a12 * a12
    q = (a00 + a11 + a22) / 3.0
    d0, d1, d2 = a00 - q, a11 - q, a22 - q
    p2 = d0 * d0 + d1 * d1 + d2 * d2 + 2.0 * off
    if p2 <= 1e-300 or off <= 1e-32 * p2:
        return py_max(py_max(a00, a11), a22)
    p = math.sqrt(p2 / 6.0)
    det = d0 * (d1 * d2 - a12 * a12) - a01 * (a01 * d2 - a12 * a02) + a02 * (a01 * a12 - d1 * a02)
    r = py_min(1.0, py_max(-1.0, det / (2.0 * p * p * p)))
    return q + 2.0 * p * math.cos(math.acos(r) / 3.0)


@njit(cache=True)
def gram_max_eigenvalue(phi: np.ndarray) -> float:
    """:func:`arm_clac.estimators.base.regressor_gram_max_eigenvalue` of a (p, m) Φ."""
    p, m = phi.shape
    if m == 1:  # NumPy's (1, p) @ (p, 1) is a dot product
        column = phi[:, 0].copy()
        return np.dot(column, column)
    size = min(p, m)
    gram = np.empty((size, size))
    syrk(phi, gram, m <= p)
    if size == 1:
        return gram[0, 0]
    if size == 2:
        a, b, c = gram[0, 0], gram[0, 1], gram[1, 1]
        return 0.5 * (a + c) + py_hypot(0.5 * (a - c), b)
    if size == 3:
        return _symmetric3_max_eigenvalue(gram)
    return np.linalg.eigvalsh(gram)[-1]


@njit(cache=True)
def eigh(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``numpy.linalg.eigh(w)`` through the same LAPACK routine (for the bench's floor)."""
    return np.linalg.eigh(w)
