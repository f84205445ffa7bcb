"""The batch API: every parameter set for every activation row, in parallel over the
sets (numba's ``prange``), with the inputs checked once at the door.

The per-case functions allocate
nothing and are compiled without numba's reference counting (``_nrt=False``), and
the batch loops hand them per-set copies of a row rather than views of the shared
arrays: otherwise every call would update, atomically and across threads, the
reference counts of its array arguments, which cost more than the arithmetic.

Each case starts from something determined by its own parameter set and
activation row only, so each result depends only on those: never on the batch it
is in, nor on thread scheduling (bit-identical reruns).
"""

from __future__ import annotations

import numba
import numpy as np
from numba import prange

from jawlab.model.directions import DIRECTIONS, LOCATIONS
from jawlab.model.params import MUSCLE_NAMES
from jawlab.solvers.checks import check_activation
from jawlab.solvers.kernel._jit import njit
from jawlab.solvers.kernel.block import (
    N_BLOCK,
    N_BLOCK_INT,
    W,
    _lane_pose,
    _load_block,
    _newton_block,
)
from jawlab.solvers.kernel.convergence import MAX_ITER
from jawlab.solvers.kernel.fast import _N_LIN, _linearise
from jawlab.solvers.kernel.forces import _contact_consistent, _spring_force, _wrench
from jawlab.solvers.kernel.layout import (
    _BITE_POINT,
    _CONDYLE_LEFT,
    _CONDYLE_RIGHT,
    _G_COM,
    _G_K,
    _G_UNILATERAL,
    _N_GEOM,
    LAYOUT,
    N_ACTUATORS,
    N_PACKED,
    _expand,
    _set_contact,
)
from jawlab.solvers.kernel.pose import _quat_to_mat, _quat_to_rotvec, _retract, _rotate_world
from jawlab.solvers.kernel.reference import _newton_reference, _solve6
from jawlab.solvers.result import NotSettledError

# Peak reduction order: location (tooth, tmj_left, tmj_right) x direction.
_DIR_AXIS = np.array([DIRECTIONS[d][0] for d in DIRECTIONS], dtype=np.int64)
_DIR_SIGN = np.array([DIRECTIONS[d][1] for d in DIRECTIONS], dtype=np.float64)
assert LOCATIONS == ("tooth", "tmj_left", "tmj_right")  # the kernel's output order


#: ``equilibrium`` codes of a case: one equilibrium, none (the unilateral joint's
#: pattern has no static equilibrium: no number is given), or several contact sets each
#: with its own (the first in :data:`~jawlab.solvers.kernel.layout.CONTACT_SETS` order is
#: given).
EQ_ONE, EQ_NONE, EQ_SEVERAL = 0, 1, 2
EQUILIBRIUM_WORDS = ("ok", "none", "several")


@njit(cache=True)
def _linear_parts(geom):
    """:func:`~jawlab.solvers.kernel.fast._linearise` of every contact set the joint
    model has (one for the spring, four for the unilateral joint): (sets, _N_LIN, 42);
    ``geom`` is left holding the first set (both engaged)."""
    nsets = 4 if geom[_G_UNILATERAL] != 0.0 else 1
    lin4 = np.empty((nsets, _N_LIN, 6, 7))
    for c in range(nsets):
        _set_contact(geom, c)
        _linearise(geom, lin4[c])
    _set_contact(geom, 0)
    return lin4.reshape((nsets, _N_LIN, 42))


