"""``arm-clac inspect MODEL``: load an arm into both engines and report what arm_clac sees.

Prints the joints (name, type, sampling range, armature, damping, dry friction, effort
limit), the sizes nq/nv, the parameter counts (standard, base and, for the paper's
two-link arm, paper), the measured agreement of Pinocchio and MuJoCo at load (max |Δτ|
against the tolerance), MuJoCo's dry friction against the Coulomb column by band of |q̇|,
what the loader changed in the file (notes), a hint where a URDF states no rotor inertia
(:func:`~arm_clac.robot.rotor.rotor_hint`), the regressor's cost per call (median of
timed batches) and the estimated size of the recording of ``arm-clac compare MODEL
--duration S`` (its default variants, ``output.signal_rate = "auto"``). ``--json`` prints
the same as one JSON object.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from arm_clac.commands._experiment import name_list
from arm_clac.commands.compare import DEFAULT_DURATION, default_config
from arm_clac.comparison import prepare
from arm_clac.comparison.config import with_overrides
from arm_clac.comparison.recording import recording_rate
from arm_clac.comparison.setup import load_arm
from arm_clac.config import check_positive
from arm_clac.errors import ConfigError
from arm_clac.outputs import jsonable
from arm_clac.paths import resolve_model_path
from arm_clac.regressor import Regressor, make_regressor
from arm_clac.robot.loading import FRICTION_CHOICES
from arm_clac.robot.rotor import rotor_hint

TIMING_BATCHES = 15
"""Timed batches per figure; the median batch is reported."""

TIMING_CALLS = 2000
"""Calls per timed batch."""


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``inspect`` on the CLI's subparsers."""
    p = sub.add_parser(
        "inspect",
        help="load an MJCF/URDF arm into MuJoCo and Pinocchio, check they agree, report sizes",
        description=__doc__.splitlines()[0],
    )
    p.add_argument("model", metavar="MODEL", help="MJCF/URDF file, or a shipped asset name")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument(
        "--joints", help="comma-separated joints to control (default: every non-mimic joint)"
    )
    p.add_argument(
        "--friction",
        choices=FRICTION_CHOICES,
        default="model",
        help="an MJCF's frictionloss: model it (Coulomb column) or drop it from the plant",
    )
    p.add_argument(
        "--rotor-inertia",
        type=float,
        metavar="KG_M2",
        help="least armature of every controlled joint, as compare --rotor-inertia "
        "(a model change, noted; default: the file's)",
    )
    p.add_argument(
        "--duration",
        type=float,
        default=DEFAULT_DURATION,
        help="simulated seconds of the compare run whose recording size is estimated "
        f"(default {DEFAULT_DURATION:g})",
    )
    p.set_defaults(func=run)


def regressor_cost_us(regressor: Regressor, *, full: bool = False, seed: int = 0) -> float:
    """Median wall time of one regressor call in [µs].

    Args:
        regressor: The regressor to time.
        full: Time :meth:`Regressor.full` (``v = q̇``) instead of ``Y(q, q̇, v, v̇)``.
        seed: Seed of the (fixed) random state the calls are made at.

    Returns:
        Median over :data:`TIMING_BATCHES` batches of :data:`TIMING_CALLS` calls.
    """
    q, qd, qdd = regressor.robot.sample_states(2, seed=seed)
    args = (q[0], qd[0], qdd[0]) if full else (q[0], qd[0], qd[1], qdd[0])
    call = regressor.full if full else regressor
    call(*args)  # warm up
    batches = []
    for _ in range(TIMING_BATCHES):
        start = time.perf_counter()
        for _ in range(TIMING_CALLS):
            call(*args)
        batches.append((time.perf_counter() - start) / TIMING_CALLS)
    return float(np.median(batches) * 1e6)


def recording_estimate(
    model: str, joint_names: tuple[str, ...], param_names: tuple[str, ...], duration: float
) -> dict[str, Any]:
    """The signal rate and estimated size of the recording of ``compare MODEL``."""
    config = with_overrides(default_config(model), **{"simulation.duration": duration})
    rate = recording_rate(config, joint_names, param_names)
    return {
        "duration": duration,
        "variants": list(config.variants),
        "signal_rate": rate.rate,
        "signal_stride": rate.stride,
        "estimated_bytes": rate.estimate,
        "full_rate_bytes": rate.full,
        "summary": rate.summary(),
    }


