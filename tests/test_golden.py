"""Case A reproduces the golden metrics of the loop before the restructuring.

``tests/data/golden_case_a_KIND[_semi-implicit]_5s.json`` were regenerated after the
one-implementation restructuring, checked against the goldens of 084e87e, by::

    arm-clac case-a --duration 5 --variants none,uniform,spectral,periodic \\
        --regressor KIND [--update semi-implicit]

for KIND = paper, base, standard (explicit) and base (semi-implicit), run with an empty
Numba cache (``NUMBA_CACHE_DIR`` and ``ARM_CLAC_CACHE_DIR`` set to new folders). From each
``metrics.json`` the wall-clock fields (:data:`~arm_clac.metrics.WALL_CLOCK_FIELDS`), the
version string and the machine-specific model path were dropped, and a diverged run keeps
only its status, divergence time and reason, and steps (its blow-up values are round-off
amplified by the blow-up, not results). Before the files were written, every kept figure of
a finished run was checked to agree with 084e87e's golden within :data:`RTOL` (relative, as
:func:`_agree` measures it) and every diverged run to have 084e87e's status and divergence
time. One run fails that check: ``standard``/``uniform`` diverges at 0.386 s (‖θ̂‖ beyond
1e6, 385 steps) where 084e87e diverged at 0.389 s (‖τ‖ beyond 1e8): a 1e-15 rad/s change of
q̇(0) moves 084e87e's own divergence time of that run anywhere in 0.383–0.399 s, so it is set
by round-off, which the restructured kernels order differently. Its record is the new run's.

A fresh run must reproduce every figure by the same rule: finished runs within :data:`RTOL`
relative, diverged runs with the same status and divergence time (and reason and steps);
keys added to ``metrics.json`` since are ignored. A change of results must regenerate the
files deliberately.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from arm_clac.cli import main
from arm_clac.metrics import WALL_CLOCK_FIELDS

DATA = Path(__file__).parent / "data"
VARIANTS = ("none", "uniform", "spectral", "periodic")
RTOL = 1e-9
"""Relative agreement of a finished run's figures."""
ROUNDOFF_ATOL = 1e-10
"""Absolute agreement of figures that are round-off by nature (:data:`ROUNDOFF`)."""
ROUNDOFF = frozenset({"lre_residual_final"})
"""``‖Z − W θ‖`` of the final LRE: round-off itself, compared absolutely."""
THETA_ERRORS = frozenset(
    {"parameter_error_final", "excited_parameter_error_final", "unexcited_parameter_error_final"}
)
"""Norms of θ − θ̂: their round-off is that of θ̂, relative to ‖θ‖ (not to the small norm)."""
DIVERGED_KEYS = ("status", "divergence_time", "divergence_reason", "steps")
"""What a diverged run's golden record holds."""
CONFIGS = {
    ("paper", "explicit"): "golden_case_a_paper_5s.json",
    ("base", "explicit"): "golden_case_a_base_5s.json",
    ("standard", "explicit"): "golden_case_a_standard_5s.json",
    ("base", "semi-implicit"): "golden_case_a_base_semi-implicit_5s.json",
}


def _scale(run: dict[str, Any], key: str, value: float | list[float]) -> float:
    """The magnitude a figure's round-off is relative to.

    A vector: its largest entry (an entry of θ̂ whose θ is 0 is not compared to itself);
    ``λ_min(W)``: ``λ_max(W)`` (an eigenvalue's round-off is relative to ‖W‖); a norm of
    θ − θ̂: ‖θ‖; any other figure: itself.
    """
    if key in THETA_ERRORS:
        return math.sqrt(sum(x * x for x in run["theta_true"]))
    if key == "eigenvalue_min_final":
        return abs(run["eigenvalue_max"])
    if isinstance(value, list):
        return max((abs(x) for x in value), default=0.0)
    return abs(value)


def _is_figure(value: object) -> bool:
    if isinstance(value, list):
        return bool(value) and all(_is_figure(x) for x in value)
    return isinstance(value, float)


def _agree(key: str, golden: Any, fresh: Any, run: dict[str, Any]) -> float | None:
    """How far ``fresh`` is from ``golden`` (relative, or absolute for round-off); None: equal.

    Floats (and lists of floats) are compared by their difference over :func:`_scale`
    (absolutely for :data:`ROUNDOFF`); anything else (status, ints, names) must be equal.
    Returns the difference when it exceeds the tolerance.
    """
    if not (_is_figure(golden) and _is_figure(fresh)):
        return None if fresh == golden else math.inf
    a = golden if isinstance(golden, list) else [golden]
    b = fresh if isinstance(fresh, list) else [fresh]
    if len(a) != len(b):
        return math.inf
    diff = max(abs(x - y) for x, y in zip(a, b, strict=True))
    if key in ROUNDOFF:
        return None if diff <= ROUNDOFF_ATOL else diff
    scale = _scale(run, key, golden)
    rel = diff / scale if diff else 0.0
    return None if rel <= RTOL else rel


