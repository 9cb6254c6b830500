"""The payload scenario: the plant's end link gains a rigid payload during the run.

:class:`PayloadConfig`: at ``time``, a payload of a mass, offset and diagonal inertia. The
composed plant is built with :mod:`dm_control.mjcf` from the robot's MJCF
(:func:`compose_payload`; the asset file is only read), loaded into MuJoCo *and* Pinocchio
by :func:`arm_clac.robot.load_robot` (which checks that they agree), and the true θ after
the switch is the composed Pinocchio model's, mapped into the controller's
parameterisation. The controller keeps the nominal model: only its estimate can follow.
:func:`payload_recovery` computes the payload metrics from a trace.
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from arm_clac.config import check_finite, check_nonnegative, check_positive
from arm_clac.errors import ConfigError, ModelError
from arm_clac.metrics import rms_norm
from arm_clac.trace import Trace

if TYPE_CHECKING:
    from arm_clac.regressor import Regressor
    from arm_clac.robot import RobotModel

PAYLOAD_MODEL = "arm_clac_payload"
"""Model name of the attached payload (its bodies are ``arm_clac_payload/...``)."""

PAYLOAD_SITE = "arm_clac_payload_mount"
"""Name of the site on the end link the payload is attached at."""


@dataclass(frozen=True)
class PayloadConfig:
    """A rigid payload the plant's end link gains at ``time`` (the controller is not told).

    Attributes:
        time: Switch time t_s [s]: the plant is the composed one from this control sample
            on. Must lie inside the run (``0 < t_s < duration``).
        mass: Payload mass [kg] (≥ 0; 0 gives a plant identical to the nominal one).
        offset: Payload centre of mass in the end body's frame [m] (e.g. the tip of the
            link, ``[0.8, 0, 0]`` for the two-link arm).
        inertia: Principal moments about the payload's centre of mass, axes of the end
            body's frame [kg·m²] (≥ 0, triangle inequality; 0: a point mass).
        body: MJCF body the payload is attached to; ``""``: the body of the last joint.
        recovery_threshold: Threshold on ``‖θ̃_e‖`` (θ − θ̂ projected on R[W]), in units
            of θ: the recovery time is measured against it (:func:`payload_recovery`).
        window: Length [s] of the windows of the before/after tracking errors.
    """

    time: float
    mass: float
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[float, float, float] = (0.0, 0.0, 0.0)
    body: str = ""
    recovery_threshold: float = 0.05
    window: float = 5.0

    def __post_init__(self) -> None:
        check_positive("scenario.payload.time", self.time)
        check_nonnegative("scenario.payload.mass", self.mass)
        for i, x in enumerate(self.offset):
            check_finite(f"scenario.payload.offset[{i}]", x)
        for i, x in enumerate(self.inertia):
            check_nonnegative(f"scenario.payload.inertia[{i}]", x)
        a, b, c = sorted(self.inertia)
        if a + b < c * (1.0 - 1e-12):
            raise ConfigError(
                "scenario.payload.inertia must satisfy the triangle inequality (each moment "
                f"<= the sum of the other two), got {list(self.inertia)}"
            )
        check_positive("scenario.payload.recovery_threshold", self.recovery_threshold)
        check_positive("scenario.payload.window", self.window)


# -- plant composition ------------------------------------------------------------------


def end_body_name(robot: RobotModel) -> str:
    """Name of the MuJoCo body carrying the robot's last joint (the default payload body)."""
    m = robot.mj_model
    jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, robot.joint_names[-1])
    return mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.jnt_bodyid[jid])) or ""


