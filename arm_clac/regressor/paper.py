"""``paper``: the paper's Table IV parameters ``θ = [θ1 … θ5, k_v1, k_v2]``, from Pinocchio.

For the planar two-link arm only. The inertial part ``Y_in = Y_R − R(q, 0, 0)`` (from a
zero-gravity copy of the model, ``R_0``) and the gravity part ``R(q, 0, 0)`` are each mapped
by a fixed matrix built from the kinematics (joint axes, the link-1 length l1), so that
link 2's first moment feeds both ``θ3 = m2 l1 lc2`` (inertial) and ``θ5 = m2 lc2``
(gravity)::

    Y(q, q̇, v, v̇) = [R_0(q, w1, v̇) | R(q, 0, 0) | R_0(q, w2, 0) | diag(q̇)] @ stack_call
    Y(q, q̇, q̇, q̈) = [R_0(q, q̇, q̈) | R(q, 0, 0) | diag(q̇)] @ stack_full

with ``w1 = (q̇ + v)/2``, ``w2 = w1 − v``. Three Pinocchio calls for the command, one more
for the regression (``R(q, 0, 0)`` is the command's). The momentum form
(:mod:`arm_clac.regressor.momentum`) maps its kinetic-energy terms as inertial ones, one
call more (``R_0(q, 0, q̇)``)::

    Y_p = [R_0(q, 0, q̇) | 0 | 0] @ stack_full
    N = [−Y_CT(q, q̇) | R(q, 0, 0) | diag(q̇)] @ stack_full
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from arm_clac.errors import ConfigError
from arm_clac.jit import kernel
from arm_clac.linalg import matmul_into
from arm_clac.regressor.base import (
    IDENTIFICATION_STATES,
    Regressor,
    joint_torque_regressor,
)
from arm_clac.regressor.momentum import coriolis_transpose_into


class PaperParameter(NamedTuple):
    """One of the paper's parameters: a sum of products of the arm's link quantities.

    The symbols are the paper's, for link j: ``mj`` mass [kg], ``lj`` length [m], ``lcj``
    distance from joint j to the link's centre of mass [m], ``Ij`` moment of inertia about
    that centre, normal to the plane of motion [kg·m²], ``kvj`` viscous friction of joint j
    (``τ = k_vj q̇_j``) [N·m·s/rad].

    Attributes:
        name: Its name in ``metrics.json`` (:data:`PAPER_NAMES`).
        terms: The products summed, each a tuple of symbols (a repeated symbol is a power):
            ``(("m2", "l1", "lc2"),)`` is ``m2 l1 l_c2``.
        unit: Its unit.
    """

    name: str
    terms: tuple[tuple[str, ...], ...]
    unit: str

    def expression(self) -> str:
        """The sum as the viewer shows it: ``"I1 + m1 l_c1² + m2 l1² + I2 + m2 l_c2²"``."""
        return " + ".join(
            " ".join(_symbol(sym) + _POWERS[term.count(sym)] for sym in dict.fromkeys(term))
            for term in self.terms
        )

    def value(self, symbols: dict[str, float]) -> float:
        """The sum evaluated at the link quantities ``symbols`` (symbol → value, SI)."""
        return sum(float(np.prod([symbols[sym] for sym in term])) for term in self.terms)


_POWERS = {1: "", 2: "²", 3: "³"}


def _symbol(sym: str) -> str:
    """``lc1`` → ``l_c1``, ``kv1`` → ``k_v1``; other symbols as they are."""
    return f"{sym[0]}_{sym[1:]}" if sym[:2] in ("lc", "kv") else sym


PAPER_PARAMETERS = (
    PaperParameter(
        "theta1",
        (("I1",), ("m1", "lc1", "lc1"), ("m2", "l1", "l1"), ("I2",), ("m2", "lc2", "lc2")),
        "kg·m²",
    ),
    PaperParameter("theta2", (("m2", "lc2", "lc2"), ("I2",)), "kg·m²"),
    PaperParameter("theta3", (("m2", "l1", "lc2"),), "kg·m²"),
    PaperParameter("theta4", (("m1", "lc1"), ("m2", "l1")), "kg·m"),
    PaperParameter("theta5", (("m2", "lc2"),), "kg·m"),
    PaperParameter("kv1", (("kv1",),), "N·m·s/rad"),
    PaperParameter("kv2", (("kv2",),), "N·m·s/rad"),
)
"""The paper's Table IV parameters θ = [θ1 … θ5, k_v1, k_v2] in the link quantities.

