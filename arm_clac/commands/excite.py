"""``arm-clac excite MODEL``: design an identification-optimal excitation for an arm.

Designs (or reads from the cache) the ``excitation`` reference of
:mod:`arm_clac.reference.excitation` on MODEL and prints, over ``--duration`` seconds
sampled at ``--dt``, the condition number, ``log det(WᵀW/N)`` and rank of the stacked base
regressor W of the excitation and of the seeded ``sinusoids`` under the same ``[reference]``
bounds (same centre, margin, ``max_amplitude``, speed and acceleration bounds), and the base
parameters the excitation leaves poorly excited. ``--out traj.csv`` writes the trajectory
as the CSV ``reference.kind = "file"`` reads (a ``t`` column every :data:`CSV_STEP` s and
one column per joint, over ``--duration``).
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from arm_clac.commands._experiment import name_list
from arm_clac.config import check_choice, check_int_range
from arm_clac.errors import ConfigError

if TYPE_CHECKING:
    from arm_clac.reference import Reference

CSV_STEP = 0.01
"""Spacing [s] of the rows of ``--out`` (the file kind's quintic spline resamples them)."""

POORLY_EXCITED = 0.1
"""A base parameter whose column is within this sine of the others' span is listed."""


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register ``excite``."""
    p = sub.add_parser(
        "excite",
        help="design an identification-optimal Fourier excitation for an arm",
        description="Design the Fourier-series excitation whose stacked base regressor is "
        "best conditioned within the arm's bounds, compare it with the seeded sinusoids "
        "under the same bounds, and optionally write it as a CSV trajectory.",
    )
    p.add_argument("model", metavar="MODEL", help="URDF/MJCF file or shipped asset name")
    p.add_argument("--joints", help="comma-separated joints to control (default: all)")
    p.add_argument(
        "--friction", choices=("model", "ignore"), default="model",
        help="an MJCF's frictionloss: model it (Coulomb column) or drop it",
    )  # fmt: skip
    p.add_argument("--period", type=float, default=10.0, help="period T [s] (default 10)")
    p.add_argument("--harmonics", type=int, default=5, help="harmonics per joint (default 5)")
    p.add_argument("--seed", type=int, default=0, help="seed of the start (default 0)")
    p.add_argument("--criterion", default="cond", help="cond (default) or logdet")
    p.add_argument(
        "--evaluations", type=int, default=2000,
        help="most criterion evaluations of the search (default 2000)",
    )  # fmt: skip
    p.add_argument("--centre", help="comma-separated centre posture (default: home, else mid)")
    p.add_argument("--dt", type=float, default=0.001, help="control period [s] (default 0.001)")
    p.add_argument(
        "--duration", type=float, default=20.0,
        help="seconds compared and written to --out (default 20)",
    )  # fmt: skip
    p.add_argument("--out", type=Path, help="write the trajectory to this CSV file")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Design, compare, report and (with ``--out``) write the excitation."""
    check_choice("--criterion", args.criterion, ("cond", "logdet"))
    check_int_range("--seed", args.seed, 0)
    for flag, value in (("--dt", args.dt), ("--duration", args.duration)):
        if not (math.isfinite(value) and value > 0):
            raise ConfigError(f"{flag} must be a finite number > 0, got {value}")
    out: Path | None = args.out
    if out is not None:
        if out.suffix.lower() != ".csv":
            raise ConfigError(f"--out must name a .csv file, got {str(out)!r}")
        if out.exists() and not args.overwrite:
            raise ConfigError(f"--out {out} exists; pass --overwrite to replace it")
    centre = None
    if args.centre is not None:
        try:
            centre = tuple(float(x) for x in name_list("--centre", args.centre, "value"))
        except ValueError:
            raise ConfigError(
                f"--centre must be comma-separated numbers, got {args.centre!r}"
            ) from None
    # Heavy imports once the flags are known to be sound.
    from arm_clac.paths import resolve_model_path
    from arm_clac.reference import ReferenceConfig, SinusoidsConfig
    from arm_clac.reference.excitation import ExcitationConfig, designed
    from arm_clac.reference.excitation_design import stacked, summary
    from arm_clac.regressor import make_regressor
    from arm_clac.robot import load_robot
    from arm_clac.tuning import arm_info

    settings = ExcitationConfig(
        period=args.period, harmonics=args.harmonics, criterion=args.criterion,
        evaluations=args.evaluations, centre=centre,
    )  # fmt: skip
    joints = None if args.joints is None else name_list("--joints", args.joints, "joint")
    robot = load_robot(resolve_model_path(args.model), joints=joints, friction=args.friction)
    arm = arm_info(robot, args.dt, args.duration)
    common = ReferenceConfig(kind="excitation", seed=args.seed, kinds={"excitation": settings})
    result = designed(settings, common, arm)
    name = Path(args.model).name
    print(
        f"excitation of {name}: {arm.n} joints, period {settings.period:g} s, "
        f"{settings.harmonics} harmonics, seed {args.seed}, criterion {settings.criterion}"
    )
    where = f" ({result.file})" if result.file is not None else " (not cached: no writable folder)"
    if result.cached:
        print(f"design: read from the cache in {result.seconds:.3g} s{where}")
    else:
        print(f"design: {result.evaluations} evaluations in {result.seconds:.3g} s{where}")
    sinusoids = ReferenceConfig(
        kind="sinusoids",
        seed=args.seed,
        kinds={"sinusoids": SinusoidsConfig(max_amplitude=settings.max_amplitude,
                                            centre=tuple(float(x) for x in result.series.centre))},
    ).build(arm)  # fmt: skip
    regressor = make_regressor(robot, "base")
    times = np.arange(max(1, round(args.duration / args.dt))) * args.dt
    rows = {}
    for label, path in (("excitation", result.series), ("sinusoids", sinusoids)):
        rows[label] = summary(stacked(regressor.full, path, times), len(times))
    p = regressor.n_params
    short = " (less than one period: the design is for whole periods)"
    print(
        f"stacked base regressor W over {args.duration:g} s at dt = {args.dt:g} s "
        f"(p = {p}; sinusoids under the same bounds){short if args.duration < args.period else ''}:"
    )
    print(f"  {'':<11} {'cond W':>10} {'log det(WᵀW/N)':>15} {'rank':>8}")
    for label, s in rows.items():
        print(f"  {label:<11} {s.condition:>10.4g} {s.logdet:>15.4g} {s.rank:>5}/{p}")
    ratio = rows["sinusoids"].condition / rows["excitation"].condition
    print(f"  cond W {ratio:.3g}× lower than sinusoids'")
    ind = rows["excitation"].independence
    order = np.argsort(ind)
    poor = [int(i) for i in order if ind[i] < POORLY_EXCITED] or [int(i) for i in order[:3]]
    label = "poorly excited" if ind[poor[0]] < POORLY_EXCITED else "least excited (none poorly)"
    print(f"{label} base parameters (sine of the angle of its column to the others' span):")
    for i in poor:
        print(f"  {ind[i]:.3g}  {regressor.param_names[i]}")
    if out is not None:
        count = write_csv(out, result.series, arm.joint_names, args.duration)
        print(f"wrote {out} ({count} rows, t every {CSV_STEP:g} s up to {args.duration:g} s)")
    return 0


def write_csv(out: Path, path: Reference, joints: tuple[str, ...], duration: float) -> int:
    """Write ``path`` sampled every :data:`CSV_STEP` s over ``[0, duration]``; the row count.

    The file is written beside ``out`` and renamed into place (never half-written).
    """
    steps = math.ceil(duration / CSV_STEP - 1e-9)
    t = np.arange(steps + 1) * CSV_STEP
    q = path.evaluate_many(t)[0]
    lines = [",".join(("t", *joints))]
    lines += [",".join(f"{x:.17g}" for x in (t[k], *q[k])) for k in range(len(t))]
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=out.parent, suffix=".csv.tmp")
    try:
        with os.fdopen(fd, "w") as f:
            f.write("\n".join(lines) + "\n")
        os.replace(tmp, out)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return len(t)
