"""Case B of the paper (§IV-B): a first-order system under sufficient and partial excitation.

Plant (paper eqs. model, simu_1), ``x ∈ R³``, ``θ ∈ R³``::

    ẋ = f(x) + u + φ(x)ᵀ θ,   f = [x1, x2, sin x3],
    φ(x) = [[x2, x1, x2²], [x1, x2, x1²], [sin x2, sin x1, x3²]]   (p × n, rows: parameters)

so ``(φᵀθ)_1 = θ1 x2 + θ2 x1 + θ3 sin x2`` etc. Controller (eqs. CE, adaptive-law)::

    e = x − x_r,   x_r = [sin t, sin t, cos t],
    u = −k_e e − f(x) − φ(x)ᵀ θ̂ + ẋ_r,
    θ̂' = γ φ(x) e + γ k_θ (Z − W θ̂) − μ W⊥ θ̂.

The tracking term's sign ``+γ φ e`` is the Lyapunov one for this plant: ``ė = −k_e e + φᵀθ̃``
and ``V = ½eᵀe + ½γ⁻¹θ̃ᵀθ̃`` give ``V̇ = −k_e‖e‖² + θ̃ᵀ(φ e − γ⁻¹θ̂')`` (θ̃ = θ − θ̂), so
the cross term cancels with ``θ̂' = γ φ e`` (it is the arm's Table IV that has a wrong sign).

Sampled-data implementation, period ``dt`` (the paper's 1 ms): at ``t_k`` the controller
reads ``x_k``, computes ``u_k`` (held over the period) and updates θ̂ with the LRE's
``Z_k, W_k`` (explicit or semi-implicit); the plant is integrated from ``t_k`` to ``t_{k+1}``
by ``plant_substeps`` RK4 steps with ``u_k`` held (local error O(dt⁵)); then the LRE takes
Remark 1's increment ``φ(x_k)[(x_{k+1} − x_k) − (f(x_k) + u_k) dt]`` — no ẋ is used.

B.I ``x(0) = [.5, 1.5, .5]``: rank φ(x(0)) = 3, θ̂ → θ. B.II ``x(0) = [2, 2, .5]``:
x1 ≡ x2 for all t, N[W] = span{[1, −1, 0]}, and θ̂ → θ − Proj(θ̃(0), N[W]) = [1.5, 1.5, −1]
(eq. simu_eq_1).

Modules: :mod:`~arm_clac.cases.case_b.config` (:class:`CaseBConfig`),
:mod:`~arm_clac.cases.case_b.simulation` (the plant and the runs, no I/O) and
:mod:`~arm_clac.cases.case_b.outputs` (figures and :func:`run_case_b`).
"""

from __future__ import annotations

from arm_clac.cases.case_b.config import N_PARAMS, N_STATES, CaseBConfig, config_from_mapping
from arm_clac.cases.case_b.outputs import figure_name, run_case_b
from arm_clac.cases.case_b.simulation import (
    SIGNALS,
    CaseBRun,
    regressor,
    simulate_case_b,
    simulate_run,
)

__all__ = [
    "N_PARAMS",
    "N_STATES",
    "SIGNALS",
    "CaseBConfig",
    "CaseBRun",
    "config_from_mapping",
    "figure_name",
    "regressor",
    "run_case_b",
    "simulate_case_b",
    "simulate_run",
]
