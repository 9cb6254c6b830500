"""The coefficients of an identification-optimal Fourier excitation, found with SciPy.

The criterion is a function of the stacked base regressor over one period,

    W = [Y(q(t_1), q̇(t_1), q̈(t_1)); …; Y(q(t_N), q̇(t_N), q̈(t_N))]   (N·n × p),

with ``Y`` the base parameterisation (``Y θ = M q̈ + C q̇ + D q̇ + g``) and singular values
``s_1 ≥ … ≥ s_p``:

* ``cond`` (Gautier & Khalil 1992): ``κ(W) = s_1/s_p``, minimised (as ``log κ``);
* ``logdet``: ``log det(WᵀW/N) = 2 Σ log s_i − p log N`` (N states), maximised.

The optimiser works on the raw coefficients ``(a, b)`` of every joint (n·2H numbers); each
is mapped to a series inside the bounds by construction
(:func:`~arm_clac.reference.fourier.bounded_series`), so the search itself is unconstrained
(SciPy's ``minimize``, Powell's method, from a start drawn from the seed). The criterion is
evaluated on a coarse grid of :data:`SAMPLES_PER_HARMONIC` samples per harmonic per period;
the caller rescales the result on the dt grid.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from arm_clac.reference.base import Reference
from arm_clac.reference.fourier import FourierSeries, Room, bounded_series, period_grid

CRITERIA = ("cond", "logdet")
"""The criteria of the design (module docstring)."""

SAMPLES_PER_HARMONIC = 24
"""Design-grid samples per period and harmonic (at least :data:`MIN_SAMPLES`): the regressor
holds products of up to a few harmonics, 24 samples per harmonic resolve them."""

MIN_SAMPLES = 120
"""Fewest design-grid samples per period."""

Regressor = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""``Y(q, q̇, q̈)`` (n, p) of one state, the base parameterisation."""

Progress = Callable[[int, int, float], None]
"""``progress(evaluations, budget, best criterion)`` during the search."""


@dataclass(frozen=True)
class Design:
    """The result of a search.

    Attributes:
        series: The bounded series (scaled on the design grid).
        value: Its criterion on the design grid (``κ(W)``, or ``log det(WᵀW/N)``).
        evaluations: Criterion evaluations spent.
    """

    series: FourierSeries
    value: float
    evaluations: int


def stacked(regressor: Regressor, path: Reference, times: np.ndarray) -> np.ndarray:
    """W (N·n × p): ``Y`` of ``path`` at each of ``times``, rows stacked in time order."""
    q, qd, qdd = path.evaluate_many(times)
    return np.concatenate([regressor(q[k], qd[k], qdd[k]) for k in range(len(times))], axis=0)


def criterion_value(w: np.ndarray, criterion: str, samples: int) -> float:
    """``κ(W)`` (``cond``; ``inf`` when rank deficient) or ``log det(WᵀW/N)`` (``logdet``).

    ``samples``: N, the states stacked in ``w``.
    """
    cond, logdet = _criteria(np.linalg.svd(w, compute_uv=False), samples)
    return cond if criterion == "cond" else logdet


def _criteria(s: np.ndarray, samples: int) -> tuple[float, float]:
    """``(κ, log det(WᵀW/N))`` of the singular values ``s`` (descending) of W."""
    cond = float(s[0] / s[-1]) if s[-1] > 0 else math.inf
    with np.errstate(divide="ignore"):
        return cond, float(2.0 * np.sum(np.log(s)) - len(s) * math.log(samples))


