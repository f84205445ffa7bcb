"""Force and moment balance of the mandible, in plain numpy (no MuJoCo).

Used to check the solvers independently: at a returned pose the muscle forces,
the three springs and gravity must sum to zero force and zero moment.
"""

from __future__ import annotations

import numpy as np

from jawlab.model.compiled import quat_to_mat
from jawlab.model.params import MUSCLE_NAMES, SIDES, JawParams, mirror


def _side(point: np.ndarray, side: str) -> np.ndarray:
    return point if side == "left" else mirror(point)


def net_wrench(
    params: JawParams, tooth: str, qpos: np.ndarray, activation: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Net force (n, 3) in N and net moment about the centre of mass (n, 3) in N m
    acting on the mandible at poses ``qpos`` (n, 7; centre of mass + quaternion)."""
    com0 = params.centre_of_mass
    com = qpos[:, :3]
    rot = quat_to_mat(qpos[:, 3:7])

    def world(point0: np.ndarray) -> np.ndarray:
        """World position of a mandible point whose unloaded position is ``point0``."""
        return com + np.einsum("nij,j->ni", rot, point0 - com0)

    force = np.zeros_like(com)
    moment = np.zeros_like(com)

    def apply(point: np.ndarray, f: np.ndarray) -> None:
        nonlocal force, moment
        force = force + f
        moment = moment + np.cross(point - com, f)

    k = 0
    for muscle in MUSCLE_NAMES:
        for side in SIDES:
            insertion = world(_side(params.insertion(muscle), side))
            line = _side(params.origin(muscle), side) - insertion
            unit = line / np.linalg.norm(line, axis=1, keepdims=True)
            apply(insertion, params.max_force(muscle) * activation[:, k : k + 1] * unit)
            k += 1
    for side in SIDES:
        anchor = _side(params.tmj_left, side)
        condyle = world(anchor)
        apply(condyle, -params.tmj_stiffness * (condyle - anchor))
    bite0 = params.tooth(tooth)
    bite = world(bite0)
    apply(bite, -params.food_stiffness * (bite - bite0))
    force = force + np.array([0.0, -params.mass * params.gravity, 0.0])
    return force, moment


def spring_forces(params: JawParams, tooth: str, qpos: np.ndarray) -> dict[str, np.ndarray]:
    """The reported forces recomputed from the pose: ``K * (position - anchor)``."""
    com0 = params.centre_of_mass
    rot = quat_to_mat(qpos[:, 3:7])

    def displacement(point0: np.ndarray) -> np.ndarray:
        return qpos[:, :3] + np.einsum("nij,j->ni", rot, point0 - com0) - point0

    return {
        "food": params.food_stiffness * displacement(params.tooth(tooth)),
        "tmj_left": params.tmj_stiffness * displacement(params.tmj_left),
        "tmj_right": params.tmj_stiffness * displacement(mirror(params.tmj_left)),
    }
