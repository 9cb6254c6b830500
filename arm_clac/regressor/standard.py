"""``standard`` and ``base``: Pinocchio's inertial parameters, all of them or the identifiable.

Both assemble Y from two Pinocchio calls, the second on a copy of the model whose gravity
is 2g (``R_2g``, :func:`~arm_clac.regressor.base.gravity_copy`)::

    Y_R(q, q̇, v, v̇) = R_2g(q, w1, v̇) − R(q, w2, 0),     w1 = (q̇ + v)/2,  w2 = w1 − v,

since ``B(w1) − B(w2) = B(q̇, v)``, ``M (v̇ − 0) = M v̇`` and gravity enters as ``2g − g``;
and ``Y(q, q̇, q̇, q̈) = [R(q, q̇, q̈), diag(q̇)]`` from one call. Every kernel ends with the
column scale ``Y diag(s)`` of :meth:`~arm_clac.regressor.base.Regressor.rescale` (``s = 1``
unless the run scales its parameters). The momentum form
(:mod:`arm_clac.regressor.momentum`) takes two: ``Y_p = [R_0(q, 0, q̇) | 0]`` and
``N = [R(q, 0, 0) − Y_CT(q, q̇) | diag(q̇)]``, with Y_CT the compiled Cᵀq̇ regressor.

* ``standard``: Pinocchio's ``[m, m c, I_o]`` per body (``I_o``: rotational inertia about
  the joint frame origin; ``m c``: first moment), then the damping per joint, then (when
  the arm has them) the armature and the Coulomb friction per joint
  (:attr:`~arm_clac.regressor.base.Regressor.extra`). Structurally rank deficient.
* ``base``: the identifiable combinations (:mod:`arm_clac.regressor.identification`): a
  subset of the standard columns, with ``θ_base = standard_map @ θ_standard``.
"""

from __future__ import annotations

import numpy as np

from arm_clac.jit import kernel
from arm_clac.regressor.base import (
    IDENTIFICATION_STATES,
    Regressor,
    columns_into,
    gravity_copy,
    joint_torque_regressor,
)
from arm_clac.regressor.identification import combination_name, identify_base
from arm_clac.regressor.momentum import coriolis_transpose_into

SCALE = 3
"""Index of the column scale ``s`` (p,) in the constants of ``standard`` and ``base`` (the
kernels below read ``consts[3]``: numba needs the literal)."""


@kernel
def scale_columns(out: np.ndarray, scale: np.ndarray) -> None:
    """``out ← out diag(scale)`` in place (the column scale ``s``)."""
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            out[i, j] *= scale[j]


@kernel
def assemble(
    consts: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    terms: tuple[np.ndarray, np.ndarray, np.ndarray],
    qd: np.ndarray,
    out: np.ndarray,
) -> None:
    """``Y(q, q̇, v, v̇) = [(R_2g(q, w1, v̇) − R(q, w2, 0))[:, c] | diag(q̇) | diag(v̇) | tanh]``."""
    extra = (consts[1], consts[2])
    columns_into(out, consts[0], terms[0], terms[1], True, qd, extra, terms[2], qd)
    scale_columns(out, consts[3])


@kernel
def assemble_full(
    consts: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    terms: tuple[np.ndarray, np.ndarray],
    qd: np.ndarray,
    out: np.ndarray,
) -> None:
    """``Y(q, q̇, q̇, q̈) = [R(q, q̇, q̈)[:, c] | diag(q̇) | diag(q̈) | tanh]``."""
    columns_into(
        out, consts[0], terms[0], terms[0], False, qd, (consts[1], consts[2]), terms[1], qd
    )
    scale_columns(out, consts[3])


@kernel
def assemble_momentum(
    consts: tuple[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, ...]],
    terms: tuple[np.ndarray, np.ndarray],
    q: np.ndarray,
    qd: np.ndarray,
    y_p: np.ndarray,
    out_n: np.ndarray,
) -> None:
    """``Y_p = [R_0(q, 0, q̇)[:, c] | 0 | diag(q̇) | 0]``, ``N = [(R − Y_CT)[:, c] | q̇ | 0 | t]``.

    (``t = diag(tanh(q̇/v_s))``.) The armature adds ``a q̇`` to the momentum ``p`` (nothing
    to ``Cᵀq̇`` or g, since it is constant); the Coulomb torque is part of N.
    """
    n = qd.shape[0]
    ct = np.empty((n, 10 * n))
    coriolis_transpose_into(consts[1], q, qd, ct)
    zero = np.zeros(n)
    extra = (consts[0][1], consts[0][2])
    columns_into(y_p, consts[0][0], terms[0], terms[0], False, zero, extra, qd, zero)
    columns_into(out_n, consts[0][0], terms[1], ct, True, qd, extra, zero, qd)
    scale_columns(y_p, consts[0][3])
    scale_columns(out_n, consts[0][3])


class StandardRegressor(Regressor):
    """The ``standard`` parameterisation: 10 inertial parameters per body + damping."""

    name = "standard"
    scale_index = SCALE
    assemble = assemble
    assemble_full = assemble_full
    assemble_momentum = assemble_momentum

    def build(self) -> tuple[tuple[str, ...], np.ndarray, tuple[np.ndarray, ...]]:
        """All standard columns; ``standard_map`` is the identity."""
        self.model_2g, self.data_2g = gravity_copy(self.model, 2.0)
        names = self.standard_names
        columns = np.arange(self.n_inertial, dtype=np.int64)
        return names, np.eye(len(names)), (columns, *self.extra, np.ones(len(names)))

    def command_terms(
        self, q: np.ndarray, vd: np.ndarray, w1: np.ndarray, w2: np.ndarray
    ) -> tuple[np.ndarray, ...]:
        """``(R_2g(q, w1, v̇), R(q, w2, 0), v̇)``."""
        pq = self.configuration(q)
        return (
            joint_torque_regressor(self.model_2g, self.data_2g, pq, w1, vd),
            joint_torque_regressor(self.model, self.data, pq, w2, self.zeros),
            vd,
        )

    def learn_terms(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        qdd: np.ndarray,
        command_terms: tuple[np.ndarray, ...] | None,
    ) -> tuple[np.ndarray, ...]:
        """``(R(q, q̇, q̈), q̈)``."""
        pq = self.configuration(q)
        return (joint_torque_regressor(self.model, self.data, pq, qd, qdd), qdd)


class BaseRegressor(StandardRegressor):
    """The ``base`` parameterisation: the identifiable combinations of the standard ones."""

    name = "base"

    def build(self) -> tuple[tuple[str, ...], np.ndarray, tuple[np.ndarray, ...]]:
        """Independent columns by pivoted QR over random states, and their combinations."""
        self.model_2g, self.data_2g = gravity_copy(self.model, 2.0)
        rows, _ = self.stacked_standard(IDENTIFICATION_STATES)
        cols, smap = identify_base(rows, self.n_inertial, self.robot.path)
        names = tuple(
            combination_name(self.standard_names, row, int(c))
            for row, c in zip(smap, cols, strict=True)
        )
        inertial = cols[cols < self.n_inertial].astype(np.int64)
        return names, smap, (inertial, *self.extra, np.ones(len(names)))
