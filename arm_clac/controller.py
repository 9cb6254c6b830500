"""The composite learning adaptive controller for robot arms (paper Table IV, stable sign).

Every control period ``dt``, with measured ``q, q̇`` and reference ``q_r, q̇_r, q̈_r``::

    e = q − q_r,   ė = q̇ − q̇_r,   e_f = ė + k_f e
    v = q̇_r − k_f e,   v̇ = q̈_r − k_f ė
    τ = −k_q e_f + Y(q, q̇, v, v̇) θ̂                                  (certainty equivalence)

and, once the plant has moved under that torque and the acceleration ``q̈`` of the period
is measured, the regression and the parameter update::

    Φ_f = a/(s+a) Y(q, q̇, q̇, q̈)^T,   τ_f = a/(s+a) τ                 (paper eq. LPFs)
    LRE step:  Z, W  ←  (Φ_f, τ_f)                                      (the chosen variant)
    θ̂' = −γ Y(q,q̇,v,v̇)^T e_f + γ k_θ (Z − W θ̂) − μ W⊥ θ̂

**Sign.** Table IV of the paper prints ``+γ Φ e_f``. With ``q̇ = e_f + v`` the plant
``M q̈ + C q̇ + D q̇ + g = τ`` becomes ``M ė_f + C e_f = τ − Y θ``, and with the control law
``M ė_f + C e_f = −k_q e_f − Y θ̃`` (``θ̃ = θ − θ̂``). For
``V = ½ e_fᵀ M e_f + ½ γ⁻¹ θ̃ᵀ θ̃``, skew-symmetry of ``Ṁ − 2C`` gives
``V̇ = −k_q ‖e_f‖² − θ̃ᵀ (Yᵀ e_f + γ⁻¹ θ̂')``, so the cross term cancels only with
``θ̂' = −γ Yᵀ e_f``. The printed sign makes the loop diverge within a fraction of a
second; ``tracking_sign = "printed"`` reproduces it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np

from arm_clac.adaptive_law import CompositeAdaptiveLaw
from arm_clac.config import check_choice, check_positive
from arm_clac.errors import ConfigError
from arm_clac.estimators import LinearRegressionEquation
from arm_clac.filters import LowPassFilter
from arm_clac.reference import Reference

if TYPE_CHECKING:
    from arm_clac.regressor import Regressor


@dataclass(frozen=True)
class ControllerConfig:
    """Feedback and regression-filter gains of the arm controller (paper Case A defaults).

    The adaptive-law gains (γ, k_θ, μ, discretisation) live in
    :class:`~arm_clac.adaptive_law.AdaptiveLawConfig`, the LRE's in
    :class:`~arm_clac.estimators.EstimatorConfig`.

    Attributes:
        k_q: Feedback gain on the filtered error e_f [N·m·s/rad]: one number, or one per
            joint (the diagonal of K_q in ``τ = −K_q e_f + Y θ̂``; the Lyapunov argument
            holds for any positive diagonal K_q).
        k_f: Error filter gain in e_f = ė + k_f e [1/s].
        a: Bandwidth a of the regression low-pass filters a/(s+a) [rad/s].
        tracking_sign: ``"stable"`` (−γ Yᵀ e_f, from the Lyapunov derivation) or
            ``"printed"`` (+γ Yᵀ e_f as printed in the paper's Table IV; diverges).
    """

    k_q: float | tuple[float, ...] = 10.0
    k_f: float = 3.0
    a: float = 5.0
    tracking_sign: Literal["stable", "printed"] = "stable"

    def __post_init__(self) -> None:
        if isinstance(self.k_q, tuple | list):
            if not self.k_q:
                raise ConfigError("controller.k_q must not be empty")
            for i, value in enumerate(self.k_q):
                check_positive(f"controller.k_q[{i}]", value)
            object.__setattr__(self, "k_q", tuple(float(v) for v in self.k_q))
        else:
            check_positive("controller.k_q", self.k_q)
        for name in ("k_f", "a"):
            check_positive(f"controller.{name}", getattr(self, name))
        check_choice("controller.tracking_sign", self.tracking_sign, ("printed", "stable"))


@dataclass
class ErrorSignals:
    """Preallocated per-step error signals of the controller (all (n,) arrays)."""

    e: np.ndarray
    ed: np.ndarray
    ef: np.ndarray
    v: np.ndarray
    vd: np.ndarray

    @classmethod
    def zeros(cls, n: int) -> ErrorSignals:
        """Allocate the buffers for an ``n``-joint arm."""
        return cls(*(np.zeros(n) for _ in range(5)))

    def update(
        self,
        k_f: float,
        q: np.ndarray,
        qd: np.ndarray,
        q_r: np.ndarray,
        qd_r: np.ndarray,
        qdd_r: np.ndarray,
    ) -> None:
        """Compute e, ė, e_f = ė + k_f e, v = q̇_r − k_f e, v̇ = q̈_r − k_f ė in place."""
        np.subtract(q, q_r, out=self.e)
        np.subtract(qd, qd_r, out=self.ed)
        np.multiply(self.e, k_f, out=self.ef)
        self.ef += self.ed
        np.multiply(self.e, -k_f, out=self.v)
        self.v += qd_r
        np.multiply(self.ed, -k_f, out=self.vd)
        self.vd += qdd_r


class CompositeLearningController:
    """Certainty-equivalence torque plus composite parameter learning for one arm.

    The simulation loop calls :meth:`command` at each sample ``t_k`` and, after the plant
    moved for one period under the held torque, :meth:`learn` with the measured state and
    acceleration of ``t_k``. All work arrays are allocated here, once.

    Args:
        regressor: The Slotine–Li regressor; ``regressor(q, q̇, v, v̇)`` and
            ``regressor.full(q, q̇, q̈)`` return (n, p) arrays with ``Y θ = H``.
        reference: Joint reference q_r(t).
        estimator: The LRE variant (``Z = W θ``), stepped once per period.
        law: The composite adaptive law holding θ̂.
        config: Feedback and filter gains.
        dt: Control period [s].
    """

    def __init__(
        self,
        regressor: Regressor,
        reference: Reference,
        estimator: LinearRegressionEquation,
        law: CompositeAdaptiveLaw,
        config: ControllerConfig,
        dt: float,
    ) -> None:
        n, p = reference.n, estimator.n_params
        self.regressor = regressor
        self.reference = reference
        self.estimator = estimator
        self.law = law
        self.config = config
        self.dt = float(dt)
        self.errors = ErrorSignals.zeros(n)
        self.q_r, self.qd_r, self.qdd_r = np.zeros(n), np.zeros(n), np.zeros(n)
        self.Y = np.zeros((n, p))
        self.tau = np.zeros(n)
        self.regressor_filter = LowPassFilter(config.a, dt, (p, n))
        self.torque_filter = LowPassFilter(config.a, dt, n)
        sign = -1.0 if config.tracking_sign == "stable" else 1.0
        self._tracking_gain = sign * law.config.gamma
        self._tracking = np.zeros(p)
        self.max_step_growth = 0.0

    @property
    def tracking_gain(self) -> float:
        """The factor of ``Yᵀ e_f`` in θ̂': −γ (``stable``) or +γ (``printed``)."""
        return self._tracking_gain

    @property
    def theta_hat(self) -> np.ndarray:
        """(p,) the current estimate θ̂ (the adaptive law's array)."""
        return self.law.theta_hat

    def command(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """τ = −k_q e_f + Y(q, q̇, v, v̇) θ̂ at time ``t`` [s]; returns :attr:`tau` [N·m]."""
        self.reference.evaluate(t, self.q_r, self.qd_r, self.qdd_r)
        err = self.errors
        err.update(self.config.k_f, q, qd, self.q_r, self.qd_r, self.qdd_r)
        self.Y = self.regressor(q, qd, err.v, err.vd)  # a fresh (n, p) array
        np.matmul(self.Y, self.law.theta_hat, out=self.tau)
        self.tau -= self.config.k_q * err.ef
        return self.tau

    def learn(
        self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, tau_applied: np.ndarray
    ) -> None:
        """Advance θ̂, the filters and the LRE by one period.

        θ̂ takes one step of the composite law with the LRE of ``t_k``
        (``θ̂⁺ = θ̂ + dt(∓γ Yᵀ e_f + γ k_θ (Z − W θ̂) − μ W⊥ θ̂)``, or its semi-implicit
        form); then the sample ``(Y(q, q̇, q̇, q̈), τ_applied)`` of ``t_k`` is filtered and
        collected by the LRE.

        Args:
            q: (n,) joint positions at t_k [rad].
            qd: (n,) joint velocities at t_k [rad/s].
            qdd: (n,) joint accelerations over the period under the held τ [rad/s²].
            tau_applied: (n,) the joint torque the actuators applied over the period
                [N·m]: the command τ, or its clamped value where an effort limit cut it.
                The regression ``τ_applied = Y(q, q̇, q̇, q̈) θ`` holds for this one.
        """
        np.matmul(self.errors.ef, self.Y, out=self._tracking)
        self._tracking *= self._tracking_gain
        self.law.step(self._tracking, self.estimator)
        phi_f = self.regressor_filter.update(self.regressor.full(q, qd, qdd).T)
        tau_f = self.torque_filter.update(tau_applied)
        # dt‖Φ_f‖_F² ≥ dt λ_max(Φ_f Φ_fᵀ): an upper bound on one step's eigenvalue growth.
        growth = self.dt * float(np.vdot(phi_f, phi_f))
        if growth > self.max_step_growth:
            self.max_step_growth = growth
        self.estimator.step(phi_f, tau_f)