def compose_payload(model_path: Path, payload: PayloadConfig, body: str) -> tuple[str, dict]:
    """The robot's MJCF with the payload attached to ``body``, via :mod:`dm_control.mjcf`.

    A site ``arm_clac_payload_mount`` at ``payload.offset`` is added to ``body`` and a
    one-body payload model (``<inertial>`` with the mass and ``diaginertia``, a massless
    marker sphere without contacts) is attached to it with ``site.attach``; MuJoCo and
    Pinocchio both weld a joint-less child body to its parent. The file at ``model_path``
    is only read.

    Args:
        model_path: The robot's MJCF file.
        payload: The payload.
        body: Name of the body that carries it.

    Returns:
        The composed MJCF as an XML string and its assets (``{file name: bytes}``, from
        ``get_assets``) to write beside it.

    Raises:
        ConfigError: ``body`` is not a body of the model.
        ModelError: dm_control cannot parse the file.
    """
    # dm_control picks an OpenGL backend on import (and glfw warns without a display);
    # composing MJCF never renders, so default to no renderer unless the user chose one.
    os.environ.setdefault("MUJOCO_GL", "disable")
    from dm_control import mjcf  # import here: dm_control is slow to import

    try:
        arm = mjcf.from_path(str(model_path))
    except Exception as exc:  # dm_control raises ValueError/KeyError/lxml errors
        text = " ".join(str(exc).split()) or type(exc).__name__
        raise ModelError(f"{model_path}: dm_control.mjcf cannot parse the MJCF: {text}") from None
    target = arm.find("body", body)
    if target is None:
        names = sorted(b.name for b in arm.find_all("body") if b.name)
        raise ConfigError(
            f"scenario.payload.body {body!r} is not a body of {model_path.name}; "
            f"bodies: {', '.join(names)}"
        )
    mount = target.add("site", name=PAYLOAD_SITE, pos=list(payload.offset), size=[0.01])
    load = mjcf.RootElement(model=PAYLOAD_MODEL)
    mass = load.worldbody.add("body", name="mass")
    if payload.mass > 0:
        mass.add(
            "inertial", pos=[0.0, 0.0, 0.0], mass=payload.mass, diaginertia=list(payload.inertia)
        )
    mass.add(
        "geom",
        type="sphere",
        size=[0.03],
        density=0,
        contype=0,
        conaffinity=0,
        rgba=[0.85, 0.1, 0.1, 1.0],
    )
    mount.attach(load)
    return arm.to_xml_string(), arm.get_assets()


def load_composed_robot(robot: RobotModel, payload: PayloadConfig) -> RobotModel:
    """Compose the payload onto ``robot``'s MJCF and load the result into both engines.

    The composed MJCF is written to a temporary folder (never beside the asset) and read
    by :func:`arm_clac.robot.load_robot`, which checks MuJoCo against Pinocchio on it.

    Raises:
        ConfigError: the robot was not loaded from an MJCF file, or a bad payload body.
        ModelError: the composed model cannot be loaded.
    """
    from arm_clac.robot import load_robot

    path = robot.path
    if path is None or _root_tag(path) != "mujoco":
        raise ConfigError(
            f"scenario.payload needs an MJCF robot.model (composed with dm_control.mjcf); "
            f"{path.name if path else 'the robot'} is not MJCF — convert the URDF to MJCF "
            "first (e.g. mujoco.MjSpec.from_file(urdf).to_xml())"
        )
    body = payload.body or end_body_name(robot)
    xml, assets = compose_payload(path, payload, body)
    with tempfile.TemporaryDirectory(prefix="arm_clac_payload_") as tmp:
        folder = Path(tmp)
        for name, data in assets.items():
            (folder / name).write_bytes(data)
        composed = folder / f"{path.stem}_payload.xml"
        composed.write_text(xml)
        joints = robot.joint_names
        loaded = load_robot(
            composed,
            joints=joints,
            tolerance=robot.tolerance,
            friction="model" if robot.frictionloss.any() else "ignore",
            coulomb_velocity=robot.coulomb_velocity,
            self_collision=not robot.mj_model.opt.disableflags
            & int(mujoco.mjtDisableBit.mjDSBL_CONTACT),
            armature=[
                (
                    dict(zip(joints, robot.armature.tolist(), strict=True)),
                    "the armature of the arm without the payload",
                )
            ],
        )
    if loaded.joint_names != robot.joint_names:
        raise ModelError(
            f"{path.name}: the composed model's joints {loaded.joint_names} differ from "
            f"{robot.joint_names}"
        )
    return loaded


def _root_tag(path: Path) -> str:
    import xml.etree.ElementTree as ET

    try:
        return ET.parse(path).getroot().tag
    except (ET.ParseError, OSError):
        return ""