@njit(cache=True, _nrt=False)
def _row(geom, nsets, act, max_iter, t, q, rot, g, jac, dx, keep):
    """One activation row by plain Newton
    (:func:`~jawlab.solvers.kernel.reference._newton_reference`): (status, equilibrium
    code).  The spring (``nsets`` 1): one solve, code :data:`EQ_ONE`.  The unilateral
    joint: the active-set solve, every contact set in turn, the consistent solutions
    counted (:func:`~.forces._contact_consistent`); the first is left in ``(t, q, rot)``
    and ``geom`` holds its set (for the reported forces).  A set whose Newton fails, or
    turns past MAX_ROTATION, has no equilibrium.  ``keep`` (7,) is scratch.  Status:
    Newton's steps, or -1 (spring only) if failed."""
    if nsets == 1:
        return _newton_reference(geom, act, max_iter, t, q, rot, g, jac, dx), EQ_ONE
    found, chosen, steps = 0, -1, 0
    for c in range(nsets):
        _set_contact(geom, c)
        # Plain Newton (the exact Jacobian at every step): a set with a free joint may
        # have far roots whose basins the fast path's chord steps cross differently, and
        # every solver (the numpy active sets, MuJoCo static) takes this path.
        it = _newton_reference(geom, act, max_iter, t, q, rot, g, jac, dx)
        if it < 0 or not _contact_consistent(geom, t, rot):
            continue
        found += 1
        if found == 1:
            chosen, steps = c, it
            for i in range(3):
                keep[i] = t[i]
            for i in range(4):
                keep[3 + i] = q[i]
    if found == 0:
        _set_contact(geom, 0)
        for i in range(3):
            t[i] = np.nan
        for i in range(4):
            q[i] = np.nan
        _quat_to_mat(q, rot)
        return 0, EQ_NONE
    _set_contact(geom, chosen)
    for i in range(3):
        t[i] = keep[i]
    for i in range(4):
        q[i] = keep[3 + i]
    _quat_to_mat(q, rot)
    return steps, EQ_ONE if found == 1 else EQ_SEVERAL


@njit(cache=True)
def _set_scratch(p):
    """One parameter set's geometry, linear parts and per-row scratch: ``(geom, lin, t, q,
    rot, g, jac, dx, keep, S, P, a6, perm6, act)``.  Per-row data go through this set's
    own scratch rather than views of the shared arrays, whose reference counts every
    thread would otherwise update per row."""
    geom = np.empty(_N_GEOM)
    _expand(p, geom)
    lin = _linear_parts(geom)
    return (geom, lin, np.empty(3), np.empty(4), np.empty(9), np.empty(6), np.empty((6, 7)),
            np.empty(6), np.empty(7), np.empty(N_BLOCK), np.empty(N_BLOCK_INT, dtype=np.int64),
            np.empty((6, 7)), np.empty(6, dtype=np.int64), np.empty(N_ACTUATORS))


@njit(cache=True, _nrt=False)
def _solve_row(activation, j, geom, lin, reference, max_iter, t, q, rot, g, jac, dx, keep, S,
               P, a6, perm6, act):
    """Row ``j`` of one set (rows visited in order): its (status, equilibrium code), its
    pose left in ``(t, q, rot)``.  The paper's spring by the fast path, :data:`W` rows
    at a time as SIMD lanes (:mod:`~jawlab.solvers.kernel.block`: the block starting at
    ``j`` is solved when ``j % W == 0``); the reference Newton and the unilateral joint's
    active sets row by row (:func:`_row`)."""
    if lin.shape[0] == 1 and not reference:
        if j % W == 0:
            _load_block(activation, j, S)
            _newton_block(geom, lin[0], S, P, max_iter, a6, perm6, act)
        return _lane_pose(S, P, j % W, t, q, rot), EQ_ONE
    for k in range(N_ACTUATORS):
        act[k] = activation[j, k]
    return _row(geom, lin.shape[0], act, max_iter, t, q, rot, g, jac, dx, keep)


@njit(cache=True)
def _solve_set(p, activation, max_iter, reference, food, tmj_l, tmj_r, trans, rotv, status,
               eq):
    """All activation rows of one parameter set; outputs are this set's (n, 3) rows."""
    geom, lin, t, q, rot, g, jac, dx, keep, S, P, a6, perm6, act = _set_scratch(p)
    out = np.empty(3)
    for j in range(activation.shape[0]):
        status[j], eq[j] = _solve_row(activation, j, geom, lin, reference, max_iter, t, q, rot,
                                      g, jac, dx, keep, S, P, a6, perm6, act)
        _spring_force(geom, t, rot, _BITE_POINT, out)
        for i in range(3):
            food[j, i] = out[i]
        _spring_force(geom, t, rot, _CONDYLE_LEFT, out)
        for i in range(3):
            tmj_l[j, i] = out[i]
        _spring_force(geom, t, rot, _CONDYLE_RIGHT, out)
        for i in range(3):
            tmj_r[j, i] = out[i]
        _quat_to_rotvec(q, out)
        for i in range(3):
            trans[j, i] = t[i]
            rotv[j, i] = out[i]


