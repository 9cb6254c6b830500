"""A sweep from its validated plan to its tables: execute, collect rows, write outputs.

:func:`prepare_sweep` does everything that can refuse the sweep file (the plan, every
run's config, the tuning candidates) and touches nothing. :func:`run_sweep` then runs
what is not done yet on a backend, phase by phase (a tuning study: the tune runs, the
winners, then their test runs), and :func:`write_tables` writes the results.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from arm_clac.errors import ConfigError
from arm_clac.metrics import RunMetrics
from arm_clac.sweep.backends import Backend
from arm_clac.sweep.figures import write_figures
from arm_clac.sweep.plan import Candidates, Plan, PlannedRun, make_plan
from arm_clac.sweep.progress import SweepProgress
from arm_clac.sweep.spec import SweepSpec
from arm_clac.sweep.statistics import compared_metrics, statistics_rows, verdicts
from arm_clac.sweep.store import SweepStore
from arm_clac.sweep.summary import candidate_scores, summarize, tuning_rows, winners
from arm_clac.sweep.table import Row, make_row, write_csv, write_parquet
from arm_clac.sweep.task import RunOutcome
from arm_clac.sweep.tune import objective_name

RUN_EXTRAS = ("max_step_growth", "saturated_samples", "lre_residual_final", "steps")
"""Numeric per-run keys of an arm comparison besides :class:`RunMetrics`' fields."""


@dataclass
class Prepared:
    """A validated sweep, ready to run.

    Attributes:
        spec: The sweep file.
        plan: Its points.
        first: The runs of the first phase (all runs, or the tune runs).
        candidates: Each point's and variant's tuning candidates (empty without
            ``[tune]``; a TPE search fills them as it runs).
        total: How many runs the sweep makes (rows of the table).
    """

    spec: SweepSpec
    plan: Plan
    first: list[PlannedRun]
    candidates: Candidates
    total: int

    @property
    def swept(self) -> list[str]:
        """The swept columns (with the tuning seed key)."""
        tune = self.spec.tune
        return [*self.spec.swept_keys, *([tune.seed_key] if tune else [])]


METRIC_PREFIXES = ("scenario.", "phases.")
"""Nested blocks of metrics.json whose scalars are results columns (and objectives)."""


def check_metric(name: str) -> None:
    """Refuse a tuning objective's metric that no run reports."""
    numeric = [
        f.name for f in dataclasses.fields(RunMetrics) if f.type in ("float", "int", "float | None")
    ]
    allowed = [*numeric, *RUN_EXTRAS]
    if name not in allowed and not name.startswith(METRIC_PREFIXES):
        raise ConfigError(
            f"unknown tune objective {name!r}; choose one of: {', '.join(sorted(allowed))}, "
            "or a scenario.* or phases.* column (e.g. phases.kinds.dwell.rms_tracking_error)"
        )


def prepare_sweep(spec: SweepSpec) -> Prepared:
    """Validate every run of ``spec`` (nothing is run or written)."""
    plan = make_plan(spec)
    if spec.tune is None:
        runs = plan.sweep_runs()
        return Prepared(spec, plan, runs, {}, len(runs))
    try:
        for metric in spec.tune.metrics:
            check_metric(metric)
    except ConfigError as exc:
        raise ConfigError(f"{spec.name}: {exc}") from None
    tune, groups = spec.tune, range(len(plan.points))
    seeds = sum(len(plan.seeds(g, tune.test_seeds)) for g in groups)
    tests = seeds * len(spec.variants) * len(tune.objectives)
    if tune.sampler == "tpe":  # candidates drawn as the search runs
        trials = sum(tune.trials_for(v) for v in spec.variants)
        tuning = trials * sum(len(plan.seeds(g, tune.tune_seeds)) for g in groups)
        return Prepared(spec, plan, [], {}, tuning + tests)
    candidates = plan.per_group(plan.candidates())
    first = plan.tune_runs(candidates)
    return Prepared(spec, plan, first, candidates, len(first) + tests)


def test_runs(prepared: Prepared, tune_rows: Sequence[Row]) -> list[PlannedRun]:
    """The test runs of every objective's winners (rows: the tune runs, with ``_group``)."""
    tune = prepared.spec.tune
    assert tune is not None
    metrics = list(tune.metrics)
    scores = candidate_scores(tune_rows, metrics)
    out = []
    for objective in tune.objectives:
        mine = {c: tuple(s[metrics.index(m)] for m in objective) for c, s in scores.items()}
        chosen = winners(mine)
        out += prepared.plan.test_runs(prepared.candidates, chosen, objective_name(objective))
    return out


