"""Named tolerances of the robot-model and regressor tests (one place, no magic numbers)."""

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
