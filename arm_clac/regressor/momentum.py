"""The momentum form of the regression: ``τ_f = Φ_fᵀ θ`` without the acceleration q̈.

**Derivation.** With the kinetic energy ``T = ½ q̇ᵀ M(q) q̇`` and the generalised momentum
``p = ∂T/∂q̇ = M(q) q̇``, Lagrange's equations of the arm with viscous friction read

    τ = d/dt(∂T/∂q̇) − ∂T/∂q + g(q) + D q̇ = ṗ − Cᵀ(q, q̇) q̇ + g(q) + D q̇,

since ``∂T/∂q = ½ q̇ᵀ (∂M/∂q) q̇ = Cᵀ q̇`` for the Christoffel C (``Ṁ = C + Cᵀ``). Every
term is linear in θ: ``p = Y_p(q, q̇) θ`` and ``g + D q̇ − Cᵀ q̇ = N(q, q̇) θ`` with
``N = Y_g + Y_D − Y_CT``. Filtered by ``a/(s+a)``, the only derivative moves onto the
filter, ``a/(s+a) ṗ = a p − a · a/(s+a) p`` (its state starts at 0 when the filter of p
starts at ``p(0)``), so

    τ_f = LPF(τ) = [a Y_p − a LPF(Y_p) + LPF(N)] θ = Φ_fᵀ θ,       LPF = a/(s+a),

with no q̈. In discrete time (:func:`arm_clac.filters.lowpass`, exact ZOH of a held input, decay
``d = e^{−a dt}``) both sides are filtered as sequences over the periods. With τ_k held
over ``[t_k, t_{k+1}]``, integrating the identity over the period gives, by the trapezoid
rule for the smooth term,

    τ_k = (p_{k+1} − p_k)/dt + N̄_k θ + O(dt²),       N̄_k = (N_k + N_{k+1})/2.

The ZOH filter of the difference quotient is, exactly, ``x_k = c (p_k − s_k)`` with
``s_{k+1} = d s_k + (1 − d) p_k`` (the same filter of p) and ``c = (1 − d)/dt`` (→ a as
dt → 0), provided ``s_0 = p_0``. So the loop keeps, at the sample k,

    Φ_f,k = c (Y_p,k − S_k) + F_N,k,     τ_f,k = LPF(τ)_k,

where S filters ``Y_p,0 … Y_p,k−1`` (``S_0 = Y_p,0``), F_N filters
``N̄_0 … N̄_{k−1}`` (``F_N,0 = 0``) and τ_f filters ``τ_0 … τ_{k−1}`` (``τ_f,0 = 0``):
``Φ_f,0 = 0 = τ_f,0``, so the filters have no initial transient of their own, and
``τ_f,k − Φ_f,kᵀ θ`` is the filtered O(dt²) trapezoid residual — plus, on a simulated
plant, the plant integrator's own step error (O(dt) for MuJoCo's Euler-type integrators;
measured in docs/concepts/regression-forms.md). The memory sees sample k one period
later than in the acceleration form (which has q̈_k, hence sample k + 1, at the end of period k).

**Regressors.** ``Y_p = R(q, 0, q̇) − R(q, 0, 0)`` (= ``R_0(q, 0, q̇)`` on a zero-gravity
copy) and ``Y_g = R(q, 0, 0)`` are Pinocchio's ``computeJointTorqueRegressor``. Pinocchio
has no regressor of Cᵀq̇; this module's :func:`coriolis_transpose_into` computes it
exactly from ``Cᵀq̇ = ∂T/∂q = Σ_i (∂v_i/∂q)ᵀ I_i v_i`` (v_i: body i's spatial velocity in
its joint frame, I_i its spatial inertia, linear in its 10 parameters π_i). Moving joint j
by δ displaces its subtree rigidly by the screw ``δ S_j`` (world frame); that leaves the
kinetic energy of the subtree unchanged except through the velocity ``v_j`` it carries,
which gives ``∂v_i/∂q_j = ⁱX_o (v_j^o × S_j^o) = ⁱX_o J̇_j`` for ``j ⪯ i`` (0 otherwise).
So, column block of body i, row j:

    Y_CT[j, π_i] = (ⁱX_o (v_j^o × S_j^o))ᵀ A(v_i),     I_i v_i = A(v_i) π_i,

with the spatial momentum regressor A (``f = m v − h × ω``, ``n = I_o ω + h × v``,
``h = m c``; :func:`momentum_coefficients`). The forward kinematics (placements, joint
screws, velocities) are this module's own, from the Pinocchio model's joint placements and
axes (revolute, continuous and prismatic joints); the tests check ``Y_CT θ`` against
``computeCoriolisMatrix(q, q̇)ᵀ q̇``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from arm_clac.errors import ConfigError
from arm_clac.jit import inlined, kernel

REVOLUTE, PRISMATIC = 0, 1
"""Joint kinds of :func:`kinematics`."""


def kinematics(model: pin.Model) -> tuple[np.ndarray, ...]:
    """Constant arrays of the arm's kinematic tree for :func:`coriolis_transpose_into`.

    Returns:
        ``(parents, kinds, axes, rotations, translations, supports)``: parent body index
        (−1: world) (nb,), :data:`REVOLUTE`/:data:`PRISMATIC` (nb,), joint axis in the
        joint frame (nb, 3), placement in the parent joint frame (nb, 3, 3) and (nb, 3), and
        ``supports[i, j] = 1`` when joint j is body i's or an ancestor's (nb, nb).

    Raises:
        ConfigError: a joint that is not one-dof revolute, continuous or prismatic.
    """
    nb = model.njoints - 1
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    parents = np.array([model.parents[i] - 1 for i in range(1, nb + 1)], dtype=np.int64)
    kinds = np.zeros(nb, dtype=np.int64)
    axes = np.zeros((nb, 3))
    rotations = np.zeros((nb, 3, 3))
    translations = np.zeros((nb, 3))
    supports = np.zeros((nb, nb))
    for i in range(1, nb + 1):
        joint = model.joints[i]
        s = np.asarray(data.joints[i].S).reshape(-1)
        if joint.nv != 1 or s.shape[0] != 6:
            raise ConfigError(
                f"the momentum regression needs one-dof joints; {joint.shortname()} has {joint.nv}"
            )
        linear, angular = s[:3], s[3:]
        if np.linalg.norm(angular) > 0.5 and np.linalg.norm(linear) < 1e-12:
            kinds[i - 1], axes[i - 1] = REVOLUTE, angular
        elif np.linalg.norm(linear) > 0.5 and np.linalg.norm(angular) < 1e-12:
            kinds[i - 1], axes[i - 1] = PRISMATIC, linear
        else:
            raise ConfigError(
                f"the momentum regression needs revolute or prismatic joints; "
                f"{joint.shortname()} moves along {s}"
            )
        placement = model.jointPlacements[i]
        rotations[i - 1] = placement.rotation
        translations[i - 1] = placement.translation
        for j in model.supports[i]:
            if j > 0:
                supports[i - 1, j - 1] = 1.0
    return parents, kinds, axes, rotations, translations, supports


@inlined
def cross(a: np.ndarray, b: np.ndarray, out: np.ndarray, scale: float) -> None:
    """``out += scale · (a × b)`` for 3-vectors."""
    out[0] += scale * (a[1] * b[2] - a[2] * b[1])
    out[1] += scale * (a[2] * b[0] - a[0] * b[2])
    out[2] += scale * (a[0] * b[1] - a[1] * b[0])


@inlined
def momentum_coefficients(m: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
    """``out = ∂(mᵀ I v)/∂π`` (10,): m, v spatial motions ``[linear, angular]`` (6,).

    ``I v = [m v_l − h × ω, I_o ω + h × v_l]`` (π = ``[m, h, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]``,
    Pinocchio's order), so ``mᵀ I v = m (m_l·v_l) + h·(m_l × ω + v_l × m_a) + m_aᵀ I_o ω``.
    """
    out[0] = m[0] * v[0] + m[1] * v[1] + m[2] * v[2]
    for k in range(1, 4):
        out[k] = 0.0
    h = out[1:4]
    cross(m[:3], v[3:], h, 1.0)
    cross(v[:3], m[3:], h, 1.0)
    a, w = m[3:], v[3:]
    out[4] = a[0] * w[0]
    out[5] = a[0] * w[1] + a[1] * w[0]
    out[6] = a[1] * w[1]
    out[7] = a[0] * w[2] + a[2] * w[0]
    out[8] = a[1] * w[2] + a[2] * w[1]
    out[9] = a[2] * w[2]


@inlined
def to_local(rot: np.ndarray, pos: np.ndarray, m: np.ndarray, out: np.ndarray) -> None:
    """``out = ᵒMᵢ⁻¹ · m``: a world motion ``[v, ω]`` (6,) in the frame ``(rot, pos)``."""
    lin = np.empty(3)
    for r in range(3):
        lin[r] = m[r]
    cross(pos, m[3:], lin, -1.0)  # v − p × ω: the velocity at the frame's origin
    for r in range(3):
        out[r] = rot[0, r] * lin[0] + rot[1, r] * lin[1] + rot[2, r] * lin[2]
        out[3 + r] = rot[0, r] * m[3] + rot[1, r] * m[4] + rot[2, r] * m[5]


@kernel
def coriolis_transpose_into(
    kin: tuple[np.ndarray, ...],
    q: np.ndarray,
    qd: np.ndarray,
    out: np.ndarray,
) -> None:
    """``out = Y_CT(q, q̇)`` (nb, 10 nb): ``Y_CT π = C(q, q̇)ᵀ q̇ = ∂T/∂q`` [N·m per unit π].

    Forward kinematics in the world frame: ``ᵒMᵢ = ᵒM_λ · placement_i · joint_i(q_i)``,
    joint screw ``S_i = ᵒMᵢ · s_i`` (s_i = [0, axis] revolute, [axis, 0] prismatic),
    velocity ``v_i = v_λ + S_i q̇_i``, ``J̇_i = v_i × S_i``; then the module docstring's rows.
    """
    parents, kinds, axes, rotations, translations, supports = kin
    nb = parents.shape[0]
    o_rot = np.zeros((nb, 3, 3))
    o_pos = np.zeros((nb, 3))
    o_vel = np.zeros((nb, 6))
    djac = np.zeros((nb, 6))
    local_vel = np.zeros((nb, 6))
    for i in range(nb):
        a = axes[i]
        c, s = np.cos(q[i]), np.sin(q[i])
        joint_rot = np.eye(3)
        joint_pos = np.zeros(3)
        if kinds[i] == REVOLUTE:  # Rodrigues: c I + s [a]× + (1 − c) a aᵀ
            for r in range(3):
                for k in range(3):
                    joint_rot[r, k] = (1.0 - c) * a[r] * a[k] + (c if r == k else 0.0)
            joint_rot[0, 1] -= s * a[2]
            joint_rot[1, 0] += s * a[2]
            joint_rot[0, 2] += s * a[1]
            joint_rot[2, 0] -= s * a[1]
            joint_rot[1, 2] -= s * a[0]
            joint_rot[2, 1] += s * a[0]
        else:
            for r in range(3):
                joint_pos[r] = a[r] * q[i]
        rot, pos = rotations[i], translations[i]
        lam = parents[i]
        placed = np.empty(3)  # placement · joint, then the parent's pose
        for r in range(3):
            placed[r] = pos[r] + rot[r, 0] * joint_pos[0] + rot[r, 1] * joint_pos[1]
            placed[r] += rot[r, 2] * joint_pos[2]
        local_rot = np.zeros((3, 3))
        for r in range(3):
            for k in range(3):
                for m in range(3):
                    local_rot[r, k] += rot[r, m] * joint_rot[m, k]
        for r in range(3):
            if lam < 0:
                o_pos[i, r] = placed[r]
            else:
                o_pos[i, r] = o_pos[lam, r]
                for k in range(3):
                    o_pos[i, r] += o_rot[lam, r, k] * placed[k]
            for k in range(3):
                if lam < 0:
                    o_rot[i, r, k] = local_rot[r, k]
                else:
                    total = 0.0
                    for m in range(3):
                        total += o_rot[lam, r, m] * local_rot[m, k]
                    o_rot[i, r, k] = total
        screw = np.zeros(6)
        world_axis = np.zeros(3)
        for r in range(3):
            for k in range(3):
                world_axis[r] += o_rot[i, r, k] * a[k]
        if kinds[i] == REVOLUTE:
            for r in range(3):
                screw[3 + r] = world_axis[r]
            lin = screw[:3]
            cross(o_pos[i], world_axis, lin, 1.0)  # p × ω
        else:
            for r in range(3):
                screw[r] = world_axis[r]
        for r in range(6):
            o_vel[i, r] = (o_vel[lam, r] if lam >= 0 else 0.0) + screw[r] * qd[i]
        v, w = o_vel[i, :3], o_vel[i, 3:]
        d = djac[i]  # v_i × S_i = [ω × S_l + v × S_a, ω × S_a]
        cross(w, screw[:3], d[:3], 1.0)
        cross(v, screw[3:], d[:3], 1.0)
        cross(w, screw[3:], d[3:], 1.0)
        to_local(o_rot[i], o_pos[i], o_vel[i], local_vel[i])
    local = np.empty(6)
    coefficients = np.empty(10)
    for i in range(nb):
        for j in range(nb):
            for k in range(10):
                out[j, 10 * i + k] = 0.0
            if supports[i, j] == 0.0:
                continue
            to_local(o_rot[i], o_pos[i], djac[j], local)
            momentum_coefficients(local, local_vel[i], coefficients)
            for k in range(10):
                out[j, 10 * i + k] = coefficients[k]
