"""Force and moment balance of the mandible, in plain numpy (no MuJoCo).

Used to check the solvers independently: at a returned pose the muscle forces,
the three springs and gravity must sum to zero force and zero moment.

The joint model (``tmj.model``) is applied here as in the kernel
(:func:`jawlab.solvers.kernel.forces._spring_law` states the law): the paper's
isotropic spring, or the unilateral joint, the same spring while its condyle is pressed
into the fossa (``s . n >= 0``, ``s`` the condyle's displacement, ``n`` the fossa normal
from condyle into skull) and no force while it is pulled away.  :func:`active_set_equilibria`
is an independent solution of the unilateral joint: Newton on this module's balance
with each contact set held in turn.
"""

from __future__ import annotations

import numpy as np

from jawlab.model.compiled import quat_to_mat
from jawlab.model.params import MUSCLE_NAMES, SIDES, JawParams, mirror


def _side(point: np.ndarray, side: str) -> np.ndarray:
    return point if side == "left" else mirror(point)


#: The contact sets of the two joints (left engaged, right engaged), in the order the
#: active-set solves try them.
CONTACT_SETS = ((True, True), (True, False), (False, True), (False, False))


def _engaged(unilateral: bool, normal: np.ndarray, displacement: np.ndarray) -> np.ndarray:
    """1.0 where the joint's spring acts, 0.0 where the unilateral joint's condyle is
    pulled away from its fossa (``s . n < 0``): the joint law, for displacements
    (..., 3) of a condyle whose fossa normal is ``normal`` (3,)."""
    if not unilateral:
        return np.ones(displacement.shape[:-1])
    return (displacement @ normal >= 0.0).astype(float)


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
    unilateral = params.tmj_model == "unilateral"
    for side in SIDES:
        anchor = _side(params.tmj_left, side)
        condyle = world(anchor)
        if unilateral:
            on = _engaged(True, _side(params.tmj_normal, side), condyle - anchor)[:, None]
            apply(condyle, -params.tmj_stiffness * on * (condyle - anchor))
        else:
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

    unilateral = params.tmj_model == "unilateral"

    def joint(side: str) -> np.ndarray:
        d = displacement(_side(params.tmj_left, side))
        if unilateral:
            return params.tmj_stiffness * _engaged(True, _side(params.tmj_normal, side), d
                                                   )[:, None] * d
        return params.tmj_stiffness * d

    return {
        "food": params.food_stiffness * displacement(params.tooth(tooth)),
        "tmj_left": joint("left"),
        "tmj_right": joint("right"),
    }


# ------------------------------------------------------------- many parameter sets at once
def geometry(cases) -> dict[str, np.ndarray]:
    """The geometry of (parameters, tooth) cases as arrays over the cases (m, ...), SI:
    ``c0`` centre of mass (m, 3); ``r0`` the 11 mandible points at rest relative to it
    (8 insertions in actuator order, left and right condyle, bite point) (m, 11, 3);
    ``origin`` the 8 muscle origins (m, 8, 3); ``fmax`` (m, 8); ``stiffness`` of the left
    and right TMJ and the food (m, 3); ``weight`` (m,); ``unilateral`` (m,) 1.0 for the
    unilateral joint; ``normal`` (m, 2, 3) the left and right fossa normals."""
    c0, r0, origin, fmax, stiffness, weight = [], [], [], [], [], []
    unilateral, normal = [], []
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
        unilateral.append(1.0 if params.tmj_model == "unilateral" else 0.0)
        normal.append([params.tmj_normal, mirror(params.tmj_normal)])
    return {k: np.asarray(v, dtype=float) for k, v in
            (("c0", c0), ("r0", r0), ("origin", origin), ("fmax", fmax),
             ("stiffness", stiffness), ("weight", weight), ("unilateral", unilateral),
             ("normal", normal))}