@njit(parallel=True, cache=True)
def _solve_kernel(packed, activation, max_iter, reference, food, tmj_l, tmj_r, trans, rotv,
                  status, eq):
    for s in prange(packed.shape[0]):
        _solve_set(packed[s], activation, max_iter, reference, food[s], tmj_l[s], tmj_r[s], trans[s],
                   rotv[s], status[s], eq[s])


@njit(cache=True)
def _peaks_set(p, activation, max_iter, reference, dir_axis, dir_sign, peaks, ext):
    """Peaks (3, 5) of one parameter set; returns (failures, first failing row or -1).

    ``ext`` (5,): over the rows that converged, the largest rotation (rad, the norm of
    the rotation vector), the largest spring displacement (m: a zero-rest-length
    spring's force over its stiffness, at the food and both condyles) and 1.0 if any
    pose or force is not finite (else 0.0): the equilibrium limits the global analyses
    check at every equilibrium, computed here so that no (n, 3) array is ever formed;
    then the number of rows with no equilibrium (left out of the peaks) and with several
    (the unilateral joint's; their first contact set's forces are in the peaks)."""
    geom, lin, t, q, rot, g, jac, dx, keep, S, P, a6, perm6, act = _set_scratch(p)
    force, rotv = np.empty(3), np.empty(3)
    points = (_BITE_POINT, _CONDYLE_LEFT, _CONDYLE_RIGHT)  # LOCATIONS order
    # Each point's spring stiffness (geometry order: left TMJ, right TMJ, food).
    stiffness = (geom[_G_K + 2], geom[_G_K], geom[_G_K + 1])
    for loc in range(3):
        for d in range(dir_axis.shape[0]):
            peaks[loc, d] = -np.inf
    ext[0], ext[1], ext[2], ext[3], ext[4] = 0.0, 0.0, 0.0, 0.0, 0.0
    failures, first = 0, -1
    for j in range(activation.shape[0]):
        it, code = _solve_row(activation, j, geom, lin, reference, max_iter, t, q, rot, g, jac,
                              dx, keep, S, P, a6, perm6, act)
        if it < 0:
            failures += 1
            if first < 0:
                first = j
            continue
        if code == EQ_NONE:
            ext[3] += 1.0
            continue
        if code == EQ_SEVERAL:
            ext[4] += 1.0
        finite = np.isfinite(t[0]) and np.isfinite(t[1]) and np.isfinite(t[2])
        for loc in range(3):
            _spring_force(geom, t, rot, points[loc], force)
            for d in range(dir_axis.shape[0]):
                value = dir_sign[d] * force[dir_axis[d]]
                if value > peaks[loc, d]:
                    peaks[loc, d] = value
            moved = np.sqrt(force[0] * force[0] + force[1] * force[1]
                            + force[2] * force[2]) / stiffness[loc]
            finite = finite and np.isfinite(moved)
            if moved > ext[1]:
                ext[1] = moved
        _quat_to_rotvec(q, rotv)
        angle = np.sqrt(rotv[0] * rotv[0] + rotv[1] * rotv[1] + rotv[2] * rotv[2])
        if angle > ext[0]:
            ext[0] = angle
        if not (finite and np.isfinite(angle)):
            ext[2] = 1.0
    return failures, first


@njit(parallel=True, cache=True)
def _peaks_kernel(packed, activation, max_iter, reference, dir_axis, dir_sign, peaks, failures,
                  first, ext):
    for s in prange(packed.shape[0]):
        failures[s], first[s] = _peaks_set(packed[s], activation, max_iter, reference, dir_axis,
                                           dir_sign, peaks[s], ext[s])


