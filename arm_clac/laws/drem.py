"""Dynamic regressor extension and mixing (DREM) as a law on the (Z, W) of any memory.

The memory's LRE ``Z = W θ`` is the *extended* regression (p equations for p unknowns).
Mixing it with the adjugate, ``adj(W) W = det(W) I``, gives p decoupled scalar regressions
(Aranovskiy, Bobtsov, Ortega, Pyrkin, "Performance enhancement of parameter estimators via
dynamic regressor extension and mixing", IEEE TAC 62(7), 2017)::

    Y = adj(W) Z = Δ θ,        Δ = det(W),        i.e.  Y_i = Δ θ_i  (i = 1..p),

each estimated by its own scalar gradient law. The gradient is normalised by ``μ_D + Δ²``
(normalised DREM laws are discussed by Ortega, Aranovskiy, Pyrkin, Astolfi, Bobtsov, "New
results on parameter estimation via dynamic regressor extension and mixing: continuous and
discrete-time cases", IEEE TAC 66(5), 2021; the exact form below is this module's choice,
not a formula quoted from that paper), plus the controller's tracking term::

    θ̂_i' = (tracking)_i + γ_D Δ/(μ_D + Δ²) (Y_i − Δ θ̂_i),

so that, without tracking and for exact data, ``θ̃_i' = −γ_D Δ²/(μ_D + Δ²) θ̃_i``: every
component converges at the same rate, ``γ_D`` when ``Δ² ≫ μ_D``, whatever the conditioning
of W along it (``Δ² ≪ μ_D``: the original DREM with gain ``γ_D/μ_D``).

**Scaling.** For p = 7, ``det W`` of an arm's LRE spans many decades (``W ~ 10⁻³`` early,
``~ 10³`` without forgetting). With ``scaling = "trace"`` (default) W and Z are divided by
``s = max(tr W / p, ε)`` before the mixing (Y_i = Δ θ_i holds for any s > 0): the scaled
eigenvalues ``λ_k/s`` have mean ≤ 1, so ``0 ≤ Δ ≤ 1`` (arithmetic–geometric mean
inequality; Δ = 1 iff W = s I). Δ then measures how *isotropic* the excitation is, not its
size, and ``μ_D`` is dimensionless. The floor ε (the memory's rank threshold) keeps an
almost empty W (start-up) from being blown up to Δ ~ 1. ``scaling = "none"``: the raw
``Δ = det W`` (units of W^p; μ_D in units of W^(2p)).

**Adjugate from the memory's eigendecomposition.** ``W = V diag(λ) Vᵀ`` (the period's
``eigh``, already in the memory's state) gives ``Δ = Π_k λ_k`` and
``adj(W) = V diag(Π_{j≠k} λ_j) Vᵀ``, computed with prefix and suffix products (no division:
exact for singular W too, where Δ = 0 and the law leaves θ̂ to the tracking term).

**Discretisation** (``[adaptive_law] discretisation``, as the composite law), with
``g = γ_D Δ/(μ_D + Δ²)`` over one period ``dt``:

* ``explicit``: ``θ̂_i⁺ = θ̂_i + dt (tracking_i + g (Y_i − Δ θ̂_i))``; stable while
  ``dt γ_D Δ²/(μ_D + Δ²) < 2``, guaranteed by ``dt γ_D < 2`` (refused otherwise).
* ``semi-implicit``: ``−g Δ θ̂_i`` taken at θ̂⁺:
  ``θ̂_i⁺ = (θ̂_i + dt (tracking_i + g Y_i)) / (1 + dt g Δ)``; unconditionally stable
  (``g Δ ≥ 0``), a scalar division per component.

Settings: ``[adaptive_law.drem]`` (:class:`DremConfig`); γ of the tracking term and the
discretisation are ``[adaptive_law]``'s (the composite law's ``k_theta``, ``mu``,
``noise_floor`` do not act on it). DREM needs only W's eigendecomposition, which every
memory provides, so it pairs with any memory (``drem`` alone = ``uniform+drem``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from arm_clac.config import check_choice, check_positive
from arm_clac.errors import ConfigError
from arm_clac.jit import kernel
from arm_clac.laws.base import Law, register_law
from arm_clac.laws.composite import AdaptiveLawConfig
from arm_clac.linalg import matvec
from arm_clac.memory import lre_views

Scaling = Literal["trace", "none"]
SCALINGS: tuple[str, ...] = ("trace", "none")


@dataclass(frozen=True)
class DremConfig:
    """``[adaptive_law.drem]``: the gain and normalisation of the scalar laws.

    Attributes:
        gamma: γ_D > 0 [1/s], the gain of every scalar law: their rate when ``Δ² ≫ μ_D``.
        mu: μ_D > 0, the normalisation constant (dimensionless with ``scaling = "trace"``):
            the rate is ``γ_D Δ²/(μ_D + Δ²)``, so directions of W far weaker than the mean
            (``Δ² ≪ μ_D``) slow the learning down instead of amplifying noise.
        scaling: ``"trace"`` (W, Z divided by ``max(tr W/p, ε)``: 0 ≤ Δ ≤ 1) or ``"none"``.

    Defaults (chosen on Case A, p = 7, dt = 1 ms): γ_D = 20 /s (time constant 50 ms, well
    inside the explicit limit γ_D dt < 2); μ_D = 1e-12, inside the range of Δ² that the
    trace-scaled uniform memory (``drem``'s default) reaches in the second half of Case A
    (Δ ≈ 2e-8 … 2e-6): larger μ_D (1e-10) leaves θ̃ at 0.3, smaller (1e-14) gains nothing.
    """

    gamma: float = 20.0
    mu: float = 1e-12
    scaling: Scaling = "trace"

    def __post_init__(self) -> None:
        check_positive("adaptive_law.drem.gamma", self.gamma)
        check_positive("adaptive_law.drem.mu", self.mu)
        check_choice("adaptive_law.drem.scaling", self.scaling, SCALINGS)


@kernel
def mixing(lam: np.ndarray, v: np.ndarray, z: np.ndarray, scale: float) -> tuple[float, np.ndarray]:
    """``Δ = det(W/s)`` and ``Y = adj(W/s) Z/s`` from ``W = V diag(λ) Vᵀ``.

    ``adj(W/s) = V diag(c) Vᵀ`` with ``c_k = Π_{j≠k} λ_j/s`` (prefix and suffix products,
    no division by an eigenvalue: W may be singular).
    """
    p = lam.shape[0]
    prefix = np.empty(p + 1)  # prefix[k] = Π_{j<k} λ_j/s
    suffix = np.empty(p + 1)  # suffix[k] = Π_{j≥k} λ_j/s
    prefix[0] = 1.0
    suffix[p] = 1.0
    for k in range(p):
        prefix[k + 1] = prefix[k] * (lam[k] / scale)
        suffix[p - 1 - k] = suffix[p - k] * (lam[p - 1 - k] / scale)
    u = matvec(v.T, z)
    for k in range(p):
        u[k] *= prefix[k] * suffix[k + 1] / scale
    delta = float(prefix[p])
    return delta, matvec(v, u)


@kernel
def step(
    theta: np.ndarray,
    params: np.ndarray,
    lre_state: np.ndarray,
    lre_params: np.ndarray,
    tracking: np.ndarray,
) -> None:
    """One period of ``θ̂_i' = tracking_i + γ_D Δ/(μ_D + Δ²) (Y_i − Δ θ̂_i)``.

    ``params = [p, dt, γ_D, μ_D, semi-implicit (0/1), trace scaling (0/1)]``.
    """
    _, z, lam, v = lre_views(lre_state, lre_params)[:4]
    dt, gain, mu, semi, traced = params[1], params[2], params[3], params[4], params[5]
    p = theta.shape[0]
    scale = 1.0
    if traced != 0.0:
        total = 0.0
        for k in range(p):
            total += lam[k]
        scale = max(total / p, lre_params[2])  # s = max(tr W / p, ε)
    delta, y = mixing(lam, v, z, scale)
    g = gain * delta / (mu + delta * delta)
    if semi == 0.0:
        for i in range(p):
            theta[i] += dt * (tracking[i] + g * (y[i] - delta * theta[i]))
        return
    shrink = 1.0 + dt * g * delta
    for i in range(p):
        theta[i] = (theta[i] + dt * (tracking[i] + g * y[i])) / shrink


@register_law
class DremLaw(Law):
    """θ̂ by DREM on the memory's LRE (normalised, trace-scaled; see the module docstring).

    Its ``config`` is the whole ``[adaptive_law]`` (:class:`AdaptiveLawConfig`: γ of the
    tracking term, the discretisation) and its own table, ``config.settings("drem")``.
    """

    name = "drem"
    Config = AdaptiveLawConfig
    Table = DremConfig
    default_memory = "uniform"
    step_kernel = step
    frozen_basis = False  # Δ = det W and adj(W) Z need W's exact eigendecomposition

    @classmethod
    def check(cls, config: Any, dt: float) -> None:
        """Refuse ``γ_D dt ≥ 2`` with the explicit discretisation (it may oscillate)."""
        own = config.settings(cls.name)
        if config.discretisation == "explicit" and not own.gamma * dt < 2.0:
            raise ConfigError(
                f"adaptive_law.drem.gamma·dt must be < 2 with the explicit discretisation "
                f"(got {own.gamma!r}·{dt!r}); lower it or use discretisation = 'semi-implicit'"
            )

    def own_params(self) -> tuple[float, ...]:
        """``γ_D, μ_D, semi-implicit (0/1), trace scaling (0/1)``."""
        cfg = self.config
        own = cfg.settings(self.name)
        semi = 1.0 if cfg.discretisation == "semi-implicit" else 0.0
        return (own.gamma, own.mu, semi, 1.0 if own.scaling == "trace" else 0.0)