def inspect_model(
    model: str,
    joints: Sequence[str] | None = None,
    friction: str = "model",
    duration: float = DEFAULT_DURATION,
    rotor_inertia: float | None = None,
) -> dict[str, Any]:
    """Everything ``arm-clac inspect`` reports, as a JSON-ready mapping.

    Args:
        model: MJCF/URDF path or shipped asset name.
        joints: Joints to control (the rest locked, as in ``arm-clac compare --joints``);
            None: every non-mimic joint.
        friction: ``model`` or ``ignore`` an MJCF's dry friction (``load_robot``).
        duration: Simulated seconds of the compare run whose recording is estimated.
        rotor_inertia: ``robot.rotor_inertia`` [kg·m²] (None: the file's armature).

    Raises:
        ModelError: the model cannot be loaded or its engines disagree.
    """
    check_positive("--duration", duration)
    path = resolve_model_path(model)
    changes = {
        "robot.joints": joints,
        "robot.friction": friction,
        "robot.rotor_inertia": rotor_inertia,
    }
    config = with_overrides(default_config(model), **changes)
    robot = load_arm(config.robot, config.simulation.dt)  # as compare loads it
    regressors = {kind: make_regressor(robot, kind) for kind in ("standard", "base")}
    try:
        regressors["paper"] = make_regressor(robot, "paper")
    except ConfigError:
        pass  # not the paper's two-link arm
    cost = {kind: regressor_cost_us(reg) for kind, reg in regressors.items()}
    cost_full = {kind: regressor_cost_us(reg, full=True) for kind, reg in regressors.items()}
    default = "paper" if "paper" in regressors else "base"
    return {
        "model": str(path),
        "joints": list(robot.joint_names),
        "joint_types": list(robot.joint_types),
        "joint_ranges": robot.joint_ranges.tolist(),
        "nq": robot.nq,
        "nv": robot.nv,
        "gravity": robot.gravity.tolist(),
        "damping": robot.damping.tolist(),
        "armature": robot.armature.tolist(),
        "frictionloss": robot.frictionloss.tolist(),
        "effort_limits": robot.effort_limits.tolist(),
        "home": None if robot.home is None else robot.home.tolist(),
        "friction_mismatch": None if robot.friction is None else robot.friction.as_dict(),
        "model_notes": list(robot.notes),
        "rotor_hint": rotor_hint(robot, rotor_inertia),
        "n_params_standard": regressors["standard"].n_params,
        "n_params_base": regressors["base"].n_params,
        "n_params_paper": regressors["paper"].n_params if "paper" in regressors else None,
        "base_params": list(regressors["base"].param_names),
        "max_torque_mismatch": robot.max_torque_mismatch,
        "torque_scale": robot.torque_scale,
        "tolerance": robot.tolerance,
        "allowed_mismatch": robot.tolerance * robot.torque_scale,
        "regressor_kind": default,
        "regressor_us": cost[default],
        "regressor_full_us": cost_full[default],
        "regressor_us_by_kind": cost,
        "regressor_full_us_by_kind": cost_full,
        "recording": recording_estimate(
            model, robot.joint_names, tuple(regressors["base"].param_names), duration
        ),
        "tuning": derived_settings(model, robot.joint_names, friction, rotor_inertia),
    }


def derived_settings(
    model: str, joints: Sequence[str], friction: str, rotor_inertia: float | None = None
) -> dict[str, Any]:
    """What ``arm-clac compare MODEL`` derives (``tuning.auto``): gains, σ bounds, margins.

    ``{"refused": message}`` when no stable setting exists (or the reference cannot fit).
    """
    changes = {
        "robot.joints": list(joints),
        "robot.friction": friction,
        "robot.rotor_inertia": rotor_inertia,
    }
    try:
        setup = prepare(with_overrides(default_config(model), **changes))
    except ConfigError as exc:
        return {"refused": str(exc)}
    tuning = setup.tuning
    assert tuning is not None  # default_config sets tuning.auto
    return {**tuning.as_dict(), "reference_notes": list(setup.reference_notes)}