@njit(cache=True)
def _tangent_steps(packed, which, contact, exact, activation, qpos, wrench, out_qpos,
                   out_step):
    """One Newton step per case on a wrench measured elsewhere, with this kernel's
    analytic Jacobian.

    ``qpos`` (n, 7) are MuJoCo free-joint poses (centre of mass, body-to-world unit
    quaternion; the unloaded orientation is the identity, so the quaternion is the
    kernel's ``q``) and ``wrench`` (n, 6) MuJoCo's generalised force there: net force
    (world frame) and moment about the centre of mass in the *body* frame, which is
    rotated to the world frame so that the Jacobian of
    :func:`~jawlab.solvers.kernel.forces._wrench` applies.
    ``out_step`` is the max-norm of the step (m, rad), ``inf`` if the Jacobian is
    singular or not finite.
    """
    geom = np.empty(_N_GEOM)
    t, q, rot = np.empty(3), np.empty(4), np.empty(9)
    g, gw, jac, dx = np.empty(6), np.empty(6), np.empty((6, 7)), np.empty(6)
    for i in range(qpos.shape[0]):
        _expand(packed[which[i]], geom)
        _set_contact(geom, contact[i])
        for j in range(3):
            t[j] = qpos[i, j] - geom[_G_COM + j]
        for j in range(4):
            q[j] = qpos[i, 3 + j]
        _quat_to_mat(q, rot)
        _wrench(geom, activation[i], t, rot, g, jac, True)
        for j in range(3):
            gw[j] = wrench[i, j]
            gw[3 + j] = (rot[3 * j] * wrench[i, 3] + rot[3 * j + 1] * wrench[i, 4]
                         + rot[3 * j + 2] * wrench[i, 5])
        step = np.inf
        if _solve6(jac, gw, dx):
            step = 0.0
            for j in range(6):
                step = max(step, abs(dx[j]))
        out_step[i] = step
        if not step < np.inf:
            for j in range(7):
                out_qpos[i, j] = qpos[i, j]
            continue
        for j in range(3):
            out_qpos[i, j] = qpos[i, j] + dx[j]
        if exact:  # the reference Newton's exact rotation (the unilateral active sets)
            _rotate_world(q, dx[3], dx[4], dx[5])
        else:
            _retract(q, dx[3], dx[4], dx[5])
        for j in range(4):
            out_qpos[i, 3 + j] = q[j]


# ============================================================== Python wrappers
def _check_packed(packed: np.ndarray) -> np.ndarray:
    packed = np.asarray(packed, dtype=np.float64)
    if packed.ndim != 2 or packed.shape[1] != N_PACKED:
        raise ValueError(
            f"packed must have shape (m, {N_PACKED}) (stack pack_params vectors), "
            f"got {packed.shape}"
        )
    if not np.all(np.isfinite(packed)):
        bad = int(np.argwhere(~np.isfinite(packed))[0, 0])
        raise ValueError(f"packed parameter set {bad} has non-finite values")

    def positive(field: str, allow_zero: bool = False) -> None:
        values = packed[:, LAYOUT[field]]
        bad = values < 0 if allow_zero else values <= 0
        if bad.any():
            row = int(np.argwhere(bad)[0, 0])
            raise ValueError(
                f"packed parameter set {row}: {field} must be "
                f"{'non-negative' if allow_zero else 'positive'}, got {values[row].tolist()}"
            )

    positive("tmj.stiffness")
    positive("food.stiffness")
    model = packed[:, LAYOUT["tmj.model"]][:, 0]
    bad = (model != 0.0) & (model != 1.0)
    if bad.any():
        row = int(np.argmax(bad))
        raise ValueError(f"packed parameter set {row}: tmj.model must be 0 (spring) or 1 "
                         f"(unilateral), got {model[row]!r}")
    positive("mandible.mass", allow_zero=True)
    positive("gravity", allow_zero=True)
    for name in MUSCLE_NAMES:
        positive(f"muscles.{name}.max_force", allow_zero=True)
        gap = packed[:, LAYOUT[f"muscles.{name}.origin"]] - packed[
            :, LAYOUT[f"muscles.{name}.insertion"]
        ]
        short = np.linalg.norm(gap, axis=1) < 1e-9
        if short.any():
            row = int(np.argwhere(short)[0, 0])
            raise ValueError(
                f"packed parameter set {row}: muscles.{name} insertion coincides with its origin"
            )
    return np.ascontiguousarray(packed)


def _check_max_iter(max_iter: int) -> int:
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise ValueError(f"max_iter must be a positive integer, got {max_iter!r}")
    return int(max_iter)


