"""``arm-clac report``: a sweep's verdicts as a page (Markdown with PNGs, and HTML).

Per group (the values of the swept keys that are neither seeds nor tuned):

- per compared metric, the ranked table of :mod:`arm_clac.sweep.statistics` (median
  [IQR] over the ``ok`` runs, ratio to the reference with its 95 % bootstrap interval,
  win rate, Wilcoxon p, runs ok/diverged/failed) and the verdict: a declared best or the
  variants that tie;
- the Pareto front of tracking against parameter error over the tuned winners
  (:mod:`arm_clac.sweep.report_figures`);
- in a tuning study, the tuning curves and the tuned settings (``tuning.csv``);
- with ``describe`` metrics (``--describe``, any sign: e.g. the signed change of ‖θ̃_e‖
  over the still phases), a table of each variant's median [IQR] over its ``ok`` test
  runs, per objective: described, not compared.

The page is a pure function of the sweep folder's tables (the bootstrap is seeded with
``tune.seed``, 0 without ``[tune]``), so the same folder gives the same bytes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from arm_clac.errors import ConfigError
from arm_clac.sweep.folder import SweepFolder
from arm_clac.sweep.page import Block, Heading, Image, Table, Text, markdown, to_html
from arm_clac.sweep.report_figures import Point, pareto_figure, tuning_figure
from arm_clac.sweep.sessions import cost_text, read_sessions
from arm_clac.sweep.spec import is_seed_key
from arm_clac.sweep.statistics import (
    RATIO_CAP,
    Verdict,
    compared_metrics,
    median_iqr,
    signed,
    standing,
    status_counts,
    verdicts,
)
from arm_clac.sweep.summary import metric_names
from arm_clac.sweep.table import Row, cell, number
from arm_clac.sweep.tune import TuneSpec, objective_name

TRACKING = "rms_tracking_error"
"""The Pareto plane's x metric."""

PARAMETERS = "parameter_error_final"
"""The Pareto plane's y metric."""

HEAD = ("rank", "variant", "median [IQR]", "ratio to ref. [95 % CI]", "wins", "p", "ok/div/fail")
"""Columns of a ranked table."""


def fmt(x: float) -> str:
    """A number to 3 significant digits (``–`` for NaN, ``∞`` for a capped ratio)."""
    if math.isnan(x):
        return "–"
    if x >= RATIO_CAP / 10 or math.isinf(x):
        return "∞"
    return f"{x:.3g}"


def ident(value: Any) -> str:
    """A group value as text, the same from a results table, ``tuning.csv`` or a run."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return repr(float(value))
    return str(cell(value))


def group_title(setting: dict[str, Any]) -> str:
    """``key = value, ...`` (arrays as ``[…]``; ``all runs`` when nothing is swept)."""
    parts = []
    for k, v in setting.items():
        text = ident(v) if not isinstance(v, int | float) else f"{v:g}"
        parts.append(f"{k} = {'[…]' if text.startswith('[') else text}")
    return ", ".join(parts) or "all runs"


def check_metrics(
    names: Sequence[str], rows: Sequence[Row], swept: Sequence[str], option: str = "--metric"
) -> None:
    """Refuse a metric no run of the sweep reports; a ``--metric`` also below 0 (ratios)."""
    known = sorted(metric_names(rows, swept))
    for name in names:
        if name not in known:
            raise ConfigError(f"unknown {option} {name!r}; this sweep's runs report: "
                              f"{', '.join(known)}")  # fmt: skip
        if option != "--metric":
            continue
        low = signed(rows, name)
        if low is not None:
            raise ConfigError(
                f"--metric {name!r} takes values below 0 (down to {low:.3g}): the paired "
                "statistics compare ratios, which need values >= 0"
            )


def ranked_table(verdict: Verdict) -> Table:
    """The ranked table of one group and metric."""
    rows = []
    for i, c in enumerate(verdict.rows):
        spread = f"{fmt(c.median)} [{fmt(c.iqr)}]" if c.ok else "diverged" if c.diverged else "–"
        ci = f"{fmt(c.ratio)} [{fmt(c.low)}, {fmt(c.high)}]" if i else "1 (reference)"
        wins = f"{c.win_rate * 100:.0f} % of {c.paired}" if i and c.paired else "–"
        p = f"{c.p:.2g}" if i and not math.isnan(c.p) else "–"
        label = f"{c.variant} ({standing(verdict, c.variant)})"
        rows.append((str(i + 1), label, spread, ci, wins, p, f"{c.ok}/{c.diverged}/{c.failed}"))
    return Table(HEAD, tuple(rows))


def verdict_text(v: Verdict) -> str:
    """One sentence: the declared best, or who ties with the reference."""
    if v.best is not None:
        return (f"Best: {v.best} (against every other variant the 95 % interval of the "
                "per-seed ratio lies above 1).")  # fmt: skip
    if not v.ties:
        return f"Only {v.reference} ran."
    return (f"No strict best: {v.reference} (lowest median) ties with {', '.join(v.ties)} "
            "(their intervals contain 1, or fewer than two seeds were paired).")  # fmt: skip


def described_table(rows: Sequence[Row], variants: Sequence[str], metrics: Sequence[str]) -> Table:
    """Each variant's median [IQR] of each metric over its ``ok`` runs (not compared)."""
    out = []
    for v in variants:
        mine = [r for r in rows if r["variant"] == v]
        if not mine:
            continue
        cells = []
        for m in metrics:
            median, iqr = median_iqr(mine, m)
            cells.append(f"{fmt(median)} [{fmt(iqr)}]" if math.isfinite(median) else "–")
        out.append((v, *cells, "/".join(map(str, status_counts(mine)))))
    head = ("variant", *(f"{m}: median [IQR]" for m in metrics), "ok/div/fail")
    return Table(head, tuple(out))


