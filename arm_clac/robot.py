"""One robot arm in two engines: the MuJoCo plant and the Pinocchio model, checked to agree.

:func:`load_robot` reads an MJCF or URDF file into both engines and returns a
:class:`RobotModel`. The joints are matched **by name**; arm_clac's joint order is
Pinocchio's (tree order), and every joint vector of arm_clac (``q``, ``q̇``, ``τ``) has
one entry per joint, in that order, joint positions being plain angles [rad] or
displacements [m] (see :meth:`RobotModel.pin_configuration` for continuous joints).

At load the two engines are compared on random states inside the joint ranges:

    τ_Pinocchio = RNEA(q, q̇, q̈) + D q̇        vs.        τ_MuJoCo = mj_inverse(q, q̇, q̈)

(contacts, joint limits and equality constraints disabled for the comparison), and a
pair that differs by more than ``tolerance · torque_scale`` is refused with a message
naming the likely cause (gravity, damping, masses, or the joint that differs most).

What the plant is:

* one unit-gear ``motor`` actuator per controlled joint, in arm_clac's joint order
  (``ctrl[i]`` is the torque [N·m] or force [N] on joint ``i``); actuators the file
  defines are replaced. Motors have no ctrl or force range, so torques are only clamped
  where the file states an effort limit: the joint's ``actuatorfrcrange`` (MJCF) or
  ``<limit effort>`` (URDF, mapped to it by MuJoCo), reported in ``effort_limits``;
* contacts disabled (``mjDSBL_CONTACT``); joint limits the file states are kept;
* viscous friction is joint damping; armature, MJCF dry friction (``frictionloss``),
  springs, gravity compensation and fluid forces are refused, since the regressor has
  no column for them. A URDF's ``<dynamics friction>`` (which MuJoCo would map to
  ``frictionloss``, a soft constraint that no ``f·sign(q̇)`` column reproduces) is
  dropped from the plant and reported in :attr:`RobotModel.notes`;
* the controlled joints are chosen by name; every other joint is *locked* at a posture
  (removed from both engines: the child body is re-placed at the locked angle in
  MuJoCo, ``buildReducedModel`` in Pinocchio). By default mimic joints (URDF
  ``<mimic>``, MJCF joint equalities: gripper fingers) are locked and all others
  controlled. Any remaining equality constraint (a closed chain or a joint coupling)
  is refused, as are floating bases and joints that are not 1-DoF, and a model whose
  mass matrix is singular (movable links without ``<inertial>``).
"""

from __future__ import annotations

import copy
import dataclasses
import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from arm_clac.errors import ModelError

DEFAULT_TOLERANCE = 1e-9
"""Relative agreement required at load: ``max|Δτ| ≤ tolerance · torque_scale``."""

DEFAULT_CHECK_STATES = 200
"""Number of random states of the load-time agreement check."""

CHECK_SEED = 0
"""Seed of the load-time check (fixed: loading is deterministic)."""

CHECK_VELOCITY = 3.0
"""Joint velocities of the check are uniform in ±CHECK_VELOCITY [rad/s or m/s]."""

CHECK_ACCELERATION = 10.0
"""Joint accelerations of the check are uniform in ±CHECK_ACCELERATION [rad/s² or m/s²]."""

UNLIMITED_REVOLUTE_RANGE = (-math.pi, math.pi)
"""Sampling range [rad] of a revolute joint without limits."""

UNLIMITED_PRISMATIC_RANGE = (-1.0, 1.0)
"""Sampling range [m] of a prismatic joint without limits."""

