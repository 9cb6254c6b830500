"""Laws: how θ̂ uses the memory's ``Z`` and ``W`` (one module each, a registry).

:data:`LAWS` maps a name to its class. The default law of every memory is ``composite``;
``drem`` (dynamic regressor extension and mixing) is the other shipped law; ``pd`` and
``oracle`` are the bounds, laws that do not learn (:mod:`arm_clac.laws.bounds`).
"""

from __future__ import annotations

from arm_clac.laws.base import LAWS, Law, check_law, register_law
from arm_clac.laws.bounds import OracleBound, PdBound
from arm_clac.laws.composite import (
    DISCRETISATIONS,
    AdaptiveLawConfig,
    CompositeAdaptiveLaw,
    Discretisation,
)
from arm_clac.laws.drem import SCALINGS, DremConfig, DremLaw

DEFAULT_LAW = "composite"
"""The law a variant named by its memory alone uses."""

__all__ = [
    "DEFAULT_LAW",
    "DISCRETISATIONS",
    "LAWS",
    "SCALINGS",
    "AdaptiveLawConfig",
    "CompositeAdaptiveLaw",
    "Discretisation",
    "DremConfig",
    "DremLaw",
    "Law",
    "OracleBound",
    "PdBound",
    "check_law",
    "register_law",
]
