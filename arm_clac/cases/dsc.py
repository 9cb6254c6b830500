"""Dynamic surface control of Case C (Table III) and the sign check of its coupling.

Dynamic surface control (Table III, eqs. z_i, filter, CE_controller, adaptive-law-h),
``j = 1 … n``, ``x_r^{(j)}`` the reference derivatives::

    z1 = x1 − x_r,   z_j = x_j − ᾱ_{j−1} − x_r^{(j−1)},
    ᾱ̇_j = ι (α_j − ᾱ_j) + c z_j,   α̃_j = ᾱ_j − α_j            (j ≤ n − 1, ι: a gain [1/s])
    α1 = −k1 z1 − Φ1ᵀθ̂,   α_j = −a z_{j−1} − k_j z_j − Φ_jᵀθ̂ − ι α̃_{j−1},
    u = α_n + x_r^{(n)},

with the filters started at ``ᾱ_j(0) = α_j(0)``.

**Sign check** (``dsc_coupling``). With ``ψ_j = φ_jᵀθ* + δ_j``, ``θ̃ = θ* − θ̂`` and the
closed loop above, ``V = ½Σz_j² + ½Σα̃_j² + ½γ⁻¹θ̃ᵀθ̃`` gives, exactly,

    V̇ = −Σ k_j z_j² − Σ ι α̃_j² + Σ z_j (δ_j + d_j) − Σ α̃_j α̇_j − γ⁻¹θ̃ᵀ(θ̂' − γ Φ z)
        + (1 − a − c) Σ_{j≥2} z_{j−1} z_j + (1 + c) Σ_{j≤n−1} z_j α̃_j.

The paper's proof (eq. dot-V-h-1) has no cross terms, which needs ``a + c = 1`` and
``c = −1``: ``a = 2, c = −1`` (``"lyapunov"``, default). The printed Table III has
``a = 1, c = +1`` (``"printed"``), which leaves ``−Σ z_{j−1}z_j + 2Σ z_j α̃_j``; the
classical DSC filter ``ᾱ̇ = ι(α − ᾱ)`` is ``a = 1, c = 0`` (``"standard"``), which leaves
``Σ z_j α̃_j`` (bounded by Young's inequality in the DSC literature). So the printed
filter's ``+ z_j`` had to become ``− z_j`` and α_j's ``−z_{j−1}`` had to become
``−2 z_{j−1}``. The weight-update signs are right as printed: ``+γ Φ z`` cancels
``Σ z_j Φ_jᵀθ̃`` (u enters with ``−Φ_jᵀθ̂``, as in Case B), and ``γ k_θ(Z − Wθ̂) =
γ k_θ(Wθ̃ + Δ_Φ)`` gives ``−k_θ θ̃ᵀWθ̃``. All three couplings stay bounded in simulation.
"""

from __future__ import annotations

import math
from typing import Literal, NamedTuple

import numpy as np

DscCoupling = Literal["lyapunov", "printed", "standard"]

COUPLINGS: dict[DscCoupling, tuple[float, float]] = {
    "lyapunov": (2.0, -1.0),
    "printed": (1.0, 1.0),
    "standard": (1.0, 0.0),
}
"""``dsc_coupling`` → ``(a, c)``: weight of ``z_{j−1}`` in α_j and of ``z_j`` in the filter."""


class SurfaceControl(NamedTuple):
    """The DSC quantities at one sample (Table III), 0-based subsystem index.

    Attributes:
        z: (n,) error surfaces z_j.
        alpha: (n,) virtual controls α_j (α_n is u without the reference term).
        alpha_tilde: (n − 1,) filter errors ``α̃_j = ᾱ_j − α_j``.
        u: Control input ``α_n + x_r^{(n)}``.
        alpha_bar_rate: (n − 1,) filter derivatives ``ᾱ̇_j = ι(α_j − ᾱ_j) + c z_j``.
    """

    z: tuple[float, ...]
    alpha: tuple[float, ...]
    alpha_tilde: tuple[float, ...]
    u: float
    alpha_bar_rate: tuple[float, ...]


def reference_derivatives(t: float, order: int) -> tuple[float, ...]:
    """``(x_r, ẋ_r, …, x_r^{(order)})`` of ``x_r = sin t``."""
    s, c = math.sin(t), math.cos(t)
    cycle = (s, c, -s, -c)
    return tuple(cycle[i % 4] for i in range(order + 1))


def surface_control(
    t: float,
    x: np.ndarray | tuple[float, ...],
    alpha_bar: np.ndarray | tuple[float, ...],
    psi_hat: np.ndarray | tuple[float, ...],
    gains: tuple[float, ...],
    filter_gain: float,
    coupling: DscCoupling = "lyapunov",
) -> SurfaceControl:
    """Evaluate Table III's surfaces, virtual controls, u and filter rates (f_j = 0).

    ``z1 = x1 − x_r``, ``z_j = x_j − ᾱ_{j−1} − x_r^{(j−1)}``, ``α1 = −k1 z1 − ψ̂1``,
    ``α_j = −a z_{j−1} − k_j z_j − ψ̂_j − ι α̃_{j−1}``, ``u = α_n + x_r^{(n)}``,
    ``ᾱ̇_j = ι(α_j − ᾱ_j) + c z_j`` with ``(a, c) = COUPLINGS[coupling]``.

    Args:
        t: Time [s].
        x: (n,) state.
        alpha_bar: (n − 1,) filter states ᾱ_j.
        psi_hat: (n,) network outputs ``ψ̂_j = Φ_jᵀθ̂ = φ_jᵀθ̂_j``.
        gains: (n,) k_j.
        filter_gain: ι [1/s].
        coupling: Key of :data:`COUPLINGS`.

    Returns:
        The :class:`SurfaceControl` quantities.
    """
    a, c = COUPLINGS[coupling]
    n = len(x)
    ref = reference_derivatives(t, n)
    z = [float(x[0]) - ref[0]]
    alpha = [-gains[0] * z[0] - float(psi_hat[0])]
    tilde: list[float] = []
    for j in range(1, n):
        tilde.append(float(alpha_bar[j - 1]) - alpha[j - 1])
        z.append(float(x[j]) - float(alpha_bar[j - 1]) - ref[j])
        alpha.append(
            -a * z[j - 1] - gains[j] * z[j] - float(psi_hat[j]) - filter_gain * tilde[j - 1]
        )
    rate = tuple(-filter_gain * tilde[j] + c * z[j] for j in range(n - 1))
    return SurfaceControl(tuple(z), tuple(alpha), tuple(tilde), alpha[-1] + ref[n], rate)


def initial_filter_state(
    t: float,
    x: np.ndarray | tuple[float, ...],
    psi_hat: np.ndarray | tuple[float, ...],
    gains: tuple[float, ...],
    filter_gain: float,
    coupling: DscCoupling = "lyapunov",
) -> np.ndarray:
    """``ᾱ_j(0) = α_j(0)`` (paper §IV-C), built in order j = 1 … n−1 (α_j needs ᾱ_{j−1}).

    Returns:
        (n − 1,) filter states with every ``α̃_j(0) = 0``.
    """
    n = len(x)
    alpha_bar = np.zeros(n - 1)
    for j in range(n - 1):
        sc = surface_control(t, x, alpha_bar, psi_hat, gains, filter_gain, coupling)
        alpha_bar[j] = sc.alpha[j]
    return alpha_bar
