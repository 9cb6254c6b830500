"""Scenarios that test what forgetting is for: payload change, sensor noise, disturbances."""

from __future__ import annotations

from arm_clac.scenarios.disturbance import (
    DisturbanceConfig,
    SinusoidConfig,
    TorqueDisturbance,
    check_disturbance,
    disturbance_summary,
)
from arm_clac.scenarios.noise import BLOCK_STEPS, NoiseConfig, SensorNoise, noise_summary
from arm_clac.scenarios.payload import (
    PAYLOAD_MODEL,
    PAYLOAD_SITE,
    PayloadConfig,
    PlantSwitch,
    compose_payload,
    composed_theta,
    end_body_name,
    load_composed_robot,
    payload_recovery,
)
from arm_clac.scenarios.plan import (
    PAYLOAD_SWITCH,
    ScenarioConfig,
    ScenarioHooks,
    ScenarioPlan,
    prepare_scenario,
)

__all__ = [
    "BLOCK_STEPS",
    "PAYLOAD_MODEL",
    "PAYLOAD_SITE",
    "PAYLOAD_SWITCH",
    "DisturbanceConfig",
    "NoiseConfig",
    "PayloadConfig",
    "PlantSwitch",
    "ScenarioConfig",
    "ScenarioHooks",
    "ScenarioPlan",
    "SensorNoise",
    "SinusoidConfig",
    "TorqueDisturbance",
    "check_disturbance",
    "compose_payload",
    "composed_theta",
    "disturbance_summary",
    "end_body_name",
    "load_composed_robot",
    "noise_summary",
    "payload_recovery",
    "prepare_scenario",
]
