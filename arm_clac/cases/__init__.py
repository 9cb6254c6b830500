"""The paper's experiments: Case A (arm comparison, any arm), Case B and Case C (ODEs)."""

from __future__ import annotations

from arm_clac.config import check_int_range, check_positive, check_steps
from arm_clac.errors import ConfigError
from arm_clac.estimators import check_variant


def check_ode_settings(
    experiment: str, expected: str, duration: float, dt: float, substeps: int, variant: str
) -> None:
    """The checks every ODE case (B, C) makes on its run settings.

    Raises:
        ConfigError: ``experiment`` is not ``expected``, ``duration`` or ``dt`` is not > 0,
            ``duration < dt``, ``substeps`` is outside [1, 1000], or ``variant`` is unknown.
    """
    if experiment != expected:
        raise ConfigError(f"experiment must be {expected!r}, got {experiment!r}")
    check_positive("duration", duration)
    check_positive("dt", dt)
    if duration < dt:
        raise ConfigError(f"duration must be >= dt (= {dt!r}), got {duration!r}")
    check_steps(duration, dt)
    check_int_range("plant_substeps", substeps, 1, 1000)
    check_variant(variant)
