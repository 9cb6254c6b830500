"""The Slotine–Li regressor of an arm, from Pinocchio, in three parameterisations.

The controller needs, with an auxiliary velocity ``v ≠ q̇`` (DESIGN §2; the paper's H of §IV-A),

    H(q, q̇, v, v̇) = M(q) v̇ + C(q, q̇) v + D q̇ + g(q) = Y(q, q̇, v, v̇) θ,

with C built from Christoffel symbols, so ``C(q, q̇) v = B(q̇, v)`` is the symmetric
bilinear form whose diagonal is the Coriolis/centrifugal torque ``B(q̇, q̇)``.
Pinocchio's ``computeJointTorqueRegressor`` gives ``R(q, w, a)`` with
``R π = M a + B(w, w) + g`` (π: 10 inertial parameters per body; no damping, no
armature). DESIGN §2 polarises with three calls,
``Y_R = R(q, 0, v̇) + ¼[R(q, q̇+v, 0) − R(q, q̇−v, 0)]``; the same identity in two calls
uses a copy of the model whose gravity is 2g (``R_2g``):

    Y_R(q, q̇, v, v̇) = R_2g(q, (q̇+v)/2, v̇) − R(q, (q̇−v)/2, 0)

since ``B((q̇+v)/2) − B((q̇−v)/2) = B(q̇, v)``, ``M (v̇ − 0) = M v̇`` and the gravity
enters as ``2g − g``: once. (A regressor depends on the kinematics and gravity only,
never on the model's own inertias, so the copy is exact.)
One viscous-friction column per joint follows: ``Y = [Y_R, diag(q̇)]``, θ = [π, D].
For ``v = q̇`` (the filtered regression ``τ = Y(q, q̇, q̇, q̈) θ``) one call suffices:
``Y = [R(q, q̇, q̈), diag(q̇)]`` (:meth:`Regressor.full`).

Parameterisations (``kind``), each with ``θ = standard_map @ θ_standard``:

* ``standard``: Pinocchio's ``[m, m c, I_o]`` per body (``I_o``: rotational inertia about
  the joint frame origin; ``m c``: first moment) followed by the damping per joint.
  Structurally rank deficient.
* ``base``: the identifiable combinations, found by QR with column pivoting on scaled
  regressors stacked over random states; ``Y_base`` is a subset of the standard columns
  and ``θ_base = standard_map @ θ_standard``.
* ``paper``: the paper's ``θ = [θ1 … θ5, k_v1, k_v2]`` (Table IV) for the planar two-link
  arm, computed from Pinocchio: the inertial part ``Y_in = Y_R − R(q, 0, 0)`` (computed
  directly with a zero-gravity copy of the model) and the gravity part ``R(q, 0, 0)``
  are each mapped by a fixed matrix built from the kinematics (joint axes, the link-1
  length l1), so that link 2's first moment feeds both ``θ3 = m2 l1 lc2`` (inertial) and
  ``θ5 = m2 lc2`` (gravity). Three Pinocchio calls.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from arm_clac.config import check_choice
from arm_clac.errors import ConfigError, ModelError
from arm_clac.robot import RobotModel

KINDS = ("base", "paper", "standard")
"""Available parameterisations."""

INERTIAL_NAMES = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
"""Pinocchio's 10 inertial parameters of a body, in its order (first moments ``m c``,
inertia about the joint frame origin)."""

PAPER_NAMES = ("theta1", "theta2", "theta3", "theta4", "theta5", "kv1", "kv2")
"""The paper's Table IV parameters."""

IDENTIFICATION_STATES = 200
"""Random states stacked to find the base parameters (and to check ``paper``)."""

IDENTIFICATION_SEED = 1
"""Seed of those states."""

RANK_TOLERANCE = 1e-9
"""A scaled pivot ``|R_kk| ≤ RANK_TOLERANCE · |R_00|`` counts as dependent."""

GEOMETRY_TOLERANCE = 1e-9
"""Tolerance on unit vectors when checking the paper's planar two-link geometry."""

_joint_torque_regressor = pin.computeJointTorqueRegressor  # hot path: skip the lookup


