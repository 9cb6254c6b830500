"""Variants (arm_clac.variants): MEMORY[+LAW] names, ``[estimator]`` tables, the built pair."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from arm_clac.config import dump_toml, from_mapping, to_mapping
from arm_clac.errors import ConfigError
from arm_clac.laws import LAWS, AdaptiveLawConfig, CompositeAdaptiveLaw
from arm_clac.memory import (
    MEMORIES,
    PeriodicConfig,
    SpectralConfig,
    SpectralForgetting,
    UniformConfig,
    UniformForgetting,
)
from arm_clac.variants import (
    EstimatorConfig,
    all_variants,
    build_estimator,
    check_variant,
    parse_variant,
)

ESTIMATOR_TOML = """
[estimator]
rank_threshold = 0.02

[estimator.spectral]
sigma_min = 1.0
sigma_max = 4.0

[estimator.uniform]
forgetting_rate = 2.5

[estimator.periodic]
eta = 3.0
attenuation_period = 0.5
"""


def test_variant_names_are_memory_and_law() -> None:
    for name in MEMORIES:
        assert parse_variant(name) == (name, "composite")
        for law in LAWS:
            assert parse_variant(f"{name}+{law}") == (name, law)


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("spectal", "unknown variant 'spectal'; choose one of: {solo}"),
        ("spectral+foo", "unknown law 'foo'; choose one of: {laws}"),
        ("+composite", "unknown variant ''; choose one of: {memories}"),
    ],
)
def test_unknown_variant_names_the_choices(name: str, message: str) -> None:
    # Alone, a name may be a memory or a law with a default memory (drem).
    solo = sorted([*MEMORIES, *(n for n, c in LAWS.items() if c.default_memory is not None)])
    with pytest.raises(ConfigError) as info:
        parse_variant(name)
    assert str(info.value) == message.format(
        memories=", ".join(sorted(MEMORIES)), laws=", ".join(sorted(LAWS)), solo=", ".join(solo)
    )
    assert "drem" in solo


def test_estimator_tables_round_trip_through_toml() -> None:
    cfg = from_mapping(EstimatorConfig, tomllib.loads(ESTIMATOR_TOML)["estimator"], "estimator")
    assert cfg.rank_threshold == 0.02
    assert cfg.settings("spectral") == SpectralConfig(sigma_min=1.0, sigma_max=4.0)
    assert cfg.settings("uniform") == UniformConfig(forgetting_rate=2.5)
    assert cfg.settings("periodic") == PeriodicConfig(eta=3.0, attenuation_period=0.5)
    assert cfg.settings("none") == MEMORIES["none"].Config()
    table = to_mapping(cfg)
    assert table == {
        "rank_threshold": 0.02,
        "periodic": {"eta": 3.0, "attenuation_period": 0.5},
        "spectral": {"sigma_min": 1.0, "sigma_max": 4.0},
        "uniform": {"forgetting_rate": 2.5},
    }
    again = tomllib.loads(dump_toml({"estimator": table}))["estimator"]
    assert from_mapping(EstimatorConfig, again, "estimator") == cfg


def test_defaults_are_the_papers_values() -> None:
    cfg = EstimatorConfig()
    assert cfg.rank_threshold == 0.01 and dict(cfg.memories) == {}
    assert cfg.settings("spectral") == SpectralConfig(sigma_min=5.0, sigma_max=10.0)
    assert cfg.settings("uniform") == UniformConfig(forgetting_rate=5.0)
    assert cfg.settings("periodic") == PeriodicConfig(eta=10.0, attenuation_period=1.0)
    assert EstimatorConfig.from_table({}, "estimator") == cfg
    assert to_mapping(cfg) == {"rank_threshold": 0.01}


def test_replace_changes_only_what_it_names() -> None:
    cfg = EstimatorConfig(memories={"uniform": UniformConfig(2.0)})
    changed = cfg.replace(spectral=SpectralConfig(1.0, 2.0))
    assert changed.settings("uniform") == UniformConfig(2.0)
    assert changed.settings("spectral") == SpectralConfig(1.0, 2.0)
    assert changed.rank_threshold == cfg.rank_threshold
    assert cfg.settings("spectral") == SpectralConfig()  # the original is unchanged
    assert cfg.replace(rank_threshold=0.5).rank_threshold == 0.5
    with pytest.raises(ConfigError, match=r"estimator\.spectral must be a SpectralConfig"):
        cfg.replace(spectral=UniformConfig())


@pytest.mark.parametrize(
    ("data", "fragment"),
    [
        ({"foo": {}}, "unknown key 'estimator.foo'; allowed keys: rank_threshold, "),
        ({"sigma_min": 1.0}, "unknown key 'estimator.sigma_min'"),  # the old flat layout
        ({"spectral": {"sigma_mn": 1.0}}, "unknown key 'estimator.spectral.sigma_mn'"),
        ({"spectral": {"sigma_min": "a"}}, "estimator.spectral.sigma_min must be a number"),
        ({"spectral": {"sigma_min": 20.0}}, "estimator.spectral.sigma_min must be <"),
        ({"uniform": {"forgetting_rate": -1}}, "estimator.uniform.forgetting_rate must be"),
        ({"rank_threshold": True}, "estimator.rank_threshold must be a number, got True"),
        ({"rank_threshold": 0}, "estimator.rank_threshold must be a finite number > 0"),
    ],
)
def test_bad_estimator_tables_name_the_key(data: dict, fragment: str) -> None:
    with pytest.raises(ConfigError) as info:
        from_mapping(EstimatorConfig, data, "estimator")
    assert fragment in str(info.value)


def test_bad_estimator_config_objects() -> None:
    with pytest.raises(
        ConfigError, match=r"estimator\.spectral must be a SpectralConfig, got Unif"
    ):
        EstimatorConfig(memories={"spectral": UniformConfig()})
    with pytest.raises(ConfigError, match="unknown estimator table 'foo'"):
        EstimatorConfig(memories={"foo": UniformConfig()})
    with pytest.raises(ConfigError, match="unknown memory 'foo'"):
        EstimatorConfig().settings("foo")


def test_check_variant_refuses_settings_the_memory_cannot_use() -> None:
    high = EstimatorConfig(rank_threshold=6.0)  # ≥ σ_min = 5, < η = 10
    with pytest.raises(
        ConfigError, match=r"rank_threshold must be < estimator\.spectral\.sigma_min"
    ):
        check_variant("spectral", high, 1e-3)
    check_variant("periodic", high, 1e-3)
    check_variant("spectral", high)  # no dt: the name only
    with pytest.raises(ConfigError, match="forgetting_rate·dt must be < 1"):
        check_variant("uniform+composite", EstimatorConfig(), 0.2)
    with pytest.raises(ConfigError, match="unknown variant 'spectal'"):
        check_variant("spectal")


def test_build_estimator_pairs_the_configured_memory_and_law() -> None:
    cfg = from_mapping(EstimatorConfig, tomllib.loads(ESTIMATOR_TOML)["estimator"], "estimator")
    law_cfg = AdaptiveLawConfig(gamma=2.0, discretisation="semi-implicit", noise_floor=0.5)
    theta0 = np.array([1.0, -2.0, 3.0])
    memory, law = build_estimator("uniform+composite", 3, 1e-3, cfg, law_cfg, theta0)
    assert type(memory) is UniformForgetting and type(law) is CompositeAdaptiveLaw
    assert memory.config == UniformConfig(forgetting_rate=2.5)
    assert (memory.n_params, memory.dt, memory.rank_threshold) == (3, 1e-3, 0.02)
    assert law.config == law_cfg and law.dt == 1e-3
    np.testing.assert_array_equal(law.theta_hat, theta0)
    assert law.theta_hat is not theta0
    memory, law = build_estimator("spectral", 2, 0.01, EstimatorConfig(), AdaptiveLawConfig())
    assert type(memory) is SpectralForgetting and memory.config == SpectralConfig()
    np.testing.assert_array_equal(law.theta_hat, np.zeros(2))
    with pytest.raises(
        ConfigError, match=r"rank_threshold must be < estimator\.spectral\.sigma_min"
    ):
        build_estimator("spectral", 2, 0.01, EstimatorConfig(6.0), AdaptiveLawConfig())


def test_all_variants_names_every_memory_and_each_parses() -> None:
    names = all_variants()
    assert set(MEMORIES) <= set(names)
    assert len(names) == len(set(names))
    for name in names:
        memory, law = parse_variant(name)
        assert memory in MEMORIES and law in LAWS
