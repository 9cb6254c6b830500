"""Case C's settings: :class:`CaseCConfig`, its defaults and validation, the TOML reader.

Defaults are the paper's §IV-C values (``experiments/case_c.toml``);
:func:`config_from_mapping` builds the config from a parsed TOML mapping.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from arm_clac.cases import check_ode_settings, check_vector
from arm_clac.cases.dsc import COUPLINGS, DscCoupling
from arm_clac.cases.rbf import N_STATES, IdealWeights, RbfInput, ideal_weights
from arm_clac.config import (
    check_finite,
    check_int_range,
    check_nonnegative,
    check_positive,
    from_mapping,
)
from arm_clac.errors import ConfigError
from arm_clac.laws import AdaptiveLawConfig
from arm_clac.variants import EstimatorConfig


def _default_law() -> AdaptiveLawConfig:
    return AdaptiveLawConfig(gamma=0.5, k_theta=20.0, mu=0.01)


@dataclass(frozen=True)
class CaseCConfig:
    """Every setting of Case C (defaults: the paper's §IV-C values; ``experiments/case_c.toml``).

    Attributes:
        experiment: Always ``"case_c"`` (lets a generic runner dispatch a TOML file).
        duration: Simulated time per run [s] (the paper plots 20 s).
        dt: Control and sampling period [s].
        plant_substeps: RK4 steps of the plant per control period (u held).
        variant: LRE variant of C.II (and of C.I's monitor); paper: ``"spectral"``.
        gains: ``(k1, k2, k3)`` surface gains [1/s].
        filter_gain: ι, gain of the first-order DSC filters [1/s] (time constant 1/ι).
        sigma_modification: σ of C.I's update ``θ̂' = γ Φ z − σ θ̂`` [1/s].
        dsc_coupling: ``"lyapunov"`` (``a = 2, c = −1``, the paper's eq. dot-V-h-1),
            ``"printed"`` (Table III as printed, ``a = 1, c = 1``) or ``"standard"``
            (``a = 1, c = 0``); see :mod:`arm_clac.cases.dsc`.
        rbf_input: ``"own_state"`` (``φ_j(x_j)``) or ``"leading_states"`` (``φ_j(x̄_j)``).
        rbf_centres: Centres μ_l of the Gaussians of every subsystem, strictly increasing.
        rbf_width: Width η of every Gaussian.
        initial_state: x(0).
        theta_hat0: θ̂(0), ``n · len(rbf_centres)`` entries (subsystem-major).
        disturbance_amplitudes: Amplitudes of ``d1 = A1 sin 2t, d2 = A2 cos 3t,
            d3 = A3 sin 4t`` (paper: 0.05 each).
        ideal_weight_interval: Ω = [lo, hi] per state, where θ* is fitted (see
            :mod:`arm_clac.cases.rbf`).
        ideal_weight_grid: Grid points per axis of that fit.
        divergence_bound: A run is stopped and marked diverged once ``|x|``, ``|u|``,
            ``|ᾱ|`` or ``|θ̂|`` exceeds this or becomes non-finite.
        adaptive_law: γ (both runs), k_θ, μ and the C.II discretisation.
        estimator: σ_min, σ_max, ε and the other variants' parameters.
    """

    experiment: Literal["case_c"] = "case_c"
    duration: float = 20.0
    dt: float = 0.001
    plant_substeps: int = 1
    variant: str = "spectral"
    gains: tuple[float, float, float] = (1.0, 1.0, 1.0)
    filter_gain: float = 8.0
    sigma_modification: float = 0.01
    dsc_coupling: DscCoupling = "lyapunov"
    rbf_input: RbfInput = "own_state"
    rbf_centres: tuple[float, ...] = (-4.0, -2.0, 0.0, 2.0, 4.0)
    rbf_width: float = 4.0
    initial_state: tuple[float, float, float] = (0.1, 0.9, 0.1)
    theta_hat0: tuple[float, ...] = (0.0,) * 15
    disturbance_amplitudes: tuple[float, float, float] = (0.05, 0.05, 0.05)
    ideal_weight_interval: tuple[float, float] = (-3.0, 3.0)
    ideal_weight_grid: int = 61
    divergence_bound: float = 1e6
    adaptive_law: AdaptiveLawConfig = field(default_factory=_default_law)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)

    def __post_init__(self) -> None:
        check_ode_settings(self, "case_c")
        check_vector("gains", self.gains, N_STATES, check_positive)
        check_positive("filter_gain", self.filter_gain)
        check_positive("sigma_modification", self.sigma_modification)
        if self.dsc_coupling not in COUPLINGS:
            raise ConfigError(
                f"unknown dsc_coupling {self.dsc_coupling!r}; choose one of: "
                + ", ".join(sorted(COUPLINGS))
            )
        if self.rbf_input not in ("own_state", "leading_states"):
            raise ConfigError(
                f"unknown rbf_input {self.rbf_input!r}; choose one of: leading_states, own_state"
            )
        if not self.rbf_centres:
            raise ConfigError("rbf_centres must name at least one centre")
        for i, c in enumerate(self.rbf_centres):
            check_finite(f"rbf_centres[{i}]", c)
        if any(b <= a for a, b in zip(self.rbf_centres, self.rbf_centres[1:], strict=False)):
            raise ConfigError(f"rbf_centres must be strictly increasing, got {self.rbf_centres}")
        check_positive("rbf_width", self.rbf_width)
        check_vector("initial_state", self.initial_state, N_STATES, check_finite)
        check_vector("theta_hat0", self.theta_hat0, self.n_params, check_finite)
        check_vector(
            "disturbance_amplitudes", self.disturbance_amplitudes, N_STATES, check_nonnegative
        )
        check_vector("ideal_weight_interval", self.ideal_weight_interval, 2, check_finite)
        lo, hi = self.ideal_weight_interval
        if not lo < hi:
            raise ConfigError(f"ideal_weight_interval must have lo < hi, got [{lo}, {hi}]")
        high = 100_000 if self.rbf_input == "own_state" else 121
        check_int_range("ideal_weight_grid", self.ideal_weight_grid, 2, high)

    @property
    def n_centres(self) -> int:
        """p_j, Gaussians per subsystem."""
        return len(self.rbf_centres)

    @property
    def n_params(self) -> int:
        """The number of weights p = n · p_j."""
        return N_STATES * len(self.rbf_centres)

    @property
    def n_steps(self) -> int:
        """Number of control periods per run: ``round(duration / dt)``."""
        return max(1, round(self.duration / self.dt))

    def ideal_weights(self) -> IdealWeights:
        """θ* of this network on Ω (:func:`arm_clac.cases.rbf.ideal_weights`)."""
        return ideal_weights(
            self.rbf_centres,
            self.rbf_width,
            self.rbf_input,
            self.ideal_weight_interval,
            self.ideal_weight_grid,
        )


def config_from_mapping(data: Mapping[str, Any], where: str = "") -> CaseCConfig:
    """Build a :class:`CaseCConfig` from a parsed TOML mapping (missing keys: defaults).

    Raises:
        ConfigError: unknown keys, wrong types or invalid values (naming the key).
    """
    return from_mapping(CaseCConfig, data, where)