class PaperTerms(NamedTuple):
    """What a caller needs to assemble the ``paper`` regressor itself (a compiled loop).

    With ``R(q, w, a)`` = ``pinocchio.computeJointTorqueRegressor`` (``n_inertial``
    columns) on ``model`` and ``R_0`` the same on the zero-gravity ``model0``::

        Y(q, q̇, v, v̇) = [R_0(q, w1, v̇) | R(q, 0, 0) | R_0(q, w2, 0) | diag(q̇)] @ stack_call
        Y(q, q̇, q̇, q̈) = [R_0(q, q̇, q̈) | R(q, 0, 0) | diag(q̇)] @ stack_full

    with ``w1 = (q̇ + v)/2``, ``w2 = w1 − v``: the products :meth:`Regressor.__call__`
    and :meth:`Regressor.full` compute, in the same order.
    """

    model0: Any
    data0: Any
    model: Any
    data: Any
    stack_call: np.ndarray
    stack_full: np.ndarray
    n_inertial: int


class ColumnTerms(NamedTuple):
    """What a caller needs to assemble a ``standard`` or ``base`` regressor itself.

    With ``R(q, w, a)`` on ``model`` and ``R_2g`` the same on the 2g-gravity ``model_2g``,
    ``c = columns`` (the kept inertial columns, ``k`` of them) and ``w1 = (q̇ + v)/2``,
    ``w2 = w1 − v``::

        Y(q, q̇, v, v̇) = [(R_2g(q, w1, v̇) − R(q, w2, 0))[:, c] | diag(q̇)]
        Y(q, q̇, q̇, q̈) = [R(q, q̇, q̈)[:, c] | diag(q̇)]

    as :meth:`Regressor.__call__` and :meth:`Regressor.full` compute them.
    """

    model_2g: Any
    data_2g: Any
    model: Any
    data: Any
    columns: np.ndarray


