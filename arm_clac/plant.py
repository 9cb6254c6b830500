"""The MuJoCo plant of a run: time settings, integrator, the copy that runs, a plant switch."""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Literal

import mujoco
import numpy as np

from arm_clac.config import check_choice, check_int_range, check_positive, check_steps
from arm_clac.errors import ConfigError
from arm_clac.scenarios import PlantSwitch

BAD_WARNINGS = np.array(
    [
        int(mujoco.mjtWarning.mjWARN_BADQPOS),
        int(mujoco.mjtWarning.mjWARN_BADQVEL),
        int(mujoco.mjtWarning.mjWARN_BADQACC),
    ],
    dtype=np.int64,
)
"""MuJoCo warnings that mean an unstable plant."""

Integrator = Literal["Euler", "implicit", "implicitfast", "RK4"]
INTEGRATORS: dict[str, int] = {
    "Euler": int(mujoco.mjtIntegrator.mjINT_EULER),
    "implicit": int(mujoco.mjtIntegrator.mjINT_IMPLICIT),
    "implicitfast": int(mujoco.mjtIntegrator.mjINT_IMPLICITFAST),
    "RK4": int(mujoco.mjtIntegrator.mjINT_RK4),
}


@dataclass(frozen=True)
class SimulationConfig:
    """Time settings of a closed-loop run.

    Attributes:
        duration: Simulated time [s].
        dt: Control (sampling) period [s]; τ is held over it (zero-order hold).
        substeps: MuJoCo steps per control period; the plant timestep is ``dt/substeps``.
        integrator: MuJoCo integrator of the plant: ``Euler`` (semi-implicit Euler with
            implicit joint damping), ``implicitfast`` (default; MuJoCo's recommendation),
            ``implicit`` or ``RK4``.
    """

    duration: float = 20.0
    dt: float = 0.001
    substeps: int = 1
    integrator: Integrator = "implicitfast"

    def __post_init__(self) -> None:
        check_positive("simulation.duration", self.duration)
        check_positive("simulation.dt", self.dt)
        check_int_range("simulation.substeps", self.substeps, 1, 1000)
        check_choice("simulation.integrator", self.integrator, INTEGRATORS)
        if self.duration < self.dt:
            raise ConfigError(
                f"simulation.duration must be at least one period dt={self.dt}, got {self.duration}"
            )
        check_steps(self.duration, self.dt)

    @property
    def n_steps(self) -> int:
        """Number of control periods, ``round(duration / dt)``."""
        return round(self.duration / self.dt)


def copy_model(model: mujoco.MjModel, sim: SimulationConfig) -> mujoco.MjModel:
    """A copy of ``model`` with the run's plant timestep ``dt/substeps`` and integrator."""
    m = copy.copy(model)
    m.opt.timestep = sim.dt / sim.substeps
    m.opt.integrator = INTEGRATORS[sim.integrator]
    return m


def start_plant(
    model: mujoco.MjModel,
    qpos_index: np.ndarray,
    qvel_index: np.ndarray,
    q0: np.ndarray,
    qd0: np.ndarray,
    sim: SimulationConfig,
) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The run's plant (:func:`copy_model`) and its data at ``(q0, q̇0)``, forward computed."""
    m = copy_model(model, sim)
    d = mujoco.MjData(m)
    d.qpos[qpos_index] = q0
    d.qvel[qvel_index] = qd0
    mujoco.mj_forward(m, d)
    return m, d


def switched_plant(
    m: mujoco.MjModel,
    d: mujoco.MjData,
    switch: PlantSwitch,
    sim: SimulationConfig,
    site: int,
    body: int,
) -> tuple[mujoco.MjModel, mujoco.MjData, int, int]:
    """The composed plant's model and data in the state of ``d``, and its tool point ids.

    Same joints and qpos/qvel layout (the payload has no joint), so ``qpos``, ``qvel``,
    ``act``, ``ctrl`` and the warm start are copied entry for entry and ``mj_forward``
    recomputes everything derived. The tool point's site or body is found by name (ids
    of unnamed ones are kept).
    """
    m2 = copy.copy(switch.model)
    m2.opt.timestep = m.opt.timestep
    m2.opt.integrator = m.opt.integrator
    if (m2.nq, m2.nv, m2.nu, m2.na) != (m.nq, m.nv, m.nu, m.na):
        raise ConfigError("the switched plant must have the same joints and actuators")
    d2 = mujoco.MjData(m2)
    d2.time = d.time
    d2.qpos[:] = d.qpos
    d2.qvel[:] = d.qvel
    d2.act[:] = d.act
    d2.ctrl[:] = d.ctrl
    d2.qacc_warmstart[:] = d.qacc_warmstart
    mujoco.mj_forward(m2, d2)

    def same(kind: mujoco.mjtObj, i: int) -> int:
        name = mujoco.mj_id2name(m, kind, i)
        j = mujoco.mj_name2id(m2, kind, name) if name else -1
        return j if j >= 0 else i

    site2 = same(mujoco.mjtObj.mjOBJ_SITE, site) if site >= 0 else -1
    return m2, d2, site2, same(mujoco.mjtObj.mjOBJ_BODY, body)
