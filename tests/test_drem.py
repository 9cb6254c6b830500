"""The DREM law (arm_clac.laws.drem): the mixing, its closed form, settings, variant names.

The oracle: with a fixed W, ``Z = W θ`` and no tracking term, the normalised DREM makes each
θ̃_i obey its own scalar equation ``θ̃_i' = −γ_D Δ²/(μ_D + Δ²) θ̃_i`` (Δ = det of the scaled
W, computed here by NumPy's LU, not from the memory's eigendecomposition), so the law's steps
must equal the closed form of its discretisation, component by component. A law that mixes
with W instead of adj(W) must fail the same check.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, replace

import numpy as np
import pytest

from arm_clac.cli import main
from arm_clac.config import dump_toml, from_mapping, to_mapping
from arm_clac.errors import ConfigError
from arm_clac.laws import LAWS, AdaptiveLawConfig, DremConfig, DremLaw, Law
from arm_clac.laws.drem import mixing
from arm_clac.memory import MEMORIES, Memory, lre_views, make_memory
from arm_clac.variants import EstimatorConfig, build_estimator, check_variant, parse_variant

DT = 0.01
EPSILON = 0.01


def _fixed_memory(p: int, spread: float, seed: int = 0) -> tuple[Memory, np.ndarray]:
    """A ``none`` memory holding a full-rank, badly scaled W (eigenvalues over ``spread``
    decades) and ``Z = W θ`` exactly; returns it and θ."""
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.standard_normal((p, p)))
    phi = q * np.sqrt(np.logspace(0.0, spread, p) / DT)  # dt Φ Φᵀ = Q diag(λ) Qᵀ
    theta = rng.standard_normal(p)
    memory = make_memory("none", p, DT)
    memory.step(phi, phi.T @ theta)
    assert memory.rank == p
    return memory, theta


def _scaled_delta(w: np.ndarray, scaling: str) -> float:
    """The oracle's Δ: ``det(W/s)``, ``s = max(tr W/p, ε)`` (or 1), by LU."""
    p = w.shape[0]
    s = max(np.trace(w) / p, EPSILON) if scaling == "trace" else 1.0
    return float(np.linalg.det(w / s))


def _closed_form_error(law: Law, memory: Memory, theta: np.ndarray, steps: int) -> float:
    """max_k ‖θ̃(k) − c^k θ̃(0)‖∞ / ‖θ̃(0)‖∞ for the law's steps, c the oracle's factor."""
    cfg = law.config
    own = cfg.settings("drem")
    delta = _scaled_delta(np.array(memory.W), own.scaling)
    rate = own.gamma * delta**2 / (own.mu + delta**2)  # θ̃_i' = −rate θ̃_i, every i
    factor = 1.0 - DT * rate if cfg.discretisation == "explicit" else 1.0 / (1.0 + DT * rate)
    error0 = law.theta_hat - theta
    worst = 0.0
    for k in range(1, steps + 1):
        law.step(np.zeros_like(theta), memory)
        expected = factor**k * error0
        worst = max(worst, float(np.abs((law.theta_hat - theta) - expected).max()))
    return worst / float(np.abs(error0).max())


class WrongMixingLaw(DremLaw):
    """DREM "mixed" with W instead of adj(W) (must fail the oracle): Y = W Z/s."""

    @staticmethod
    def step_kernel(  # type: ignore[override]
        theta: np.ndarray,
        params: np.ndarray,
        lre_state: np.ndarray,
        lre_params: np.ndarray,
        tracking: np.ndarray,
    ) -> None:
        w, z, lam = lre_views(lre_state, lre_params)[:3]
        p = theta.shape[0]
        s = max(lam.sum() / p, lre_params[2])
        delta = float(np.prod(lam / s))
        g = params[2] * delta / (params[3] + delta * delta)
        theta += params[1] * (tracking + g * (w @ z / s - delta * theta))


# -- the mixing ------------------------------------------------------------------------------


@pytest.mark.parametrize("rank", [4, 3, 2])
def test_mixing_is_det_and_adjugate_also_when_singular(rank: int) -> None:
    # adj(W)_ij = (−1)^(i+j) det(W without row j, column i); Y = adj(W) Z, Δ = det W.
    rng = np.random.default_rng(rank)
    a = rng.standard_normal((4, rank))
    w = a @ a.T
    z = rng.standard_normal(4)
    lam, v = np.linalg.eigh(w)
    adj = np.empty((4, 4))
    for i in range(4):
        for j in range(4):
            minor = np.delete(np.delete(w, j, axis=0), i, axis=1)
            adj[i, j] = (-1) ** (i + j) * np.linalg.det(minor)
    delta, y = mixing(lam, v, z, 1.0)
    scale = max(1.0, float(lam[-1])) ** 3  # the size of a product of 3 eigenvalues
    assert delta == pytest.approx(np.linalg.det(w), abs=1e-12 * scale * lam[-1])
    np.testing.assert_allclose(y, adj @ z, rtol=0, atol=1e-10 * scale * np.abs(z).max())
    delta_s, y_s = mixing(lam, v, z, 2.0)  # adj(W/s) Z/s = adj(W) Z / s^p
    assert delta_s == pytest.approx(delta / 2.0**4, abs=1e-12)
    np.testing.assert_allclose(y_s, y / 2.0**4, rtol=0, atol=1e-10 * scale)
    if rank < 4:
        assert abs(delta) < 1e-10 * scale