class Executor:
    """Runs planned runs on a backend, skipping those the store already holds."""

    def __init__(self, store: SweepStore, backend: Backend, progress: SweepProgress) -> None:
        self.store = store
        self.backend = backend
        self.progress = progress
        self.failed: dict[str, dict[str, Any]] = {}
        self.ran = 0

    def execute(self, runs: Sequence[PlannedRun]) -> None:
        """Run every distinct config of ``runs`` not done yet (a repeated config runs once)."""
        unique = list({r.key: r for r in runs}.values())
        todo = [r for r in unique if not self.store.done(r.key) and r.key not in self.failed]
        self.progress.skip(len(runs) - len(todo))

        def on_done(run: PlannedRun, outcome: RunOutcome) -> None:
            self.store.save(run.key, outcome)
            if not outcome.ok:
                self.failed[run.key] = outcome.metrics
            self.ran += 1
            self.progress.advance()

        self.backend.run(todo, on_done)

    def metrics(self, key: str) -> dict[str, Any]:
        """The metrics of a run made (or kept) by this sweep."""
        return self.failed[key] if key in self.failed else self.store.metrics(key)


def run_sweep(prepared: Prepared, executor: Executor, batch: int = 1) -> list[Row]:
    """Execute the sweep phase by phase; the rows of every run, in plan order.

    ``batch``: trials a TPE search asks at once per group and variant (``--jobs``).
    """
    spec = prepared.spec
    tuning = spec.tune is not None
    swept = prepared.swept

    def rows_of(runs: Sequence[PlannedRun]) -> list[Row]:
        rows = [make_row(r, swept, executor.metrics(r.key), tuning) for r in runs]
        for row, run in zip(rows, runs, strict=True):
            row["_group"] = run.group
        return rows

    def execute(runs: list[PlannedRun]) -> list[Row]:
        executor.execute(runs)
        return rows_of(runs)

    if spec.tune is not None and spec.tune.sampler == "tpe":
        from arm_clac.sweep.search import tpe_candidates

        prepared.candidates = tpe_candidates(prepared.plan, execute, batch)
        prepared.first = prepared.plan.tune_runs(prepared.candidates)
    rows = execute(prepared.first)
    if spec.tune is None:
        return rows
    tests = test_runs(prepared, rows)
    return rows + execute(tests)


def write_tables(prepared: Prepared, store: SweepStore, rows: list[Row]) -> list[Row]:
    """Write results, summary, statistics, tuning table and figures; return the summary."""
    spec = prepared.spec
    tune = spec.tune
    swept = prepared.swept
    public = [{k: v for k, v in r.items() if k != "_group"} for r in rows]
    store.write_with("results.csv", lambda p: write_csv(p, public))
    store.write_with("results.parquet", lambda p: write_parquet(p, public))
    summary = summarize(public, swept, tune is not None)
    store.write_with("summary.csv", lambda p: write_csv(p, summary))
    if tune is not None:
        tune_rows = [r for r in rows if r.get("phase") == "tune"]
        table = tuning_rows(tune_rows, swept, tune.objectives)
        store.write_with("tuning.csv", lambda p: write_csv(p, table))
    tuned = tune.keys if tune is not None else ()
    tested = [r for r in public if tune is None or r.get("phase") == "test"]
    metrics = compared_metrics(tested, tune.metrics if tune is not None else [])
    grouped = [*swept, "objective"] if tune is not None else swept
    found = verdicts(tested, grouped, tuned, metrics, tune.seed if tune is not None else 0)
    store.write_with("statistics.csv", lambda p: write_csv(p, statistics_rows(found)))
    # The box plots and the scatter show the first objective's winners.
    first = objective_name(tune.objectives[0]) if tune is not None else None
    drawn = [r for r in public if r.get("objective") in (None, first)]
    write_figures(store.out / "figures", drawn, swept, tuned, tune is not None)
    return summary


def format_summary(summary: Sequence[Row], keys: Sequence[str]) -> str:
    """A plain-text view of the summary: one line per group."""
    head = (
        f"{'variant':<22} {'runs':>4} {'ok':>3} {'div':>3} {'fail':>4} {'rms e':>10} "
        f"{'‖θ̃‖':>10}  setting"
    )
    lines = [head, "-" * len(head)]
    for s in summary:
        setting = ", ".join(f"{k}={s[k]}" for k in keys if s.get(k) is not None)
        lines.append(
            f"{s['variant']:<22} {s['runs']:>4} {s['ok']:>3} {s['diverged']:>3} {s['failed']:>4} "
            f"{s.get('rms_tracking_error.median', float('nan')):>10.4g} "
            f"{s.get('parameter_error_final.median', float('nan')):>10.4g}  {setting}"
        )
    return "\n".join(lines)
