"""Case B's settings: :class:`CaseBConfig`, its defaults and validation, the TOML reader.

Defaults are the paper's values (``experiments/case_b.toml``); :func:`config_from_mapping`
builds the config from a parsed TOML mapping.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from arm_clac.cases import check_ode_settings, check_vector
from arm_clac.config import check_finite, check_positive, from_mapping
from arm_clac.errors import ConfigError
from arm_clac.laws import AdaptiveLawConfig
from arm_clac.variants import EstimatorConfig

N_STATES = 3
N_PARAMS = 3


def _default_law() -> AdaptiveLawConfig:
    return AdaptiveLawConfig(gamma=0.05, k_theta=50.0, mu=5.0)


@dataclass(frozen=True)
class CaseBConfig:
    """Every setting of Case B (defaults: the paper's values; ``experiments/case_b.toml``).

    Attributes:
        experiment: Always ``"case_b"`` (lets a generic runner dispatch a TOML file).
        duration: Simulated time per run [s] (paper: 40 s).
        dt: Control and sampling period [s] (paper: 1 ms).
        plant_substeps: RK4 steps of the plant per control period (u held).
        variant: LRE variant (paper: ``"spectral"``).
        k_e: Feedback gain k_e [1/s].
        theta: True parameters θ.
        theta_hat0: Initial estimate θ̂(0).
        run_names: Names of the runs, in order.
        initial_states: x(0) of each run (same order as ``run_names``).
        divergence_bound: A run is stopped and marked diverged when ``‖x‖₁ + ‖θ̂‖₁``
            exceeds this or becomes non-finite.
        adaptive_law: γ, k_θ, μ and the θ̂ discretisation.
        estimator: σ_min, σ_max, ε and the other variants' parameters.
    """

    experiment: Literal["case_b"] = "case_b"
    duration: float = 40.0
    dt: float = 0.001
    plant_substeps: int = 1
    variant: str = "spectral"
    k_e: float = 5.0
    theta: tuple[float, float, float] = (1.0, 2.0, -1.0)
    theta_hat0: tuple[float, float, float] = (0.5, 0.5, 0.5)
    run_names: tuple[str, ...] = ("B.I", "B.II")
    initial_states: tuple[tuple[float, float, float], ...] = ((0.5, 1.5, 0.5), (2.0, 2.0, 0.5))
    divergence_bound: float = 1e6
    adaptive_law: AdaptiveLawConfig = field(default_factory=_default_law)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)

    def __post_init__(self) -> None:
        check_ode_settings(self, "case_b")
        check_positive("k_e", self.k_e)
        for name in ("theta", "theta_hat0"):
            check_vector(name, getattr(self, name), N_PARAMS, check_finite)
        if not self.run_names:
            raise ConfigError("run_names must name at least one run")
        if len(set(self.run_names)) != len(self.run_names) or not all(self.run_names):
            raise ConfigError(f"run_names must be distinct and non-empty, got {self.run_names}")
        if len(self.initial_states) != len(self.run_names):
            raise ConfigError(
                f"initial_states must have one entry per run ({len(self.run_names)}), "
                f"got {len(self.initial_states)}"
            )
        for r, x0 in enumerate(self.initial_states):
            if len(x0) != N_STATES:
                raise ConfigError(f"initial_states[{r}] must have {N_STATES} entries")
            for i, v in enumerate(x0):
                check_finite(f"initial_states[{r}][{i}]", v)

    @property
    def n_steps(self) -> int:
        """Number of control periods per run: ``round(duration / dt)``."""
        return max(1, round(self.duration / self.dt))


def config_from_mapping(data: Mapping[str, Any], where: str = "") -> CaseBConfig:
    """Build a :class:`CaseBConfig` from a parsed TOML mapping (missing keys: defaults).

    Raises:
        ConfigError: unknown keys, wrong types or invalid values (naming the key).
    """
    return from_mapping(CaseBConfig, data, where)