:meth:`PaperRegressor._paper_maps` computes the same sums from Pinocchio's inertias (about
the joint: ``a_jᵀ I_j a_j = I_j + m_j l_cj²`` by the parallel-axis theorem);
``tests/test_regressor.py`` evaluates these at the shipped arm's inertials and compares.
"""

PAPER_NAMES = tuple(p.name for p in PAPER_PARAMETERS)
"""The paper's Table IV parameters' names."""

PAPER_SYMBOLS = (
    "m_j mass, l_j length, l_cj distance from joint j to the centre of mass of link j, "
    "I_j moment of inertia about that centre (normal to the plane of motion), "
    "k_vj viscous friction of joint j (τ_j = k_vj q̇_j)"
)
"""What the symbols of :data:`PAPER_PARAMETERS` are, for the viewer."""

GEOMETRY_TOLERANCE = 1e-9
"""Tolerance on unit vectors when checking the paper's planar two-link geometry."""


@kernel
def stacked_into(
    out: np.ndarray, stack: np.ndarray, blocks: tuple[np.ndarray, ...], qd: np.ndarray
) -> None:
    """``out = [blocks[0] | blocks[1] | … | diag(q̇)] @ stack``."""
    n = qd.shape[0]
    ni = blocks[0].shape[1]
    width = len(blocks) * ni + n
    rows = np.zeros((n, width))
    for b, block in enumerate(blocks):
        for i in range(n):
            for j in range(ni):
                rows[i, b * ni + j] = block[i, j]
    for i in range(n):
        rows[i, width - n + i] = qd[i]
    matmul_into(out, rows, stack)


@kernel
def assemble(
    consts: tuple[np.ndarray, np.ndarray],
    terms: tuple[np.ndarray, np.ndarray, np.ndarray],
    qd: np.ndarray,
    out: np.ndarray,
) -> None:
    """``Y(q, q̇, v, v̇)`` from ``(R_0(q, w1, v̇), R(q, 0, 0), R_0(q, w2, 0))``."""
    stacked_into(out, consts[0], terms, qd)


@kernel
def assemble_full(
    consts: tuple[np.ndarray, np.ndarray],
    terms: tuple[np.ndarray, np.ndarray],
    qd: np.ndarray,
    out: np.ndarray,
) -> None:
    """``Y(q, q̇, q̇, q̈)`` from ``(R_0(q, q̇, q̈), R(q, 0, 0))``."""
    stacked_into(out, consts[1], terms, qd)


@kernel
def assemble_momentum(
    consts: tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, ...]],
    terms: tuple[np.ndarray, np.ndarray],
    q: np.ndarray,
    qd: np.ndarray,
    y_p: np.ndarray,
    out_n: np.ndarray,
) -> None:
    """``Y_p``, ``N`` from ``(R_0(q, 0, q̇), R(q, 0, 0))`` and Y_CT (module docstring)."""
    n = qd.shape[0]
    ct = np.empty((n, 10 * n))
    coriolis_transpose_into(consts[1], q, qd, ct)
    for i in range(n):
        for j in range(10 * n):
            ct[i, j] = -ct[i, j]
    stack = consts[0][1]
    stacked_into(y_p, stack, (terms[0], np.zeros((n, 10 * n))), np.zeros(n))
    stacked_into(out_n, stack, (ct, terms[1]), qd)


