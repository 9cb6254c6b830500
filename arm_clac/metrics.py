"""The common metrics schema every experiment writes to ``metrics.json``.

Schema::

    {"experiment": str, "arm_clac_version": str, "dt": float, "duration": float,
     "runs": {NAME: RUN}}

with each RUN holding at least the keys of :class:`RunMetrics`. Fields that depend on the
wall clock are listed in :data:`WALL_CLOCK_FIELDS` (tests compare everything else).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from arm_clac import __version__
from arm_clac.outputs import write_json

WALL_CLOCK_FIELDS = ("wall_time", "real_time_factor")
"""Per-run keys whose values depend on the machine, not on the configuration."""


@dataclass(frozen=True)
class RunMetrics:
    """Summary of one closed-loop run (one variant, one case).

    Attributes:
        status: ``"ok"``, ``"diverged"`` or ``"failed"`` (its process died: no trace, the
            other fields NaN or empty).
        divergence_time: Simulated time [s] at which divergence was detected, else None.
        divergence_reason: Why the run was stopped (or failed), else None.
        rms_tracking_error: ``sqrt(mean_k ‖e_k‖²)`` over the whole run (units of the state).
        rms_tracking_error_last_half: The same over samples with ``t ≥ t_end / 2``.
        eigenvalue_max: ``max_t λ_max(W(t))``.
        eigenvalue_min_final: ``λ_min(W)`` at the end of the run.
        rank_final: ``rank W`` at the end (eigenvalues ≥ ε); None when the run has no W
            (a controller that reports none).
        theta_true: True parameter vector θ of the plant (at the end of the run).
        theta_hat_final: Estimate θ̂ at the end.
        parameter_error_final: ``‖θ − θ̂‖``.
        excited_parameter_error_final: ``‖Proj(θ − θ̂, R[W])‖`` with the final W (for a
            diverged run, the W of the step at which the divergence was detected).
        unexcited_parameter_error_final: ``‖Proj(θ − θ̂, N[W])‖`` with the final W.
        excited_theta_norm: ``‖Proj(θ, R[W])‖`` with the final W (scale for the above).
        wall_time: Wall-clock seconds spent in the loop.
        real_time_factor: Simulated seconds reached per wall second.
        extra: Experiment-specific additions (merged into the run's JSON object).
    """

    status: Literal["ok", "diverged", "failed"]
    divergence_time: float | None
    divergence_reason: str | None
    rms_tracking_error: float
    rms_tracking_error_last_half: float
    eigenvalue_max: float
    eigenvalue_min_final: float
    rank_final: int | None
    theta_true: list[float]
    theta_hat_final: list[float]
    parameter_error_final: float
    excited_parameter_error_final: float
    unexcited_parameter_error_final: float
    excited_theta_norm: float
    wall_time: float
    real_time_factor: float
    extra: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def failed(cls, reason: str) -> RunMetrics:
        """A run that produced nothing (its worker died): the status and ``reason``."""
        nan = float("nan")
        return cls("failed", None, reason, nan, nan, nan, nan, 0, [], [], nan, nan, nan, nan,
                   nan, nan)  # fmt: skip

    @classmethod
    def from_dict(cls, run: dict[str, Any]) -> RunMetrics:
        """A run's JSON object back as RunMetrics (keys that are not fields go to ``extra``)."""
        names = {f.name for f in dataclasses.fields(cls)} - {"extra"}
        fields = {k: v for k, v in run.items() if k in names}
        return cls(**fields, extra={k: v for k, v in run.items() if k not in names})

    def to_dict(self) -> dict[str, Any]:
        """The run's JSON object (``extra`` merged in at the top level)."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "extra"}
        d.update(self.extra)
        return d


def rms_norm(error: np.ndarray) -> float:
    """``sqrt(mean_k ‖e_k‖²)`` of an (N, n) error history; NaN for N = 0."""
    e = np.asarray(error, dtype=float).reshape(len(error), -1)
    if e.shape[0] == 0:
        return float("nan")
    return float(np.sqrt(np.mean(np.sum(e * e, axis=1))))


def rank_of(eigenvalues: np.ndarray, threshold: float) -> int | None:
    """``rank W``: the eigenvalues ``≥ threshold`` (ε); None when W is undefined (NaN)."""
    lam = np.asarray(eigenvalues, dtype=float)
    return int(np.sum(lam >= threshold)) if np.isfinite(lam).all() else None


def subspace_split(
    vector: np.ndarray, excitation_matrix: np.ndarray, threshold: float
) -> tuple[np.ndarray, np.ndarray]:
    """Split ``vector`` into its projections on R[W] and N[W].

    The null space is spanned by the eigenvectors of the symmetric W with ``λ < threshold``
    (the paper's "threshold of effective excitation richness" ε).

    Returns:
        ``(excited, unexcited)``, both of the shape of ``vector``, summing to it.
    """
    lam, vecs = np.linalg.eigh(0.5 * (excitation_matrix + excitation_matrix.T))
    null = vecs[:, lam < threshold]
    unexcited = null @ (null.T @ vector)
    return vector - unexcited, unexcited


def summarize_run(
    *,
    time: np.ndarray,
    tracking_error: np.ndarray,
    eigenvalues: np.ndarray,
    excitation_matrix_final: np.ndarray,
    theta_true: np.ndarray,
    theta_hat_final: np.ndarray,
    threshold: float,
    wall_time: float,
    divergence_time: float | None = None,
    divergence_reason: str | None = None,
    extra: dict[str, Any] | None = None,
) -> RunMetrics:
    """Compute the common metrics of one run from its recorded arrays.

    Args:
        time: (N,) sample times [s] of the samples actually reached.
        tracking_error: (N, n) tracking error e at those times.
        eigenvalues: (N, p) eigenvalues of W at those times (ascending).
        excitation_matrix_final: (p, p) W at the last sample.
        theta_true: (p,) true θ at the end of the run.
        theta_hat_final: (p,) θ̂ at the last sample.
        threshold: ε, rank threshold on the eigenvalues of W.
        wall_time: Wall-clock seconds of the loop.
        divergence_time: Time [s] of the detected divergence, or None.
        divergence_reason: Short text, or None.
        extra: Experiment-specific keys.
    """
    t = np.asarray(time, dtype=float)
    n = len(t)
    t_end = float(t[-1]) if n else 0.0
    half = t >= 0.5 * t_end
    lam_final = np.asarray(eigenvalues[-1]) if n else np.zeros(len(theta_true))
    err = np.asarray(theta_true, dtype=float) - np.asarray(theta_hat_final, dtype=float)
    if np.all(np.isfinite(err)) and np.all(np.isfinite(excitation_matrix_final)):
        excited, unexcited = subspace_split(err, excitation_matrix_final, threshold)
        theta_e, _ = subspace_split(
            np.asarray(theta_true, float), excitation_matrix_final, threshold
        )
        e_norm, u_norm, th_e = (float(np.linalg.norm(v)) for v in (excited, unexcited, theta_e))
    else:
        e_norm = u_norm = th_e = float("nan")
    eig = np.asarray(eigenvalues, dtype=float)
    finite_eig = eig[np.isfinite(eig)] if n else np.array([])
    return RunMetrics(
        status="diverged" if divergence_time is not None else "ok",
        divergence_time=divergence_time,
        divergence_reason=divergence_reason,
        rms_tracking_error=rms_norm(tracking_error),
        rms_tracking_error_last_half=rms_norm(np.asarray(tracking_error)[half]),
        eigenvalue_max=float(finite_eig.max()) if finite_eig.size else float("nan"),
        eigenvalue_min_final=float(lam_final.min()) if lam_final.size else float("nan"),
        rank_final=rank_of(lam_final, threshold),
        theta_true=[float(x) for x in theta_true],
        theta_hat_final=[float(x) for x in theta_hat_final],
        parameter_error_final=float(np.linalg.norm(err)),
        excited_parameter_error_final=e_norm,
        unexcited_parameter_error_final=u_norm,
        excited_theta_norm=th_e,
        wall_time=float(wall_time),
        real_time_factor=float(t_end / wall_time) if wall_time > 0 else float("nan"),
        extra=dict(extra or {}),
    )


def write_metrics(
    path: Path,
    *,
    experiment: str,
    dt: float,
    duration: float,
    runs: dict[str, RunMetrics],
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Write ``metrics.json`` in the common schema and return the written object."""
    data: dict[str, Any] = {
        "experiment": experiment,
        "arm_clac_version": __version__,
        "dt": float(dt),
        "duration": float(duration),
        **(extra or {}),
        "runs": {name: run.to_dict() for name, run in runs.items()},
    }
    write_json(path, data)
    return data


def _number(value: float | None, width: int, spec: str) -> str:
    """``value`` formatted right-aligned in ``width``; ``—`` when undefined (None or NaN)."""
    if value is None or value != value:
        return f"{'—':>{width}}"
    return f"{value:>{width}{spec}}"


def format_table(runs: dict[str, RunMetrics]) -> str:
    """A plain-text summary table of the runs, for stdout (``—``: undefined, e.g. no W)."""
    w = max([10, *(len(name) for name in runs)])  # the run names' column
    header = (
        f"{'run':<{w}} {'status':<9} {'t_div[s]':>8} {'rms e':>10} {'rms e 2nd½':>11} "
        f"{'λmax(W)':>10} {'λmin end':>10} {'rank':>4} {'‖θ̃‖':>9} {'‖θ̃_e‖':>9} {'RTF':>7}"
    )
    lines = [header, "-" * len(header)]
    for name, r in runs.items():
        if r.status == "failed":
            lines.append(f"{name:<{w}} {r.status:<9} {r.divergence_reason}")
            continue
        tdiv = f"{r.divergence_time:.3f}" if r.divergence_time is not None else "-"
        lines.append(
            f"{name:<{w}} {r.status:<9} {tdiv:>8} {r.rms_tracking_error:>10.3g} "
            f"{r.rms_tracking_error_last_half:>11.3g} {_number(r.eigenvalue_max, 10, '.4g')} "
            f"{_number(r.eigenvalue_min_final, 10, '.4g')} {_number(r.rank_final, 4, 'd')} "
            f"{r.parameter_error_final:>9.3g} {_number(r.excited_parameter_error_final, 9, '.3g')} "
            f"{r.real_time_factor:>7.1f}"
        )
    return "\n".join(lines)
