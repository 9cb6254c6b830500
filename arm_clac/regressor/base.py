"""The Slotine–Li regressor of an arm, from Pinocchio: the contract of a parameterisation.

The controller needs, with an auxiliary velocity ``v ≠ q̇`` (the paper's H of §IV-A),

    H(q, q̇, v, v̇) = M(q) v̇ + C(q, q̇) v + D q̇ + g(q) = Y(q, q̇, v, v̇) θ,

with C built from Christoffel symbols, so ``C(q, q̇) v = B(q̇, v)`` is the symmetric
bilinear form whose diagonal is the Coriolis/centrifugal torque ``B(q̇, q̇)``.
Pinocchio's ``computeJointTorqueRegressor`` gives ``R(q, w, a)`` with
``R π = M a + B(w, w) + g`` (π: 10 inertial parameters per body; no damping, no
armature). Polarisation with the velocities ``w1 = (q̇ + v)/2`` and ``w2 = w1 − v``
(``B(w1) − B(w2) = B(q̇, v)``) gives ``Y`` from two or three calls; for ``v = q̇`` (the
filtered regression ``τ = Y(q, q̇, q̇, q̈) θ``) one call suffices.

A parameterisation is a subclass with a registry ``name`` that says which Pinocchio calls
it needs — :meth:`Regressor.command_terms` (for ``Y(q, q̇, v, v̇)``) and
:meth:`Regressor.learn_terms` (for ``Y(q, q̇, q̇, q̈)``), both in Python — and two kernels
that assemble Y from those terms, ``assemble(consts, terms, q̇, out)`` and
``assemble_full(consts, terms, q̇, out)``, with the constant arrays :attr:`consts`. One
viscous-friction column per joint follows the inertial ones: ``Y = [Y_R, diag(q̇)]``.
An arm with armature (rotor inertia a_j) gets one more column per joint, ``a_j v̇_j``
(``a_j q̈_j`` in the regression), and one with dry friction a Coulomb column
``f_c,j tanh(q̇_j/v_s)`` (:mod:`arm_clac.robot.friction`); both are linear in their
parameter by definition, so they are written here rather than taken from Pinocchio, whose
regressor includes neither. An arm without them has no such column.
Every parameterisation has ``θ = standard_map @ θ_standard``; :meth:`Regressor.rescale`
changes its units (``θ_s = θ / s``, ``Y_s = Y diag(s)``, ``Y_s θ_s = Y θ``).

The q̈-free *momentum form* (:mod:`arm_clac.regressor.momentum`) needs ``Y_p`` (``p = M q̇
= Y_p θ``) and ``N = Y_g + Y_D − Y_CT`` (``N θ = g + D q̇ − Cᵀ q̇``): Pinocchio's terms from
:meth:`Regressor.momentum_terms` and a third kernel, ``assemble_momentum(consts, terms, q,
q̇, y_p, n)`` with the constants :attr:`Regressor.momentum_consts`.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin

from arm_clac.errors import ConfigError
from arm_clac.jit import kernel
from arm_clac.regressor.momentum import coriolis_transpose_into, kinematics
from arm_clac.robot import RobotModel
from arm_clac.robot.friction import coulomb

INERTIAL_NAMES = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
"""Pinocchio's 10 inertial parameters of a body, in its order (first moments ``m c``,
inertia about the joint frame origin)."""

IDENTIFICATION_STATES = 200
"""Random states stacked to find the base parameters (and to check ``paper``)."""

IDENTIFICATION_SEED = 1
"""Seed of those states."""

ARMATURE = 0
"""Kind of an extra column block: the armature ``a_j v̇_j`` (parameter ``JOINT.armature``)."""

COULOMB = 1
"""Kind of an extra column block: dry friction ``f_c,j tanh(q̇_j/v_s)`` (``JOINT.coulomb``)."""

joint_torque_regressor = pin.computeJointTorqueRegressor  # hot path: skip the lookup


@kernel
def columns_into(
    out: np.ndarray,
    columns: np.ndarray,
    r1: np.ndarray,
    r2: np.ndarray,
    subtract: bool,
    qd: np.ndarray,
    extra: tuple[np.ndarray, np.ndarray],
    accel: np.ndarray,
    velocity: np.ndarray,
) -> None:
    """``out = [(r1 − r2)[:, columns] | diag(q̇) | extra blocks]`` (no ``r2`` without ``subtract``).

    ``extra = (kinds, v_s)``: one diagonal block per entry of ``kinds`` after the viscous one,
    :data:`ARMATURE` ``diag(accel)`` (``a_j v̇_j``, ``a_j q̈_j`` or, in ``Y_p``, ``a_j q̇_j``)
    or :data:`COULOMB` ``diag(tanh(velocity / v_s))`` (``f_c,j tanh(q̇_j/v_s)``).
    """
    n, p = out.shape
    count = columns.shape[0]
    a, b = r1.reshape((n, -1)), r2.reshape((n, -1))  # Pinocchio gives (10,) for one joint
    kinds, v_s = extra
    for i in range(n):
        for j in range(count):
            c = columns[j]
            out[i, j] = a[i, c] - b[i, c] if subtract else a[i, c]
        for j in range(count, p):
            out[i, j] = 0.0
        out[i, count + i] = qd[i]
        for k in range(kinds.shape[0]):
            col = count + (k + 1) * n + i
            if kinds[k] == ARMATURE:
                out[i, col] = accel[i]
            else:
                out[i, col] = coulomb(velocity[i], v_s[0])


def gravity_copy(model: Any, factor: float) -> tuple[Any, Any]:
    """A copy of a Pinocchio model with gravity scaled by ``factor``, and its data.

    A regressor depends on the kinematics and gravity only, never on the model's own
    inertias, so ``R_2g − R_g`` counts gravity once and ``R_0`` has none.
    """
    copy = pin.Model(model)
    copy.gravity = pin.Motion(factor * np.asarray(model.gravity.vector, dtype=float))
    return copy, copy.createData()


class Regressor:
    """``Y(q, q̇, v, v̇)`` with ``M v̇ + C(q, q̇) v + D q̇ + g = Y θ`` for one robot.

    Build one with :func:`arm_clac.regressor.make_regressor`. Calls reuse Pinocchio
    ``Data`` objects (a regressor is not thread-safe) and return a fresh (nv, p) array.

    Attributes:
        name: Registry name of the parameterisation (``kind``).
        robot: The robot model it belongs to.
        n_params: Number of parameters p.
        param_names: Name of each parameter (p,).
        theta_true: The loaded model's parameters θ (p,) in this parameterisation.
        standard_map: (p, p_standard) matrix with ``θ = standard_map @ θ_standard``.
        parameter_scale: (p,) column scale ``s`` of :meth:`rescale` (ones unless rescaled).
        consts: Constant arrays the assembling kernels read.
        extra: ``(kinds, [v_s])``: the extra column blocks after the viscous one
            (:data:`ARMATURE`, :data:`COULOMB`; empty without armature and dry friction)
            and the Coulomb smoothing speed [rad/s or m/s].
    """

    name: ClassVar[str]
    scale_index: ClassVar[int | None] = None
    """Where the column scale ``s`` sits in :attr:`consts` (None: not scalable)."""
    symbols: ClassVar[str] = ""
    """What the symbols of :attr:`param_descriptions` are (empty: they say it themselves)."""
    assemble: ClassVar[Callable[..., None]]
    assemble_full: ClassVar[Callable[..., None]]
    assemble_momentum: ClassVar[Callable[..., None]]

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        self._convert = robot.has_continuous_joints
        self.model = robot.pin_model
        self.data = robot.pin_model.createData()
        self.n_inertial = 10 * (robot.pin_model.njoints - 1)
        self.zeros = np.zeros(robot.nv)
        blocks = [("kv", robot.damping)]
        kinds = []
        if np.any(robot.armature != 0):
            blocks.append(("armature", robot.armature))
            kinds.append(ARMATURE)
        if robot.frictionloss.size and np.any(robot.frictionloss != 0):
            blocks.append(("coulomb", robot.frictionloss))
            kinds.append(COULOMB)
        self.extra: tuple[np.ndarray, np.ndarray] = (
            np.array(kinds, dtype=np.int64),
            np.array([robot.coulomb_velocity], dtype=float),
        )
        self.standard_names = tuple(
            f"{joint}.{p}" for joint in robot.joint_names for p in INERTIAL_NAMES
        ) + tuple(f"{joint}.{what}" for what, _ in blocks for joint in robot.joint_names)
        inertias = robot.pin_model.inertias
        self.theta_standard = np.concatenate(
            [
                *(inertias[i].toDynamicParameters() for i in range(1, robot.nv + 1)),
                *(np.asarray(values, dtype=float) for _, values in blocks),
            ]
        )
        names, smap, consts = self.build()
        smap.flags.writeable = False
        self.standard_map: np.ndarray = smap
        self.n_params = smap.shape[0]
        self.param_names: tuple[str, ...] = tuple(names)
        self.consts: tuple[np.ndarray, ...] = consts
        theta = smap @ self.theta_standard
        theta.flags.writeable = False
        self.theta_true: np.ndarray = theta
        self.parameter_scale: np.ndarray = np.ones(self.n_params)
        self.validate()

    def rescale(self, scale: np.ndarray) -> None:
        """Measure parameter j in units of ``1/s_j``: ``θ_s = θ / s``, ``Y_s = Y diag(s)``.

        ``Y_s θ_s = Y θ``, so the plant and the torque are unchanged; what changes is the
        metric every estimator works in (W, its eigenvalues, ``‖θ̃‖``). ``scale`` replaces
        any earlier one (it is relative to the unscaled parameterisation).

        Raises:
            ConfigError: the parameterisation cannot be scaled (``paper``) or ``scale`` is
                not (p,) positive and finite.
        """
        if self.scale_index is None:
            raise ConfigError(
                f"tuning.parameter_scale: the {self.name!r} parameterisation cannot be scaled; "
                "use robot.regressor 'base' or 'standard'"
            )
        s = np.asarray(scale, dtype=float)
        if s.shape != (self.n_params,) or not np.all(np.isfinite(s) & (s > 0)):
            raise ConfigError(
                f"tuning.parameter_scale: the scale must be {self.n_params} positive finite numbers"
            )
        unscaled = self.standard_map * self.parameter_scale[:, None]
        smap = unscaled / s[:, None]
        smap.flags.writeable = False
        self.standard_map = smap
        theta = smap @ self.theta_standard
        theta.flags.writeable = False
        self.theta_true = theta
        self.consts[self.scale_index][:] = s
        self.parameter_scale = s.copy()

    @property
    def param_descriptions(self) -> tuple[str, ...]:
        """What each parameter is (p,), for the viewer.

        Its name (a base combination names its standard parameters already), unless the
        parameterisation says more.
        """
        return self.param_names

    @property
    def kind(self) -> str:
        """The parameterisation's registry name."""
        return self.name

    def __repr__(self) -> str:
        return f"{type(self).__name__}(n_params={self.n_params}, nv={self.robot.nv})"

    # -- what a parameterisation defines ----------------------------------------------------

    def build(self) -> tuple[tuple[str, ...], np.ndarray, tuple[np.ndarray, ...]]:
        """Parameter names, ``standard_map`` and :attr:`consts` of this parameterisation."""
        raise NotImplementedError

    def validate(self) -> None:
        """Refuse a robot the parameterisation does not fit (default: every robot fits)."""

    def command_terms(
        self, q: np.ndarray, vd: np.ndarray, w1: np.ndarray, w2: np.ndarray
    ) -> tuple[np.ndarray, ...]:
        """Pinocchio's terms of ``Y(q, q̇, v, v̇)`` (``w1 = (q̇ + v)/2``, ``w2 = w1 − v``)."""
        raise NotImplementedError

    def learn_terms(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        qdd: np.ndarray,
        command_terms: tuple[np.ndarray, ...] | None,
    ) -> tuple[np.ndarray, ...]:
        """Pinocchio's terms of ``Y(q, q̇, q̇, q̈)``; may reuse the same q's ``command_terms``."""
        raise NotImplementedError

    def momentum_terms(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        qdd: np.ndarray,
        command_terms: tuple[np.ndarray, ...] | None,
    ) -> tuple[np.ndarray, ...]:
        """Pinocchio's terms of the momentum form (q̈ unused: the loop's signature).

        Default ``(R_0(q, 0, q̇), R(q, 0, 0))``: ``Y_p`` and ``Y_g`` in standard columns.
        """
        pq, z = self.configuration(q), self.zeros
        model_0g, data_0g = self.zero_gravity
        return (
            joint_torque_regressor(model_0g, data_0g, pq, z, qd),
            joint_torque_regressor(self.model, self.data, pq, z, z),
        )

    @functools.cached_property
    def zero_gravity(self) -> tuple[Any, Any]:
        """A zero-gravity copy of the model and its data (``R_0``)."""
        return gravity_copy(self.model, 0.0)

    @functools.cached_property
    def momentum_consts(self) -> tuple[Any, ...]:
        """``(consts, kinematics)``: what ``assemble_momentum`` reads."""
        return (self.consts, kinematics(self.model))

    # -- evaluation -----------------------------------------------------------------------

    def configuration(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio's configuration of the joint positions ``q`` (cos/sin for continuous)."""
        return self.robot.pin_configuration(q) if self._convert else q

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
        w1 = (np.asarray(qd, float) + v) * 0.5
        out = np.zeros((self.robot.nv, self.n_params))
        qd = np.ascontiguousarray(qd, dtype=float)
        type(self).assemble(self.consts, self.command_terms(q, vd, w1, w1 - v), qd, out)
        return out

    def full(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Regressor at ``v = q̇``: ``Y(q, q̇, q̇, q̈) θ = M q̈ + C q̇ + D q̇ + g``.

        Returns:
            (nv, p) regressor (a new array, in the closed loop's column-major layout: one
            compilation of ``assemble_full`` serves both).
        """
        out = np.zeros((self.n_params, self.robot.nv)).T
        qd = np.ascontiguousarray(qd, dtype=float)
        type(self).assemble_full(self.consts, self.learn_terms(q, qd, qdd, None), qd, out)
        return out

    def momentum(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The momentum form's regressors at ``(q, q̇)``, each (nv, p), no q̈.

        Returns:
            ``(Y_p, N)`` with ``Y_p θ = M(q) q̇`` [N·m·s] and
            ``N θ = g(q) + D q̇ − C(q, q̇)ᵀ q̇`` [N·m] (new arrays).
        """
        nv, p = self.robot.nv, self.n_params
        y_p, n = np.zeros((p, nv)).T, np.zeros((p, nv)).T  # the loop's layout
        q = np.ascontiguousarray(q, dtype=float)
        qd = np.ascontiguousarray(qd, dtype=float)
        terms = self.momentum_terms(q, qd, self.zeros, None)
        type(self).assemble_momentum(self.momentum_consts, terms, q, qd, y_p, n)
        return y_p, n

    def coriolis_transpose(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """``Y_CT`` (nv, 10 nb) in the standard inertial columns: ``Y_CT π = C(q, q̇)ᵀ q̇``."""
        out = np.zeros((self.robot.nv, self.n_inertial))
        coriolis_transpose_into(
            self.momentum_consts[1],
            np.ascontiguousarray(q, dtype=float),
            np.ascontiguousarray(qd, dtype=float),
            out,
        )
        return out

    def stacked_standard(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Standard regressors ``Y(q, q̇, q̇, q̈)`` (n·nv, p_std) at ``n`` random states.

        Returns:
            The stacked regressors and the states (n, 3, nv) as rows ``(q, q̇, q̈)``.
        """
        q, qd, qdd = self.robot.sample_states(n, seed=IDENTIFICATION_SEED)
        nv, ni = self.robot.nv, self.n_inertial
        rows = np.zeros((n * nv, len(self.standard_names)))
        every = np.arange(ni, dtype=np.int64)
        for k in range(n):
            pq = self.robot.pin_configuration(q[k])
            r = joint_torque_regressor(self.model, self.data, pq, qd[k], qdd[k])
            block = rows[k * nv : (k + 1) * nv]
            columns_into(block, every, r, r, False, qd[k], self.extra, qdd[k], qd[k])
        return rows, np.stack([q, qd, qdd], axis=1)