@pytest.fixture(scope="module")
def fresh_runs(
    tmp_path_factory: pytest.TempPathFactory,
) -> Callable[[str, str], dict[str, Any]]:
    """A fresh Case A ``metrics.json`` per (regressor, update), run once per module."""
    done: dict[tuple[str, str], dict[str, Any]] = {}

    def get(regressor: str, update: str) -> dict[str, Any]:
        if (regressor, update) not in done:
            out = tmp_path_factory.mktemp(f"golden_{regressor}_{update}") / "run"
            flags = ["--regressor", regressor, "--update", update, "--duration", "5"]
            flags += ["--variants", ",".join(VARIANTS)]
            assert main(["case-a", "--out", str(out), "--quiet", *flags]) == 0
            done[regressor, update] = json.loads((out / "metrics.json").read_text())
        return done[regressor, update]

    return get


def _golden(regressor: str, update: str) -> dict[str, Any]:
    return json.loads((DATA / CONFIGS[regressor, update]).read_text())


@pytest.mark.parametrize(("regressor", "update"), list(CONFIGS))
def test_golden_files_hold_what_the_rule_compares(regressor: str, update: str) -> None:
    golden = _golden(regressor, update)
    assert "arm_clac_version" not in golden and "robot" not in golden
    assert golden["duration"] == 5.0 and golden["regressor"] == regressor
    assert tuple(golden["runs"]) == VARIANTS
    for name, run in golden["runs"].items():
        assert not set(run) & set(WALL_CLOCK_FIELDS), name
        assert run["status"] in ("ok", "diverged"), name
        if run["status"] == "diverged":
            assert tuple(run) == DIVERGED_KEYS, name
        else:
            assert run["divergence_time"] is None and run["steps"] == 5000, name


@pytest.mark.parametrize(("regressor", "update"), list(CONFIGS))
def test_run_metadata_equals_the_golden_file(
    regressor: str, update: str, fresh_runs: Callable[[str, str], dict[str, Any]]
) -> None:
    golden, fresh = _golden(regressor, update), fresh_runs(regressor, update)
    assert list(fresh["runs"]) == list(golden["runs"])
    for key, value in golden.items():
        if key != "runs":
            assert fresh[key] == value, key


@pytest.mark.parametrize(
    ("regressor", "update", "variant"),
    [
        pytest.param(
            *config,
            variant,
            id=f"{config[0]}-{config[1]}-{variant}",
        )
        for config in CONFIGS
        for variant in VARIANTS
    ],
)
def test_run_equals_the_golden_run(
    regressor: str,
    update: str,
    variant: str,
    fresh_runs: Callable[[str, str], dict[str, Any]],
) -> None:
    golden = _golden(regressor, update)["runs"][variant]
    fresh = fresh_runs(regressor, update)["runs"][variant]
    if golden["status"] == "diverged":
        assert {k: fresh[k] for k in DIVERGED_KEYS} == golden
        return
    off = {
        key: diff
        for key, value in golden.items()
        if (diff := _agree(key, value, fresh[key], golden)) is not None
    }
    assert not off, {k: (golden[k], fresh[k], off[k]) for k in off}


def test_the_rule_tells_round_off_from_a_change() -> None:
    """The comparison itself: scaled where round-off is, strict everywhere else."""
    run = {"theta_true": [3.0, 4.0], "eigenvalue_max": 10.0}
    assert _agree("rms_tracking_error", 0.02, 0.02 * (1 + 5e-10), run) is None
    assert _agree("rms_tracking_error", 0.02, 0.02 * (1 + 5e-9), run) is not None
    # An entry of θ̂ near 0 is compared to the vector's scale, not to itself.
    assert _agree("theta_hat_final", [3.0, 1e-7], [3.0, 1e-7 + 1e-15], run) is None
    assert _agree("theta_hat_final", [3.0, 1e-7], [3.0, 1e-7 + 1e-8], run) is not None
    # ‖θ − θ̂‖ relative to ‖θ‖ = 5; λ_min relative to λ_max = 10.
    assert _agree("parameter_error_final", 1e-5, 1e-5 + 2e-9, run) is None
    assert _agree("parameter_error_final", 1e-5, 1e-5 + 1e-8, run) is not None
    assert _agree("eigenvalue_min_final", -5e-16, 7e-16, run) is None
    assert _agree("eigenvalue_min_final", 0.3, 0.3 + 1e-7, run) is not None
    assert _agree("lre_residual_final", 1e-14, 5e-11, run) is None
    assert _agree("lre_residual_final", 1e-14, 1e-9, run) is not None
    assert _agree("rank_final", 7, 6, run) is not None
    assert _agree("loop", "compiled", "compiled", run) is None
