"""Per-phase metrics of a run, and how much its task can teach (``metrics.json`` ``phases``).

From a run's trace at full rate and its reference's phases
(:class:`~arm_clac.reference.base.Phase`):

* per phase kind, the RMS of ``‖e‖`` over that kind's samples [rad];
* over each still phase (``dwell``, ``hold``), the change of ``‖θ̃_e‖`` (θ − θ̂ projected on
  R[W], the recorded ``param_error[:, 0]``) from its first to its last sample: does the
  memory keep what it learnt when the excitation stops? (``> 0``: it lost some);
* at the end of each phase, rank W and ``λ_min(W)``.

For the task as a whole, :func:`task_excitation` integrates ``G = ∫ Φ_f Φ_fᵀ dt`` along the
reference tracked exactly (``Φ_f``: the regressor ``Y(q_r, q̇_r, q̇_r, q̈_r)ᵀ`` through the
controller's filter ``a/(s+a)``, as the tuning probe does) and reports its numerical rank
(singular values above ``ε``) and condition number ``λ_max/λ_min`` over that rank.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from arm_clac.metrics import rank_of, rms_norm
from arm_clac.reference.base import PHASE_KINDS, STILL_KINDS, Phase
from arm_clac.trace import SignalSpec, Trace

if TYPE_CHECKING:
    from arm_clac.reference import Reference
    from arm_clac.regressor import Regressor


def phase_metrics(trace: Trace, phases: Sequence[Phase], threshold: float) -> dict[str, Any]:
    """The ``phases`` block of a run (module docstring); phases after the run's end skipped.

    Args:
        trace: The run's trace (``error``, ``param_error``, ``eigenvalues``).
        phases: The reference's phases.
        threshold: ε (eigenvalues ``≥ ε`` count in rank W).
    """
    t, err = trace.time, trace["error"]
    eps = trace["param_error"][:, 0]
    lam = trace["eigenvalues"]
    dt = trace.dt
    by_kind: dict[str, Any] = {}
    intervals: list[dict[str, Any]] = []
    for kind in dict.fromkeys(p.kind for p in phases):
        sel = np.zeros(len(t), dtype=bool)
        for p in phases:
            if p.kind == kind:
                sel |= (t >= p.start - 1e-12) & (t < p.stop - 1e-12)
        if np.any(sel):
            by_kind[kind] = {
                "rms_tracking_error": rms_norm(err[sel]),
                "duration": float(np.sum(sel) * dt),
            }
    changes: list[float] = []
    for p in phases:
        first = int(np.searchsorted(t, p.start - 1e-9))
        if first >= len(t):
            break
        last = min(int(np.searchsorted(t, p.stop - 1e-9)), len(t) - 1)
        row: dict[str, Any] = {"kind": p.kind, "start": p.start, "stop": p.stop}
        row["rank_end"] = rank_of(lam[last], threshold)  # None: no W
        row["eigenvalue_min_end"] = float(np.min(lam[last]))
        if p.kind in STILL_KINDS:
            row["excited_parameter_error_change"] = float(eps[last] - eps[first])
            changes.append(row["excited_parameter_error_change"])
        intervals.append(row)
    out: dict[str, Any] = {"kinds": by_kind, "intervals": intervals}
    if changes:
        out["still"] = {
            "excited_parameter_error_change_max": float(np.max(changes)),  # NaN: no W
            "excited_parameter_error_change_mean": float(np.mean(changes)),
        }
    return out


def task_excitation(
    regressor: Regressor,
    reference: Reference,
    dt: float,
    duration: float,
    filter_bandwidth: float,
    threshold: float,
) -> dict[str, Any]:
    """Numerical rank and condition of ``G = ∫ Φ_f Φ_fᵀ dt`` along ``reference``.

    Returns:
        ``rank`` (eigenvalues of G ``≥ threshold``), ``condition`` (``λ_max/λ_min`` over
        those; None at rank 0), ``eigenvalue_max`` and ``parameters`` (p).
    """
    from arm_clac.probe import filtered_gram

    steps = max(1, round(duration / dt))
    gram = filtered_gram(regressor, reference, dt, steps, filter_bandwidth)[0] * dt
    lam = np.linalg.eigvalsh(gram)
    kept = lam[lam >= threshold]
    return {
        "rank": int(kept.size),
        "parameters": int(gram.shape[0]),
        "condition": float(kept[-1] / kept[0]) if kept.size else None,
        "eigenvalue_max": float(lam[-1]),
    }


def phases_markdown(runs: Mapping[str, Mapping[str, Any]]) -> str:
    """The overview's per-phase table, one row per run (variant → its ``phases`` block).

    Columns: RMS ‖e‖ per phase kind, the largest change of ‖θ̃_e‖ over a still phase, and
    rank W at the end.
    """
    kinds = list(dict.fromkeys(k for block in runs.values() for k in block.get("kinds", {})))
    head = [f"rms e {k}" for k in kinds] + ["max Δ‖θ̃_e‖ still", "rank W end"]
    lines = ["### Phases", "", "| run | " + " | ".join(head) + " |", "|---" * (len(head) + 1) + "|"]
    for run, block in runs.items():
        cells = [_cell(block.get("kinds", {}).get(k, {}).get("rms_tracking_error")) for k in kinds]
        cells.append(_cell(block.get("still", {}).get("excited_parameter_error_change_max")))
        ends = block.get("intervals", [])
        rank = ends[-1]["rank_end"] if ends else None
        cells.append("–" if rank is None else str(rank))
        lines.append(f"| {run} | " + " | ".join(cells) + " |")
    task = next((b["task"] for b in runs.values() if "task" in b), None)
    if task is not None:
        cond = task["condition"]
        lines += [
            "",
            f"The task excites rank {task['rank']} of {task['parameters']} directions of "
            f"∫Φ_fΦ_fᵀ (condition {cond:.3g})."
            if cond is not None
            else "The task excites nothing.",
        ]
    return "\n".join(lines)


def _cell(value: float | None) -> str:
    return "–" if value is None or value != value else f"{value:.3g}"


PHASE_SPEC = SignalSpec(
    "phase", ("phase",), "", "phase: " + ", ".join(f"{i} {k}" for i, k in enumerate(PHASE_KINDS))
)
"""The recording's phase lane: the index in :data:`PHASE_KINDS` of each sample's phase."""


def with_phase_lane(trace: Trace, phases: Sequence[Phase]) -> Trace:
    """``trace`` with the phase lane :data:`PHASE_SPEC` (unchanged for a one-kind task)."""
    if len({p.kind for p in phases}) < 2:
        return trace
    lane = np.zeros((len(trace.time), 1))
    for p in phases:
        sel = (trace.time >= p.start - 1e-12) & (trace.time < p.stop - 1e-12)
        lane[sel, 0] = PHASE_KINDS.index(p.kind)
    lane.flags.writeable = False
    signals = {**trace.signals, PHASE_SPEC.name: lane}
    return replace(trace, signals=signals, specs={**trace.specs, PHASE_SPEC.name: PHASE_SPEC})