def _not_settled(count: int, total: int, where: tuple[int, int], activation: np.ndarray,
                 max_iter: int) -> NotSettledError:
    s, j = where
    return NotSettledError(
        f"kernel: {count} of {total} cases did not converge in {max_iter} Newton iterations "
        f"(e.g. parameter set {s}, activation row {j}: {activation[j].tolist()})"
    )


def solve_equilibria(
    packed: np.ndarray, activation: np.ndarray, *, _max_iter: int = MAX_ITER
) -> dict[str, np.ndarray]:
    """Static equilibria of every parameter set for every activation row.

    Parameters
    ----------
    packed : numpy.ndarray
        ``(m, N_PACKED)`` parameter sets from :func:`pack_params` (SI).
    activation : numpy.ndarray
        ``(n, 8)`` activations in [0, 1], :data:`jawlab.model.patterns.ACTUATORS` order.

    Returns
    -------
    dict of numpy.ndarray
        ``food`` (the tooth on the food), ``tmj_left``, ``tmj_right`` (each condyle
        on the skull): ``(m, n, 3)`` forces in N; ``translation`` ``(m, n, 3)`` of
        the centre of mass in m; ``rotation`` ``(m, n, 3)`` rotation vectors in rad.

    Raises
    ------
    ValueError
        Malformed or non-physical inputs.
    jawlab.solvers.result.NotSettledError
        Any case did not converge; no numbers are returned then.
    """
    return _solve(packed, activation, _max_iter, False)


def _solve_reference(packed: np.ndarray, activation: np.ndarray,
                     max_iter: int = MAX_ITER) -> dict[str, np.ndarray]:
    """:func:`solve_equilibria` by the plain Newton of
    :func:`~jawlab.solvers.kernel.reference._newton_reference` (exact
    Jacobian at every step), the reference for tests and benchmarks."""
    return _solve(packed, activation, max_iter, True)


def _solve(packed: np.ndarray, activation: np.ndarray, max_iter: int,
           reference: bool) -> dict[str, np.ndarray]:
    packed = _check_packed(packed)
    activation = check_activation(activation)
    max_iter = _check_max_iter(max_iter)
    m, n = packed.shape[0], activation.shape[0]
    out = {k: np.empty((m, n, 3)) for k in ("food", "tmj_left", "tmj_right", "translation",
                                             "rotation")}
    status = np.empty((m, n), dtype=np.int64)
    eq = np.zeros((m, n), dtype=np.int64)
    if m == 1 and n:
        # One parameter set (the optimisers' calls, thousands of them): solved in this
        # thread, since waking numba's thread pool for one set costs more than the solve.
        _solve_set(packed[0], activation, max_iter, reference, out["food"][0],
                   out["tmj_left"][0], out["tmj_right"][0], out["translation"][0],
                   out["rotation"][0], status[0], eq[0])
    elif m and n:
        _solve_kernel(packed, activation, max_iter, reference, out["food"], out["tmj_left"],
                      out["tmj_right"], out["translation"], out["rotation"], status, eq)
    failed = status < 0
    if failed.any():
        s, j = np.argwhere(failed)[0]
        raise _not_settled(int(failed.sum()), m * n, (int(s), int(j)), activation, max_iter)
    out["equilibrium"] = eq
    return out


def peak_forces(
    packed: np.ndarray, activation: np.ndarray, *, _max_iter: int = MAX_ITER
) -> np.ndarray:
    """Peak forces of every parameter set over the activation rows, fused with the solve.

    Parameters
    ----------
    packed : numpy.ndarray
        ``(m, N_PACKED)`` parameter sets from :func:`pack_params` (SI).
    activation : numpy.ndarray
        ``(n, 8)`` activations in [0, 1], ``n >= 1``.

    Returns
    -------
    numpy.ndarray
        ``(m, 3, 5)`` in N: locations in :data:`jawlab.solvers.peaks.LOCATIONS` order (tooth,
        tmj_left, tmj_right), directions in :data:`jawlab.solvers.peaks.DIRECTIONS` order
        (left +x, occlusion +y, protrusion +z, right -x, retraction -z); each is the
        maximum of that component over the ``n`` rows.  Memory is O(m), never O(m n).

    Raises
    ------
    ValueError
        Malformed or non-physical inputs, or no activation rows.
    jawlab.solvers.result.NotSettledError
        Any case did not converge.
    """
    peaks, _, failures, first, activation, max_iter = _peaks_run(packed, activation, _max_iter,
                                                                 False)
    if failures.any():
        s = int(np.argmax(failures > 0))
        raise _not_settled(int(failures.sum()), len(peaks) * activation.shape[0],
                           (s, int(first[s])), activation, max_iter)
    return peaks


