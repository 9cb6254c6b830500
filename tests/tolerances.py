"""Named tolerances of the tests (one place, no magic numbers)."""

TORQUE_ATOL = 1e-9
"""[N·m] Two computations of the same joint torque (engines, regressors, oracles)."""

PARAM_ATOL = 1e-12
"""Parameter vectors computed two ways (e.g. θ_paper from Pinocchio vs the paper's formula)."""

REGRESSOR_ATOL = 1e-12
"""Entries of two regressors that are the same computation up to round-off."""

N_STATES = 100
"""Random states per dynamics comparison."""

SEED = 12345
"""Seed of the test states (different from the load-time check's)."""

# -- memories, laws, filters (relative to the scale of the quantity compared) ----------------

ULP_RTOL = 1e-15
"""A single floating-point operation computed two ways (a few ulp)."""

STEP_RTOL = 1e-13
"""One step of a law or a memory rebuilt in the test from the paper's formula."""

ROUNDOFF_RTOL = 1e-12
"""An identity exact in real arithmetic, a few dozen operations deep (or a closed form)."""

ACCUMULATED_RTOL = 1e-10
"""Round-off accumulated over a few hundred to a few thousand steps (e.g. ``Z − W θ``)."""

PSD_RTOL = 1e-12
"""Most negative eigenvalue of W allowed, relative to max(1, λ_max(W))."""

LOOSE_RTOL = 1e-9
"""Two computations that differ by an integration scheme or a cancellation (exact ZOH vs
scipy's ``lsim``; Z built from Remark 1's state differences)."""

CANCELLATION_RTOL = 1e-8
"""A difference of two nearby states ``x_{k+1} − x_k`` (digits lost to cancellation)."""

# -- Case B, Case C (the paper's §IV-B and §IV-C) ------------------------------------------

STATE_ATOL = 1e-12
"""Two O(1) states equal in exact arithmetic (e.g. B.II's x1 ≡ x2, a symmetry of the plant)."""

CASE_B_THETA_ATOL = 0.02
"""max |θ̂(40 s) − θ̂_∞| per component, θ̂_∞ the paper's derived limit (Case B's acceptance)."""

CASE_B_NULL_SPACE_TOL = 1e-3
"""sin of the angle between B.II's final N[W] and span{[1, −1, 0]}."""

CASE_B_TRACKING_TOL = 1e-3
"""max |e| over the last 10 s of a Case B run."""

CASE_B_LYAPUNOV_DECAY = 1e-3
"""V_e(40 s) / V_e(0) of B.I is below this."""

CASE_C_TRACKING_RATIO = 0.5
"""C.II / C.I rms_tracking_error_last_half (measured: 0.36 at 20 s, 0.46 at 60 s)."""

CASE_C_PSI_RATIO = 0.25
"""C.II / C.I psi_estimation_rms, every subsystem (measured: ≤ 0.17 at 20 s, ≤ 0.08 at 60 s)."""

CASE_C_STATE_BOUND = 3.0
"""max |x_j| over a Case C run (the fit interval Ω; measured ≤ 2.44)."""

CASE_C_INPUT_BOUND = 10.0
"""max |u| (and |ᾱ_j|) over a Case C run (measured ≤ 4.8)."""

CASE_C_WEIGHT_BOUND = 10.0
"""max |θ̂_i| over a Case C run (measured ≤ 3)."""

CASE_C_FIT_RMS_BOUND = 0.01
"""RMS of the ideal-weight fit of ψ_j on Ω (well below the disturbances' 0.05)."""

RBF_RTOL = 1e-14
"""A Gaussian RBF feature (or a product of up to three) recomputed from its formula."""

LYAPUNOV_IDENTITY_RTOL = 1e-10
"""The DSC Lyapunov identity at a random state, relative to the scale of its terms."""
