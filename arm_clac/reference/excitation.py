"""``excitation``: a periodic Fourier series per joint designed to identify the whole base θ.

The path is a finite Fourier series per joint (:mod:`arm_clac.reference.fourier`; Swevers,
Ganseman, De Schutter, Van Brussel 1997) of period ``T`` and ``H`` harmonics about a centre
posture (the table's ``centre``, else the file's home keyframe, else mid-range). Its
coefficients minimise the condition number of the stacked base regressor over one period
(Gautier & Khalil 1992), or maximise ``log det`` (:mod:`arm_clac.reference.excitation_design`),
from a start drawn from ``[reference] seed``.

**Limits, by construction.** Every candidate is offset and scaled per joint so that, on a
grid over one period, ``|q − c| ≤ P``, ``|q̇| ≤ V`` and ``|q̈| ≤ A`` (the search is then
unconstrained); the result is scaled once more on a grid of step ``dt/4`` over one period,
so the bounds hold at every control sample of every period. The bounds are those of
``sinusoids`` under the same ``[reference]`` settings, each shrunk by its margin of this
table: ``P = (1 − position_margin)·min((1 − margin)·min(c − low, high − c), max_amplitude)``
(no cap on prismatic joints), ``V = (1 − velocity_margin)·velocity_fraction·v_max``
(``default_velocity`` where the file states none), ``A = (1 − acceleration_margin)·
max_acceleration``.

**Cache.** A design is stored in ``<cache dir>/excitation/<key>.json``
(:func:`arm_clac.jit.cache_dir`: ``$ARM_CLAC_CACHE_DIR`` …), keyed by a hash of the arm file's
content, the loaded dynamics (Pinocchio's inertias and joint placements, which a locked
posture changes), the joints, the bounds, dt, the settings, the seed, the package version
and the source of the design's modules.
Phases: one ``move``.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from arm_clac.config import check_choice, check_finite, check_int_range, check_positive
from arm_clac.errors import ConfigError
from arm_clac.reference.base import ArmInfo, bounds, register_reference, single_phase
from arm_clac.reference.excitation_design import CRITERIA, Progress, design
from arm_clac.reference.fourier import FourierSeries, Room, bounded_series, period_grid
from arm_clac.reference.sinusoids import excursion
from arm_clac.reference.task import Task

if TYPE_CHECKING:
    from arm_clac.reference.config import ReferenceConfig

DESIGN_SOURCES = hashlib.sha256(
    b"".join(
        (Path(__file__).parent / name).read_bytes()
        for name in ("fourier.py", "excitation_design.py", "excitation.py")
    )
).hexdigest()
"""Hash of the modules that compute a design (part of the cache key: a changed search is
never answered from the cache of the old one). Read once, at import."""

MIN_PERIOD_STEPS = 10
"""The period must span at least this many control periods dt."""

CHECK_REFINE = 4
"""The final scaling samples one period at ``dt / CHECK_REFINE``."""


@dataclass(frozen=True)
class ExcitationConfig:
    """``[reference.excitation]``.

    Attributes:
        period: Period T of the series [s] (at least 10 dt).
        harmonics: Harmonics H per joint (≥ 1).
        criterion: ``cond`` (κ of the stacked base regressor, minimised) or ``logdet``.
        evaluations: Most criterion evaluations the search may spend.
        max_amplitude: Largest excursion of a revolute joint [rad] (as ``sinusoids``').
        centre: Centre posture; None: the file's home keyframe, else mid-range.
        position_margin: Fraction of the position excursion bound kept free, in [0, 1).
        velocity_margin: Fraction of the speed bound kept free, in [0, 1).
        acceleration_margin: Fraction of the acceleration bound kept free, in [0, 1).
    """

    period: float = 10.0
    harmonics: int = 5
    criterion: str = "cond"
    evaluations: int = 2000
    max_amplitude: float = 0.8
    centre: tuple[float, ...] | None = None
    position_margin: float = 0.02
    velocity_margin: float = 0.02
    acceleration_margin: float = 0.02

    def __post_init__(self) -> None:
        where = "reference.excitation"
        check_positive(f"{where}.period", self.period)
        check_int_range(f"{where}.harmonics", self.harmonics, 1, 50)
        check_choice(f"{where}.criterion", self.criterion, CRITERIA)
        check_int_range(f"{where}.evaluations", self.evaluations, 1)
        check_positive(f"{where}.max_amplitude", self.max_amplitude)
        for name in ("position_margin", "velocity_margin", "acceleration_margin"):
            value = getattr(self, name)
            check_finite(f"{where}.{name}", value)
            if not 0.0 <= value < 1.0:
                raise ConfigError(f"{where}.{name} must be in [0, 1), got {value!r}")
        for i, value in enumerate(self.centre or ()):
            check_finite(f"{where}.centre[{i}]", value)


@dataclass(frozen=True)
class Designed:
    """A designed excitation and how it was obtained.

    Attributes:
        series: The path.
        value: Its criterion on the design grid (κ, or log det(WᵀW/N)).
        evaluations: Criterion evaluations the search spent (0 if never searched here).
        cached: True when read from the cache.
        file: The cache file (None when it could not be written).
        seconds: Wall time of the design or of the cache read [s].
        room: The bounds the series keeps to.
    """

    series: FourierSeries
    value: float
    evaluations: int
    cached: bool
    file: Path | None
    seconds: float
    room: Room


@register_reference("excitation", ExcitationConfig)
def build(settings: ExcitationConfig, common: ReferenceConfig, arm: ArmInfo) -> Task:
    """The designed Fourier excitation on ``arm`` (one ``move`` phase)."""
    return Task(designed(settings, common, arm).series, single_phase(arm.duration))


def room(
    settings: ExcitationConfig, common: ReferenceConfig, arm: ArmInfo
) -> tuple[np.ndarray, Room]:
    """The centre posture and the bounds of the series (module docstring).

    Raises:
        ConfigError: the centre leaves a joint no room (one line naming it).
    """
    centre = settings.centre
    if centre is None and arm.home is not None:
        centre = tuple(float(x) for x in arm.home)
    c, position = excursion(
        arm.limits, centre, common.margin, settings.max_amplitude, "reference.excitation.centre"
    )
    b = bounds(arm.limits, common)
    return c, Room(
        position=(1.0 - settings.position_margin) * position,
        velocity=(1.0 - settings.velocity_margin) * b.velocity,
        acceleration=(1.0 - settings.acceleration_margin) * b.acceleration,
    )


def designed(
    settings: ExcitationConfig,
    common: ReferenceConfig,
    arm: ArmInfo,
    progress: Progress | None = None,
) -> Designed:
    """The excitation of ``settings`` on ``arm``: from the cache, else designed and cached.

    Args:
        settings: ``[reference.excitation]``.
        common: ``[reference]`` (seed, margin, velocity and acceleration bounds).
        arm: The arm, with its loaded robot as ``dynamics``.
        progress: Called during a search; default: one line updated on stderr when it is a
            terminal.

    Raises:
        ConfigError: no dynamics in ``arm``, a period under 10 dt, or no room to move.
    """
    if arm.dynamics is None:
        raise ConfigError("reference.kind 'excitation' needs the arm's dynamics (a loaded robot)")
    if settings.period < MIN_PERIOD_STEPS * arm.dt - 1e-12:
        raise ConfigError(
            f"reference.excitation.period = {settings.period:g} s is shorter than "
            f"{MIN_PERIOD_STEPS} control periods ({MIN_PERIOD_STEPS} × dt = "
            f"{MIN_PERIOD_STEPS * arm.dt:g} s)"
        )
    centre, bound = room(settings, common, arm)
    start = time.perf_counter()
    file = _cache_file(_key(settings, common, arm, centre, bound))
    found = _read(file, arm.n, settings.harmonics)
    if found is not None:
        series, value = found
        return Designed(series, value, 0, True, file, time.perf_counter() - start, bound)
    from arm_clac.regressor import make_regressor  # Pinocchio and the compiled kernels

    regressor = make_regressor(arm.dynamics, "base")
    line = _StderrProgress(settings.criterion) if progress is None else None
    result = design(
        regressor.full,
        centre,
        bound,
        period=settings.period,
        harmonics=settings.harmonics,
        seed=common.seed,
        criterion=settings.criterion,
        evaluations=settings.evaluations,
        progress=progress if line is None else line,
    )
    if line is not None:
        line.close()
    fine = period_grid(settings.period, CHECK_REFINE * math.ceil(settings.period / arm.dt))
    s = result.series
    series = bounded_series(centre, s.sine, s.cosine, settings.period, bound, fine)
    written = _write(file, series, result.value)
    seconds = time.perf_counter() - start
    return Designed(series, result.value, result.evaluations, False, written, seconds, bound)


class _StderrProgress:
    """One line on stderr, updated at most every 0.2 s (silent when it is not a terminal)."""

    def __init__(self, criterion: str) -> None:
        self.criterion = criterion
        self.enabled = sys.stderr.isatty()
        self.last = 0.0
        self.shown = False

    def __call__(self, done: int, budget: int, best: float) -> None:
        now = time.monotonic()
        if not self.enabled or (now - self.last < 0.2 and done < budget):
            return
        self.last = now
        sys.stderr.write(
            f"\rexcitation design: {done}/{budget} evaluations, best {self.criterion} {best:.4g}   "
        )
        sys.stderr.flush()
        self.shown = True

    def close(self) -> None:
        """End the line (when one was shown)."""
        if self.shown:
            sys.stderr.write("\n")
            sys.stderr.flush()


def _key(
    settings: ExcitationConfig,
    common: ReferenceConfig,
    arm: ArmInfo,
    centre: np.ndarray,
    bound: Room,
) -> str:
    """Hash of what the design depends on (module docstring)."""
    from arm_clac import __version__

    robot = arm.dynamics
    h = hashlib.sha256()
    path = getattr(robot, "path", None)
    if path is not None and Path(path).is_file():
        h.update(Path(path).read_bytes())
    model = robot.pin_model
    for i in range(1, model.njoints):
        h.update(np.asarray(model.inertias[i].toDynamicParameters(), float).tobytes())
        h.update(np.asarray(model.jointPlacements[i].homogeneous, float).tobytes())
    for name in ("damping", "armature", "frictionloss"):
        h.update(np.asarray(getattr(robot, name, ()), float).tobytes())
    data = {
        "joints": list(arm.joint_names),
        "centre": centre.tolist(),
        "room": [bound.position.tolist(), bound.velocity.tolist(), bound.acceleration.tolist()],
        "dt": arm.dt,
        "settings": asdict(settings),
        "seed": common.seed,
        "version": __version__,
        "sources": DESIGN_SOURCES,
    }
    h.update(json.dumps(data, sort_keys=True).encode())
    return h.hexdigest()[:32]


def cache_folder() -> Path:
    """Folder of the cached designs: ``excitation/`` in :func:`arm_clac.jit.cache_dir`."""
    from arm_clac.jit import cache_dir

    return cache_dir() / "excitation"


def _cache_file(key: str) -> Path:
    return cache_folder() / f"{key}.json"


def _read(file: Path, n: int, harmonics: int) -> tuple[FourierSeries, float] | None:
    """The cached series and criterion, or None (missing or unreadable: designed again)."""
    try:
        data: dict[str, Any] = json.loads(file.read_text())
        series = FourierSeries(
            centre=np.array(data["centre"], dtype=float),
            offset=np.array(data["offset"], dtype=float),
            sine=np.array(data["sine"], dtype=float),
            cosine=np.array(data["cosine"], dtype=float),
            period=float(data["period"]),
        )
        value = float(data["value"])
    except (OSError, ValueError, KeyError, TypeError, ConfigError):
        return None
    if series.sine.shape != (n, harmonics) or series.centre.shape != (n,):
        return None
    return series, value


def _write(file: Path, series: FourierSeries, value: float) -> Path | None:
    """Store ``series`` atomically (write a temporary file, then rename); None if it fails."""
    data = {
        "centre": series.centre.tolist(),
        "offset": series.offset.tolist(),
        "sine": series.sine.tolist(),
        "cosine": series.cosine.tolist(),
        "period": series.period,
        "value": value,
    }
    try:
        file.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=file.parent, suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            json.dump(data, f)
        os.replace(tmp, file)
    except OSError:
        return None
    return file
