"""``file``: a recorded or planned trajectory, read from a CSV or NPZ file.

The CSV has a header row: ``t`` [s] and one column per controlled joint, named as the
joint [rad or m]; the NPZ has an array ``t`` and one array per joint name. The samples are
interpolated by a quintic B-spline (SciPy ``make_interp_spline``, ``k = 5``, C⁴), which is
evaluated at the control times, with its exact first and second derivatives.

Refused, with one line naming the file, the row (1-based, data rows) and the joint: ``t``
not strictly increasing; a NaN or inf; a missing or unknown joint column; a position
outside the joint range; a speed or acceleration of the spline above the bounds
(``[reference] velocity_fraction`` of the file's velocity limit, ``max_acceleration``);
fewer than 6 rows; a file that starts after 0 or ends before the run. Phases: one ``move``.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from arm_clac.errors import ConfigError
from arm_clac.reference.base import ArmInfo, bounds, register_reference, single_phase
from arm_clac.reference.task import Task

if TYPE_CHECKING:
    from arm_clac.reference.config import ReferenceConfig

CHECK_STEP = 1e-3
"""Spacing [s] (at most) of the times at which the spline's speed and acceleration are
checked against the bounds (also every sample time)."""


@dataclass(frozen=True)
class FileConfig:
    """``[reference.file]``.

    Attributes:
        path: The CSV (``.csv``) or NPZ (``.npz``) file; a relative path is relative to the
            experiment file's folder when it is read from one.
    """

    path: str = ""

    def __post_init__(self) -> None:
        if self.path and Path(self.path).suffix.lower() not in (".csv", ".npz"):
            raise ConfigError(f"reference.file.path must end in .csv or .npz, got {self.path!r}")


@dataclass(frozen=True)
class SplinePath:
    """A quintic spline through samples and its derivatives."""

    spline: Any
    velocity: Any
    acceleration: Any
    n: int

    def evaluate_many(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(T, n) q_r, q̇_r, q̈_r at each of ``times`` [s]."""
        t = np.asarray(times, dtype=float)
        return self.spline(t), self.velocity(t), self.acceleration(t)


def read_samples(path: Path, joints: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """``t`` (N,) and ``q`` (N, n) of the file, columns in the order of ``joints``."""
    name = path.name
    try:
        if path.suffix.lower() == ".npz":
            with np.load(path) as data:
                columns = {k: np.asarray(data[k], dtype=float).ravel() for k in data.files}
        else:
            with path.open(newline="") as f:
                rows = list(csv.reader(f))
            if not rows:
                raise ConfigError(f"{name}: empty file")
            header = [h.strip() for h in rows[0]]
            values = np.full((len(rows) - 1, len(header)), np.nan)
            for r, row in enumerate(rows[1:], start=1):
                if len(row) != len(header):
                    raise ConfigError(
                        f"{name}: row {r} has {len(row)} fields, the header {len(header)}"
                    )
                for c, text in enumerate(row):
                    try:
                        values[r - 1, c] = float(text)
                    except ValueError:
                        raise ConfigError(
                            f"{name}: row {r}, column {header[c]}: {text!r} is not a number"
                        ) from None
            columns = {h: values[:, c] for c, h in enumerate(header)}
    except OSError as exc:
        raise ConfigError(f"{name}: cannot read: {exc.strerror or exc}") from None
    except ValueError as exc:  # a malformed NPZ
        raise ConfigError(f"{name}: cannot read: {exc}") from None
    unknown = [c for c in columns if c != "t" and c not in joints]
    if unknown:
        raise ConfigError(
            f"{name}: header: column {unknown[0]!r} is not a controlled joint; "
            f"joints: {', '.join(joints)}"
        )
    for key in ("t", *joints):
        if key not in columns:
            raise ConfigError(f"{name}: header: no column {key!r} (a 't' column and one per joint)")
    t = columns["t"]
    q = np.stack([columns[j] for j in joints], axis=1)
    for label, arr in (("t", t[:, None]), *((j, q[:, [i]]) for i, j in enumerate(joints))):
        bad = np.flatnonzero(~np.isfinite(arr[:, 0]))
        if bad.size:
            what = "t" if label == "t" else f"joint {label}"
            raise ConfigError(f"{name}: row {bad[0] + 1}, {what}: {arr[bad[0], 0]} is not finite")
    return t, q


@register_reference("file", FileConfig, seeded=False)
def build(settings: FileConfig, common: ReferenceConfig, arm: ArmInfo) -> Task:
    """The spline through the file's samples (module docstring)."""
    from scipy.interpolate import make_interp_spline  # SciPy is slow to import

    if not settings.path:
        raise ConfigError("reference.file.path: name the CSV or NPZ file of the trajectory")
    path = Path(settings.path)
    name = path.name
    t, q = read_samples(path, arm.joint_names)
    if len(t) < 6:
        raise ConfigError(f"{name}: {len(t)} rows; a quintic spline needs at least 6")
    step = np.diff(t)
    if np.any(step <= 0):
        r = int(np.argmax(step <= 0)) + 2
        raise ConfigError(
            f"{name}: row {r}: t = {t[r - 1]:g} does not increase (t must increase strictly)"
        )
    if t[0] > 0:
        raise ConfigError(f"{name}: row 1: t = {t[0]:g} s; the file must start at or before 0")
    if t[-1] < arm.duration - 1e-9:
        raise ConfigError(
            f"{name}: row {len(t)}: ends at t = {t[-1]:g} s, shorter than the run "
            f"({arm.duration:g} s)"
        )
    low, high = arm.limits.low, arm.limits.high
    out = ~((q >= low) & (q <= high))
    if np.any(out):
        r, j = (int(x) for x in np.argwhere(out)[0])
        raise ConfigError(
            f"{name}: row {r + 1}, joint {arm.joint_names[j]}: q = {q[r, j]:g} outside its "
            f"range [{low[j]:g}, {high[j]:g}]"
        )
    spline = make_interp_spline(t, q, k=5)
    path_ = SplinePath(spline, spline.derivative(1), spline.derivative(2), arm.n)
    b = bounds(arm.limits, common, margin=0.0)
    stop = min(t[-1], arm.duration)
    check = np.union1d(t[t <= stop], np.linspace(0.0, stop, int(stop / CHECK_STEP) + 2))
    _, qd, qdd = path_.evaluate_many(check)
    for label, value, bound in (("speed", qd, b.velocity), ("acceleration", qdd, b.acceleration)):
        over = np.abs(value) > bound
        if np.any(over):
            k, j = (int(x) for x in np.argwhere(over)[0])
            r = int(np.clip(np.searchsorted(t, check[k]), 0, len(t) - 1)) + 1
            raise ConfigError(
                f"{name}: row {r}, joint {arm.joint_names[j]}: the {label} reaches "
                f"{abs(value[k, j]):.4g} at t = {check[k]:.4g} s, above its bound {bound[j]:.4g}"
            )
    return Task(path_, single_phase(arm.duration))