def _peaks_run(packed, activation, max_iter, reference):
    packed = _check_packed(packed)
    activation = check_activation(activation)
    max_iter = _check_max_iter(max_iter)
    if activation.shape[0] == 0:
        raise ValueError("peak_forces needs at least one activation row")
    m = packed.shape[0]
    peaks = np.empty((m, len(LOCATIONS), len(DIRECTIONS)))
    ext = np.zeros((m, 5))
    failures = np.zeros(m, dtype=np.int64)
    first = np.full(m, -1, dtype=np.int64)
    if m:
        _peaks_kernel(packed, activation, max_iter, reference, _DIR_AXIS, _DIR_SIGN, peaks,
                      failures, first, ext)
    return peaks, ext, failures, first, activation, max_iter


def peak_forces_checked(
    packed: np.ndarray, activation: np.ndarray, *, reference: bool = False,
    _max_iter: int = MAX_ITER,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`peak_forces` (the same numbers, to the bit) with what the global analyses
    check at every equilibrium, and without raising for a set that does not converge.

    Returns ``(peaks (m, 3, 5) N, extremes (m, 3), failures (m,))``: ``extremes`` holds,
    over each set's converged rows, the largest rotation (rad), the largest spring
    displacement (m) and 1.0 where a pose or force is not finite; ``failures`` counts the
    rows that did not converge (their peaks are then of the other rows and mean
    nothing).  ``reference``: plain Newton (an exact Jacobian at every step) instead of
    the fast chord iteration.
    """
    peaks, ext, failures, _, _, _ = _peaks_run(packed, activation, _max_iter, bool(reference))
    return peaks, ext, failures


def tangent_steps(
    packed: np.ndarray, which: np.ndarray, activation: np.ndarray, qpos: np.ndarray,
    wrench: np.ndarray, contact: np.ndarray | None = None, exact: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Newton steps for MuJoCo's static solver: the analytic Jacobian applied to a
    generalised force measured by MuJoCo.

    Parameters
    ----------
    packed : numpy.ndarray
        ``(m, N_PACKED)`` parameter sets (one per compiled jaw).
    which : numpy.ndarray
        ``(n,)`` integer index into ``packed`` for each case.
    activation : numpy.ndarray
        ``(n, 8)`` activations.
    qpos : numpy.ndarray
        ``(n, 7)`` free-joint poses (m, unit quaternion).
    wrench : numpy.ndarray
        ``(n, 6)`` MuJoCo's generalised force at ``qpos``: force (N, world frame) and
        moment about the centre of mass (N m, body frame).
    contact : numpy.ndarray, optional
        ``(n,)`` the contact set held in each case (index into
        :data:`~jawlab.solvers.kernel.layout.CONTACT_SETS`; default 0, both joints
        engaged, which is the paper's spring).
    exact : bool
        Rotate by the step exactly (as the reference Newton does) rather than to first
        order: the unilateral joint's active sets, whose far roots' basins depend on it.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        The stepped poses ``(n, 7)`` and each step's max-norm ``(n,)`` in m and rad
        (``inf``, pose unchanged, where the Jacobian is singular).
    """
    n = qpos.shape[0]
    out_qpos, out_step = np.empty((n, 7)), np.empty(n)
    if n:
        contact = np.zeros(n, dtype=np.int64) if contact is None else contact
        _tangent_steps(np.ascontiguousarray(packed, dtype=np.float64),
                       np.ascontiguousarray(which, dtype=np.int64),
                       np.ascontiguousarray(contact, dtype=np.int64), bool(exact),
                       np.ascontiguousarray(activation, dtype=np.float64),
                       np.ascontiguousarray(qpos, dtype=np.float64),
                       np.ascontiguousarray(wrench, dtype=np.float64), out_qpos, out_step)
    return out_qpos, out_step


def threads() -> int:
    """Threads the kernels run on (numba's pool; set with ``NUMBA_NUM_THREADS``)."""
    return numba.get_num_threads()
