"""The compiled MuJoCo jaw and what every solver needs from it.

:class:`CompiledJaw` compiles the MJCF once and knows where things live in the
MuJoCo arrays: the rollout state layout, the sensors that give the positions of
the spring ends, and the spring anchors.  Solvers batch their work through
``mujoco.rollout``, which steps many independent cases in C on a thread pool.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import mujoco
import numpy as np

from jawlab.model.mjcf import JawLayout, build_mjcf
from jawlab.model.params import JawParams

_FULLPHYSICS = mujoco.mjtState.mjSTATE_FULLPHYSICS.value


def _state_offset(model: mujoco.MjModel, bit: mujoco.mjtState) -> int:
    """Offset of one component inside an mjSTATE_FULLPHYSICS vector (components are
    stored in increasing bit order)."""
    below = _FULLPHYSICS & (bit.value - 1)
    return mujoco.mj_stateSize(model, below)


def per_case(models, which: np.ndarray) -> list:
    """The model of each case, as the list ``mujoco.rollout`` takes: ``models[which[i]]``,
    gathered in one C loop (a Python loop costs a microsecond a case)."""
    if len(models) == 1:
        return [models[0]] * len(which)
    table = np.empty(len(models), dtype=object)
    table[:] = list(models)
    return table[which].tolist()


def default_threads() -> int:
    """Threads for MuJoCo's rollout pool: the cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


@dataclass
class CompiledJaw:
    """One jaw model (parameters + bite point) compiled for MuJoCo."""

    params: JawParams
    tooth: str
    xml: str = field(init=False, repr=False)
    model: mujoco.MjModel = field(init=False, repr=False)
    #: Solver-specific compiled copies, built on first use (see static/dynamic).
    cache: dict = field(init=False, repr=False, default_factory=dict)

    def __post_init__(self) -> None:
        self.layout = JawLayout(self.tooth)
        # The solvers' copy: the physics without the drawn geometry (see build_mjcf).
        self.xml = build_mjcf(self.params, self.tooth, visual=False).to_xml_string(precision=17)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        m = self.model
        self.nstate = mujoco.mj_stateSize(m, _FULLPHYSICS)
        self.qpos_slice = slice(
            _state_offset(m, mujoco.mjtState.mjSTATE_QPOS),
            _state_offset(m, mujoco.mjtState.mjSTATE_QPOS) + m.nq,
        )
        self.qvel_slice = slice(
            _state_offset(m, mujoco.mjtState.mjSTATE_QVEL),
            _state_offset(m, mujoco.mjtState.mjSTATE_QVEL) + m.nv,
        )
        self.qpos0 = m.qpos0.copy()

        def site(name: str) -> np.ndarray:
            return m.site_pos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, name)].copy()

        def tendon_stiffness(name: str) -> float:
            return float(m.tendon_stiffness[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, name)])

        # World sites: their body is the world, so site_pos is the world position.
        self.food_anchor = site("food_anchor")
        self.tmj_anchors = (site("tmj_anchor_left"), site("tmj_anchor_right"))
        self.food_stiffness = tendon_stiffness(self.layout.food_tendon)
        self.tmj_stiffness = tuple(tendon_stiffness(t) for t in self.layout.tmj_tendons)

        def sensor(name: str) -> slice:
            i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, name)
            adr = int(m.sensor_adr[i])
            return slice(adr, adr + int(m.sensor_dim[i]))

        self.bite_sensor = sensor("bite_pos")
        self.condyle_sensors = (sensor("condyle_left_pos"), sensor("condyle_right_pos"))
        # Generalised mass at the unloaded pose: body frame at the centre of mass and
        # on the principal axes, so it is diagonal: (m, m, m, Ixx, Iyy, Izz).
        self.mass_diag = np.concatenate([np.full(3, self.params.mass), self.params.inertia])

    def solver_copy(self) -> mujoco.MjModel:
        """A fresh compiled copy for a solver to adjust (integrator, damping, step).

        Stages that cannot act in this model - it has no contacts, limits or equality
        constraints - are switched off; the physics is unchanged.
        """
        m = mujoco.MjModel.from_xml_string(self.xml)
        m.opt.disableflags |= (
            mujoco.mjtDisableBit.mjDSBL_CONTACT
            | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
            | mujoco.mjtDisableBit.mjDSBL_WARMSTART
        )
        return m

    # ------------------------------------------------------------------ states
    def initial_states(self, qpos: np.ndarray, qvel: np.ndarray | None = None) -> np.ndarray:
        """(n, nstate) rollout states at time 0 with the given qpos (and qvel, default 0)."""
        n = qpos.shape[0]
        state = np.zeros((n, self.nstate))
        state[:, self.qpos_slice] = qpos
        if qvel is not None:
            state[:, self.qvel_slice] = qvel
        return state

    def spring_forces(self, sensordata: np.ndarray) -> dict[str, np.ndarray]:
        """Forces (N) each spring end exerts on the skull/food: ``K * (position - anchor)``.

        ``food``: the tooth on the food; ``tmj_left``/``tmj_right``: each condyle on the skull.
        """
        bite = sensordata[:, self.bite_sensor]
        left = sensordata[:, self.condyle_sensors[0]]
        right = sensordata[:, self.condyle_sensors[1]]
        return {
            "food": self.food_stiffness * (bite - self.food_anchor),
            "tmj_left": self.tmj_stiffness[0] * (left - self.tmj_anchors[0]),
            "tmj_right": self.tmj_stiffness[1] * (right - self.tmj_anchors[1]),
        }

    def displacement(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Translation of the centre of mass (m) and rotation vector (rad) from the unloaded pose."""
        translation = qpos[:, :3] - self.qpos0[:3]
        return translation, quat_to_rotvec(qpos[:, 3:7])


# ---------------------------------------------------------------- quaternions
def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (..., 4) quaternions (w, x, y, z), MuJoCo's convention."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def rotvec_to_quat(v: np.ndarray) -> np.ndarray:
    angle = np.linalg.norm(v, axis=-1, keepdims=True)
    half = 0.5 * angle
    # sin(x)/x, safe at 0: the Taylor series is exact to rounding for |x| < 1e-4.
    small = angle < 1e-4
    sinc = np.where(small, 0.5 - angle**2 / 48.0, np.sin(half) / np.where(small, 1.0, angle))
    return np.concatenate([np.cos(half), v * sinc], axis=-1)


def quat_to_rotvec(q: np.ndarray) -> np.ndarray:
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    q = np.where(q[..., :1] < 0, -q, q)
    s = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, q[..., :1])
    scale = np.where(s < 1e-12, 2.0, angle / np.where(s < 1e-12, 1.0, s))
    return q[..., 1:] * scale


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=-2,
    )


def integrate_free(qpos: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """Move free-joint poses (n, 7) by tangent steps (n, 6), as ``mj_integratePos`` does:
    world-frame translation, body-frame rotation."""
    out = np.empty_like(qpos)
    out[:, :3] = qpos[:, :3] + dq[:, :3]
    quat = quat_mul(qpos[:, 3:7], rotvec_to_quat(dq[:, 3:6]))
    out[:, 3:7] = quat / np.linalg.norm(quat, axis=-1, keepdims=True)
    return out
