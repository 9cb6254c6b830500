"""The composite adaptive law (paper eq. adaptive-law) and its two discretisations.

    θ̂' = (tracking term) + γ k_θ (Z − W θ̂) − μ W⊥ θ̂

* The tracking (Lyapunov) term is supplied by the caller, *including* γ and its sign, which
  depends on the plant: ``+γ φ(x) e`` for the paper's first-order system (Case B), ``−γ Yᵀ
  e_f`` for the arm (the paper's Table IV prints ``+``, which diverges).
* The composite term pulls θ̂ towards the LRE's solution set, the μ-modification term pulls
  the unexcited component ``W⊥ θ̂`` to zero.

Discretisations over one control period ``dt``, with the memory's current ``Z``, ``W`` and
eigendecomposition:

* ``explicit`` (forward Euler, default): ``θ̂⁺ = θ̂ + dt θ̂'``; stable for the composite
  term only while ``dt γ k_θ λ_max(W) < 2``.
* ``semi-implicit``: ``−γ k_θ W θ̂`` taken at θ̂⁺::

      (I + dt γ k_θ W) θ̂⁺ = θ̂ + dt (tracking + γ k_θ Z − μ W⊥ θ̂),

  solved as ``V diag(1/(1 + dt γ k_θ λ)) Vᵀ (…)`` with the memory's eigendecomposition, no
  factorisation. Unconditionally stable for the composite term.

With a frozen eigenbasis (``estimator.eigen_period > 1``) V and λ are the memory's frozen
basis and Rayleigh quotients: W⊥ and the weights use them, the explicit update uses W
itself, and the semi-implicit solve with ``V diag(λ) Vᵀ`` (W's diagonal part in that basis)
is the preconditioner of conjugate gradients on ``(I + dt γ k_θ W) θ̂⁺ = rhs`` with W itself
(O(p²) per iteration, a few iterations; with a noise floor it is not refined: W_s is
defined by W's exact eigenvectors).

**Per-direction weights (paper Remark 7).** With ``W = Σ_k λ_k E_k`` the reconstructed LRE
``Z_s = Σ_k s_k E_k Z``, ``W_s = Σ_k s_k λ_k E_k`` replaces ``(Z, W)`` in the composite
term, which becomes ``γ k_θ V diag(s) Vᵀ (Z − W θ̂)`` (explicit) and
``(I + dt γ k_θ W_s) θ̂⁺ = θ̂ + dt (tracking + γ k_θ Z_s − μ W⊥ θ̂)`` (semi-implicit). With
``noise_floor`` > 0, ``s_k = 0`` for ``λ_k <`` the floor and 1 otherwise: the paper's remedy
for weak directions "overpowered" by noise. The μ-modification still acts on N[W] only.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from arm_clac.config import (
    check_choice,
    check_nonnegative,
    check_positive,
    convert_value,
    from_mapping,
    to_mapping,
)
from arm_clac.errors import ConfigError
from arm_clac.jit import kernel
from arm_clac.laws.base import LAWS, Law, register_law
from arm_clac.linalg import dot, matvec
from arm_clac.memory import lre_views, project_unexcited
from arm_clac.memory.lre import frozen

Discretisation = Literal["explicit", "semi-implicit"]
DISCRETISATIONS: tuple[str, ...] = ("explicit", "semi-implicit")


@dataclass(frozen=True)
class AdaptiveLawConfig:
    """``[adaptive_law]``: the laws' shared keys, the composite law's gains, the laws' tables.

    Defaults: the paper's Case A values. ``gamma`` and ``discretisation`` apply to every law
    (γ of the tracking term; how the law's own term is discretised); ``k_theta``, ``mu`` and
    ``noise_floor`` are the composite law's. A law with settings of its own (``Law.Table``)
    reads them from ``[adaptive_law.NAME]`` (e.g. ``[adaptive_law.drem]``); a table of a law
    that the comparison does not run is validated and kept.

    Attributes:
        gamma: γ > 0, adaptation gain (also inside the caller's tracking term).
        k_theta: k_θ > 0, weight of the composite (prediction-error) term.
        mu: μ > 0, μ-modification gain on the unexcited subspace [1/s].
        discretisation: ``"explicit"`` or ``"semi-implicit"``.
        noise_floor: Remark 7's floor on λ_k (units of W): ``s_k = 0`` below it; 0 (default):
            off, every direction used.
        laws: Law name → its own settings (an instance of its ``Table``), from the tables
            ``[adaptive_law.NAME]``; a law without a table uses its defaults.
    """

    gamma: float = 5.0
    k_theta: float = 10.0
    mu: float = 5.0
    discretisation: Discretisation = "explicit"
    noise_floor: float = 0.0
    laws: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_positive("adaptive_law.gamma", self.gamma)
        check_positive("adaptive_law.k_theta", self.k_theta)
        check_positive("adaptive_law.mu", self.mu)
        check_choice("adaptive_law.discretisation", self.discretisation, DISCRETISATIONS)
        check_nonnegative("adaptive_law.noise_floor", self.noise_floor)
        tables = _law_tables()
        for name, settings in self.laws.items():
            check_choice("adaptive_law table", name, tables)
            if not isinstance(settings, tables[name]):
                raise ConfigError(
                    f"adaptive_law.{name} must be a {tables[name].__name__}, "
                    f"got {type(settings).__name__}"
                )

    def settings(self, law: str) -> Any:
        """The own settings of ``law`` (its ``[adaptive_law.NAME]`` table, else defaults)."""
        tables = _law_tables()
        check_choice("law with a table", law, tables)
        found = self.laws.get(law)
        return found if found is not None else tables[law]()

    @classmethod
    def from_table(cls, data: Mapping[str, Any], where: str) -> AdaptiveLawConfig:
        """Parse ``[adaptive_law]``: the shared and composite keys, one table per law."""
        hints = typing.get_type_hints(cls)
        scalars = [f.name for f in dataclasses.fields(cls) if f.name != "laws"]
        tables = _law_tables()
        kwargs: dict[str, Any] = {}
        laws: dict[str, Any] = {}
        for key, value in data.items():
            if key in scalars:
                kwargs[key] = convert_value(hints[key], value, f"{where}.{key}")
            elif key in tables:
                laws[key] = from_mapping(tables[key], value, f"{where}.{key}")
            else:
                allowed = ", ".join([*sorted(scalars), *sorted(tables)])
                raise ConfigError(
                    f"unknown key '{where}.{key}'; allowed keys: {allowed} (a law's own "
                    f"settings are its table, e.g. [{where}.drem])"
                )
        return cls(**kwargs, laws=laws)

    def to_table(self) -> dict[str, Any]:
        """The ``[adaptive_law]`` table (resolved config): keys, then the laws' tables."""
        out: dict[str, Any] = {
            f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "laws"
        }
        for name in sorted(self.laws):
            out[name] = to_mapping(self.laws[name])
        return out


def _law_tables() -> dict[str, type]:
    """Law name → the dataclass of its ``[adaptive_law.NAME]`` table (laws that have one)."""
    return {name: cls.Table for name, cls in LAWS.items() if cls.Table is not None}


@kernel
def step(
    theta: np.ndarray,
    params: np.ndarray,
    lre_state: np.ndarray,
    lre_params: np.ndarray,
    tracking: np.ndarray,
) -> None:
    """One period of ``θ̂' = tracking + γ k_θ (Z − W θ̂) − μ W⊥ θ̂`` (explicit or semi-implicit).

    ``params = [p, dt, γ k_θ, μ, semi-implicit (0/1), noise floor]``.
    """
    w, z, lam, v, mask, counters = lre_views(lre_state, lre_params)
    dt, gain, mu, semi, floor = params[1], params[2], params[3], params[4], params[5]
    p = theta.shape[0]
    weighted = floor > 0.0
    # μ W⊥ θ̂ (W⊥ = 0 at full rank)
    damping = mu * project_unexcited(v, mask, theta) if counters[0] < p else np.zeros(p)
    if semi == 0.0:
        r = z - matvec(w, theta)
        if weighted:  # Remark 7: V diag(s) Vᵀ r
            r = matvec(v, weights(lam, floor) * matvec(v.T, r))
        for i in range(p):
            theta[i] += dt * (r[i] * gain + tracking[i] - damping[i])
        return
    zs = matvec(v, weights(lam, floor) * matvec(v.T, z)) if weighted else z
    rhs = np.empty(p)
    for i in range(p):
        rhs[i] = (zs[i] * gain + tracking[i] - damping[i]) * dt + theta[i]
    s = weights(lam, floor)
    new = implicit_solve(v, lam, s, dt * gain, rhs)
    if frozen(lre_params) and not weighted:  # V diag(λ) Vᵀ ≠ W: solve with W itself
        refine(new, w, v, lam, s, dt * gain, rhs)
    for i in range(p):
        theta[i] = new[i]


@kernel
def refine(
    x: np.ndarray,
    w: np.ndarray,
    v: np.ndarray,
    lam: np.ndarray,
    s: np.ndarray,
    scale: float,
    rhs: np.ndarray,
) -> None:
    """``(I + scale W) x = rhs`` by conjugate gradients from ``x``, each iteration O(p²).

    Preconditioned by the frozen-basis solve :func:`implicit_solve` (SPD). Stops when
    ``‖r‖ ≤ 1e-14 ‖rhs‖`` or after p iterations (exact in exact arithmetic).
    """
    p = x.shape[0]
    residual = rhs - x - scale * matvec(w, x)
    tolerance = 1e-14 * math.sqrt(dot(rhs, rhs))
    z = implicit_solve(v, lam, s, scale, residual)
    direction = z.copy()
    rz = dot(residual, z)
    for _ in range(p):
        if math.sqrt(dot(residual, residual)) <= tolerance or rz <= 0.0:
            return
        image = direction + scale * matvec(w, direction)
        step = rz / dot(direction, image)
        for i in range(p):
            x[i] += step * direction[i]
            residual[i] -= step * image[i]
        z = implicit_solve(v, lam, s, scale, residual)
        rz_new = dot(residual, z)
        for i in range(p):
            direction[i] = z[i] + (rz_new / rz) * direction[i]
        rz = rz_new


@kernel
def implicit_solve(
    v: np.ndarray, lam: np.ndarray, s: np.ndarray, scale: float, rhs: np.ndarray
) -> np.ndarray:
    """``V diag(1/(1 + scale s λ)) Vᵀ rhs``: ``(I + scale W_s)⁻¹ rhs`` when V diagonalises W."""
    projected = matvec(v.T, rhs)
    for k in range(lam.shape[0]):
        projected[k] /= 1.0 + scale * s[k] * lam[k]  # λ ≥ 0 (PSD W, or its Rayleigh quotients)
    return matvec(v, projected)


@kernel
def weights(lam: np.ndarray, floor: float) -> np.ndarray:
    """Remark 7's ``s_k``: 1 where ``λ_k ≥`` the floor, else 0 (all 1 when the floor is 0)."""
    out = np.empty_like(lam)
    for k in range(lam.shape[0]):
        out[k] = 1.0 if lam[k] >= floor else 0.0
    return out


@register_law
class CompositeAdaptiveLaw(Law):
    """The parameter estimate θ̂ and its composite update (the default law of every memory)."""

    name = "composite"
    Config = AdaptiveLawConfig
    step_kernel = step

    def own_params(self) -> tuple[float, ...]:
        """``γ k_θ, μ, semi-implicit (0/1), noise floor``."""
        cfg = self.config
        semi = 1.0 if cfg.discretisation == "semi-implicit" else 0.0
        return (cfg.gamma * cfg.k_theta, cfg.mu, semi, cfg.noise_floor)
