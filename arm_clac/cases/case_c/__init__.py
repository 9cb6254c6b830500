"""Case C of the paper (§III, §IV-C): RBFNN dynamic surface control of a third-order system.

Plant (paper eq. simu_model), ``x ∈ R³``, scalar ``u``::

    ẋ1 = x2 + ψ1(x1) + d1(t),   ψ1 = 0.1 x1² + 0.5 sin x1,   d1 = 0.05 sin 2t,
    ẋ2 = x3 + ψ2(x2) + d2(t),   ψ2 = 0.1 x2² + 0.5 cos x2,   d2 = 0.05 cos 3t,
    ẋ3 = u  + ψ3(x3) + d3(t),   ψ3 = 0.1 x3² + 0.5 sin x3,   d3 = 0.05 sin 4t,

``f_j = 0``, reference ``x_r = sin t``, ``x(0) = [0.1, 0.9, 0.1]``, ``θ̂(0) = 0``.

The RBF network ``ψ_j ≈ φ_jᵀ θ_j*`` (eq. RBFNN), its compact form ``Φ = blockdiag(φ1, φ2,
φ3)`` and the ideal weights θ* of the metrics are in :mod:`arm_clac.cases.rbf`; the dynamic
surface control (Table III: surfaces z_j, virtual controls α_j, filters ᾱ_j, u) and the sign
check of its ``dsc_coupling`` are in :mod:`arm_clac.cases.dsc`.

Weight updates: C.I ``θ̂' = γ Φ z − σ θ̂`` (σ-modification), C.II ``θ̂' = γ Φ z + γ k_θ
(Z − W θ̂) − μ W⊥ θ̂`` with the registered ``spectral`` LRE (eqs. Zh, Wh) fed by Remark 1's
increment (no ẋ)::

    ΔZ = Φ(x_k) [(x_{k+1} − x_k) − F(x_k, u_k) dt],    ΔW = dt Φ(x_k) Φ(x_k)ᵀ.

Sampled-data implementation, period ``dt`` (1 ms): at ``t_k`` the controller reads
``x_k``, computes ``z, α, u_k`` (u held over the period) and updates θ̂ (forward Euler for
C.I; the shared :class:`~arm_clac.laws.CompositeAdaptiveLaw` for C.II) and ᾱ
(exact zero-order hold of ``ᾱ̇ = ι((α + c z/ι) − ᾱ)``, the shared
:class:`~arm_clac.filters.LowPassFilter`); the plant is integrated to ``t_{k+1}`` by
``plant_substeps`` RK4 steps with ``u_k`` held (``d_j(t)`` evaluated inside RK4); then the
LRE takes the increment above. The left-rectangle ``x_{j+1,k} dt`` of ``∫x_{j+1}`` biases
ΔZ by ``≈ dt²/2·ẋ_{j+1}`` per step, small next to the disturbances (0.05).

C.I runs the same LRE as a passive monitor (it does not enter the C.I update), so both
runs report W's eigenvalues and the excited/unexcited split with one definition.

**θ_true.** The network has no true weights; the metrics' ``theta_true`` is the
least-squares best fit of :func:`~arm_clac.cases.rbf.ideal_weights`, and the primary
estimation metric is ``psi_estimation_rms``: the RMS of ``ψ̂_j − ψ_j`` along the trajectory
over ``t ≥ t_end/2``, per subsystem.

Modules: :mod:`~arm_clac.cases.case_c.config` (:class:`CaseCConfig`),
:mod:`~arm_clac.cases.case_c.simulation` (the plant and the runs, no I/O) and
:mod:`~arm_clac.cases.case_c.outputs` (figures and :func:`run_case_c`).
"""

from __future__ import annotations

from arm_clac.cases.case_c.config import CaseCConfig, config_from_mapping
from arm_clac.cases.case_c.outputs import COMPARISON_FIGURES, figure_name, run_case_c
from arm_clac.cases.case_c.simulation import (
    RUNS,
    CaseCRun,
    plant_rate,
    signal_specs,
    simulate_case_c,
    simulate_run,
)
from arm_clac.cases.dsc import (
    COUPLINGS,
    DscCoupling,
    initial_filter_state,
    reference_derivatives,
    surface_control,
)
from arm_clac.cases.rbf import (
    N_STATES,
    THETA_TRUE_DEFINITION,
    IdealWeights,
    RbfInput,
    block_regressor,
    ideal_weights,
    rbf_features,
    unknown_function,
)

__all__ = [
    "COMPARISON_FIGURES",
    "COUPLINGS",
    "N_STATES",
    "RUNS",
    "THETA_TRUE_DEFINITION",
    "CaseCConfig",
    "CaseCRun",
    "DscCoupling",
    "IdealWeights",
    "RbfInput",
    "block_regressor",
    "config_from_mapping",
    "figure_name",
    "ideal_weights",
    "initial_filter_state",
    "plant_rate",
    "rbf_features",
    "reference_derivatives",
    "run_case_c",
    "signal_specs",
    "simulate_case_c",
    "simulate_run",
    "surface_control",
    "unknown_function",
]