_REVOLUTE = frozenset(
    {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
)
_CONTINUOUS = frozenset(
    {"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned"}
)
_PRISMATIC = frozenset(
    {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}
)

JOINT_TYPES = ("revolute", "continuous", "prismatic")
"""Joint types arm_clac handles (1 DoF each); continuous = revolute without limits."""

MASS_MATRIX_TOLERANCE = 1e-12
"""``λ_min(M) ≤ MASS_MATRIX_TOLERANCE · λ_max(M)`` counts as a singular mass matrix."""

MASS_MATRIX_STATES = 20
"""Random configurations at which the mass matrix is checked at load."""

_UNSUPPORTED_JOINTS = {
    "JointModelFreeFlyer": "a floating base (free-flyer, 6 DoF): fix the root link to the "
    "world (URDF: no floating joint; MJCF: no <freejoint>)",
    "JointModelPlanar": "a planar joint (3 DoF)",
    "JointModelSpherical": "a ball joint (3 DoF)",
    "JointModelSphericalZYX": "a ball joint (3 DoF)",
    "JointModelTranslation": "a translation joint (3 DoF)",
    "JointModelMimic": "a mimic joint (coupled to another joint): leave it out of joints",
    "JointModelComposite": "a composite joint (several DoF in one body)",
}
"""Why a Pinocchio joint model is refused, for the messages."""


@dataclasses.dataclass(frozen=True, slots=True, eq=False)
class RobotModel:
    """An arm loaded into MuJoCo (the plant) and Pinocchio (the model), checked to agree.

    Build it with :func:`load_robot` (from a file) or :meth:`from_models`. Arrays are
    read-only; vectors are indexed in :attr:`joint_names` order.

    Attributes:
        path: The robot description it was loaded from (``None`` if built from models).
        mj_model: MuJoCo plant: one unit-gear motor per joint, contacts disabled.
        pin_model: Pinocchio model, gravity equal to MuJoCo's.
        joint_names: Controlled joints, in Pinocchio's (tree) order; same names in both.
        joint_types: ``"revolute"``, ``"continuous"`` or ``"prismatic"`` per joint.
        nq: Size of Pinocchio's configuration vector (a continuous joint takes 2: cos, sin).
        nv: Number of joints (degrees of freedom); size of ``q``, ``q̇``, ``τ``.
        gravity: Gravity (3,) [m/s²] in the world frame (zero if MuJoCo disables it).
        damping: Viscous friction D (nv,) [N·m·s/rad or N·s/m]: ``τ_friction = D q̇``.
        armature: Rotor inertia (nv,) [kg·m²]; always zero (non-zero is refused).
        effort_limits: Largest torque/force magnitude (nv,) the plant applies; ``inf``
            where the file states none.
        joint_ranges: Sampling ranges (nv, 2): the joint limits, or
            :data:`UNLIMITED_REVOLUTE_RANGE` / :data:`UNLIMITED_PRISMATIC_RANGE`.
        mj_qpos_index: ``mj_data.qpos[mj_qpos_index]`` is q (nv,).
        mj_dof_index: ``mj_data.qvel[mj_dof_index]`` is q̇ (nv,) (also qacc, qfrc_*).
        pin_q_index: Index of each joint's (first) entry in Pinocchio's configuration.
        tolerance: Relative tolerance of the agreement check.
        torque_scale: Largest |τ| [N·m] over the check states (scale of the tolerance).
        max_torque_mismatch: Measured max |τ_Pinocchio − τ_MuJoCo| [N·m] at load.
        velocity_limits: Largest speed (nv,) [rad/s or m/s] the file states (URDF
            ``<limit velocity>``); ``inf`` where it states none (or 0).
        locked_joints: Movable joints of the file that are locked (not controlled).
        locked_posture: Position of each locked joint [rad or m], same order.
        notes: What the loader changed in the description to make it usable (e.g. a
            URDF's dry friction dropped), one sentence each.
    """

    path: Path | None
    mj_model: mujoco.MjModel
    pin_model: pin.Model
    joint_names: tuple[str, ...]
    joint_types: tuple[str, ...]
    nq: int
    nv: int
    gravity: np.ndarray
    damping: np.ndarray
    armature: np.ndarray
    effort_limits: np.ndarray
    joint_ranges: np.ndarray
    mj_qpos_index: np.ndarray
    mj_dof_index: np.ndarray
    pin_q_index: np.ndarray
    tolerance: float
    torque_scale: float
    max_torque_mismatch: float
    _continuous: np.ndarray = dataclasses.field(repr=False)
    velocity_limits: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    locked_joints: tuple[str, ...] = ()
    locked_posture: tuple[float, ...] = ()
    notes: tuple[str, ...] = ()

    @classmethod
    def from_models(
        cls,
        mj_model: mujoco.MjModel,
        pin_model: pin.Model,
        *,
        path: str | Path | None = None,
        tolerance: float = DEFAULT_TOLERANCE,
        n_check: int = DEFAULT_CHECK_STATES,
    ) -> RobotModel:
        """Pair an already built MuJoCo and Pinocchio model and check that they agree.

        Nothing is copied between the two (unlike :func:`load_robot`, which copies
        MuJoCo's gravity into Pinocchio), so a mismatched pair is refused.

        Args:
            mj_model: Plant with one unit-gear joint motor per joint of ``pin_model``, in
                Pinocchio's joint order. Stored as given (contacts are disabled in place).
            pin_model: Model whose joints (names) are exactly MuJoCo's.
            path: File the models came from, for messages.
            tolerance: Relative tolerance: refuse when max|Δτ| > tolerance · torque_scale.
            n_check: Number of random states (fixed seed :data:`CHECK_SEED`).

        Returns:
            The checked robot model.

        Raises:
            ModelError: unsupported joints or features, wrong actuators, or disagreement.
        """
        where = str(path) if path is not None else "robot"
        if not (tolerance > 0 and math.isfinite(tolerance)):
            raise ModelError(f"{where}: tolerance must be a finite number > 0, got {tolerance!r}")
        if n_check < 1:
            raise ModelError(f"{where}: n_check must be >= 1, got {n_check}")
        names, types, pin_q, mj_qpos, mj_dof = _match_joints(mj_model, pin_model, where)
        _check_actuators(mj_model, names, where)
        _refuse_unsupported(mj_model, pin_model, names, mj_dof, where)
        _check_mass_matrix(pin_model, names, where)
        mj_model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)

        nv = len(names)
        jnt_ids = [mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names]
        ranges = np.empty((nv, 2))
        effort = np.full(nv, np.inf)
        for i, (jid, kind) in enumerate(zip(jnt_ids, types, strict=True)):
            if mj_model.jnt_limited[jid]:
                ranges[i] = mj_model.jnt_range[jid]
            elif kind == "prismatic":
                ranges[i] = UNLIMITED_PRISMATIC_RANGE
            else:
                ranges[i] = UNLIMITED_REVOLUTE_RANGE
            if mj_model.jnt_actfrclimited[jid]:
                effort[i] = np.max(np.abs(mj_model.jnt_actfrcrange[jid]))

        robot = cls(
            path=Path(path) if path is not None else None,
            mj_model=mj_model,
            pin_model=pin_model,
            joint_names=names,
            joint_types=types,
            nq=int(pin_model.nq),
            nv=nv,
            gravity=_readonly(_mj_gravity(mj_model)),
            damping=_readonly(np.array(pin_model.damping, dtype=float)),
            armature=_readonly(np.zeros(nv)),
            effort_limits=_readonly(effort),
            joint_ranges=_readonly(ranges),
            mj_qpos_index=_readonly(mj_qpos),
            mj_dof_index=_readonly(mj_dof),
            pin_q_index=_readonly(pin_q),
            tolerance=float(tolerance),
            torque_scale=math.nan,
            max_torque_mismatch=math.nan,
            _continuous=_readonly(np.array([t == "continuous" for t in types])),
            velocity_limits=_readonly(_velocity_limits(pin_model, nv)),
        )
        mismatch, scale, worst = robot._measure_agreement(n_check)
        if not mismatch <= tolerance * scale:
            raise ModelError(robot._explain_mismatch(where, mismatch, scale, worst))
        return dataclasses.replace(robot, torque_scale=scale, max_torque_mismatch=mismatch)

    @property
    def has_continuous_joints(self) -> bool:
        """Whether Pinocchio's configuration differs from q (some joint is a cos/sin pair)."""
        return bool(self._continuous.any())

    def pin_configuration(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio configuration (nq,) of the joint positions ``q`` (nv,).

        Revolute and prismatic joints copy their entry; a continuous joint at angle
        ``q_i`` becomes the pair ``(cos q_i, sin q_i)``. Without continuous joints this
        returns ``q`` itself (no copy).
        """
        q = np.asarray(q, dtype=float)
        if not self._continuous.any():
            return q
        out = np.empty(self.nq)
        out[self.pin_q_index] = np.where(self._continuous, np.cos(q), q)
        out[self.pin_q_index[self._continuous] + 1] = np.sin(q[self._continuous])
        return out

    def joint_positions(self, pin_q: np.ndarray) -> np.ndarray:
        """Joint positions q (nv,) of a Pinocchio configuration; inverts :meth:`pin_configuration`.

        A continuous joint's angle is ``atan2(sin, cos)`` in (−π, π].
        """
        pin_q = np.asarray(pin_q, dtype=float)
        q = pin_q[self.pin_q_index].copy()
        idx = self.pin_q_index[self._continuous]
        q[self._continuous] = np.arctan2(pin_q[idx + 1], pin_q[idx])
        return q

    def read_state(self, mj_data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions and velocities ``(q, q̇)``, each (nv,), from MuJoCo data."""
        return mj_data.qpos[self.mj_qpos_index], mj_data.qvel[self.mj_dof_index]

    def write_state(self, mj_data: mujoco.MjData, q: np.ndarray, qd: np.ndarray) -> None:
        """Set MuJoCo's joint positions and velocities from ``q``, ``q̇`` (nv,)."""
        mj_data.qpos[self.mj_qpos_index] = q
        mj_data.qvel[self.mj_dof_index] = qd

    def sample_states(
        self, n: int, seed: int = CHECK_SEED
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Random states ``(q, q̇, q̈)``, each (n, nv): q uniform in :attr:`joint_ranges`.

        Velocities and accelerations are uniform in ±:data:`CHECK_VELOCITY` and
        ±:data:`CHECK_ACCELERATION`. Deterministic for a given ``seed``.
        """
        rng = np.random.default_rng(seed)
        low, high = self.joint_ranges[:, 0], self.joint_ranges[:, 1]
        q = rng.uniform(low, high, size=(n, self.nv))
        qd = rng.uniform(-CHECK_VELOCITY, CHECK_VELOCITY, size=(n, self.nv))
        qdd = rng.uniform(-CHECK_ACCELERATION, CHECK_ACCELERATION, size=(n, self.nv))
        return q, qd, qdd

    def inverse_dynamics_mujoco(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """τ (nv,) from MuJoCo's ``mj_inverse``, constraints (contacts, limits, equalities) off.

        ``τ = M(q) q̈ + C(q, q̇) q̇ + g(q) + D q̇`` as MuJoCo computes it; a reference for
        tests and the load-time check, not for the control loop (it allocates).
        """
        model, data = self._inverse_pair()
        return self._mj_inverse(model, data, q, qd, qdd)

    def inverse_dynamics_pinocchio(
        self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
    ) -> np.ndarray:
        """τ (nv,) from Pinocchio: ``rnea(q, q̇, q̈) + D q̇`` (rnea ignores damping)."""
        data = self.pin_model.createData()
        tau = pin.rnea(self.pin_model, data, self.pin_configuration(q), qd, qdd)
        return tau + self.damping * qd

    # -- load-time check -------------------------------------------------------------

    def _inverse_pair(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        model = copy.copy(self.mj_model)
        model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
        return model, mujoco.MjData(model)

    def _mj_inverse(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        q: np.ndarray,
        qd: np.ndarray,
        qdd: np.ndarray,
    ) -> np.ndarray:
        data.qpos[:] = model.qpos0
        data.qvel[:] = 0.0
        data.qacc[:] = 0.0
        data.qpos[self.mj_qpos_index] = q
        data.qvel[self.mj_dof_index] = qd
        data.qacc[self.mj_dof_index] = qdd
        mujoco.mj_inverse(model, data)
        return data.qfrc_inverse[self.mj_dof_index].copy()

    def _measure_agreement(self, n: int) -> tuple[float, float, np.ndarray]:
        """Max |Δτ| [N·m], max |τ| [N·m] and the per-joint max |Δτ| over ``n`` states."""
        model, data = self._inverse_pair()
        pdata = self.pin_model.createData()
        worst = np.zeros(self.nv)
        scale = 0.0
        for q, qd, qdd in zip(*self.sample_states(n), strict=True):
            tau_mj = self._mj_inverse(model, data, q, qd, qdd)
            tau_pin = pin.rnea(self.pin_model, pdata, self.pin_configuration(q), qd, qdd)
            tau_pin = tau_pin + self.damping * qd
            worst = np.maximum(worst, np.abs(tau_pin - tau_mj))
            scale = max(scale, float(np.max(np.abs(tau_mj))))
        scale = max(scale, float(np.finfo(float).tiny))
        return float(worst.max()), scale, worst

    def _explain_mismatch(
        self, where: str, mismatch: float, scale: float, worst: np.ndarray
    ) -> str:
        j = int(np.argmax(worst))
        head = (
            f"{where}: MuJoCo and Pinocchio disagree: max |Δτ| = {mismatch:.3g} N·m > "
            f"{self.tolerance:g} · {scale:.3g} N·m, largest at joint {self.joint_names[j]!r}"
        )
        causes = []
        g_pin = np.asarray(self.pin_model.gravity.linear, dtype=float)
        if np.max(np.abs(g_pin - self.gravity)) > 1e-12:
            causes.append(
                f"gravity differs: MuJoCo {_fmt_vec(self.gravity)} vs Pinocchio "
                f"{_fmt_vec(g_pin)} m/s²"
            )
        d_mj = _mj_damping(self.mj_model)[self.mj_dof_index]
        diff = np.flatnonzero(np.abs(d_mj - self.damping) > 1e-12)
        if diff.size:
            k = int(diff[0])
            causes.append(
                f"damping differs at joint {self.joint_names[k]!r}: MuJoCo {d_mj[k]:g} vs "
                f"Pinocchio {self.damping[k]:g} N·m·s"
            )
        m_mj = float(np.sum(self.mj_model.body_mass))
        m_pin = float(sum(inertia.mass for inertia in self.pin_model.inertias))
        if abs(m_mj - m_pin) > 1e-9 * max(1.0, m_mj):
            causes.append(
                f"total mass differs: MuJoCo {m_mj:g} vs Pinocchio {m_pin:g} kg (a body "
                "dropped? Pinocchio's MJCF parser skips bodies inside <frame>)"
            )
        if not causes:
            causes.append("inertial parameters or joint placements differ")
        return f"{head}; likely cause: {'; '.join(causes)}"


def load_robot(
    path: str | Path,
    *,
    joints: Sequence[str] | None = None,
    locked_posture: Mapping[str, float] | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
    n_check: int = DEFAULT_CHECK_STATES,
) -> RobotModel:
    """Load an MJCF or URDF arm into MuJoCo and Pinocchio and check that they agree.

    The format is read from the root element (``<mujoco>``: MJCF, ``<robot>``: URDF),
    not the file name.

    * URDF: Pinocchio reads the file (``buildModelFromUrdf``); MuJoCo parses it with
      ``MjSpec.from_file`` and its mesh geoms and mesh assets are deleted before
      compiling (masses and inertias come from ``<inertial>``), so missing, DAE or
      ``package://`` meshes do not matter. Gravity may be given in a ``<mujoco><option
      gravity>`` extension (MuJoCo's default is 9.81 m/s²). ``<dynamics friction>`` is
      dropped (see :attr:`RobotModel.notes`); a root link named ``world`` is the world.
    * MJCF: MuJoCo reads the file; Pinocchio via ``buildModelFromMJCF``.

    In both cases the file's actuators are replaced by one unit-gear motor per joint
    and MuJoCo's gravity is copied into Pinocchio (which otherwise uses 9.81 m/s²).

    Args:
        path: The robot description (MJCF ``.xml`` or URDF).
        joints: Names of the joints to control; the others are locked at
            ``locked_posture`` (removed from MuJoCo's tree, ``buildReducedModel`` in
            Pinocchio). ``None``: every movable joint that is not a mimic joint. The
            order is always the model's tree order.
        locked_posture: Position [rad or m] of locked joints, by name. A locked joint
            not named here is locked at 0, or at the middle of its range when 0 is
            outside it.
        tolerance: Relative agreement required: ``max|Δτ| ≤ tolerance · torque_scale``.
        n_check: Number of random states of the agreement check.

    Returns:
        The checked robot model.

    Raises:
        ModelError: missing, malformed or unknown file; no movable joint; unknown,
            mimic or unsupported joints; a closed chain or coupling; movable links
            without inertia; the engines disagree.
    """
    p = Path(path)
    if not p.is_file():
        raise ModelError(f"{p}: no such robot description file")
    kind, root = _file_kind(p)
    try:
        spec = mujoco.MjSpec.from_file(str(p))
    except Exception as exc:  # MuJoCo raises ValueError; keep any parser failure one line
        raise ModelError(f"{p}: MuJoCo cannot parse the {kind}: {_one_line(exc)}") from None
    if not [j for j in spec.joints if j.type != mujoco.mjtJoint.mjJNT_FREE]:
        raise ModelError(f"{p}: the model has no movable joint")
    notes: list[str] = []
    if kind == "URDF":
        for geom in list(spec.geoms):
            if geom.type == mujoco.mjtGeom.mjGEOM_MESH:
                spec.delete(geom)
        for mesh in list(spec.meshes):
            spec.delete(mesh)
        for joint in spec.joints:
            if joint.frictionloss != 0:
                notes.append(
                    f"joint {joint.name!r}: dry friction {joint.frictionloss:g} (URDF <dynamics "
                    "friction>) dropped: the regressor has no Coulomb-friction column"
                )
                joint.frictionloss = 0.0
    try:
        pin_model = (
            pin.buildModelFromUrdf(str(p)) if kind == "URDF" else pin.buildModelFromMJCF(str(p))
        )
    except Exception as exc:  # Pinocchio raises ValueError/RuntimeError
        raise ModelError(f"{p}: Pinocchio cannot load the {kind}: {_one_line(exc)}") from None

    movable = [pin_model.names[i] for i in range(1, pin_model.njoints)]
    if not movable:
        raise ModelError(f"{p}: the model has no movable joint")
    for i in range(1, pin_model.njoints):
        _joint_kind(pin_model, i, str(p))
    mimic = _urdf_mimic_joints(root) if kind == "URDF" else _mjcf_mimic_joints(spec)
    selected = _select_joints(joints, movable, mimic, p)
    locked = [name for name in movable if name not in selected]
    posture = _locked_posture(pin_model, locked, locked_posture or {}, p)
    if locked:
        pin_model = _lock_joints(spec, pin_model, posture, p)
    names = [pin_model.names[i] for i in range(1, pin_model.njoints)]
    _refuse_equalities(spec, p)
    _check_mass_matrix(pin_model, tuple(names), str(p))  # before MuJoCo's terser refusal

    for actuator in list(spec.actuators):
        spec.delete(actuator)
    for key in list(spec.keys):
        spec.delete(key)
    spec_joints = {j.name for j in spec.joints}
    for name in names:
        if name not in spec_joints:
            raise ModelError(f"{p}: joint {name!r} is in Pinocchio's model but not in MuJoCo's")
        motor = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        motor.gear[0] = 1.0
        motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        motor.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE
    mj_model = _compile(spec, kind, p)
    pin_model.gravity = pin.Motion(np.concatenate([_mj_gravity(mj_model), np.zeros(3)]))
    robot = RobotModel.from_models(
        mj_model, pin_model, path=p, tolerance=tolerance, n_check=n_check
    )
    return dataclasses.replace(
        robot,
        locked_joints=tuple(posture),
        locked_posture=tuple(float(v) for v in posture.values()),
        notes=tuple(notes),
    )


# -- helpers ---------------------------------------------------------------------------


def _file_kind(p: Path) -> tuple[str, ET.Element]:
    try:
        root = ET.parse(p).getroot()
    except ET.ParseError as exc:
        raise ModelError(f"{p}: malformed XML: {_one_line(exc)}") from None
    except OSError as exc:
        raise ModelError(f"{p}: cannot read: {exc.strerror}") from None
    if root.tag == "robot":
        return "URDF", root
    if root.tag == "mujoco":
        return "MJCF", root
    raise ModelError(
        f"{p}: neither URDF (<robot>) nor MJCF (<mujoco>): the root element is <{root.tag}>"
    )


def _compile(spec: mujoco.MjSpec, kind: str, p: Path) -> mujoco.MjModel:
    try:
        return spec.compile()
    except Exception as exc:
        text = _one_line(exc)
        if "mass and inertia of moving bodies" in text:
            raise ModelError(
                f"{p}: a movable link has no mass or inertia ({text}); give every link "
                "below a joint an <inertial> with mass > 0"
            ) from None
        raise ModelError(f"{p}: MuJoCo cannot compile the {kind}: {text}") from None


def _urdf_mimic_joints(root: ET.Element) -> dict[str, str]:
    """``{mimic joint: the joint it follows}`` from a URDF's ``<mimic>`` elements."""
    out = {}
    for joint in root.iter("joint"):
        m = joint.find("mimic")
        if m is not None and joint.get("name"):
            out[str(joint.get("name"))] = str(m.get("joint", ""))
    return out


def _mjcf_mimic_joints(spec: mujoco.MjSpec) -> dict[str, str]:
    """``{joint1: joint2}`` of an MJCF's joint equalities (joint1 follows joint2)."""
    return {
        e.name1: e.name2
        for e in spec.equalities
        if e.type == mujoco.mjtEq.mjEQ_JOINT and e.name1 and e.name2
    }


def _select_joints(
    joints: Sequence[str] | None, movable: list[str], mimic: dict[str, str], p: Path
) -> list[str]:
    """The controlled joints: the requested ones (checked), else every non-mimic joint."""
    if joints is None:
        chosen = [name for name in movable if name not in mimic]
        if not chosen:
            raise ModelError(f"{p}: every movable joint is a mimic joint")
        return chosen
    joints = tuple(joints)
    unknown = [j for j in joints if j not in movable]
    if unknown:
        raise ModelError(f"{p}: unknown joint {unknown[0]!r}; movable joints: {', '.join(movable)}")
    if not joints:
        raise ModelError(f"{p}: joints selects no joint; movable joints: {', '.join(movable)}")
    coupled = [j for j in joints if j in mimic]
    if coupled:
        j = coupled[0]
        raise ModelError(
            f"{p}: joint {j!r} mimics {mimic[j]!r} (a coupled joint, e.g. a gripper finger) and "
            "cannot be controlled on its own; leave it out of joints (it is then locked)"
        )
    return [name for name in movable if name in joints]


def _locked_posture(
    pin_model: pin.Model, locked: list[str], given: Mapping[str, float], p: Path
) -> dict[str, float]:
    """Position of every locked joint: as given, else 0, else the middle of its range."""
    unknown = sorted(set(given) - set(locked))
    if unknown:
        raise ModelError(
            f"{p}: locked_posture names {unknown[0]!r}, which is not a locked joint; locked "
            f"joints: {', '.join(locked) or '(none)'}"
        )
    out = {}
    for name in locked:
        i = pin_model.getJointId(name)
        idx = pin_model.idx_qs[i]
        low, high = pin_model.lowerPositionLimit[idx], pin_model.upperPositionLimit[idx]
        bounded = pin_model.nqs[i] == 1 and np.isfinite(low) and np.isfinite(high) and low < high
        if name in given:
            value = float(given[name])
            if not math.isfinite(value) or (bounded and not low <= value <= high):
                raise ModelError(
                    f"{p}: locked_posture of joint {name!r} is {value!r}, outside its range "
                    f"[{low:g}, {high:g}]"
                )
        elif bounded and not low <= 0.0 <= high:
            value = 0.5 * (low + high)
        else:
            value = 0.0
        out[name] = value
    return out


def _lock_joints(
    spec: mujoco.MjSpec, pin_model: pin.Model, posture: dict[str, float], p: Path
) -> pin.Model:
    """Remove the locked joints from both engines at their posture; return Pinocchio's."""
    probe = _compile(spec, "model", p)  # resolved body frames, joint anchors and axes
    q_ref = pin.neutral(pin_model)
    for name, value in posture.items():
        i = pin_model.getJointId(name)
        idx = pin_model.idx_qs[i]
        if pin_model.nqs[i] == 2:  # continuous: (cos, sin)
            q_ref[idx], q_ref[idx + 1] = math.cos(value), math.sin(value)
        else:
            q_ref[idx] = value
        _place_locked_body(spec, probe, name, value, p)
    for eq in list(spec.equalities):
        if eq.type == mujoco.mjtEq.mjEQ_JOINT and (eq.name1 in posture or eq.name2 in posture):
            spec.delete(eq)  # a mimic coupling of a locked joint
    ids = [pin_model.getJointId(name) for name in posture]
    return pin.buildReducedModel(pin_model, ids, q_ref)


def _place_locked_body(
    spec: mujoco.MjSpec, probe: mujoco.MjModel, name: str, value: float, p: Path
) -> None:
    """Delete joint ``name`` from ``spec`` and move its body to where ``value`` put it.

    A hinge at anchor ``c`` with axis ``a`` (body frame) turned by ``θ = value − ref``
    moves the body frame by ``T(c) R(a, θ) T(−c)``; a slide by ``(value − ref) a``:
    ``pos ← pos + R_b (c − R c)`` (hinge) or ``pos + R_b a d`` (slide), ``quat ← quat ⊗ q``.
    """
    joint = spec.joint(name)
    body = joint.parent
    jid = mujoco.mj_name2id(probe, mujoco.mjtObj.mjOBJ_JOINT, name)
    bid = int(probe.jnt_bodyid[jid])
    if int(probe.body_jntadr[bid]) != jid and value != 0.0:
        raise ModelError(
            f"{p}: cannot lock joint {name!r} at {value:g}: it is not the first joint of its "
            "body; lock it at 0 or control it"
        )
    if body.frame is not None and value != 0.0:
        raise ModelError(
            f"{p}: cannot lock joint {name!r} at {value:g}: its body sits in a <frame>"
        )
    pos = np.array(probe.body_pos[bid], dtype=float)
    quat = np.array(probe.body_quat[bid], dtype=float)
    anchor = np.array(probe.jnt_pos[jid], dtype=float)
    axis = np.array(probe.jnt_axis[jid], dtype=float)
    shift = value - float(probe.qpos0[probe.jnt_qposadr[jid]])
    rot_flat = np.zeros(9)
    mujoco.mju_quat2Mat(rot_flat, quat)
    rot_b = rot_flat.reshape(3, 3)
    if probe.jnt_type[jid] == mujoco.mjtJoint.mjJNT_SLIDE:
        pos = pos + rot_b @ (axis * shift)
    else:
        dq = np.zeros(4)
        mujoco.mju_axisAngle2Quat(dq, axis, shift)
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, dq)
        pos = pos + rot_b @ (anchor - rot.reshape(3, 3) @ anchor)
        new = np.zeros(4)
        mujoco.mju_mulQuat(new, quat, dq)
        quat = new
    if value != 0.0:
        body.pos = pos
        body.quat = quat
        body.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT
    spec.delete(joint)


def _refuse_equalities(spec: mujoco.MjSpec, p: Path) -> None:
    """Refuse the equality constraints left: closed chains and couplings of controlled joints."""
    for k, eq in enumerate(spec.equalities):
        label = repr(eq.name) if eq.name else f"#{k}"
        what = mujoco.mjtEq(eq.type).name.removeprefix("mjEQ_").lower()
        if eq.type == mujoco.mjtEq.mjEQ_JOINT:
            raise ModelError(
                f"{p}: equality {label} ({what}) couples joint {eq.name1!r} to {eq.name2!r}: "
                "arm_clac controls independent joints; leave the coupled one out of joints"
            )
        raise ModelError(
            f"{p}: equality {label} ({what}, between {eq.name1!r} and {eq.name2!r}) closes a "
            "kinematic loop: arm_clac handles open serial chains only"
        )


def _joint_kind(pin_model: pin.Model, i: int, where: str) -> str:
    """``"revolute"``, ``"continuous"`` or ``"prismatic"`` of Pinocchio joint ``i``, or refuse."""
    short = pin_model.joints[i].shortname()
    if short in _REVOLUTE:
        return "revolute"
    if short in _CONTINUOUS:
        return "continuous"
    if short in _PRISMATIC:
        return "prismatic"
    why = _UNSUPPORTED_JOINTS.get(short, "not a 1-DoF joint")
    raise ModelError(
        f"{where}: joint {pin_model.names[i]!r} is a {short}; supported: "
        f"{', '.join(JOINT_TYPES)} joints of a fixed-base serial arm, and this is {why}"
    )


def _match_joints(
    mj_model: mujoco.MjModel, pin_model: pin.Model, where: str
) -> tuple[tuple[str, ...], tuple[str, ...], np.ndarray, np.ndarray, np.ndarray]:
    """Joint names and types in Pinocchio order, with Pinocchio/MuJoCo index maps."""
    if pin_model.njoints <= 1 or mj_model.nv == 0:
        raise ModelError(f"{where}: the model has no movable joint")
    names, types, pin_q, mj_qpos, mj_dof = [], [], [], [], []
    for i in range(1, pin_model.njoints):
        name = pin_model.names[i]
        kind = _joint_kind(pin_model, i, where)
        mj_type = (
            mujoco.mjtJoint.mjJNT_SLIDE if kind == "prismatic" else mujoco.mjtJoint.mjJNT_HINGE
        )
        jid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            raise ModelError(f"{where}: joint {name!r} is in Pinocchio's model but not in MuJoCo's")
        if mj_model.jnt_type[jid] != mj_type:
            raise ModelError(
                f"{where}: joint {name!r} is {kind} in Pinocchio but "
                f"{mujoco.mjtJoint(mj_model.jnt_type[jid]).name} in MuJoCo"
            )
        names.append(name)
        types.append(kind)
        pin_q.append(pin_model.idx_qs[i])
        mj_qpos.append(mj_model.jnt_qposadr[jid])
        mj_dof.append(mj_model.jnt_dofadr[jid])
    if mj_model.nv != len(names):
        extra = sorted(
            {
                mujoco.mj_id2name(mj_model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"#{j}"
                for j in range(mj_model.njnt)
            }
            - set(names)
        )
        raise ModelError(f"{where}: MuJoCo has joints Pinocchio lacks: {', '.join(extra)}")
    as_int = lambda xs: np.array(xs, dtype=np.intp)  # noqa: E731
    return tuple(names), tuple(types), as_int(pin_q), as_int(mj_qpos), as_int(mj_dof)


def _check_actuators(mj_model: mujoco.MjModel, names: tuple[str, ...], where: str) -> None:
    if mj_model.nu != len(names):
        raise ModelError(
            f"{where}: the plant needs one motor per joint ({len(names)}), it has {mj_model.nu}"
        )
    for i, name in enumerate(names):
        target = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, name)
        ok = (
            mj_model.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT
            and mj_model.actuator_trnid[i, 0] == target
            and mj_model.actuator_gear[i, 0] == 1.0
            and mj_model.actuator_dyntype[i] == mujoco.mjtDyn.mjDYN_NONE
            and mj_model.actuator_gaintype[i] == mujoco.mjtGain.mjGAIN_FIXED
            and mj_model.actuator_gainprm[i, 0] == 1.0
            and mj_model.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_NONE
            and not mj_model.actuator_ctrllimited[i]
            and not mj_model.actuator_forcelimited[i]
        )
        if not ok:
            raise ModelError(
                f"{where}: actuator {i} must be an unlimited unit-gear motor on joint {name!r}"
            )


def _refuse_unsupported(
    mj_model: mujoco.MjModel,
    pin_model: pin.Model,
    names: tuple[str, ...],
    mj_dof: np.ndarray,
    where: str,
) -> None:
    """Refuse the forces arm_clac's regressor has no column for."""
    checks = (
        ("armature (rotor inertia)", mj_model.dof_armature[mj_dof]),
        ("armature (rotor inertia) in Pinocchio", np.asarray(pin_model.armature)),
        ("frictionloss (dry friction)", mj_model.dof_frictionloss[mj_dof]),
        ("spring stiffness", mj_model.jnt_stiffness[[mj_model.dof_jntid[d] for d in mj_dof]]),
    )
    for what, values in checks:
        bad = np.flatnonzero(np.asarray(values) != 0)
        if bad.size:
            k = int(bad[0])
            raise ModelError(
                f"{where}: joint {names[k]!r} has {what} {values[k]:g}; arm_clac models only "
                "rigid bodies and viscous damping — set it to 0"
            )
    if np.any(mj_model.body_gravcomp != 0):
        raise ModelError(f"{where}: gravity compensation (gravcomp) is not supported")
    if mj_model.opt.density != 0 or mj_model.opt.viscosity != 0:
        raise ModelError(f"{where}: fluid forces (option density/viscosity) are not supported")


def _check_mass_matrix(pin_model: pin.Model, names: tuple[str, ...], where: str) -> None:
    """Refuse a singular mass matrix M(q) (links below a joint with no mass or inertia).

    ``M`` (Pinocchio's ``crba``, upper triangle mirrored) is checked at the neutral
    configuration and :data:`MASS_MATRIX_STATES` random ones; the joint named is the
    largest component of the eigenvector of ``λ_min(M)``.
    """
    data = pin_model.createData()
    rng = np.random.default_rng(CHECK_SEED)
    configs = [pin.neutral(pin_model)]
    for _ in range(MASS_MATRIX_STATES):
        q = pin.neutral(pin_model)
        for i in range(1, pin_model.njoints):
            idx, nq = pin_model.idx_qs[i], pin_model.nqs[i]
            low, high = pin_model.lowerPositionLimit[idx], pin_model.upperPositionLimit[idx]
            if nq == 2:  # continuous: (cos, sin) of a random angle
                angle = rng.uniform(-math.pi, math.pi)
                q[idx], q[idx + 1] = math.cos(angle), math.sin(angle)
            elif nq == 1:
                finite = math.isfinite(low) and math.isfinite(high) and low < high
                q[idx] = rng.uniform(low, high) if finite else rng.uniform(-math.pi, math.pi)
        configs.append(q)
    for q in configs:
        m = pin.crba(pin_model, data, q)
        m = np.triu(m) + np.triu(m, 1).T
        values, vectors = np.linalg.eigh(m)
        if values[0] > MASS_MATRIX_TOLERANCE * max(values[-1], float(np.finfo(float).tiny)):
            continue
        j = int(np.argmax(np.abs(vectors[:, 0])))
        joint_id = pin_model.getJointId(names[j])
        links = [
            f.name for f in pin_model.frames if f.type == pin.BODY and f.parentJoint == joint_id
        ]
        link = f" (link {links[0]!r} and those below it)" if links else ""
        raise ModelError(
            f"{where}: the mass matrix is singular (λ_min(M) = {values[0]:.3g}): joint "
            f"{names[j]!r} moves no mass or inertia{link}; give every movable link an "
            "<inertial> with mass > 0 and a positive-definite inertia"
        )


def _velocity_limits(pin_model: pin.Model, nv: int) -> np.ndarray:
    """Pinocchio's velocity limits (nv,), ``inf`` where the file states none or 0."""
    limits = np.array(pin_model.velocityLimit, dtype=float).reshape(-1)
    if limits.size != nv:
        return np.full(nv, np.inf)
    return np.where((limits > 0) & np.isfinite(limits), limits, np.inf)


def _mj_gravity(mj_model: mujoco.MjModel) -> np.ndarray:
    if mj_model.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_GRAVITY):
        return np.zeros(3)
    return np.array(mj_model.opt.gravity, dtype=float)


def _mj_damping(mj_model: mujoco.MjModel) -> np.ndarray:
    if mj_model.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_DAMPER):
        return np.zeros(mj_model.nv)
    return np.array(mj_model.dof_damping, dtype=float)


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a)
    a.flags.writeable = False
    return a


def _fmt_vec(v: np.ndarray) -> str:
    return "(" + ", ".join(f"{x:g}" for x in v) + ")"


def _one_line(exc: BaseException) -> str:
    """The exception's message on one line (Pinocchio's: only the part after "message:")."""
    text = str(exc)
    if "message:" in text:  # Pinocchio prefixes file, function and line of its C++ source
        text = text.rsplit("message:", 1)[1]
    return " ".join(text.split()) or type(exc).__name__