class Regressor:
    """``Y(q, q̇, v, v̇)`` with ``M v̇ + C(q, q̇) v + D q̇ + g = Y θ`` for one robot.

    Build it with :func:`make_regressor`. Calls reuse Pinocchio ``Data`` objects (a
    Regressor is not thread-safe) and return a fresh (nv, p) array each time.

    Attributes:
        robot: The robot model it belongs to.
        kind: ``"standard"``, ``"base"`` or ``"paper"``.
        n_params: Number of parameters p.
        param_names: Name of each parameter (p,).
        theta_true: The loaded model's parameters θ (p,) in this parameterisation.
        standard_map: (p, p_standard) matrix with ``θ = standard_map @ θ_standard``.
    """

    __slots__ = (
        "_base_columns",
        "_convert",
        "_data",
        "_data_0g",
        "_data_2g",
        "_model",
        "_model_0g",
        "_model_2g",
        "_n_inertial",
        "_n_out_inertial",
        "_paper_call",
        "_paper_full",
        "_shape",
        "_zeros",
        "kind",
        "n_params",
        "param_names",
        "robot",
        "standard_map",
        "theta_true",
    )

    def __init__(self, robot: RobotModel, kind: str = "standard") -> None:
        """Build the ``kind`` parameterisation of ``robot`` (see :func:`make_regressor`)."""
        check_choice("regressor kind", kind, KINDS)
        self.robot = robot
        self.kind = kind
        nv = robot.nv
        self._convert = robot.has_continuous_joints
        self._model = robot.pin_model
        self._data = robot.pin_model.createData()
        # Copies of the model with gravity 2g and 0 (see the module docstring):
        # Y_R = R_2g(q, (q̇+v)/2, v̇) − R_g(q, (q̇−v)/2, 0), Y_in = R_0(…) − R_0(…).
        gravity = np.asarray(robot.pin_model.gravity.vector, dtype=float)
        self._model_2g = pin.Model(robot.pin_model)
        self._model_2g.gravity = pin.Motion(2.0 * gravity)
        self._data_2g = self._model_2g.createData()
        self._model_0g = pin.Model(robot.pin_model)
        self._model_0g.gravity = pin.Motion.Zero()
        self._data_0g = self._model_0g.createData()
        self._n_inertial = 10 * (robot.pin_model.njoints - 1)
        n_std = self._n_inertial + nv
        self._zeros = np.zeros(nv)
        self._base_columns = np.arange(self._n_inertial)
        self._paper_call: tuple | None = None
        self._paper_full: tuple | None = None

        std_names = tuple(
            f"{joint}.{p}" for joint in robot.joint_names for p in INERTIAL_NAMES
        ) + tuple(f"{joint}.kv" for joint in robot.joint_names)
        theta_std = np.concatenate(
            [
                *(robot.pin_model.inertias[i].toDynamicParameters() for i in range(1, nv + 1)),
                robot.damping,
            ]
        )
        if kind == "standard":
            names, smap = std_names, np.eye(n_std)
        elif kind == "base":
            cols, smap = self._identify_base()
            self._base_columns = cols[cols < self._n_inertial]
            names = tuple(
                _combination_name(std_names, row, int(c)) for row, c in zip(smap, cols, strict=True)
            )
        else:
            a_in, a_grav, smap = self._paper_maps()
            # Products of [R_0(q, w1, v̇), R(q, 0, 0), R_0(q, w2, 0), diag(q̇)] (__call__)
            # and [R_0(q, q̇, q̈), R(q, 0, 0), diag(q̇)] (full) with these give Y_paper.
            friction = np.hstack([np.zeros((nv, 5)), np.eye(nv)])
            inertial = np.hstack([a_in, np.zeros((self._n_inertial, nv))])
            gravity = np.hstack([a_grav, np.zeros((self._n_inertial, nv))])
            common = (self._model_0g, self._data_0g, self._model, self._data, self._zeros)
            # Row buffers [R_0(w1, v̇) | R(0, 0) | R_0(w2, 0) | diag(q̇)] (and the same without
            # the third block for full): written in place, their friction blocks stay
            # diagonal, so a call allocates only its result.
            ni = self._n_inertial
            call_rows = np.zeros((nv, 3 * ni + nv))
            full_rows = np.zeros((nv, 2 * ni + nv))
            self._paper_call = (
                *common,
                np.vstack([inertial, gravity, -inertial, friction]),
                call_rows,
                call_rows.reshape(-1)[3 * ni :: call_rows.shape[1] + 1],  # diag(q̇) view
            )
            self._paper_full = (
                *common,
                np.vstack([inertial, gravity, friction]),
                full_rows,
                full_rows.reshape(-1)[2 * ni :: full_rows.shape[1] + 1],
            )
            names = PAPER_NAMES
        smap.flags.writeable = False
        self.standard_map = smap
        self.n_params = smap.shape[0]
        self._n_out_inertial = self.n_params - nv
        self._shape = (nv, self.n_params)
        self.param_names = names
        theta = smap @ theta_std
        theta.flags.writeable = False
        self.theta_true = theta
        if kind == "paper":
            self._check_paper(theta_std)

    def __repr__(self) -> str:
        return f"Regressor(kind={self.kind!r}, n_params={self.n_params}, nv={self.robot.nv})"

    def __call__(self, q: np.ndarray, qd: np.ndarray, v: np.ndarray, vd: np.ndarray) -> np.ndarray:
        """Slotine–Li regressor ``Y(q, q̇, v, v̇)``: ``Y θ = M v̇ + C(q, q̇) v + D q̇ + g``.

        Args:
            q: Joint positions (nv,) [rad or m].
            qd: Joint velocities q̇ (nv,).
            v: Auxiliary velocity (nv,) (e.g. ``q̇_r − k_f e``).
            vd: Its derivative v̇ (nv,).

        Returns:
            (nv, p) regressor (a new array).
        """
        pq = self.robot.pin_configuration(q) if self._convert else q
        w1 = qd + v
        w1 *= 0.5
        w2 = w1 - v
        if self._paper_call is not None:
            # Y_paper = Y_in A_in + R0 A_grav + [0, diag(q̇)]
            #         = [R_0(w1, v̇), R0, R_0(w2, 0), diag(q̇)] @ stack   (one product)
            m0, d0, m, d, z, stack, rows, diag = self._paper_call
            ni = self._n_inertial
            rows[:, :ni] = _joint_torque_regressor(m0, d0, pq, w1, vd)
            rows[:, ni : 2 * ni] = _joint_torque_regressor(m, d, pq, z, z)
            rows[:, 2 * ni : 3 * ni] = _joint_torque_regressor(m0, d0, pq, w2, z)
            diag[:] = qd
            return rows @ stack
        y = np.zeros(self._shape)
        k = self._n_out_inertial
        r1 = _joint_torque_regressor(self._model_2g, self._data_2g, pq, w1, vd)
        r2 = _joint_torque_regressor(self._model, self._data, pq, w2, self._zeros)
        if self.kind == "standard":
            np.subtract(r1, r2, out=y[:, :k])
        else:
            r1 -= r2
            y[:, :k] = r1[..., self._base_columns]
        y.reshape(-1)[k :: self.n_params + 1] = qd
        return y

    def paper_terms(self) -> PaperTerms | None:
        """The ``paper`` regressor's Pinocchio terms and maps (None for other kinds)."""
        if self._paper_call is None or self._paper_full is None or self._convert:
            return None
        m0, d0, m, d, _, stack_call = self._paper_call[:6]
        return PaperTerms(m0, d0, m, d, stack_call, self._paper_full[5], self._n_inertial)

    def column_terms(self) -> ColumnTerms | None:
        """The ``standard``/``base`` regressor's Pinocchio terms (None for ``paper``)."""
        if self.kind == "paper" or self._convert:
            return None
        return ColumnTerms(
            self._model_2g, self._data_2g, self._model, self._data, self._base_columns.copy()
        )

    def full(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Regressor at ``v = q̇``: ``Y(q, q̇, q̇, q̈) θ = M q̈ + C q̇ + D q̇ + g`` (one call).

        Args:
            q: Joint positions (nv,).
            qd: Joint velocities q̇ (nv,).
            qdd: Joint accelerations q̈ (nv,).

        Returns:
            (nv, p) regressor (a new array).
        """
        pq = self.robot.pin_configuration(q) if self._convert else q
        if self._paper_full is not None:
            m0, d0, m, d, z, stack, rows, diag = self._paper_full
            ni = self._n_inertial
            rows[:, :ni] = _joint_torque_regressor(m0, d0, pq, qd, qdd)
            rows[:, ni : 2 * ni] = _joint_torque_regressor(m, d, pq, z, z)
            diag[:] = qd
            return rows @ stack
        y = np.zeros(self._shape)
        k = self._n_out_inertial
        r = _joint_torque_regressor(self._model, self._data, pq, qd, qdd)
        y[:, :k] = r if self.kind == "standard" else r[..., self._base_columns]
        y.reshape(-1)[k :: self.n_params + 1] = qd
        return y

    # -- construction -----------------------------------------------------------------

    def _stacked_standard(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Standard regressors ``Y(q, q̇, q̇, q̈)`` (n·nv, p_std) at ``n`` random states.

        Returns:
            The stacked regressors and the states (n, 3, nv) as rows ``(q, q̇, q̈)``.
        """
        q, qd, qdd = self.robot.sample_states(n, seed=IDENTIFICATION_SEED)
        nv, ni = self.robot.nv, self._n_inertial
        rows = np.zeros((n * nv, ni + nv))
        for k in range(n):
            block = rows[k * nv : (k + 1) * nv]
            pq = self.robot.pin_configuration(q[k])
            block[:, :ni] = _joint_torque_regressor(self._model, self._data, pq, qd[k], qdd[k])
            block[:, ni:] = np.diag(qd[k])
        return rows, np.stack([q, qd, qdd], axis=1)

    def _identify_base(self) -> tuple[np.ndarray, np.ndarray]:
        """Independent standard columns and the (r, p_std) map to the base parameters.

        With column scales ``s`` and ``W S⁻¹ P = Q R`` (pivoted QR), the dependent
        columns satisfy ``W_dep = W_ind K``, ``K = S_ind⁻¹ R11⁻¹ R12 S_dep``, hence
        ``W θ = W_ind (θ_ind + K θ_dep)``.
        """
        w, _ = self._stacked_standard(IDENTIFICATION_STATES)
        n_std = w.shape[1]
        scale = np.linalg.norm(w, axis=0)
        live = np.flatnonzero(scale > RANK_TOLERANCE * scale.max())
        ws = w[:, live] / scale[live]
        import scipy.linalg  # here: importing scipy.linalg costs ~0.3 s at start-up

        _, r, perm = scipy.linalg.qr(ws, mode="economic", pivoting=True)
        pivots = np.abs(np.diag(r))
        rank = int(np.sum(pivots > RANK_TOLERANCE * pivots[0]))
        ind, dep = live[perm[:rank]], live[perm[rank:]]
        k = scipy.linalg.solve_triangular(r[:rank, :rank], r[:rank, rank:])
        k = k / scale[ind][:, None] * scale[dep][None, :]
        k[np.abs(k) < RANK_TOLERANCE] = 0.0
        smap = np.zeros((rank, n_std))
        smap[np.arange(rank), ind] = 1.0
        smap[:, dep] = k
        order = np.argsort(ind)
        ind, smap = ind[order], smap[order]
        if not np.all(np.isin(np.arange(self._n_inertial, n_std), ind)):
            raise ModelError(
                f"base parameters of {self.robot.path}: a friction column is not identifiable"
            )
        theta = np.random.default_rng(IDENTIFICATION_SEED).standard_normal(n_std)
        err = np.max(np.abs(w[:, ind] @ (smap @ theta) - w @ theta))
        if err > 1e-9 * max(1.0, float(np.max(np.abs(w @ theta)))):
            raise ModelError(
                f"base parameters of {self.robot.path}: reconstruction error {err:.3g}; "
                "the regressor is numerically ill-conditioned"
            )
        return ind.astype(np.intp), smap

    def _paper_maps(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Maps of the paper parameterisation: ``A_in``, ``A_grav`` and ``T``.

        ``T`` (7, p_std) gives θ_paper from θ_standard using the joint axes ``a1, a2``,
        the link-1 vector ``l1 u1`` (joint-2 origin, normal to axis 1) and ``u2`` (u1 in
        frame 2): ``θ1 = a1ᵀI1a1 + a2ᵀI2a2 + l1² m2``, ``θ2 = a2ᵀI2a2``,
        ``θ3 = l1 u2·h2``, ``θ4 = u1·h1 + l1 m2``, ``θ5 = u2·h2`` (h: first moments).
        The regressor columns are ``Φ_in = Y_in T_in⁺`` and ``Φ_g = R0 T_g⁺``.
        """
        robot, model = self.robot, self._model
        where = robot.path or "robot"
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

        def zz(
            a: np.ndarray,
        ) -> np.ndarray:  # weights of aᵀ I a over (Ixx, Ixy, Iyy, Ixz, Iyz, Izz)
            return np.array(
                [a[0] ** 2, 2 * a[0] * a[1], a[1] ** 2, 2 * a[0] * a[2], 2 * a[1] * a[2], a[2] ** 2]
            )

        ni = self._n_inertial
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

    def _check_paper(self, theta_std: np.ndarray) -> None:
        """Refuse ``paper`` unless ``Y_paper T = Y_standard`` and the model fits it."""
        w, states = self._stacked_standard(IDENTIFICATION_STATES // 4)
        nv = self.robot.nv
        y = np.empty_like(w[:, : self.n_params])
        for k, (q, qd, qdd) in enumerate(states):
            y[k * nv : (k + 1) * nv] = self.full(q, qd, qdd)
        touched = np.flatnonzero(np.any(self.standard_map != 0, axis=0))
        structural = np.max(np.abs(y @ self.standard_map[:, touched] - w[:, touched]))
        tau = w @ theta_std
        fit = np.max(np.abs(y @ self.theta_true - tau))
        scale = max(1.0, float(np.max(np.abs(tau))))
        if structural > 1e-9 * max(1.0, float(np.max(np.abs(w)))) or fit > 1e-9 * scale:
            raise ConfigError(
                f"regressor kind 'paper' does not fit {self.robot.path or 'robot'} "
                f"(|Δτ| = {fit:.3g} N·m: centres of mass off the link lines?); use kind 'base'"
            )


def make_regressor(robot: RobotModel, kind: str = "standard") -> Regressor:
    """The regressor of ``robot`` in parameterisation ``kind``.

    Args:
        robot: A loaded, checked robot model (:func:`arm_clac.robot.load_robot`).
        kind: ``"standard"`` (10 per body + friction), ``"base"`` (identifiable
            combinations) or ``"paper"`` (Table IV, planar two-link arm only).

    Returns:
        The regressor; ``theta_true`` holds the model's own parameters.

    Raises:
        ConfigError: unknown ``kind``, or ``paper`` for an arm that is not the paper's.
    """
    return Regressor(robot, kind)


def _combination_name(std_names: tuple[str, ...], row: np.ndarray, pivot: int) -> str:
    """``"shoulder.Iyy + 0.64·elbow.m"`` for a base parameter row."""
    terms = [std_names[pivot]]
    for j in np.flatnonzero(row):
        if j != pivot:
            c = float(row[j])
            sign = "-" if c < 0 else "+"
            terms.append(f"{sign} {abs(c):.4g}·{std_names[j]}")
    return " ".join(terms)
