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


# ------------------------------------------------------------- many parameter sets at once
def geometry(cases) -> dict[str, np.ndarray]:
    """The geometry of (parameters, tooth) cases as arrays over the cases (m, ...), SI:
    ``c0`` centre of mass (m, 3); ``r0`` the 11 mandible points at rest relative to it
    (8 insertions in actuator order, left and right condyle, bite point) (m, 11, 3);
    ``origin`` the 8 muscle origins (m, 8, 3); ``fmax`` (m, 8); ``stiffness`` of the left
    and right TMJ and the food (m, 3); ``weight`` (m,)."""
    c0, r0, origin, fmax, stiffness, weight = [], [], [], [], [], []
    for params, tooth in cases:
        com = params.centre_of_mass
        ins, ori, fm = [], [], []
        for muscle in MUSCLE_NAMES:
            for side in SIDES:
                ins.append(_side(params.insertion(muscle), side))
                ori.append(_side(params.origin(muscle), side))
                fm.append(params.max_force(muscle))
        points = np.array([*ins, params.tmj_left, mirror(params.tmj_left), params.tooth(tooth)])
        c0.append(com)
        r0.append(points - com)
        origin.append(ori)
        fmax.append(fm)
        stiffness.append([params.tmj_stiffness, params.tmj_stiffness, params.food_stiffness])
        weight.append(params.mass * params.gravity)
    return {k: np.asarray(v, dtype=float) for k, v in
            (("c0", c0), ("r0", r0), ("origin", origin), ("fmax", fmax),
             ("stiffness", stiffness), ("weight", weight))}


def _skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices (..., 3, 3) of vectors (..., 3): ``skew(a) @ b == a x b``."""
    z = np.zeros(v.shape[:-1])
    x, y, w = v[..., 0], v[..., 1], v[..., 2]
    return np.stack([np.stack([z, -w, y], -1), np.stack([w, z, -x], -1),
                     np.stack([-y, x, z], -1)], -2)


def wrench_and_stiffness(geom: dict[str, np.ndarray], qpos: np.ndarray,
                         activation: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Net force (m, n, 3) N, net moment about the centre of mass (m, n, 3) N m, and their
    Jacobian ``d(force, moment)/d(translation, rotation)`` (m, n, 6, 6) at poses ``qpos``
    (m, n, 7) of the cases of ``geom`` (:func:`geometry`) under ``activation`` (n, 8).

    Written out by hand from the same physics as :func:`net_wrench` (which it equals; a
    test checks it, and its Jacobian against finite differences): a point force ``f`` at
    lever arm ``r`` with ``df = -A dp`` and ``dp = dt - S_r dtheta`` (rotations in the
    world frame, ``S_r`` the cross-product matrix of ``r``) adds ``-A``, ``A S_r``,
    ``-S_r A`` and ``S_f S_r + S_r A S_r`` to the four blocks; ``A = K I`` for a spring,
    ``(a F / L)(I - u u^T)`` for a muscle of length ``L`` pulling along ``u``.
    """
    c0, r0 = geom["c0"][:, None], geom["r0"]
    rot = quat_to_mat(qpos[..., 3:7])  # (m, n, 3, 3)
    t = qpos[..., :3] - c0  # (m, n, 3)
    r = np.einsum("mnij,mkj->mnki", rot, r0)  # (m, n, 11, 3) lever arms
    p = c0[:, :, None] + t[:, :, None] + r  # world positions
    d = geom["origin"][:, None] - p[:, :, :8]
    length = np.linalg.norm(d, axis=-1)
    u = d / length[..., None]
    pull = activation[None] * geom["fmax"][:, None]  # (m, n, 8) N
    f_muscle = pull[..., None] * u
    rest = (c0 + r0)[:, None, 8:]  # spring anchors (m, 1, 3, 3)
    k = geom["stiffness"][:, None, :, None]
    f_spring = -k * (p[:, :, 8:] - rest)
    f = np.concatenate([f_muscle, f_spring], axis=2)  # (m, n, 11, 3)
    force = f.sum(axis=2)
    force[..., 1] -= geom["weight"][:, None]
    moment = np.cross(r, f).sum(axis=2)
    # The four blocks in closed form, summed over the points (the 3x3 products written
    # out: S_a S_b = b a^T - (a.b) I, and for a muscle A S_r = c (S_r + u w^T), w = r x u).
    eye = np.eye(3)
    c = np.concatenate([pull / length, np.broadcast_to(geom["stiffness"][:, None],
                                                        (*pull.shape[:2], 3))], axis=2)
    muscle = np.zeros(c.shape)
    muscle[..., :8] = c[..., :8]  # the (I - u u^T) part belongs to muscles only
    u_all = np.concatenate([u, np.zeros_like(f_spring)], axis=2)
    w = np.cross(r, u_all)
    def outer_sum(weight, x, y):  # sum_k weight_k x_k y_k^T as a batched (3 x 11)(11 x 3)
        return np.swapaxes(weight[..., None] * x, -1, -2) @ y

    cu = muscle[..., None] * u_all
    jac = np.empty((*force.shape[:2], 6, 6))
    jac[..., :3, :3] = (-c.sum(axis=2)[..., None, None] * eye
                        + np.swapaxes(cu, -1, -2) @ u_all)
    jac[..., :3, 3:] = _skew((c[..., None] * r).sum(axis=2)) + np.swapaxes(cu, -1, -2) @ w
    jac[..., 3:, :3] = np.swapaxes(jac[..., :3, 3:], -1, -2)
    jac[..., 3:, 3:] = (np.swapaxes(r, -1, -2) @ f
                        - (f * r).sum(axis=(2, 3))[..., None, None] * eye
                        + outer_sum(c, r, r) - (c * (r * r).sum(axis=3)).sum(axis=2)[..., None, None] * eye
                        + outer_sum(muscle, w, w))
    return force, moment, jac
