"""The runs of a sweep: one validated config per grid point, variant (and tuning trial).

A run's config is the base with ``[set]``, the point's grid and zip values (and a tuning
candidate and seed) applied as dotted overrides and ``variants`` set to its one variant,
leaving out the keys the variant does not read (another memory's ``estimator.NAME.*``,
another law's ``adaptive_law.NAME.*``: :func:`reads`), so that they do not multiply its runs;
it is validated by :func:`~arm_clac.comparison.with_overrides` like any ``--set``.
Unless the sweep sets ``output.recording`` or ``output.figures`` itself, a run writes
neither. A run is identified by the SHA-256 of its resolved config's TOML text (the
``run`` column, the folder ``runs/<run>``): the same file gives the same runs whatever
the backend, and ``--resume`` skips those already written.
"""

from __future__ import annotations

import hashlib
import itertools
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from functools import partial
from typing import Any

from arm_clac.comparison import ArmExperimentConfig, with_overrides
from arm_clac.config import dump_toml, to_mapping
from arm_clac.errors import ConfigError
from arm_clac.sweep.spec import SweepSpec, check_auto_tuning

OUTPUT_KEYS = ("output.recording", "output.figures")
"""Outputs a sweep's runs write only when the sweep file sets them."""

Point = dict[str, Any]
"""Dotted key → value of one grid (and zip) point."""

Candidates = dict[tuple[int, str], list[Point]]
"""(point, variant) → its tuning candidates, in trial order."""


@dataclass(frozen=True)
class PlannedRun:
    """One run of the sweep.

    Attributes:
        key: Hash of the resolved config (16 hex digits).
        variant: Its variant.
        values: Swept key → value (the row's columns; tuning keys included).
        config_text: The resolved config as TOML (what a worker runs; ``config.toml``).
        phase: ``"sweep"``, or ``"tune"`` / ``"test"`` in a tuning study.
        trial: The tuning candidate's index (-1 outside tuning).
        group: Index of the grid point.
        objective: The tuning objective whose winner this test run is (else empty).
    """

    key: str
    variant: str
    values: dict[str, Any]
    config_text: str
    phase: str = "sweep"
    trial: int = -1
    group: int = 0
    objective: str = ""


@dataclass
class Plan:
    """The points of a sweep and the runs made from them.

    Attributes:
        spec: The sweep file.
        points: Every grid × zip point (``[{}]`` for none).
        seeded: Per point, whether ``tune.seed_key`` takes every seed (not, e.g.,
            ``reference.seed`` on the paper's reference: such a point runs once per setting,
            its tune and test runs alike).
    """

    spec: SweepSpec
    points: list[Point] = field(default_factory=list)
    seeded: list[bool] = field(default_factory=list)

    def config(self, point: Mapping[str, Any], variant: str) -> ArmExperimentConfig:
        """The validated config of ``variant`` at ``point`` (dotted overrides)."""
        spec = self.spec
        changes: dict[str, Any] = {
            **{k: v for k, v in {**spec.fixed, **point}.items() if reads(variant, k)},
            "variants": [variant],
        }
        for key in OUTPUT_KEYS:
            changes.setdefault(key, False)
        auto = changes.get("tuning.auto", spec.base.tuning.auto)
        check_auto_tuning(auto is True, tuple(k for k in changes if k != "variants"))
        return with_overrides(spec.base, **changes)

    def run(
        self, point: Mapping[str, Any], variant: str, group: int, phase: str = "sweep",
        trial: int = -1,
    ) -> PlannedRun:  # fmt: skip
        """The :class:`PlannedRun` of ``variant`` at ``point``."""
        text = dump_toml(to_mapping(self.config(point, variant)))
        key = hashlib.sha256(text.encode()).hexdigest()[:16]
        return PlannedRun(key, variant, dict(point), text, phase, trial, group)

    def sweep_runs(self) -> list[PlannedRun]:
        """Every point × variant (a sweep without ``[tune]``)."""
        return [
            self.run(point, v, g) for g, point in enumerate(self.points) for v in self.spec.variants
        ]

    def seeds(self, group: int, seeds: tuple[int, ...]) -> list[Point]:
        """``{seed_key: s}`` per seed, or ``[{}]`` at a point that takes no seed."""
        tune = self.spec.tune
        if tune is None or not self.seeded[group]:
            return [{}]
        return [{tune.seed_key: s} for s in seeds]

    def candidates(self) -> dict[str, list[Point]]:
        """Each variant's tuning candidates, valid at every point (see :mod:`.tune`)."""
        tune = self.spec.tune
        assert tune is not None
        try:
            return {v: tune.candidates(v, partial(self.refusal, v)) for v in self.spec.variants}
        except ConfigError as exc:
            raise ConfigError(f"{self.spec.name}: {exc}") from None

    def refusal(self, variant: str, candidate: Point) -> str | None:
        """None if ``candidate`` is a valid config of ``variant`` at every point, else why not."""
        tune = self.spec.tune
        assert tune is not None
        for g, point in enumerate(self.points):
            try:
                self.config({**point, **candidate, **self.seeds(g, tune.tune_seeds)[0]}, variant)
            except ConfigError as exc:
                return str(exc)
        return None

    def per_group(self, candidates: Mapping[str, list[Point]]) -> Candidates:
        """The same candidates of each variant at every point (the random search)."""
        return {(g, v): candidates[v] for g in range(len(self.points)) for v in self.spec.variants}

    def trial_runs(
        self, group: int, variant: str, trial: int, candidate: Point
    ) -> list[PlannedRun]:
        """One candidate's runs at one point: one per tune seed."""
        tune = self.spec.tune
        assert tune is not None
        point = self.points[group]
        return [
            self.run({**point, **candidate, **seed}, variant, group, "tune", trial)
            for seed in self.seeds(group, tune.tune_seeds)
        ]

    def tune_runs(self, candidates: Candidates) -> list[PlannedRun]:
        """Every point × variant × candidate × tune seed (point-major)."""
        return [
            run
            for (g, v), found in candidates.items()
            for i, candidate in enumerate(found)
            for run in self.trial_runs(g, v, i, candidate)
        ]

    def test_runs(
        self, candidates: Candidates, winners: Mapping[tuple[int, str], int], objective: str = ""
    ) -> list[PlannedRun]:
        """Each point × variant at its winning candidate (for ``objective``) × test seed."""
        tune = self.spec.tune
        assert tune is not None
        return [
            replace(
                self.run({**point, **candidates[g, v][w], **seed}, v, g, "test", w),
                objective=objective,
            )
            for g, point in enumerate(self.points)
            for v in self.spec.variants
            for w in (winners[g, v],)
            for seed in self.seeds(g, tune.test_seeds)
        ]