class PaperRegressor(Regressor):
    """The paper's 7-parameter regressor of the planar two-link arm (Table IV)."""

    name = "paper"
    symbols = PAPER_SYMBOLS
    assemble = assemble
    assemble_full = assemble_full
    assemble_momentum = assemble_momentum

    def build(self) -> tuple[tuple[str, ...], np.ndarray, tuple[np.ndarray, ...]]:
        """The maps ``A_in``, ``A_grav``, ``T`` and the two stacks of the module docstring."""
        self.model_0g, self.data_0g = self.zero_gravity
        a_in, a_grav, smap = self._paper_maps()
        nv = self.robot.nv
        friction = np.hstack([np.zeros((nv, 5)), np.eye(nv)])
        inertial = np.hstack([a_in, np.zeros((self.n_inertial, nv))])
        gravity = np.hstack([a_grav, np.zeros((self.n_inertial, nv))])
        stack_call = np.vstack([inertial, gravity, -inertial, friction])
        stack_full = np.vstack([inertial, gravity, friction])
        return PAPER_NAMES, smap, (stack_call, stack_full)

    @property
    def param_descriptions(self) -> tuple[str, ...]:
        """Each parameter's expression in the link quantities, with its unit."""
        return tuple(f"{p.expression()} [{p.unit}]" for p in PAPER_PARAMETERS)

    def command_terms(
        self, q: np.ndarray, vd: np.ndarray, w1: np.ndarray, w2: np.ndarray
    ) -> tuple[np.ndarray, ...]:
        """``(R_0(q, w1, v̇), R(q, 0, 0), R_0(q, w2, 0))``."""
        pq, z = self.configuration(q), self.zeros
        return (
            joint_torque_regressor(self.model_0g, self.data_0g, pq, w1, vd),
            joint_torque_regressor(self.model, self.data, pq, z, z),
            joint_torque_regressor(self.model_0g, self.data_0g, pq, w2, z),
        )

    def learn_terms(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        qdd: np.ndarray,
        command_terms: tuple[np.ndarray, ...] | None,
    ) -> tuple[np.ndarray, ...]:
        """``(R_0(q, q̇, q̈), R(q, 0, 0))``, the second from ``command_terms`` when given."""
        pq = self.configuration(q)
        r0 = joint_torque_regressor(self.model_0g, self.data_0g, pq, qd, qdd)
        return (r0, self._gravity(pq, command_terms))

    def momentum_terms(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        qdd: np.ndarray,
        command_terms: tuple[np.ndarray, ...] | None,
    ) -> tuple[np.ndarray, ...]:
        """``(R_0(q, 0, q̇), R(q, 0, 0))``, the second from ``command_terms`` when given."""
        pq = self.configuration(q)
        r0 = joint_torque_regressor(self.model_0g, self.data_0g, pq, self.zeros, qd)
        return (r0, self._gravity(pq, command_terms))

    def _gravity(self, pq: np.ndarray, command_terms: tuple[np.ndarray, ...] | None) -> np.ndarray:
        """``R(q, 0, 0)``: the one of the same q's ``command_terms`` when given."""
        if command_terms is not None:
            return command_terms[1]
        return joint_torque_regressor(self.model, self.data, pq, self.zeros, self.zeros)

    def _paper_maps(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Maps of the paper parameterisation: ``A_in``, ``A_grav`` and ``T``.

        ``T`` (7, p_std) gives θ_paper from θ_standard using the joint axes ``a1, a2``,
        the link-1 vector ``l1 u1`` (joint-2 origin, normal to axis 1) and ``u2`` (u1 in
        frame 2): ``θ1 = a1ᵀI1a1 + a2ᵀI2a2 + l1² m2``, ``θ2 = a2ᵀI2a2``,
        ``θ3 = l1 u2·h2``, ``θ4 = u1·h1 + l1 m2``, ``θ5 = u2·h2`` (h: first moments).
        The regressor columns are ``Φ_in = Y_in T_in⁺`` and ``Φ_g = R0 T_g⁺``.
        """
        robot, model = self.robot, self.model
        where = robot.path or "robot"
        if self.extra[0].size:
            raise ConfigError(
                f"regressor kind 'paper' has no armature or dry-friction parameter and "
                f"{where} has them; use kind 'base'"
            )
        if robot.nv != 2 or model.njoints != 3 or model.parents[2] != 1:
            raise ConfigError(
                f"regressor kind 'paper' needs the planar two-link arm of the paper; "
                f"{where} has {robot.nv} joints {robot.joint_names}; use kind 'base'"
            )
        if any(t not in ("revolute", "continuous") for t in robot.joint_types):
            raise ConfigError(
                f"regressor kind 'paper' needs two revolute joints; {where} has "
                f"{robot.joint_types}; use kind 'base'"
            )
        data = model.createData()
        pin.forwardKinematics(model, data, pin.neutral(model))
        a1 = np.asarray(data.joints[1].S).reshape(6)[3:]
        a2 = np.asarray(data.joints[2].S).reshape(6)[3:]
        a1w, a2w = data.oMi[1].rotation @ a1, data.oMi[2].rotation @ a2
        placement = model.jointPlacements[2]
        r = placement.translation - (placement.translation @ a1) * a1
        l1 = float(np.linalg.norm(r))
        g = robot.gravity
        g_norm = float(np.linalg.norm(g))
        problems = []
        if np.linalg.norm(np.cross(a1w, a2w)) > GEOMETRY_TOLERANCE or a1w @ a2w < 0:
            problems.append("the joint axes are not parallel and equally oriented")
        if l1 <= GEOMETRY_TOLERANCE:
            problems.append("joint 2 lies on the axis of joint 1")
        if g_norm > 0 and abs(a1w @ g) > GEOMETRY_TOLERANCE * g_norm:
            problems.append("the plane of motion is not vertical")
        u1 = r / l1 if l1 > 0 else r
        u1w = data.oMi[1].rotation @ u1
        if g_norm > 0 and (
            abs(u1w @ g) > GEOMETRY_TOLERANCE * g_norm or np.cross(a1w, u1w) @ g >= 0
        ):
            problems.append("q = 0 is not link 1 horizontal with q > 0 raising it")
        if problems:
            raise ConfigError(
                f"regressor kind 'paper' needs the paper's planar two-link arm; {where}: "
                f"{'; '.join(problems)}; use kind 'base'"
            )
        u2 = placement.rotation.T @ u1

        def zz(a: np.ndarray) -> np.ndarray:  # weights of aᵀ I a over (Ixx, Ixy, …, Izz)
            return np.array(
                [a[0] ** 2, 2 * a[0] * a[1], a[1] ** 2, 2 * a[0] * a[2], 2 * a[1] * a[2], a[2] ** 2]
            )

        ni = self.n_inertial
        t = np.zeros((7, ni + 2))
        t[0, 4:10], t[0, 14:20], t[0, 10] = zz(a1), zz(a2), l1**2
        t[1, 14:20] = zz(a2)
        t[2, 11:14] = l1 * u2
        t[3, 1:4], t[3, 10] = u1, l1
        t[4, 11:14] = u2
        t[5, ni], t[6, ni + 1] = 1.0, 1.0
        a_in = np.zeros((ni, 5))
        a_in[:, :3] = np.linalg.pinv(t[:3, :ni])
        a_grav = np.zeros((ni, 5))
        a_grav[:, 3:] = np.linalg.pinv(t[3:5, :ni])
        return a_in, a_grav, t

    def validate(self) -> None:
        """Refuse ``paper`` unless ``Y_paper T = Y_standard`` and the model fits it."""
        w, states = self.stacked_standard(IDENTIFICATION_STATES // 4)
        nv = self.robot.nv
        y = np.empty_like(w[:, : self.n_params])
        for k, (q, qd, qdd) in enumerate(states):
            y[k * nv : (k + 1) * nv] = self.full(q, qd, qdd)
        touched = np.flatnonzero(np.any(self.standard_map != 0, axis=0))
        structural = np.max(np.abs(y @ self.standard_map[:, touched] - w[:, touched]))
        tau = w @ self.theta_standard
        fit = np.max(np.abs(y @ self.theta_true - tau))
        scale = max(1.0, float(np.max(np.abs(tau))))
        if structural > 1e-9 * max(1.0, float(np.max(np.abs(w)))) or fit > 1e-9 * scale:
            raise ConfigError(
                f"regressor kind 'paper' does not fit {self.robot.path or 'robot'} "
                f"(|Δτ| = {fit:.3g} N·m: centres of mass off the link lines?); use kind 'base'"
            )