def run(args: argparse.Namespace) -> int:
    """Print the report of ``args.model`` (text, or JSON with ``--json``); return 0."""
    joints = None if args.joints is None else name_list("--joints", args.joints, "joint")
    report = inspect_model(args.model, joints, args.friction, args.duration, args.rotor_inertia)
    if args.json:
        print(json.dumps(jsonable(report), allow_nan=False))
        return 0
    print(f"model   {report['model']}")
    print(f"sizes   nq = {report['nq']}, nv = {report['nv']}")
    print(f"joints  {'':<18} {'type':<10} {'range':<18} armature  damping  friction  effort")
    rows = zip(
        report["joints"],
        report["joint_types"],
        report["joint_ranges"],
        report["armature"],
        report["damping"],
        report["frictionloss"],
        report["effort_limits"],
        strict=True,
    )
    for name, kind, (low, high), arm, damp, fric, effort in rows:
        span = f"[{low:+.4g}, {high:+.4g}]"
        print(
            f"  {name:<24} {kind:<10} {span:<18} {arm:8.4g} {damp:8.4g} {fric:9.4g}  "
            f"{'none' if effort == float('inf') else f'±{effort:g}'}"
        )
    if report["home"] is not None:
        print("home    " + ", ".join(f"{x:g}" for x in report["home"]) + " (keyframe)")
    paper = report["n_params_paper"]
    print(
        f"params  standard {report['n_params_standard']}, base {report['n_params_base']}"
        + (f", paper {paper}" if paper is not None else "")
    )
    for name in report["base_params"]:
        print(f"  base: {name}")
    print(
        f"agree   max |Δτ| = {report['max_torque_mismatch']:.3g} N·m "
        f"(tolerance {report['tolerance']:g} × {report['torque_scale']:.3g} N·m "
        f"= {report['allowed_mismatch']:.3g} N·m)"
    )
    _print_friction(report["friction_mismatch"])
    for note in report["model_notes"]:
        print(f"note    {note}")
    if report["rotor_hint"] is not None:
        print(f"hint    {report['rotor_hint']}")
    print("cost    µs per call (median)   Y(q,q̇,v,v̇)   Y(q,q̇,q̇,q̈)")
    for kind, us in report["regressor_us_by_kind"].items():
        full = report["regressor_full_us_by_kind"][kind]
        print(f"  {kind:<26} {us:10.2f}   {full:10.2f}")
    _print_tuning(report["tuning"])
    rec = report["recording"]
    print(
        f"record  compare --duration {rec['duration']:g} ({','.join(rec['variants'])}): "
        + rec["summary"].removeprefix("recording: ")
    )
    return 0


def _print_tuning(tuning: dict[str, Any]) -> None:
    """The settings compare derives and their predicted explicit steps (stable below 2)."""
    if "refused" in tuning:
        print(f"tuning  refused: {tuning['refused']}")
        return
    m = tuning["margins"]
    print(
        f"tuning  γ = {tuning['gamma']:.3g}, k_θ = {tuning['k_theta']:.3g}, σ = "
        f"[{tuning['sigma_min']:.3g}, {tuning['sigma_max']:.3g}], ω_c = {tuning['bandwidth']:.3g}"
        " rad/s, k_q = " + ", ".join(f"{k:.3g}" for k in tuning["k_q"])
    )
    if any(f < 1.0 for f in tuning["plant_scale"]):  # joints the plant-step check lowered
        print("        plant-step factors " + ", ".join(f"{f:.3g}" for f in tuning["plant_scale"]))
    print(
        f"margins explicit steps: plant {m['feedback_step']:.3g}, tracking "
        f"{m['tracking_step']:.3g}, composite {m['composite_step']:.3g} (stable below "
        f"{m['stability_limit']:g}); joint damping {m['damping_step']:.3g} per period"
        + (
            " (above 1: the sampled model does not hold, lower simulation.dt)"
            if m["damping_step"] > 1
            else ""
        )
    )
    for note in tuning["reference_notes"]:
        print(f"note    {note}")


def _print_friction(mismatch: dict[str, Any] | None) -> None:
    """The friction table: max |Δτ| of MuJoCo's frictionloss vs ``f_c tanh(q̇/v_s)`` by |q̇|."""
    if mismatch is None:
        return
    print(
        f"friction MuJoCo frictionloss vs f_c·tanh(q̇/{mismatch['coulomb_velocity']:g}), "
        f"{mismatch['states']} states: max |Δτ| by |q̇| band"
    )
    rows = zip(mismatch["bands"], mismatch["relative"], mismatch["absolute"], strict=True)
    for (low, high), rel, absolute in rows:
        band = f"[{low:g}, {'∞' if high is None else f'{high:g}'})"
        print(f"  |q̇| in {band:<14} {rel:7.3f}·f_c   {absolute:.3g} N·m")