# -- the oracle ------------------------------------------------------------------------------


@pytest.mark.parametrize("discretisation", ["explicit", "semi-implicit"])
@pytest.mark.parametrize("scaling", ["trace", "none"])
@pytest.mark.parametrize(("p", "spread"), [(3, 1.0), (7, 3.0)])
def test_each_component_follows_its_scalar_closed_form(
    discretisation: str, scaling: str, p: int, spread: float
) -> None:
    memory, theta = _fixed_memory(p, spread)
    delta = _scaled_delta(np.array(memory.W), scaling)
    # μ_D comparable to Δ² (the normalisation acts), γ_D dt < 2 (explicit allowed).
    own = DremConfig(gamma=30.0, mu=delta**2, scaling=scaling)  # type: ignore[arg-type]
    cfg = AdaptiveLawConfig(discretisation=discretisation, laws={"drem": own})  # type: ignore[arg-type]
    theta0 = np.random.default_rng(9).standard_normal(p) * 3.0
    law = DremLaw(p, DT, cfg, theta0)
    assert _closed_form_error(law, memory, theta, 300) < 1e-8
    np.testing.assert_allclose(law.theta_hat, theta, atol=1e-3 * np.abs(theta0 - theta).max())


def test_the_oracle_fails_when_the_mixing_is_broken() -> None:
    memory, theta = _fixed_memory(4, 1.0)
    delta = _scaled_delta(np.array(memory.W), "trace")
    own = DremConfig(gamma=30.0, mu=delta**2)
    cfg = AdaptiveLawConfig(discretisation="explicit", laws={"drem": own})
    law = WrongMixingLaw(4, DT, cfg, np.zeros(4))
    assert _closed_form_error(law, memory, theta, 100) > 1e-2
    good = DremLaw(4, DT, cfg, np.zeros(4))
    assert _closed_form_error(good, memory, theta, 100) < 1e-8


def test_a_singular_w_leaves_theta_to_the_tracking_term() -> None:
    memory = make_memory("none", 3, DT)
    phi = np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 2.0]]) * 3.0  # rank 2 of 3
    memory.step(phi, phi.T @ np.array([1.0, 2.0, 3.0]))
    for discretisation in ("explicit", "semi-implicit"):
        law = DremLaw(3, DT, AdaptiveLawConfig(discretisation=discretisation))  # type: ignore[arg-type]
        tracking = np.array([0.1, -0.2, 0.3])
        law.step(tracking, memory)
        np.testing.assert_allclose(law.theta_hat, DT * tracking, rtol=0, atol=1e-15)


def test_semi_implicit_is_stable_where_explicit_is_refused() -> None:
    memory, theta = _fixed_memory(4, 0.5)
    own = DremConfig(gamma=1e4, mu=1e-12)  # γ_D dt = 100
    with pytest.raises(ConfigError) as info:
        DremLaw(4, DT, AdaptiveLawConfig(laws={"drem": own}))
    assert str(info.value).startswith("adaptive_law.drem.gamma·dt must be < 2")
    cfg = AdaptiveLawConfig(discretisation="semi-implicit", laws={"drem": own})
    law = DremLaw(4, DT, cfg, np.full(4, 5.0))
    for _ in range(20):
        law.step(np.zeros(4), memory)
    np.testing.assert_allclose(law.theta_hat, theta, atol=1e-6)


# -- settings --------------------------------------------------------------------------------

LAW_TOML = """
[adaptive_law]
gamma = 2.0
discretisation = "semi-implicit"

[adaptive_law.drem]
gamma = 40.0
mu = 1e-8
"""


