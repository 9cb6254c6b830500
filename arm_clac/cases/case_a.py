"""Case A (paper §IV-A): the paper's own comparison, a preset of :mod:`arm_clac.comparison`.

The paper's Case A is an arm comparison like any other: the two-link arm of
``assets/two_link_arm.xml``, the paper's 7-parameter regressor (computed from Pinocchio), its
reference, gains and σ bounds, and the variants ``none`` (A.I), ``uniform`` (A.II) and
``spectral`` (A.III). All of that is data, ``experiments/case_a.toml``; its scenarios
(payload switch, measurement noise, disturbance) are ``experiments/case_a_NAME.toml``. How
any arm comparison is set up and run lives in :mod:`arm_clac.comparison`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from arm_clac.paths import experiment

CONFIG = "case_a.toml"
"""The shipped config of the paper's Case A (in ``experiments/``)."""


def preset(scenarios: Sequence[str] = ()) -> Path:
    """The shipped config ``arm-clac case-a`` starts from.

    One scenario name alone: its own ``experiments/case_a_NAME.toml`` (duration and
    experiment name included); none or several: ``experiments/case_a.toml``, to which the
    caller adds the scenario tables.
    """
    if len(scenarios) == 1:
        return experiment(f"case_a_{scenarios[0]}.toml")
    return experiment(CONFIG)
