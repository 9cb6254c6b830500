"""Scenarios that test what forgetting is for: payload change, sensor noise, disturbances.

One module per scenario (:mod:`~arm_clac.scenarios.payload`, :mod:`~arm_clac.scenarios.noise`,
:mod:`~arm_clac.scenarios.disturbance`); :mod:`~arm_clac.scenarios.plan` combines them.
"""

from __future__ import annotations

from arm_clac.scenarios.disturbance import DisturbanceConfig, SinusoidConfig, TorqueDisturbance
from arm_clac.scenarios.noise import BLOCK_STEPS, NoiseConfig, SensorNoise
from arm_clac.scenarios.payload import PayloadConfig, PlantSwitch, compose_payload, payload_recovery
from arm_clac.scenarios.plan import (
    PAYLOAD_SWITCH,
    ScenarioConfig,
    ScenarioHooks,
    ScenarioPlan,
    prepare_scenario,
)

__all__ = [
    "BLOCK_STEPS",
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
    "compose_payload",
    "payload_recovery",
    "prepare_scenario",
]
