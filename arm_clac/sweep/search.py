"""``tune.sampler = "tpe"``: Optuna's TPE search, asked in batches so any backend agrees.

One study per group and variant (tuning is per group), its sampler
``TPESampler(seed, constant_liar=True, n_startup_trials)`` seeded by ``tune.seed``, the
group and the variant's name, with ``n_startup_trials = max(1, trials // 3)`` random
trials before TPE models the scores. The runner asks every study for a batch of up to
``--jobs`` trials at once (constant liar: a trial asked but not yet told counts as a bad
one, so a batch spreads out), runs the batch's tune runs on the backend, then tells each
trial its score in trial order. The scores are pure functions of the configs, so a batch
size gives the same candidates, and the same tables, on ``local`` and ``ray`` and for any
number of workers. A trial steers by the first objective's first metric (median over
the tune seeds, a diverged or failed run +∞); every objective then picks its winner
among the same candidates. A drawn setting the config refuses (σ_min ≥ σ_max) is told
as failed and drawn again. Drawn numbers are rounded as the random search's are
(:meth:`~arm_clac.sweep.tune.Dimension.rounded`).
"""

from __future__ import annotations

import math
import warnings
import zlib
from collections.abc import Callable
from functools import partial
from typing import Any

from arm_clac.sweep.plan import Candidates, Plan, PlannedRun
from arm_clac.sweep.summary import candidate_scores
from arm_clac.sweep.table import Row
from arm_clac.sweep.tune import MAX_REDRAWS, Dimension, TuneSpec, too_few_valid


def distribution(dim: Dimension) -> Any:
    """The Optuna distribution of a :class:`Dimension`."""
    from optuna.distributions import (
        CategoricalDistribution,
        FloatDistribution,
        IntDistribution,
    )

    if dim.values:
        return CategoricalDistribution(list(dim.values))
    if dim.integer:
        return IntDistribution(math.ceil(dim.low), math.floor(dim.high), log=dim.log)
    return FloatDistribution(dim.low, dim.high, log=dim.log)


class TpeSearch:
    """The TPE study of one group and variant."""

    def __init__(
        self, tune: TuneSpec, group: int, variant: str,
        accept: Callable[[dict[str, Any]], str | None],
    ) -> None:  # fmt: skip
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        self.variant = variant
        self.dims = tune.space[variant]
        self.accept = accept
        seed = zlib.crc32(f"{tune.seed}/{group}/{variant}".encode())
        with warnings.catch_warnings():  # constant_liar is marked experimental
            warnings.simplefilter("ignore")
            sampler = optuna.samplers.TPESampler(
                seed=seed, constant_liar=True,
                n_startup_trials=max(1, tune.trials_for(variant) // 3),
            )  # fmt: skip
        self.study = optuna.create_study(sampler=sampler, direction="minimize")
        self.distributions = {key: distribution(d) for key, d in self.dims.items()}

    def ask(self) -> tuple[Any, dict[str, Any]]:
        """A trial and its candidate (a valid config; refused draws are told as failed)."""
        from optuna.trial import TrialState

        reason = ""
        for _ in range(MAX_REDRAWS):
            trial = self.study.ask(self.distributions)
            candidate = {k: d.rounded(trial.params[k]) for k, d in self.dims.items()}
            refused = self.accept(candidate)
            if refused is None:
                return trial, candidate
            reason = refused
            self.study.tell(trial, state=TrialState.FAIL)
        raise too_few_valid(self.variant, 0, MAX_REDRAWS, reason)

    def tell(self, trial: Any, value: float) -> None:
        """The trial's score (+∞ for a diverged or failed candidate)."""
        self.study.tell(trial, value if not math.isnan(value) else math.inf)


def tpe_candidates(
    plan: Plan, execute: Callable[[list[PlannedRun]], list[Row]], batch: int
) -> Candidates:
    """Run the TPE search of every group and variant; their candidates in trial order.

    ``execute`` runs a batch of tune runs and returns their rows (with ``_group``). A
    variant without a space runs its base setting as its one candidate, in the first batch.
    """
    tune = plan.spec.tune
    assert tune is not None
    found: Candidates = {}
    searches: dict[tuple[int, str], TpeSearch] = {}
    for g in range(len(plan.points)):
        for v in plan.spec.variants:
            found[g, v] = [] if tune.space.get(v) else [{}]
            if tune.space.get(v):
                searches[g, v] = TpeSearch(tune, g, v, partial(plan.refusal, v))
    runs = [r for (g, v), c in found.items() if c for r in plan.trial_runs(g, v, 0, {})]
    while True:
        asked = []
        for (g, v), search in searches.items():
            for _ in range(min(batch, tune.trials_for(v) - len(found[g, v]))):
                trial, candidate = search.ask()
                found[g, v].append(candidate)
                asked.append((g, v, len(found[g, v]) - 1, trial))
                runs += plan.trial_runs(g, v, len(found[g, v]) - 1, candidate)
        if not runs:
            return found
        scores = candidate_scores(execute(runs), [tune.metric])
        for g, v, i, trial in asked:
            searches[g, v].tell(trial, scores[g, v, i][0])
        runs = []