def _joint_on(geom: dict[str, np.ndarray], p: np.ndarray, rest: np.ndarray) -> np.ndarray | None:
    """(m, n, 3) multipliers of the three springs' stiffness (1.0 acting, 0.0 off) at
    world positions ``p`` (m, n, 3, 3) of the condyles and bite point, or None where every
    spring acts everywhere (the paper's joint).  ``geom["contact"]`` (m, 2), if given,
    holds a contact set (the active-set solves); otherwise the unilateral joint's law
    decides from the condyles' displacements."""
    contact = geom.get("contact")
    unilateral = geom.get("unilateral")
    if contact is None and (unilateral is None or not np.any(unilateral)):
        return None
    on = np.ones(p.shape[:3])
    if contact is not None:
        on[..., :2] = np.asarray(contact, dtype=float)[:, None, :]
        return on
    press = np.einsum("mnsi,msi->mns", p[:, :, :2] - rest[:, :, :2], geom["normal"])
    on[..., :2] = np.where((unilateral[:, None, None] != 0) & (press < 0.0), 0.0, 1.0)
    return on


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
    on = _joint_on(geom, p[:, :, 8:], rest)
    if on is None:  # the paper's springs: every one acts
        k = geom["stiffness"][:, None, :, None]
        k_springs = np.broadcast_to(geom["stiffness"][:, None], (*pull.shape[:2], 3))
    else:
        k_springs = geom["stiffness"][:, None] * on
        k = k_springs[..., None]
    f_spring = -k * (p[:, :, 8:] - rest)
    f = np.concatenate([f_muscle, f_spring], axis=2)  # (m, n, 11, 3)
    force = f.sum(axis=2)
    force[..., 1] -= geom["weight"][:, None]
    moment = np.cross(r, f).sum(axis=2)
    # The four blocks in closed form, summed over the points (the 3x3 products written
    # out: S_a S_b = b a^T - (a.b) I, and for a muscle A S_r = c (S_r + u w^T), w = r x u).
    eye = np.eye(3)
    c = np.concatenate([pull / length, k_springs], axis=2)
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


