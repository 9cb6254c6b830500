"""The paper's analytic two-link arm (Section IV-A, Table IV): the tests' oracle only.

The package never hand-derives dynamics; these formulas exist to check it. Table IV's
m12 prints l2 where it means l1 (l1 = l2 here, so it does not matter).
"""

from __future__ import annotations

import numpy as np

M1, M2 = 2.0, 1.4
L1, L2 = 0.8, 0.8
LC1, LC2 = 0.4, 0.4
I1, I2 = 0.5, 0.1
G = 9.8
KV1, KV2 = 0.8, 1.6

THETA = np.array(
    [
        I1 + M1 * LC1**2 + M2 * L1**2 + I2 + M2 * LC2**2,
        M2 * LC2**2 + I2,
        M2 * L1 * LC2,
        M1 * LC1 + M2 * L1,
        M2 * LC2,
        KV1,
        KV2,
    ]
)
"""θ = [θ1..θ5, kv1, kv2] of Table IV."""


def phi_transpose(q: np.ndarray, qd: np.ndarray, v: np.ndarray, vd: np.ndarray) -> np.ndarray:
    """Φ(q, q̇, v, v̇)ᵀ (2, 7) of Table IV."""
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    phi13 = (2 * vd[0] + vd[1]) * c2 - (qd[1] * v[0] + (qd[0] + qd[1]) * v[1]) * s2
    phi14 = G * np.cos(q[0])
    phi15 = G * np.cos(q[0] + q[1])
    phi23 = vd[0] * c2 + qd[0] * v[0] * s2
    return np.array(
        [
            [vd[0], vd[1], phi13, phi14, phi15, qd[0], 0.0],
            [0.0, vd[0] + vd[1], phi23, 0.0, phi15, 0.0, qd[1]],
        ]
    )


def auxiliary_torque(q: np.ndarray, qd: np.ndarray, v: np.ndarray, vd: np.ndarray) -> np.ndarray:
    """H = M(q) v̇ + C(q, q̇) v + D q̇ + G(q) from the paper's M, C, D, G (eq. robot_arm)."""
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    m11 = M1 * LC1**2 + I1 + I2 + M2 * (L1**2 + LC2**2 + 2 * L1 * LC2 * c2)
    m12 = M2 * LC2**2 + I2 + M2 * L1 * LC2 * c2
    m22 = M2 * LC2**2 + I2
    h = M2 * L1 * LC2 * s2
    mass = np.array([[m11, m12], [m12, m22]])
    coriolis = np.array([[-h * qd[1], -h * (qd[0] + qd[1])], [h * qd[0], 0.0]])
    gravity = G * np.array(
        [
            M1 * LC1 * np.cos(q[0]) + M2 * (LC2 * np.cos(q[0] + q[1]) + L1 * np.cos(q[0])),
            M2 * LC2 * np.cos(q[0] + q[1]),
        ]
    )
    return mass @ vd + coriolis @ v + np.array([KV1, KV2]) * qd + gravity
