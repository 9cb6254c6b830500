"""The arms in 3-D: each run's arm side by side, and a camera framed on their reach.

Each run's arm is a line strip through the points its links join (joint anchors, then
the tool point), drawn in the run's colour. The arms are laid out on a grid in the
world's x–z plane, ``spacing`` apart (2.4 × the arm's reach, so no two can touch), and
the camera looks at the grid from −y (the plane a planar arm moves in), far enough that
every arm's reach fits in the view.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import rerun as rr

from arm_clac.errors import ConfigError
from arm_clac.recorder.timelines import period_ns, time_indexes


@dataclass(frozen=True)
class ArmGeometry:
    """The arm's pose over time, per run, as the points its links join.

    Attributes:
        points: Run name → (M, n_links + 1, 3) world positions [m] of the base joint,
            the following joints and the tool point, in chain order (the simulation takes
            them from MuJoCo's ``xanchor`` and the tool site, else the last body's
            ``xpos``). Rows with a non-finite entry (a diverged sample) are skipped.
        radius: Link radius [m] of the drawn segments.
        steps: Run name → (M,) control steps of the rows of ``points``; omitted (None or a
            missing run) means the rows are the samples of the run's trace (M = its length).
    """

    points: Mapping[str, np.ndarray]
    radius: float = 0.03
    steps: Mapping[str, np.ndarray] | None = None


@dataclass(frozen=True)
class ArmLayout:
    """Where each run's arm is drawn and where the 3-D camera looks from.

    Attributes:
        offsets: Run name → (3,) translation [m] of its arm.
        reach: The arm's reach [m] (longest base-to-point distance of any finite pose,
            at least the summed link lengths of the first pose).
        eye: Camera position [m].
        target: Point [m] the camera looks at (the centre of the arms' grid).
    """

    offsets: dict[str, np.ndarray]
    reach: float
    eye: tuple[float, float, float]
    target: tuple[float, float, float]


def arm_reach(points: Mapping[str, np.ndarray]) -> tuple[float, np.ndarray]:
    """The reach [m] of the arm and its base point, from the logged poses of every run."""
    reach, base = 0.0, np.zeros(3)
    for pts in points.values():
        pts = np.asarray(pts, dtype=np.float64)
        if pts.ndim != 3 or pts.shape[1] < 2 or pts.shape[2] != 3 or not pts.shape[0]:
            continue  # a wrong shape is refused by log_arm
        ok = np.all(np.isfinite(pts), axis=(1, 2))
        if not np.any(ok):
            continue
        good = pts[ok]
        base = good[0, 0]
        links = float(np.sum(np.linalg.norm(np.diff(good[0], axis=0), axis=1)))
        far = float(np.max(np.linalg.norm(good - good[:, :1], axis=2)))
        reach = max(reach, links, far)
    return (reach if reach > 0 else 1.0), base


def arm_layout(
    run_names: Sequence[str], points: Mapping[str, np.ndarray], offset: np.ndarray | None
) -> ArmLayout:
    """Side-by-side offsets of the arms (or ``i · offset`` when given) and the camera."""
    names = [n for n in run_names if n in points]
    reach, base = arm_reach({n: points[n] for n in names})
    if offset is not None:
        offsets = {n: i * np.asarray(offset, dtype=float) for i, n in enumerate(names)}
    else:
        cols = max(1, math.ceil(math.sqrt(len(names))))
        spacing = 2.4 * reach
        offsets = {
            n: np.array([(i % cols) * spacing, 0.0, -(i // cols) * spacing])
            for i, n in enumerate(names)
        }
    shifted = np.array([base + o for o in offsets.values()]) if offsets else base[None]
    lo, hi = shifted.min(axis=0) - reach, shifted.max(axis=0) + reach
    centre = (lo + hi) / 2.0
    size = float(max(hi[0] - lo[0], hi[2] - lo[2], hi[1] - lo[1]))
    dist = 0.95 * size
    eye = centre + np.array([0.25 * dist, -dist, 0.3 * dist])
    return ArmLayout(
        offsets=offsets,
        reach=reach,
        eye=(float(eye[0]), float(eye[1]), float(eye[2])),
        target=(float(centre[0]), float(centre[1]), float(centre[2])),
    )


def log_arm(
    rec: rr.RecordingStream,
    path: str,
    run: str,
    trace_step: np.ndarray,
    dt: float,
    arm: ArmGeometry,
    color: tuple[int, int, int],
    pose_rate: float,
    offset: np.ndarray,
) -> None:
    """One run's arm: its offset and style (static), then its poses at ``pose_rate``."""
    points = np.asarray(arm.points[run], dtype=np.float64)
    steps = arm.steps.get(run) if arm.steps is not None else None
    step = np.asarray(trace_step if steps is None else steps, dtype=np.int64)
    if points.ndim != 3 or points.shape[2] != 3 or points.shape[1] < 2:
        raise ConfigError(
            f"arm points of run {run!r} must be (M, n_links + 1 >= 2, 3), got {points.shape}"
        )
    if points.shape[0] != step.shape[0]:
        raise ConfigError(
            f"arm points of run {run!r} have {points.shape[0]} rows but {step.shape[0]} steps"
        )
    stride = max(1, round(1.0 / (pose_rate * dt)))
    keep = (step % stride) == 0
    if keep.size:
        keep[-1] = True
    keep &= np.all(np.isfinite(points), axis=(1, 2))
    rec.log(
        path,
        rr.Transform3D(translation=offset),
        rr.LineStrips3D.from_fields(radii=[arm.radius], colors=[color], labels=[run]),
        static=True,
        strict=True,
    )
    if np.any(keep):
        rec.send_columns(
            path,
            indexes=time_indexes(step[keep], period_ns(dt, run)),
            columns=rr.LineStrips3D.columns(strips=points[keep]),
            strict=True,
        )
