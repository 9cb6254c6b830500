"""The per-joint plant-step limit (``arm_clac.plant_step.limit_gains``) on small mass matrices."""

from __future__ import annotations

import numpy as np
import pytest

from arm_clac.plant_step import inverse_masses, limit_gains, worst_mode

DT = 1e-3
TARGET = 0.2
RTOL = 1e-9
"""Only operation order differs between the compared numbers (module docstrings)."""


def _arm(heavy: float = 10.0, light: float = 1e-3, coupling: float = 0.3) -> np.ndarray:
    """(3, 2, 2) mass matrices of a heavy and a light joint, coupled by ``coupling``·√(m₁m₂)."""
    rows = []
    for c in (0.0, 0.5 * coupling, coupling):
        off = c * np.sqrt(heavy * light)
        rows.append(np.array([[heavy, off], [off, light]]))
    return np.array(rows)


def _step(masses: np.ndarray, k: np.ndarray) -> float:
    return DT * worst_mode(inverse_masses(masses), k)[0]


def test_only_the_joint_beyond_the_limit_is_lowered() -> None:
    masses = _arm()
    requested = np.array([100.0, 5.0])  # heavy: dt k/M = 0.01; light: 5, far beyond 0.2
    k, step = limit_gains(inverse_masses(masses), requested, DT, TARGET)
    assert step == pytest.approx(TARGET, rel=1e-6)
    assert _step(masses, k) <= TARGET * (1 + 1e-9)
    assert k[0] / requested[0] > 0.95  # the heavy joint keeps its gain
    assert k[1] / requested[1] < 0.05  # the light one takes the cut
    # The former rule, one factor for both joints, would have cut the heavy one as much.
    common = TARGET / _step(masses, requested)
    assert common < 0.05


def test_within_the_limit_nothing_changes() -> None:
    masses = _arm()
    requested = np.array([100.0, 0.05])
    k, step = limit_gains(inverse_masses(masses), requested, DT, TARGET)
    np.testing.assert_array_equal(k, requested)
    assert step == pytest.approx(_step(masses, requested), rel=RTOL)


def test_a_mode_shared_by_every_joint_gets_the_common_factor() -> None:
    masses = np.array([np.eye(2)])  # uncoupled, equal: both joints carry the mode equally
    requested = np.array([1000.0, 1000.0])  # dt k/M = 1
    k, _ = limit_gains(inverse_masses(masses), requested, DT, TARGET)
    np.testing.assert_allclose(k, requested * TARGET, rtol=1e-6)


def test_masses_and_gains_scaled_together_give_the_same_factors() -> None:
    masses = _arm(coupling=0.6)
    requested = np.array([300.0, 2.0])
    k, step = limit_gains(inverse_masses(masses), requested, DT, TARGET)
    k100, step100 = limit_gains(inverse_masses(100.0 * masses), 100.0 * requested, DT, TARGET)
    np.testing.assert_allclose(k100, 100.0 * k, rtol=1e-6)
    assert step100 == pytest.approx(step, rel=1e-6)
