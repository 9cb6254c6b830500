"""``[tune]``: each variant's hyperparameters picked with one budget, tested on other seeds.

::

    [tune]
    metric = "rms_tracking_error"     # a scalar metric of metrics.json (a results column)
    # or one winner per objective (each a metric, or a list: ties broken by the next one):
    # objectives = ["rms_tracking_error", "rms_tracking_error_last_half",
    #               ["excited_parameter_error_final", "rms_tracking_error"]]
    trials = 8                        # candidate settings per variant, the same for all
    # trials_per_dimension = 6        # or: 6 × the dimension of each variant's space
    sampler = "random"                # or "tpe": Optuna's TPE (arm_clac.sweep.search)
    seed = 0                          # seed of the random search
    seed_key = "reference.seed"       # the config key the seeds below are written to
    tune_seeds = [0, 1, 2]            # candidates are ranked on these ...
    test_seeds = [10, 11, 12]         # ... and the winner is run on these
    [tune.space.uniform]
    "estimator.uniform.forgetting_rate" = { low = 0.1, high = 50.0, log = true }
    [tune.space.spectral]
    "estimator.spectral.sigma_min" = { low = 0.1, high = 100.0, log = true }
    "estimator.spectral.sigma_max" = { low = 0.1, high = 100.0, log = true }

A dimension is ``{low, high}`` (uniform), ``{low, high, log = true}`` (log-uniform),
either with ``integer = true`` or ``step = S`` (rounded to a multiple of S, e.g. a window
of whole periods: ``step = 0.001``), or ``{values = [...]}`` (a choice). Drawn floats are
kept to 6 significant digits. The search is a seeded
random search (:func:`candidates`): per variant, ``trials`` draws from its space with a
generator seeded by ``seed`` and the variant's name, so the candidates do not depend on
the backend, the number of workers or the other variants. A draw the config refuses
(e.g. σ_min ≥ σ_max) is redrawn. A variant without a space has nothing to tune: it runs
its base setting (one candidate). A candidate's score is the median of ``metric`` over
the tune seeds, a diverged or failed run counting as +∞; the lowest score wins (ties: the
earlier trial). A list of metrics is an objective compared lexicographically (the median
of the first; among equal ones, of the second; ...). With ``objectives`` every objective
picks its own winner per variant and group from the same tune runs, and each winner runs
on the test seeds (a run chosen by several objectives runs once).
"""

from __future__ import annotations

import importlib.util
import math
import zlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from arm_clac.config import check_choice, check_int_range
from arm_clac.errors import ConfigError

TUNE_KEYS = (
    "metric", "objectives", "sampler", "seed", "seed_key", "space", "test_seeds", "trials",
    "trials_per_dimension", "tune_seeds",
)  # fmt: skip

SAMPLERS = ("random", "tpe")
"""Values of ``tune.sampler``: the seeded random search, or Optuna's TPE (:mod:`.search`)."""

OPTUNA_HINT = "pip install 'arm_clac[tune]'"
"""How to get Optuna."""
"""The keys of ``[tune]``."""

Objective = tuple[str, ...]
"""Metrics minimised lexicographically (the first, then the next among equal ones)."""

OBJECTIVE_JOIN = " then "
"""Joins an objective's metrics in its name (``a then b``)."""


def objective_name(objective: Objective) -> str:
    """``metric`` or ``metric then tie-breaker ...`` (the ``objective`` column)."""
    return OBJECTIVE_JOIN.join(objective)


MAX_REDRAWS = 100
"""Draws per accepted candidate before a space is refused as (almost) all invalid."""


@dataclass(frozen=True)
class Dimension:
    """One tuned key: a range (``low``, ``high``, ``log``, ``integer``, ``step``) or ``values``."""

    low: float = 0.0
    high: float = 0.0
    log: bool = False
    integer: bool = False
    values: tuple[Any, ...] = ()
    step: float = 0.0

    def draw(self, rng: np.random.Generator) -> Any:
        """One value: uniform (or log-uniform) in [low, high], or one of ``values``."""
        if self.values:
            return self.values[int(rng.integers(len(self.values)))]
        if self.log:
            x = math.exp(rng.uniform(math.log(self.low), math.log(self.high)))
        else:
            x = float(rng.uniform(self.low, self.high))
        return self.rounded(x)

    def rounded(self, x: float) -> Any:
        """A drawn number as used: whole, a multiple of ``step``, or 6 significant digits."""
        if self.integer:
            return round(x)
        if self.step:
            x = round(x / self.step) * self.step
        return float(f"{x:.6g}")


