"""Case A reproduces the golden metrics of the loop before the restructuring.

``tests/data/golden_case_a_KIND[_semi-implicit]_5s.json`` were regenerated after the
one-implementation restructuring, checked against the goldens of 084e87e, by::

    arm-clac case-a --duration 5 --variants none,uniform,spectral,periodic \\
        --regressor KIND [--update semi-implicit]

for KIND = paper, base, standard (explicit) and base (semi-implicit), run with an empty
Numba cache. From each ``metrics.json`` the wall-clock fields
(:data:`~arm_clac.metrics.WALL_CLOCK_FIELDS`), the version string and the machine-specific
model path were dropped. Before the files were written, every kept figure of a finished
run was checked to agree with 084e87e's golden within :data:`RTOL` (relative, as
:func:`_agree` measures it).

A diverged run's record is not its blow-up, which is round-off amplified by the instability
(which bound trips, and when, depends on the CPU, the BLAS kernels and the order of sums):
it holds its status, its divergence time (compared within
:data:`~golden.DIVERGENCE_RTOL`) and ``early``, the metrics of the same run stopped at half
its divergence time, compared like a finished run's (:mod:`golden` says how each tolerance
was measured, and regenerates the ``early`` records).

A fresh run must reproduce every figure by the same rule: finished runs (and ``early``
records) within :data:`RTOL` relative; keys added to ``metrics.json`` since are ignored. A
change of results must regenerate the files deliberately.
:func:`test_goldens_hold_with_perturbed_round_off` reruns the most sensitive file with
q̇(0) moved by round-off-sized amounts: the rule must not depend on the last bits.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from typing import Any

import pytest
from golden import (
    CONFIGS,
    DATA,
    DIVERGED_KEYS,
    DIVERGENCE_RTOL,
    DURATION,
    VARIANTS,
    early_time,
    run_record,
)

from arm_clac.cli import main
from arm_clac.metrics import WALL_CLOCK_FIELDS

RTOL = 1e-9
"""Relative agreement of a finished run's figures: the order of operations of the kernels
(and another CPU's BLAS and MuJoCo) changes the last bits, amplified over 5000 steps of a
stable loop to ~1e-13 (measured, :mod:`golden`); 1e-9 leaves four orders of margin and still
catches any change of the arithmetic."""
ROUNDOFF_ATOL = 1e-10
"""Absolute agreement of figures that are round-off by nature (:data:`ROUNDOFF`): ‖Z − Wθ‖ is
1e-14…1e-12 on these runs, ~1e-14 × ‖W‖ ‖θ‖ × steps; 1e-10 is far above that and far below
any model error (≥ 1e-3)."""
ROUNDOFF = frozenset({"lre_residual_final"})
"""``‖Z − W θ‖`` of the final LRE: round-off itself, compared absolutely."""
THETA_ERRORS = frozenset(
    {"parameter_error_final", "excited_parameter_error_final", "unexcited_parameter_error_final"}
)
"""Norms of θ − θ̂: their round-off is that of θ̂, relative to ‖θ‖ (not to the small norm)."""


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


def _off(golden: dict[str, Any], fresh: dict[str, Any]) -> dict[str, Any]:
    """Every figure of ``golden`` that ``fresh`` misses by more than the rule allows."""
    return {
        key: (value, fresh.get(key), diff)
        for key, value in golden.items()
        if key != "time" and (diff := _agree(key, value, fresh.get(key), golden)) is not None
    }


def _diverged_off(
    golden: dict[str, Any], fresh: dict[str, Any], early: Callable[[float], dict[str, Any]]
) -> dict[str, Any]:
    """What of a diverged run's record ``fresh`` misses: status, time, the early record."""
    if fresh["status"] != "diverged":
        return {"status": (golden["status"], fresh["status"])}
    t, t_fresh = golden["divergence_time"], fresh["divergence_time"]
    if abs(t_fresh - t) > DIVERGENCE_RTOL * t:
        return {"divergence_time": (t, t_fresh)}
    assert golden["early"]["time"] == early_time(t)
    off = _off(golden["early"], early(golden["early"]["time"]))
    return {f"early.{key}": value for key, value in off.items()}


@pytest.fixture(scope="module")
def fresh_runs(
    tmp_path_factory: pytest.TempPathFactory,
) -> Callable[[str, str], dict[str, Any]]:
    """A fresh Case A ``metrics.json`` per (regressor, update), run once per module."""
    done: dict[tuple[str, str], dict[str, Any]] = {}

    def get(regressor: str, update: str) -> dict[str, Any]:
        if (regressor, update) not in done:
            out = tmp_path_factory.mktemp(f"golden_{regressor}_{update}") / "run"
            flags = ["--regressor", regressor, "--update", update, "--duration", str(DURATION)]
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
    assert golden["duration"] == DURATION and golden["regressor"] == regressor
    assert tuple(golden["runs"]) == VARIANTS
    for name, run in golden["runs"].items():
        assert not set(run) & set(WALL_CLOCK_FIELDS), name
        assert run["status"] in ("ok", "diverged"), name
        if run["status"] == "diverged":
            assert tuple(run) == DIVERGED_KEYS, name
            early = run["early"]
            assert early["time"] == early_time(run["divergence_time"]), name
            assert early["status"] == "ok" and not set(early) & set(WALL_CLOCK_FIELDS), name
            assert early["steps"] == round(early["time"] / golden["dt"]), name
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
        off = _diverged_off(golden, fresh, lambda t: run_record(regressor, update, variant, t))
    else:
        off = _off(golden, fresh)
    assert not off, off


@pytest.mark.parametrize("qd0", [1e-15, -1e-14, 1e-13], ids=lambda d: f"qd0={d:g}")
def test_goldens_hold_with_perturbed_round_off(qd0: float) -> None:
    """The most sensitive file (``standard``, explicit: three runs diverge, one of them at a
    time set by round-off) still passes with q̇(0) moved by round-off-sized amounts [rad/s].

    These perturbations move ``uniform``'s divergence between 0.385 and 0.436 s; a rule that
    compared blow-up values (the files before this rule) fails at least one of them.
    """
    regressor, update = "standard", "explicit"
    golden = _golden(regressor, update)["runs"]
    for variant, run in golden.items():
        fresh = run_record(regressor, update, variant, DURATION, qd0=(qd0, 0.0))
        if run["status"] == "diverged":
            off = _diverged_off(
                run, fresh, lambda t, v=variant: run_record(regressor, update, v, t, (qd0, 0.0))
            )
        else:
            off = _off(run, fresh)
        assert not off, (variant, off)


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
