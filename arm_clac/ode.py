"""Classical Runge–Kutta for the paper's three-state ODE examples (Cases B and C).

The plants have three scalar states, so plain Python floats beat NumPy arrays by far.
"""

from __future__ import annotations

from collections.abc import Callable

State3 = tuple[float, float, float]
Rate3 = Callable[..., State3]
"""``rate(x1, x2, x3, t, *params) -> ẋ``: the plant's right-hand side, input in ``params``."""


def rk4(rate: Rate3, x: State3, t: float, h: float, substeps: int, *params: object) -> State3:
    """Integrate ``ẋ = rate(x, t, *params)`` over ``substeps`` RK4 steps of ``h`` [s] from ``t``.

    Local error O(h⁵) per step; the control input, passed in ``params``, is held (ZOH).
    """
    x1, x2, x3 = x
    m = 0.5 * h
    for i in range(substeps):
        s = t + i * h
        g = s + m
        a = rate(x1, x2, x3, s, *params)
        b = rate(x1 + m * a[0], x2 + m * a[1], x3 + m * a[2], g, *params)
        c = rate(x1 + m * b[0], x2 + m * b[1], x3 + m * b[2], g, *params)
        d = rate(x1 + h * c[0], x2 + h * c[1], x3 + h * c[2], s + h, *params)
        x1 += h / 6.0 * (a[0] + 2.0 * b[0] + 2.0 * c[0] + d[0])
        x2 += h / 6.0 * (a[1] + 2.0 * b[1] + 2.0 * c[1] + d[1])
        x3 += h / 6.0 * (a[2] + 2.0 * b[2] + 2.0 * c[2] + d[2])
    return x1, x2, x3