def build_report(
    folder: SweepFolder, out: Path, metrics: Sequence[str] = (), describe: Sequence[str] = ()
) -> list[Block]:
    """The page's blocks; its figures are written into ``out/figures``."""
    spec, tune = folder.spec, folder.spec.tune
    tested = [r for r in folder.rows if tune is None or r.get("phase") == "test"]
    check_metrics(metrics, tested, folder.swept)
    check_metrics(describe, tested, folder.swept, "--describe")
    tuned = tune.keys if tune is not None else ()
    chosen = list(metrics) or compared_metrics(tested, tune.metrics if tune else [])
    grouped = [*folder.swept, "objective"] if tune else folder.swept
    found = verdicts(tested, grouped, tuned, chosen, tune.seed if tune else 0)
    objectives = [objective_name(o) for o in tune.objectives] if tune else [None]
    keys = [k for k in folder.swept if not is_seed_key(k) and k not in tuned]
    ok, diverged, failed = status_counts(folder.rows)
    blocks: list[Block] = [
        Heading("Sweep report", 1),
        Text(f"{len(folder.rows)} runs ({ok} ok, {diverged} diverged, "
             f"{failed} failed) of the variants {', '.join(spec.variants)}."),
    ]  # fmt: skip
    sessions = read_sessions(folder.out)
    if sessions:
        blocks.append(Text(cost_text(sessions)))
    if folder.missing:
        blocks.append(Text(f"Partial: {folder.missing} planned runs are missing from this "
                           "report (an unfinished sweep)."))  # fmt: skip
    seeds = [k for k in folder.swept if is_seed_key(k)]
    blocks.append(Text(_method(tune, seeds)))
    (out / "figures").mkdir(parents=True, exist_ok=True)

    def where(row: dict[str, Any]) -> tuple[str, ...]:
        return tuple(ident(row.get(k)) for k in keys)

    settings = list(dict.fromkeys(where(v.setting) for v in found))
    level = 4 if len(objectives) > 1 else 3
    for g, setting_id in enumerate(settings, 1):
        mine = [v for v in found if where(v.setting) == setting_id]
        title = group_title({k: mine[0].setting[k] for k in keys})
        blocks.append(Heading(f"Group {g}: {title}", 2))
        for objective in objectives:
            if level == 4:
                blocks.append(Heading(f"Tuned for {objective}", 3))
            for v in mine:
                if v.setting.get("objective") == objective:
                    blocks += [Heading(v.metric, level), Text(verdict_text(v)), ranked_table(v)]
            if describe:
                rows = [r for r in tested if where(r) == setting_id
                        and (tune is None or r.get("objective") == objective)]  # fmt: skip
                blocks += [Heading("Described (not compared)", level),
                           described_table(rows, spec.variants, describe)]  # fmt: skip
        members = [r for r in tested if where(r) == setting_id]
        blocks += _pareto(out, g, title, members, spec.variants, objectives)
        if tune is not None:
            table = [r for r in folder.tuning if where(r) == setting_id]
            blocks += _tuning(out, g, title, table, tune)
    return blocks