def design(
    regressor: Regressor,
    centre: np.ndarray,
    room: Room,
    *,
    period: float,
    harmonics: int,
    seed: int,
    criterion: str,
    evaluations: int,
    progress: Progress | None = None,
) -> Design:
    """The coefficients optimising ``criterion`` within ``room`` (module docstring).

    Start: ``a_jk, b_jk ~ N(0, 1)/k`` from ``numpy.random.default_rng(seed)``. Search:
    ``scipy.optimize.minimize(method="Powell")`` on ``log κ`` or ``−log det`` of the
    bounded series, at most ``evaluations`` criterion evaluations; the best point seen is
    returned (the search is deterministic: the same inputs give the same coefficients).
    """
    from scipy.optimize import minimize  # SciPy is slow to import

    n = len(centre)
    grid = period_grid(period, max(MIN_SAMPLES, SAMPLES_PER_HARMONIC * harmonics))
    rng = np.random.default_rng(seed)
    k = np.arange(1, harmonics + 1)
    x0 = (rng.standard_normal((2, n, harmonics)) / k).ravel()
    best: dict[str, object] = {"cost": math.inf, "x": x0}
    count = [0]

    def series_of(x: np.ndarray) -> FourierSeries:
        ab = x.reshape(2, n, harmonics)
        return bounded_series(centre, ab[0], ab[1], period, room, grid)

    def cost(x: np.ndarray) -> float:
        value = criterion_value(stacked(regressor, series_of(x), grid), criterion, len(grid))
        c = math.log(value) if criterion == "cond" else -value
        c = c if math.isfinite(c) else 1e300
        count[0] += 1
        if c < float(best["cost"]):  # type: ignore[arg-type]
            best["cost"], best["x"] = c, np.array(x)
        if progress is not None:
            progress(count[0], evaluations, _value(float(best["cost"]), criterion))  # type: ignore[arg-type]
        return c

    cost(x0)
    minimize(
        cost,
        x0,
        method="Powell",
        options={"maxfev": max(1, evaluations - 1), "xtol": 1e-4, "ftol": 1e-6},
    )
    x = np.asarray(best["x"])
    return Design(series_of(x), _value(float(best["cost"]), criterion), count[0])  # type: ignore[arg-type]


def _value(cost: float, criterion: str) -> float:
    """The criterion of a cost (``κ = e^cost``, ``log det = −cost``)."""
    if cost >= 1e300:
        return math.inf if criterion == "cond" else -math.inf
    return math.exp(cost) if criterion == "cond" else -cost


@dataclass(frozen=True)
class Summary:
    """How well a stacked base regressor W (N·n × p) excites θ.

    Attributes:
        rank: Singular values above ``s_1 · max(N·n, p) · ε_machine`` (NumPy's rule).
        condition: ``κ(W) = s_1/s_p`` (``inf`` when rank deficient).
        logdet: ``log det(WᵀW/N)`` (N: the samples, ``-inf`` when rank deficient).
        independence: (p,) per parameter, the sine of the angle between its column
            ``w_i`` and the span of the others, ``1/sqrt(‖w_i‖² [(WᵀW)⁻¹]_ii)`` ∈ [0, 1]:
            1 is orthogonal to the others, near 0 nearly a combination of them (its
            estimate is then poorly determined by this trajectory).
    """

    rank: int
    condition: float
    logdet: float
    independence: np.ndarray


def summary(w: np.ndarray, samples: int) -> Summary:
    """The :class:`Summary` of ``w`` stacked over ``samples`` states."""
    _, s, vt = np.linalg.svd(w, full_matrices=False)
    p = len(s)
    rank = int(np.sum(s > s[0] * max(w.shape) * np.finfo(float).eps))
    cond, logdet = _criteria(s, samples)
    with np.errstate(divide="ignore"):
        # diag((WᵀW)⁻¹) = Σ_k v_ik² / s_k²  (0 where s_k = 0: no information at all)
        inv_diag = np.sum((vt.T / np.where(s > 0, s, np.inf)) ** 2, axis=1)
        norms = np.linalg.norm(w, axis=0)
        independence = np.where((rank == p) & (norms > 0), 1.0 / np.sqrt(norms**2 * inv_diag), 0.0)
    return Summary(rank, cond, logdet, independence)