@dataclass(frozen=True)
class TuneSpec:
    """A validated ``[tune]`` table (see the module docstring).

    Attributes:
        objectives: Each a tuple of results columns minimised lexicographically (medians
            over the tune seeds); one winner per objective.
        trials: Candidates per variant.
        seed: Seed of the random search.
        seed_key: Dotted config key the tune and test seeds are written to.
        tune_seeds: Seeds candidates are ranked on.
        test_seeds: Seeds the winner is evaluated on (disjoint from ``tune_seeds``).
        space: Variant → dotted key → :class:`Dimension`.
        sampler: ``"random"`` or ``"tpe"``.
        trials_per_dimension: If > 0, a variant's trials are this × its space's dimension
            (instead of ``trials``).
    """

    objectives: tuple[Objective, ...]
    trials: int
    seed: int
    seed_key: str
    tune_seeds: tuple[int, ...]
    test_seeds: tuple[int, ...]
    space: dict[str, dict[str, Dimension]]
    sampler: str = "random"
    trials_per_dimension: int = 0

    def trials_for(self, variant: str) -> int:
        """Candidates of ``variant``: 1 without a space, else ``trials`` (or per dimension)."""
        dims = self.space.get(variant)
        if not dims:
            return 1
        return self.trials_per_dimension * len(dims) if self.trials_per_dimension else self.trials

    @property
    def metric(self) -> str:
        """The first objective's first metric."""
        return self.objectives[0][0]

    @property
    def metrics(self) -> tuple[str, ...]:
        """Every metric of every objective, in order of first appearance."""
        return tuple(dict.fromkeys(m for o in self.objectives for m in o))

    @property
    def keys(self) -> tuple[str, ...]:
        """Every tuned key, in order of first appearance."""
        return tuple(dict.fromkeys(k for dims in self.space.values() for k in dims))

    def candidates(
        self, variant: str, accept: Callable[[dict[str, Any]], str | None]
    ) -> list[dict[str, Any]]:
        """The variant's ``trials`` candidates (``[{}]`` without a space).

        Args:
            variant: The variant's name (seeds its generator, with :attr:`seed`).
            accept: Returns None for a valid candidate, else why the config refuses it.

        Raises:
            ConfigError: fewer than ``trials`` valid draws in ``MAX_REDRAWS × trials``.
        """
        dims = self.space.get(variant)
        if not dims:
            return [{}]
        rng = np.random.default_rng([self.seed, zlib.crc32(variant.encode())])
        out: list[dict[str, Any]] = []
        trials = self.trials_for(variant)
        reason = ""
        for _ in range(MAX_REDRAWS * trials):
            candidate = {key: dim.draw(rng) for key, dim in dims.items()}
            refused = accept(candidate)
            if refused is None:
                out.append(candidate)
                if len(out) == trials:
                    return out
            else:
                reason = refused
        raise too_few_valid(variant, len(out), MAX_REDRAWS * trials, reason)


def too_few_valid(variant: str, valid: int, draws: int, reason: str) -> ConfigError:
    """The error of a space whose draws the config (almost) always refuses."""
    return ConfigError(
        f"[tune.space.{variant}]: only {valid} of {draws} draws are valid configs "
        f"(last refusal: {reason})"
    )


def score(values: Sequence[float]) -> float:
    """A candidate's score: the median over its tune runs (NaN, a failed run, → +∞)."""
    clean = [v if v is not None and math.isfinite(v) else math.inf for v in values]
    return float(np.median(clean)) if clean else math.inf