def _method(tune: TuneSpec | None, seeds: Sequence[str]) -> str:
    where = f"seed key {', '.join(seeds)}" if seeds else "no seed key (one run per variant)"
    if tune is None:
        return f"Variants compared seed by seed ({where}); lower is better for every metric."
    names = "; ".join(objective_name(o) for o in tune.objectives)
    budget = (f"{tune.trials_per_dimension} trials per dimension" if tune.trials_per_dimension
              else f"{tune.trials} trials")  # fmt: skip
    search = "TPE" if tune.sampler == "tpe" else "random search"
    return (f"Each variant tuned for each objective ({names}) with {budget} ({search}) on "
            f"the seeds {list(tune.tune_seeds)}, its winners compared seed by seed on the "
            f"test seeds {list(tune.test_seeds)} ({where}); lower is better for every "
            "metric.")  # fmt: skip


def _pareto(
    out: Path, g: int, title: str, rows: Sequence[Row], variants: Sequence[str],
    objectives: Sequence[str | None],
) -> list[Block]:  # fmt: skip
    points: list[Point] = []
    for objective in objectives:
        for v in variants:
            mine = [r for r in rows if r["variant"] == v and r.get("objective") == objective]
            label = v if len(objectives) == 1 else f"{v} ({objective})"
            if mine:
                points.append(
                    (label, median_iqr(mine, TRACKING)[0], median_iqr(mine, PARAMETERS)[0])
                )
    name = f"figures/group{g}_pareto.png"
    if not pareto_figure(out / name, title, points, variants):
        return [Text("No variant has an ok run: no Pareto front.")]
    return [Heading("Tracking against parameter error", 3),
            Image(name, f"Group {g}: median RMS tracking error against median final ‖θ̃‖ "
                        "of each tuned winner, with the Pareto front")]  # fmt: skip


def _tuning(out: Path, g: int, title: str, table: Sequence[Row], tune: TuneSpec) -> list[Block]:
    """Tuning curves (``best.<objective>`` of ``tuning.csv``) and the tuned settings."""
    objectives = [objective_name(o) for o in tune.objectives]
    curves: dict[str, list[float]] = {}
    for objective in objectives:
        for r in table:
            label = r["variant"] if len(objectives) == 1 else f"{r['variant']} ({objective})"
            x = number(r.get(f"best.{objective}"))
            curves.setdefault(label, []).append(x if math.isfinite(x) else math.inf)
    blocks: list[Block] = [Heading("Tuning curves", 3)]
    name = f"figures/group{g}_tuning.png"
    what = "best score so far (median over the tune seeds of each objective's first metric)"
    if tuning_figure(out / name, title, curves, what):
        blocks.append(Image(name, f"Group {g}: {what} against the trial, per variant"))
    rows = []
    for objective, metrics in zip(objectives, tune.objectives, strict=True):
        for r in table:
            if objective in str(r.get("chosen_by") or "").split("; "):
                values = ", ".join(_setting(k, r[k]) for k in tune.keys if r.get(k) is not None)
                scores = ", ".join(fmt(number(r.get(f"{m}.score"))) for m in metrics)
                rows.append((r["variant"], objective, str(r["trial"]), scores,
                             values or "(nothing tuned)"))  # fmt: skip
    head = ("variant", "tuned for", "trial", "score", "setting")
    blocks += [Heading("Tuned settings", 3), Table(head, tuple(rows))]
    return blocks


def _setting(key: str, value: Any) -> str:
    return f"{key} = {value:g}" if isinstance(value, float) else f"{key} = {value}"


def write_report(
    folder: SweepFolder, out: Path, metrics: Sequence[str] = (), describe: Sequence[str] = ()
) -> list[Path]:
    """Write ``out/report.md``, ``out/report.html`` and their figures; the pages written."""
    blocks = build_report(folder, out, metrics, describe)
    md, page = out / "report.md", out / "report.html"
    md.write_text(markdown(blocks))
    page.write_text(to_html(blocks, "Sweep report"))
    return [md, page]