def composed_theta(regressor: Regressor, composed: RobotModel) -> np.ndarray:
    """True θ of the composed plant in the controller's parameterisation.

    Pinocchio's standard parameters of the composed model (``toDynamicParameters`` per
    joint, the payload merged into its body; damping unchanged), mapped by the nominal
    regressor's ``standard_map`` (in its units when it is rescaled). For the ``paper``
    parameterisation the composed model must still fit it (the regressor built on it
    checks; an offset off the link line does not).

    Raises:
        ConfigError: the composed plant cannot be written in the regressor's parameterisation.
    """
    try:
        check = type(regressor)(composed)
        if np.any(regressor.parameter_scale != 1.0):
            check.rescale(regressor.parameter_scale)
    except ConfigError as exc:
        raise ConfigError(f"scenario.payload: {exc}") from None
    if check.standard_map.shape != regressor.standard_map.shape or not np.allclose(
        check.standard_map, regressor.standard_map, rtol=0.0, atol=1e-12
    ):
        raise ModelError("scenario.payload: the composed plant's parameterisation differs")
    return np.array(check.theta_true, dtype=float)


# -- runtime switch ----------------------------------------------------------------------


@dataclass(frozen=True)
class PlantSwitch:
    """Replace the plant at the start of control step ``step`` (same joints, same layout).

    Attributes:
        step: Control step k_s = round(t_s/dt) whose sample is the first on the new plant.
        model: The composed plant's MuJoCo model (copied by the loop).
        theta_true: (p,) the true θ from step ``step`` on.
        time: t_s [s] (for the event).
    """

    step: int
    model: mujoco.MjModel
    theta_true: np.ndarray
    time: float


# -- metrics -----------------------------------------------------------------------------


def payload_recovery(
    trace: Trace,
    payload: PayloadConfig,
    diverged: bool,
) -> dict[str, Any]:
    """Recovery of one run after the payload switch at ``t_s``.

    With ``ε_k = ‖θ̃_e(t_k)‖`` (the recorded excited error ``param_error[:, 0]``:
    ``θ − θ̂`` projected on R[W(t_k)], with the true θ of the plant at ``t_k``):

    * ``excited_parameter_error_before``: ``ε`` at the last sample before ``t_s``;
    * ``excited_parameter_error_peak_after``: ``max ε`` over ``t ≥ t_s``;
    * ``recovery_time``: ``t_r − t_s`` [s], where ``t_r`` is the first sample time after
      which ``ε`` stays ``≤`` the threshold until the end of the run (``0`` if it never
      exceeds it after ``t_s``); None if ``ε`` is above it at the last sample or the run
      diverged (never recovered);
    * ``rms_tracking_error_before``: RMS of ``‖e‖`` over ``[t_s − w, t_s)``;
      ``rms_tracking_error_after``: over ``[t_s, t_s + w)``;
      ``rms_tracking_error_final``: over the last ``w`` seconds (``w``: ``window``).

    Returns:
        The metrics (JSON-ready).
    """
    t = trace.time
    ks = round(payload.time / trace.dt)
    eps = trace["param_error"][:, 0]
    err = trace["error"]
    n = len(t)
    w = payload.window
    reached = n > ks
    out: dict[str, Any] = {
        "switch_time": payload.time,
        "recovery_threshold": payload.recovery_threshold,
        "window": w,
        "excited_parameter_error_before": float(eps[ks - 1]) if 0 < ks <= n else None,
        "excited_parameter_error_peak_after": float(np.max(eps[ks:])) if reached else None,
        "recovery_time": None,
        "rms_tracking_error_before": _rms_between(t, err, payload.time - w, payload.time),
        "rms_tracking_error_after": _rms_between(t, err, payload.time, payload.time + w)
        if reached
        else None,
        "rms_tracking_error_final": _rms_between(t, err, t[-1] - w, math.inf) if reached else None,
    }
    if reached and not diverged:
        above = np.flatnonzero(~(eps[ks:] <= payload.recovery_threshold))
        if above.size == 0:
            out["recovery_time"] = 0.0
        elif ks + int(above[-1]) < n - 1:
            out["recovery_time"] = float(t[ks + int(above[-1]) + 1] - payload.time)
    return out


def _rms_between(t: np.ndarray, e: np.ndarray, start: float, stop: float) -> float | None:
    sel = (t >= start - 1e-12) & (t < stop - 1e-12)
    return rms_norm(e[sel]) if np.any(sel) else None