def test_the_drem_table_round_trips_and_old_tables_keep_their_meaning() -> None:
    data = tomllib.loads(LAW_TOML)["adaptive_law"]
    cfg = from_mapping(AdaptiveLawConfig, data, "adaptive_law")
    assert cfg.gamma == 2.0 and cfg.discretisation == "semi-implicit" and cfg.k_theta == 10.0
    assert cfg.settings("drem") == DremConfig(gamma=40.0, mu=1e-8, scaling="trace")
    table = to_mapping(cfg)
    assert table["drem"] == {"gamma": 40.0, "mu": 1e-8, "scaling": "trace"}
    again = tomllib.loads(dump_toml({"adaptive_law": table}))["adaptive_law"]
    assert from_mapping(AdaptiveLawConfig, again, "adaptive_law") == cfg
    # A table without [adaptive_law.drem]: the same object as before DREM existed.
    plain = from_mapping(AdaptiveLawConfig, {"gamma": 5.0, "mu": 5.0}, "adaptive_law")
    assert plain == AdaptiveLawConfig() and "drem" not in to_mapping(plain)
    assert plain.settings("drem") == DremConfig()
    law = DremLaw(7, 1e-3, cfg)
    np.testing.assert_array_equal(law.params, [7, 1e-3, 40.0, 1e-8, 1.0, 1.0])
    assert law.gamma == 2.0  # the tracking term's γ is [adaptive_law]'s


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (
            {"drem": {"gama": 1.0}},
            "unknown key 'adaptive_law.drem.gama'; allowed keys: gamma, mu, scaling",
        ),
        ({"drem": {"mu": 0.0}}, "adaptive_law.drem.mu must be a finite number > 0, got 0.0"),
        ({"drem": {"gamma": "a"}}, "adaptive_law.drem.gamma must be a number, got 'a'"),
        (
            {"drem": {"scaling": "det"}},
            "unknown adaptive_law.drem.scaling 'det'; choose one of: trace, none",
        ),
        ({"composite": {}}, "unknown key 'adaptive_law.composite'; allowed keys: "),
        ({"gamma": True}, "adaptive_law.gamma must be a number, got True"),
    ],
)
def test_bad_law_tables_are_refused_in_one_line(data: dict, message: str) -> None:
    with pytest.raises(ConfigError) as info:
        from_mapping(AdaptiveLawConfig, data, "adaptive_law")
    assert str(info.value).startswith(message) and "\n" not in str(info.value)


def test_bad_law_config_objects() -> None:
    with pytest.raises(ConfigError, match=r"adaptive_law\.drem must be a DremConfig"):
        AdaptiveLawConfig(laws={"drem": EstimatorConfig()})
    with pytest.raises(ConfigError, match="unknown adaptive_law table 'foo'"):
        AdaptiveLawConfig(laws={"foo": DremConfig()})


# -- variant names and pairings --------------------------------------------------------------


def test_drem_alone_is_the_uniform_memory_with_the_drem_law() -> None:
    assert LAWS["drem"] is DremLaw and DremLaw.default_memory == "uniform"
    assert parse_variant("drem") == ("uniform", "drem")
    for name in MEMORIES:
        assert parse_variant(f"{name}+drem") == (name, "drem")
    memory, law = build_estimator("drem", 3, DT, EstimatorConfig(), AdaptiveLawConfig())
    assert memory.name == "uniform" and type(law) is DremLaw
    with pytest.raises(ConfigError, match="unknown variant 'composite'"):
        parse_variant("composite")  # the composite law has no default memory
    with pytest.raises(ConfigError, match="unknown variant 'drem'"):
        parse_variant("drem+composite")


def test_check_variant_refuses_a_drem_gain_too_high_for_dt() -> None:
    cfg = AdaptiveLawConfig(laws={"drem": DremConfig(gamma=3000.0)})
    with pytest.raises(ConfigError, match=r"adaptive_law\.drem\.gamma·dt must be < 2"):
        check_variant("spectral+drem", EstimatorConfig(), 1e-3, cfg)
    check_variant("spectral", EstimatorConfig(), 1e-3, cfg)  # the composite law: no limit
    semi = replace(cfg, discretisation="semi-implicit")
    check_variant("spectral+drem", EstimatorConfig(), 1e-3, semi)  # unconditionally stable


@dataclass(frozen=True)
class PickySettings:
    gamma: float = 1.0


class PickyLaw(Law):
    """A law that cannot use a memory without forgetting (the hook's test)."""

    name = "picky"
    Config = PickySettings

    @classmethod
    def check_memory(cls, memory: type[Memory]) -> None:
        if memory.name == "none":
            raise ConfigError("the picky law needs a memory that forgets, not 'none'")


@pytest.fixture
def picky():
    LAWS["picky"] = PickyLaw
    yield
    del LAWS["picky"]


@pytest.mark.usefixtures("picky")
def test_a_law_refuses_a_memory_it_cannot_use(tmp_path, capsys) -> None:
    assert parse_variant("spectral+picky") == ("spectral", "picky")
    for call in (
        lambda: parse_variant("none+picky"),
        lambda: check_variant("none+picky"),
        lambda: build_estimator("none+picky", 2, DT, EstimatorConfig(), AdaptiveLawConfig()),
    ):
        with pytest.raises(ConfigError, match="the picky law needs a memory that forgets"):
            call()
    out = tmp_path / "out"
    assert main(["case-a", "--variants", "none+picky", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "the picky law needs a memory that forgets" in err and "\n" not in err
    assert not out.exists()


# -- in the arm loop -------------------------------------------------------------------------


def test_drem_runs_compiled_in_case_a() -> None:
    from arm_clac.comparison import load_config, prepare, run_variant, with_overrides
    from arm_clac.paths import experiment

    config = with_overrides(
        load_config(experiment("case_a.toml")),
        **{"simulation.duration": 0.3, "variants": ["drem", "spectral+drem"]},
    )
    setup = prepare(config)
    for variant in config.variants:
        metrics = run_variant(setup, variant).metrics
        assert metrics.status == "ok"
        assert metrics.extra["loop"] == "compiled" and metrics.extra["loop_reason"] is None
