"""Scenarios that test what forgetting is for: a payload change, sensor noise, torque disturbances.

Forgetting exists so an adaptive controller can track parameters that change and stay sane
when its data are impure. A ``[scenario]`` table in an arm comparison's config adds any of:

* **payload** (:class:`PayloadConfig`): at ``time`` the plant's end link gains a rigid
  payload (mass, offset, diagonal inertia). The composed plant is built with
  :mod:`dm_control.mjcf` from the robot's MJCF (:func:`compose_payload`; the asset file is
  only read), loaded into MuJoCo *and* Pinocchio by :func:`arm_clac.robot.load_robot`
  (which checks that they agree), and the true θ after the switch is the composed
  Pinocchio model's, mapped into the controller's parameterisation. The controller keeps
  the nominal model: only its estimate can follow.
* **noise** (:class:`NoiseConfig`): white Gaussian noise of standard deviations σ_q, σ_q̇,
  σ_q̈ added to the measured ``q``, ``q̇`` (what the controller sees) and ``q̈`` (what the
  regression uses) — at the sensor, never to MuJoCo's state.
* **disturbance** (:class:`DisturbanceConfig`): an additive joint torque
  ``d(t) = Σ_s A_s sin(2π f_s t + φ_s) + x(t)`` the controller does not know, with ``x`` a
  band-limited (first-order Gauss–Markov) noise; applied as MuJoCo's ``qfrc_applied``, so
  ``ctrl`` stays the controller's τ.

:class:`ScenarioPlan` is prepared once per comparison (validation, composition, θ after
the switch); :meth:`ScenarioPlan.hooks` gives each variant fresh, identically seeded noise
and disturbance sources, so every variant sees the same sequences. The simulation loop
(:func:`arm_clac.simulation.run_closed_loop`) applies the hooks; with no scenario it runs
exactly as before. :func:`payload_recovery` computes the payload metrics from a trace.
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from arm_clac.config import check_finite, check_int_range, check_nonnegative, check_positive
from arm_clac.errors import ConfigError, ModelError
from arm_clac.metrics import rms_norm
from arm_clac.trace import SignalSpec, Trace

if TYPE_CHECKING:
    from arm_clac.figures import Panel
    from arm_clac.regressor import Regressor
    from arm_clac.robot import RobotModel

BLOCK_STEPS = 10_000
"""Noise and disturbance samples are drawn in blocks of this many control steps (bounded
memory for any run length; the sequences do not depend on the block size)."""

PAYLOAD_MODEL = "arm_clac_payload"
"""Model name of the attached payload (its bodies are ``arm_clac_payload/...``)."""

PAYLOAD_SITE = "arm_clac_payload_mount"
"""Name of the site on the end link the payload is attached at."""

PAYLOAD_SWITCH = "payload switch"
"""Name of the payload switch event in traces, recordings and figures."""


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


@dataclass(frozen=True)
class NoiseConfig:
    """White Gaussian sensor noise on the measured joint state (never on the plant's).

    Attributes:
        sigma_q: Standard deviation on q [rad] (≥ 0).
        sigma_qd: Standard deviation on q̇ [rad/s] (≥ 0).
        sigma_qdd: Standard deviation on the measured q̈ the regression uses [rad/s²] (≥ 0).
        seed: Seed of the noise; every variant of a comparison sees the same sequence.
    """

    sigma_q: float = 0.0
    sigma_qd: float = 0.0
    sigma_qdd: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("sigma_q", "sigma_qd", "sigma_qdd"):
            check_nonnegative(f"scenario.noise.{name}", getattr(self, name))
        check_int_range("scenario.noise.seed", self.seed, 0)


@dataclass(frozen=True)
class SinusoidConfig:
    """One sinusoidal disturbance torque ``A_i sin(2π f t + φ_i)`` per joint i.

    Attributes:
        amplitude: A_i per joint [N·m] (≥ 0).
        frequency: f [Hz] (> 0).
        phase: φ_i per joint [rad]; empty: all zero.
    """

    amplitude: tuple[float, ...]
    frequency: float
    phase: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        for i, a in enumerate(self.amplitude):
            check_nonnegative(f"scenario.disturbance.sinusoids.amplitude[{i}]", a)
        check_positive("scenario.disturbance.sinusoids.frequency", self.frequency)
        for i, p in enumerate(self.phase):
            check_finite(f"scenario.disturbance.sinusoids.phase[{i}]", p)
        if self.phase and len(self.phase) != len(self.amplitude):
            raise ConfigError(
                "scenario.disturbance.sinusoids.phase must have as many entries as amplitude "
                f"({len(self.amplitude)}), got {len(self.phase)}"
            )


@dataclass(frozen=True)
class DisturbanceConfig:
    """Additive joint torque ``d(t)`` unknown to the controller.

    ``d_k = Σ_s A_s sin(2π f_s t_k + φ_s) + x_k`` with the band-limited noise
    ``x_{k+1} = a x_k + σ √(1 − a²) w_k``, ``a = exp(−2π f_c dt)``, ``w_k ~ N(0, I)``,
    ``x_0 ~ N(0, σ² I)``: the exact sampling of a first-order low-pass (corner ``f_c``)
    driven by white noise, stationary with standard deviation σ on every joint.

    Attributes:
        sinusoids: The sinusoidal components (array of tables in TOML).
        noise_sigma: σ of the band-limited noise [N·m] (≥ 0; 0: none).
        noise_bandwidth: Its corner frequency f_c [Hz] (> 0).
        seed: Seed of the band-limited noise (same sequence for every variant).
    """

    sinusoids: tuple[SinusoidConfig, ...] = ()
    noise_sigma: float = 0.0
    noise_bandwidth: float = 2.0
    seed: int = 0

    def __post_init__(self) -> None:
        check_nonnegative("scenario.disturbance.noise_sigma", self.noise_sigma)
        check_positive("scenario.disturbance.noise_bandwidth", self.noise_bandwidth)
        check_int_range("scenario.disturbance.seed", self.seed, 0)


@dataclass(frozen=True)
class ScenarioConfig:
    """The ``[scenario]`` table: any combination of payload, noise and disturbance.

    Attributes:
        payload: Payload change, or None.
        noise: Sensor noise, or None.
        disturbance: Torque disturbance, or None.
    """

    payload: PayloadConfig | None = None
    noise: NoiseConfig | None = None
    disturbance: DisturbanceConfig | None = None

    @property
    def active(self) -> bool:
        """Whether any scenario is set (otherwise the run is the plain comparison)."""
        return any(x is not None for x in (self.payload, self.noise, self.disturbance))

    def check_against(self, duration: float, dt: float) -> None:
        """Refuse settings that do not fit the run's time settings (ConfigError)."""
        p = self.payload
        if p is not None and not p.time < duration:
            raise ConfigError(
                f"scenario.payload.time must be < simulation.duration = {duration!r} s "
                f"(the switch must happen during the run), got {p.time!r}"
            )
        if p is not None and round(p.time / dt) < 1:
            raise ConfigError(
                f"scenario.payload.time must be at least one period dt = {dt!r} s, got {p.time!r}"
            )
        if p is not None and abs(p.time / dt - round(p.time / dt)) > 1e-9 * max(1.0, p.time / dt):
            raise ConfigError(
                f"scenario.payload.time must be a whole number of periods dt = {dt!r} s (the "
                f"plant switches at a control step), got {p.time!r}"
            )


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
        loaded = load_robot(composed, joints=joints, tolerance=robot.tolerance)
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


def composed_theta(regressor: Regressor, composed: RobotModel, kind: str) -> np.ndarray:
    """True θ of the composed plant in the controller's parameterisation.

    Pinocchio's standard parameters of the composed model (``toDynamicParameters`` per
    joint, the payload merged into its body; damping unchanged), mapped by the nominal
    regressor's ``standard_map``. For ``kind = "paper"`` the composed model must still fit
    the paper's parameterisation (the regressor built on it checks; an offset off the link
    line does not fit).

    Raises:
        ConfigError: the composed plant cannot be written in ``kind``.
    """
    from arm_clac.regressor import make_regressor

    try:
        check = make_regressor(composed, kind)
    except ConfigError as exc:
        raise ConfigError(f"scenario.payload: {exc}") from None
    if check.standard_map.shape != regressor.standard_map.shape or not np.allclose(
        check.standard_map, regressor.standard_map, rtol=0.0, atol=1e-12
    ):
        raise ModelError("scenario.payload: the composed plant's parameterisation differs")
    return np.array(check.theta_true, dtype=float)


# -- runtime sources ---------------------------------------------------------------------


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


class SensorNoise:
    """Seeded white noise on the measured q, q̇, q̈, drawn in blocks of :data:`BLOCK_STEPS`.

    Each channel has its own generator (spawned from ``seed``), so its sequence is the
    same for any block size and any other channel's σ.

    Args:
        config: Standard deviations and seed.
        n: Number of joints.
        block: Block length in steps.
    """

    def __init__(self, config: NoiseConfig, n: int, block: int = BLOCK_STEPS) -> None:
        check_int_range("block", block, 1)
        seeds = np.random.SeedSequence(config.seed).spawn(3)
        self._rngs = [np.random.default_rng(s) for s in seeds]
        self._sigmas = (config.sigma_q, config.sigma_qd, config.sigma_qdd)
        self._bufs = [np.zeros((block, n)) for _ in range(3)]
        self._block = block
        self._start = 0
        self._end = 0

    def _fill(self, k: int) -> None:
        self._start, self._end = k, k + self._block
        for rng, sigma, buf in zip(self._rngs, self._sigmas, self._bufs, strict=True):
            if sigma > 0:
                rng.standard_normal(out=buf)
                buf *= sigma

    def measure(self, k: int, q: np.ndarray, qd: np.ndarray) -> None:
        """Add the noise of step ``k`` to ``q`` [rad] and ``q̇`` [rad/s] in place.

        Steps must be visited in increasing order (as the loop does).
        """
        if k >= self._end:
            self._fill(k)
        i = k - self._start
        q += self._bufs[0][i]
        qd += self._bufs[1][i]

    def measure_acceleration(self, k: int, qdd: np.ndarray) -> None:
        """Add the noise of step ``k`` to the measured ``q̈`` [rad/s²] in place."""
        qdd += self._bufs[2][k - self._start]


class TorqueDisturbance:
    """The disturbance torque ``d_k`` of :class:`DisturbanceConfig`, in blocks.

    Args:
        config: Sinusoids and band-limited noise.
        n: Number of joints (every sinusoid's amplitude must have n entries).
        dt: Control period [s].
        block: Block length in steps.

    Raises:
        ConfigError: a sinusoid's amplitude or phase does not have ``n`` entries.
    """

    def __init__(self, config: DisturbanceConfig, n: int, dt: float, block: int = BLOCK_STEPS):
        check_disturbance(config, n)
        self.dt = float(dt)
        s = len(config.sinusoids)
        self._amp = np.array([c.amplitude for c in config.sinusoids], dtype=float).reshape(s, n)
        self._omega = np.array([2.0 * math.pi * c.frequency for c in config.sinusoids])
        self._phase = np.array(
            [c.phase if c.phase else (0.0,) * n for c in config.sinusoids], dtype=float
        ).reshape(s, n)
        self._sigma = config.noise_sigma
        self._a = math.exp(-2.0 * math.pi * config.noise_bandwidth * dt)
        self._b = config.noise_sigma * math.sqrt(1.0 - self._a**2)
        self._rng = np.random.default_rng(config.seed)
        self._x = self._rng.standard_normal(n) * self._sigma if self._sigma > 0 else np.zeros(n)
        self._buf = np.zeros((block, n))
        self._block = block
        self._start = 0
        self._end = 0

    def _fill(self, k: int) -> None:
        self._start, self._end = k, k + self._block
        t = (k + np.arange(self._block)) * self.dt
        buf = self._buf
        buf[:] = 0.0
        for amp, omega, phase in zip(self._amp, self._omega, self._phase, strict=True):
            buf += amp * np.sin(omega * t[:, None] + phase)
        if self._sigma > 0:
            # x_k for the block: x_k = a x_{k−1} + b w_{k−1}, starting from the carried x.
            w = self._rng.standard_normal(buf.shape)
            drive = np.vstack([self._x[None, :], self._b * w[:-1]])
            import scipy.signal  # here: scipy.signal costs ~0.7 s to import

            x = scipy.signal.lfilter([1.0], [1.0, -self._a], drive, axis=0)
            buf += x
            self._x = self._a * x[-1] + self._b * w[-1]

    def at(self, k: int) -> np.ndarray:
        """(n,) d_k [N·m] of step ``k`` (a view; steps in increasing order)."""
        if k >= self._end:
            self._fill(k)
        return self._buf[k - self._start]


def check_disturbance(config: DisturbanceConfig, n: int) -> None:
    """Refuse sinusoids whose amplitude (or phase) does not have one entry per joint."""
    for i, s in enumerate(config.sinusoids):
        if len(s.amplitude) != n:
            raise ConfigError(
                f"scenario.disturbance.sinusoids[{i}].amplitude must have {n} entries "
                f"(one per joint), got {len(s.amplitude)}"
            )


@dataclass(frozen=True)
class ScenarioHooks:
    """What the simulation loop applies for one run (fresh sources, identical seeds)."""

    plant_switch: PlantSwitch | None = None
    sensor_noise: SensorNoise | None = None
    disturbance: TorqueDisturbance | None = None


@dataclass(frozen=True)
class ScenarioPlan:
    """A validated scenario of one comparison, prepared before the first run.

    Attributes:
        config: The ``[scenario]`` table.
        n: Number of joints.
        dt: Control period [s].
        theta_before: (p,) the nominal plant's true θ.
        theta_after: (p,) the true θ after the payload switch (= ``theta_before`` without
            a payload).
        composed: The composed robot (payload scenario), else None.
    """

    config: ScenarioConfig
    n: int
    dt: float
    theta_before: np.ndarray
    theta_after: np.ndarray
    composed: RobotModel | None = field(default=None, repr=False)

    @property
    def switch_step(self) -> int | None:
        """k_s = round(t_s/dt), or None without a payload."""
        p = self.config.payload
        return None if p is None else round(p.time / self.dt)

    def hooks(self) -> ScenarioHooks:
        """Fresh sources for one run (each variant gets the same noise and disturbance)."""
        cfg = self.config
        switch = None
        if cfg.payload is not None and self.composed is not None:
            switch = PlantSwitch(
                int(self.switch_step or 0),
                self.composed.mj_model,
                self.theta_after,
                cfg.payload.time,
            )
        noise = SensorNoise(cfg.noise, self.n) if cfg.noise is not None else None
        dist = None
        if cfg.disturbance is not None:
            dist = TorqueDisturbance(cfg.disturbance, self.n, self.dt)
        return ScenarioHooks(switch, noise, dist)

    def signal_specs(
        self, joint_names: tuple[str, ...], param_names: tuple[str, ...]
    ) -> list[SignalSpec]:
        """Signals recorded besides the arm's (see ``arm_signal_specs`` of the loop)."""
        specs = []
        if self.config.payload is not None:
            specs.append(SignalSpec("theta_true", param_names, "", "true θ of the plant"))
        if self.config.noise is not None:
            specs.append(SignalSpec("q_measured", joint_names, "rad", "measured q (with noise)"))
        if self.config.disturbance is not None:
            specs.append(SignalSpec("disturbance", joint_names, "N·m", "disturbance torque d"))
        return specs

    def views(self) -> tuple[tuple[str, ...], ...]:
        """Extra recording views: measured vs true q, the disturbance."""
        views: list[tuple[str, ...]] = []
        if self.config.noise is not None:
            views.append(("q_measured", "q"))
        if self.config.disturbance is not None:
            views.append(("disturbance",))
        return tuple(views)

    def figure_panels(self) -> list[Panel]:
        """Extra figure panels: the disturbance torque."""
        from arm_clac.figures import Panel

        if self.config.disturbance is None:
            return []
        return [Panel(("disturbance",), title="disturbance torque d")]

    def run_metrics(self, trace: Trace, diverged: bool) -> dict[str, Any]:
        """The per-run ``scenario`` block of ``metrics.json``."""
        out: dict[str, Any] = {}
        if self.config.payload is not None:
            out["payload"] = {
                "theta_true_before": [float(x) for x in self.theta_before],
                "theta_true_after": [float(x) for x in self.theta_after],
                **payload_recovery(trace, self.config.payload, diverged),
            }
        if self.config.noise is not None:
            out["noise"] = noise_summary(trace)
        if self.config.disturbance is not None:
            out["disturbance"] = disturbance_summary(trace)
        return out

    def events(self) -> dict[str, float]:
        """Scenario instants to mark (the payload switch)."""
        p = self.config.payload
        return {} if p is None else {PAYLOAD_SWITCH: p.time}

    def summary(self) -> dict[str, Any]:
        """The comparison-level ``scenario`` block of ``metrics.json``."""
        from arm_clac.config import to_mapping

        out: dict[str, Any] = {k: v for k, v in to_mapping(self.config).items() if v is not None}
        if self.config.payload is not None:
            out["payload"]["theta_true_before"] = [float(x) for x in self.theta_before]
            out["payload"]["theta_true_after"] = [float(x) for x in self.theta_after]
        return out


def prepare_scenario(
    config: ScenarioConfig,
    robot: RobotModel,
    regressor: Regressor,
    kind: str,
    dt: float,
) -> ScenarioPlan:
    """Validate ``config`` against the arm and build what the runs need.

    Raises:
        ConfigError: settings that do not fit the arm (sizes, body, parameterisation).
        ModelError: the composed plant cannot be loaded or disagrees between engines.
    """
    n = len(robot.joint_names)
    if config.disturbance is not None:
        check_disturbance(config.disturbance, n)
    before = np.array(regressor.theta_true, dtype=float)
    after, composed = before, None
    if config.payload is not None:
        composed = load_composed_robot(robot, config.payload)
        after = composed_theta(regressor, composed, kind)
    before.flags.writeable = False
    after.flags.writeable = False
    return ScenarioPlan(config, n, float(dt), before, after, composed)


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


def noise_summary(trace: Trace) -> dict[str, Any]:
    """Measured noise of a run: RMS of (measured − true) q per joint [rad]."""
    diff = trace["q_measured"] - trace["q"]
    return {"rms_measurement_error_q": [float(x) for x in np.sqrt(np.mean(diff**2, axis=0))]}


def disturbance_summary(trace: Trace) -> dict[str, Any]:
    """RMS and peak of the applied disturbance per joint [N·m]."""
    d = trace["disturbance"]
    return {
        "rms_disturbance": [float(x) for x in np.sqrt(np.mean(d**2, axis=0))],
        "max_abs_disturbance": [float(x) for x in np.max(np.abs(d), axis=0)],
    }


__all__ = [
    "BLOCK_STEPS",
    "PAYLOAD_SWITCH",
    "DisturbanceConfig",
    "NoiseConfig",
    "PayloadConfig",
    "PlantSwitch",
    "ScenarioConfig",
    "ScenarioHooks",
    "ScenarioPlan",
    "SensorNoise",
    "SinusoidConfig",
    "TorqueDisturbance",
    "compose_payload",
    "composed_theta",
    "disturbance_summary",
    "end_body_name",
    "load_composed_robot",
    "noise_summary",
    "payload_recovery",
    "prepare_scenario",
]