def parse_tune(table: Any, variants: Sequence[str]) -> TuneSpec:
    """Validate ``[tune]`` for a sweep of ``variants``."""
    if not isinstance(table, Mapping):
        raise ConfigError("[tune] must be a table")
    unknown = sorted(set(table) - set(TUNE_KEYS))
    if unknown:
        raise ConfigError(f"unknown key 'tune.{unknown[0]}'; allowed keys: {', '.join(TUNE_KEYS)}")
    if "metric" in table and "objectives" in table:
        raise ConfigError("give tune.metric (one objective) or tune.objectives, not both")
    if "objectives" in table:
        listed = table["objectives"]
        if not isinstance(listed, list) or not listed:
            raise ConfigError(f"tune.objectives must be a non-empty list, got {listed!r}")
        objectives = tuple(_objective("tune.objectives[]", o) for o in listed)
        if len(set(objectives)) != len(objectives):
            raise ConfigError(f"tune.objectives must not repeat, got {listed}")
    else:
        objectives = (_objective("tune.metric", table.get("metric", "rms_tracking_error")),)
    if "trials" in table and "trials_per_dimension" in table:
        raise ConfigError("give tune.trials or tune.trials_per_dimension, not both")
    trials = table.get("trials", 8)
    check_int_range("tune.trials", trials, 1, 10_000)
    per_dimension = table.get("trials_per_dimension", 0)
    if "trials_per_dimension" in table:
        check_int_range("tune.trials_per_dimension", per_dimension, 1, 10_000)
    sampler = table.get("sampler", "random")
    check_choice("tune.sampler", sampler, SAMPLERS)
    if sampler == "tpe" and importlib.util.find_spec("optuna") is None:
        raise ConfigError(
            f'tune.sampler = "tpe" needs Optuna, which is not installed: {OPTUNA_HINT}'
        )
    seed = table.get("seed", 0)
    check_int_range("tune.seed", seed, 0)
    seed_key = table.get("seed_key", "reference.seed")
    if not isinstance(seed_key, str) or not all(seed_key.split(".")):
        raise ConfigError(f"tune.seed_key must be a dotted config key, got {seed_key!r}")
    tune_seeds = _seeds(table, "tune_seeds")
    test_seeds = _seeds(table, "test_seeds")
    shared = sorted(set(tune_seeds) & set(test_seeds))
    if shared:
        raise ConfigError(f"tune.test_seeds must be held out: {shared} also in tune.tune_seeds")
    space_table = table.get("space", {})
    if not isinstance(space_table, Mapping):
        raise ConfigError("[tune.space] must hold one table per variant")
    space: dict[str, dict[str, Dimension]] = {}
    for variant, dims in space_table.items():
        if variant not in variants:
            raise ConfigError(
                f"[tune.space.{variant}]: not a variant of this sweep; "
                f"its variants: {', '.join(variants)}"
            )
        if not isinstance(dims, Mapping) or not dims:
            raise ConfigError(f"[tune.space.{variant}] must map dotted keys to ranges")
        space[variant] = {
            key: _dimension(f"tune.space.{variant}.{key}", dim) for key, dim in _dotted(dims)
        }
    return TuneSpec(
        objectives, trials, seed, seed_key, tune_seeds, test_seeds, space, sampler, per_dimension
    )


def _objective(name: str, value: Any) -> Objective:
    """A metric name, or a non-empty list of distinct ones (lexicographic)."""
    metrics = [value] if isinstance(value, str) else value
    if (
        not isinstance(metrics, list) or not metrics
        or not all(isinstance(m, str) and m for m in metrics) or len(set(metrics)) < len(metrics)
    ):  # fmt: skip
        raise ConfigError(f"{name} must be a metric name or a list of distinct ones, got {value!r}")
    return tuple(metrics)


def _dotted(dims: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    """Dotted key → dimension table (a table with ``low`` or ``values`` ends a key)."""
    out: list[tuple[str, Any]] = []
    for key, value in dims.items():
        dotted = f"{prefix}.{key}" if prefix else key
        if isinstance(value, Mapping) and not ({"low", "values"} & set(value)):
            out += _dotted(value, dotted)
        else:
            out.append((dotted, value))
    return out


def _seeds(table: Mapping[str, Any], key: str) -> tuple[int, ...]:
    seeds = table.get(key)
    if not isinstance(seeds, list) or not seeds:
        raise ConfigError(f"tune.{key} must be a non-empty list of integers, got {seeds!r}")
    for s in seeds:
        check_int_range(f"tune.{key}[]", s, 0)
    if len(set(seeds)) != len(seeds):
        raise ConfigError(f"tune.{key} must not repeat, got {seeds}")
    return tuple(seeds)


def _dimension(name: str, dim: Any) -> Dimension:
    """A validated :class:`Dimension` from its table."""
    if not isinstance(dim, Mapping):
        raise ConfigError(
            f"{name} must be {{low, high[, log, integer]}} or {{values}}, got {dim!r}"
        )
    allowed = {"low", "high", "log", "integer", "step", "values"}
    unknown = sorted(set(dim) - allowed)
    if unknown:
        raise ConfigError(
            f"unknown key '{name}.{unknown[0]}'; allowed: {', '.join(sorted(allowed))}"
        )
    if "values" in dim:
        values = dim["values"]
        if set(dim) != {"values"} or not isinstance(values, list) or not values:
            raise ConfigError(f"{name}: values must be a non-empty list, alone")
        return Dimension(values=tuple(values))
    low, high = dim.get("low"), dim.get("high")
    for bound, v in (("low", low), ("high", high)):
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise ConfigError(f"{name}.{bound} must be a finite number, got {v!r}")
    assert isinstance(low, int | float) and isinstance(high, int | float)
    if not low < high:
        raise ConfigError(f"{name}: low must be < high, got {low} and {high}")
    log, integer = dim.get("log", False), dim.get("integer", False)
    for flag, v in (("log", log), ("integer", integer)):
        if not isinstance(v, bool):
            raise ConfigError(f"{name}.{flag} must be true or false, got {v!r}")
    if log and low <= 0:
        raise ConfigError(f"{name}: a log range needs low > 0, got {low}")
    step = dim.get("step", 0.0)
    if isinstance(step, bool) or not isinstance(step, int | float) or step < 0:
        raise ConfigError(f"{name}.step must be a number >= 0, got {step!r}")
    return Dimension(float(low), float(high), log, integer, step=float(step))