def reads(variant: str, key: str) -> bool:
    """Whether ``variant`` reads ``key``: not another memory's or law's own table.

    ``estimator.NAME.*`` of another memory and ``adaptive_law.NAME.*`` of another law are
    left out of its config, so a grid over one memory's setting runs every other variant
    once (its runs share one config and key).
    """
    from arm_clac.controllers import is_controller
    from arm_clac.laws import LAWS
    from arm_clac.memory import MEMORIES
    from arm_clac.variants import parse_variant

    section, _, rest = key.partition(".")
    name = rest.partition(".")[0] if "." in rest else ""
    memory, law = ("", "") if is_controller(variant) else parse_variant(variant)
    if section == "estimator" and name in MEMORIES:
        return name == memory
    if section == "adaptive_law" and name in LAWS:
        return name == law
    return True


def grid_points(spec: SweepSpec) -> list[Point]:
    """The cartesian product of ``[grid]`` times the pairs of ``[zip]`` (grid-major)."""
    grid = [
        dict(zip(spec.grid, combo, strict=True)) for combo in itertools.product(*spec.grid.values())
    ]
    n_zip = len(next(iter(spec.zipped.values()))) if spec.zipped else 0
    zipped = [{k: v[i] for k, v in spec.zipped.items()} for i in range(n_zip)] or [{}]
    return [{**g, **z} for g in grid for z in zipped]


def make_plan(spec: SweepSpec) -> Plan:
    """The plan of ``spec``, with every point's config validated for every variant.

    Raises:
        ConfigError: a key or value the config refuses, prefixed by the sweep file's name.
    """
    plan = Plan(spec, grid_points(spec))
    try:
        for point in plan.points:
            # Every key once, read or not (a variant's config leaves out what it ignores).
            with_overrides(spec.base, **spec.fixed, **point, variants=[spec.variants[0]])
            for variant in spec.variants:
                plan.config(point, variant)
            plan.seeded.append(_seedable(plan, point))
    except ConfigError as exc:
        raise ConfigError(f"{spec.name}: {exc}") from None
    check_arms(plan)
    if spec.tune is not None and not any(plan.seeded):
        tune = spec.tune
        raise ConfigError(
            f"{spec.name}: tune.seed_key {tune.seed_key!r} cannot be set at any point"
        )
    return plan


ARM_SECTIONS = ("robot", "reference", "initial", "scenario", "controller", "tuning")
"""Sections whose settings are checked against the arm (:func:`check_arms`)."""


def check_arms(plan: Plan) -> None:
    """Load the arm of each distinct point and check the settings that need it.

    :func:`~arm_clac.comparison.prepare` (sizes of vectors, a scenario's body, a
    reference that fits the joints, ...) runs once per distinct set of values of the keys
    in :data:`ARM_SECTIONS`, for the first variant; nothing is run.

    Raises:
        ArmClacError: the first refusal, naming the sweep file and the point.
    """
    from arm_clac.comparison import prepare
    from arm_clac.errors import ArmClacError

    seen: set[str] = set()
    for point in plan.points:
        arm = {k: v for k, v in point.items() if k.split(".", 1)[0] in ARM_SECTIONS}
        ident = repr(sorted(arm.items()))
        if ident in seen:
            continue
        seen.add(ident)
        try:
            prepare(plan.config(point, plan.spec.variants[0]))
        except ArmClacError as exc:
            where = ", ".join(f"{k} = {v!r}" for k, v in arm.items())
            raise type(exc)(f"{plan.spec.name}: {f'at {where}: ' if where else ''}{exc}") from None


def _seedable(plan: Plan, point: Point) -> bool:
    """Whether ``tune.seed_key`` takes every tune and test seed at ``point``.

    True without ``[tune]``.
    """
    tune = plan.spec.tune
    if tune is None:
        return True
    try:
        for seed in (*tune.tune_seeds, *tune.test_seeds):
            plan.config({**point, tune.seed_key: seed}, plan.spec.variants[0])
    except ConfigError:
        return False
    return True