# ------------------------------------------------- the unilateral joint by active sets
def _newton_held(geom: dict[str, np.ndarray], activation: np.ndarray, max_iter: int,
                 force_tol: float, moment_tol: float, step_tol: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Newton on :func:`wrench_and_stiffness` from the unloaded pose, for one case (m = 1)
    with its contact set held: poses (n, 7) and whether each row converged."""
    from jawlab.model.compiled import quat_mul, rotvec_to_quat

    n = activation.shape[0]
    qpos = np.tile(np.r_[geom["c0"][0], 1.0, 0.0, 0.0, 0.0], (n, 1))
    done = np.zeros(n, dtype=bool)
    failed = np.zeros(n, dtype=bool)
    for _ in range(max_iter):
        live = np.flatnonzero(~done & ~failed)
        if not live.size:
            break
        force, moment, jac = wrench_and_stiffness(geom, qpos[None, live], activation[live])
        res = np.concatenate([force[0], moment[0]], axis=1)
        settled = (np.abs(force[0]).max(axis=1) < force_tol) & (np.abs(moment[0]).max(axis=1)
                                                                 < moment_tol)
        done[live[settled]] = True
        live, res, jac = live[~settled], res[~settled], jac[0][~settled]
        if not live.size:
            break
        with np.errstate(all="ignore"):
            ok = np.all(np.isfinite(jac), axis=(1, 2)) & np.all(np.isfinite(res), axis=1)
            ok[ok] = np.abs(np.linalg.det(jac[ok])) > 0
        failed[live[~ok]] = True
        live, res, jac = live[ok], res[ok], jac[ok]
        step = -np.linalg.solve(jac, res[..., None])[..., 0]
        qpos[live, :3] += step[:, :3]
        # rotations in the world frame: R <- expm(skew(dtheta)) R
        quat = quat_mul(rotvec_to_quat(step[:, 3:]), qpos[live, 3:7])
        qpos[live, 3:7] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
        small = np.abs(step).max(axis=1) < step_tol
        done[live[small]] = True
        failed[live[~np.all(np.isfinite(step), axis=1)]] = True
    return qpos, done & ~failed


def active_set_equilibria(params: JawParams, tooth: str, activation: np.ndarray, *,
                          max_iter: int = 60, force_tol: float = 1e-9,
                          moment_tol: float = 1e-10, step_tol: float = 1e-12
                          ) -> dict[str, np.ndarray]:
    """The unilateral joint's static equilibria by active sets, in numpy: for each
    contact set of :data:`CONTACT_SETS` the smooth equilibrium with that set held
    (Newton from the unloaded pose on this module's balance, with the free joints'
    springs removed), kept where it is consistent with the set - an engaged condyle
    pressed into its fossa (``s . n >= 0``), a free one on the free side (``s . n <= 0``)
    and within :data:`jawlab.solvers.checks.MAX_DISPLACEMENT` of its rest position.
    A set whose Newton does not converge, or whose root turns past
    :data:`jawlab.solvers.checks.MAX_ROTATION`, has none.

    Returns ``consistent`` (n, 4) bool per contact set; ``count`` (n,) how many sets
    have an equilibrium (0: the pattern has none, >1: several); ``contact`` (n,) the
    first consistent set (-1 if none); ``qpos`` (n, 7) and ``food``, ``tmj_left``,
    ``tmj_right`` (n, 3) N of that set (NaN where there is none)."""
    from jawlab.model.compiled import quat_to_rotvec
    from jawlab.solvers.checks import MAX_DISPLACEMENT, MAX_ROTATION

    activation = np.asarray(activation, dtype=float)
    n = activation.shape[0]
    geom = geometry([(params, tooth)])
    rest = geom["c0"][0] + geom["r0"][0, 8:10]  # the condyles' rest positions
    consistent = np.zeros((n, len(CONTACT_SETS)), dtype=bool)
    poses = np.full((len(CONTACT_SETS), n, 7), np.nan)
    for c, (left, right) in enumerate(CONTACT_SETS):
        held = dict(geom, contact=np.array([[left, right]], dtype=float))
        qpos, ok = _newton_held(held, activation, max_iter, force_tol, moment_tol, step_tol)
        ok &= np.linalg.norm(quat_to_rotvec(qpos[:, 3:7]), axis=1) <= MAX_ROTATION
        rot = quat_to_mat(qpos[:, 3:7])
        condyles = qpos[:, None, :3] + np.einsum("nij,sj->nsi", rot, geom["r0"][0, 8:10])
        press = np.einsum("nsi,si->ns", condyles - rest, geom["normal"][0])
        moved = np.linalg.norm(condyles - rest, axis=2)
        want = np.array([left, right])
        consistent[:, c] = ok & np.all(np.where(want, press >= 0.0, (press <= 0.0)
                                                & (moved <= MAX_DISPLACEMENT)), axis=1)
        poses[c] = qpos
    count = consistent.sum(axis=1)
    contact = np.where(count > 0, np.argmax(consistent, axis=1), -1)
    qpos = np.full((n, 7), np.nan)
    forces = {k: np.full((n, 3), np.nan) for k in ("food", "tmj_left", "tmj_right")}
    for c, (left, right) in enumerate(CONTACT_SETS):
        rows = np.flatnonzero(contact == c)
        if not rows.size:
            continue
        qpos[rows] = poses[c, rows]
        spring = spring_forces(params.replace(**{"tmj.model": "spring"}), tooth, qpos[rows])
        forces["food"][rows] = spring["food"]
        forces["tmj_left"][rows] = spring["tmj_left"] * float(left)
        forces["tmj_right"][rows] = spring["tmj_right"] * float(right)
    return {"consistent": consistent, "count": count, "contact": contact, "qpos": qpos,
            **forces}
