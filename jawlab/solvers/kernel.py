"""Compiled static equilibrium of the jaw: Newton's method in numba, batched and parallel.

The global sensitivity analysis needs millions of equilibria; the MuJoCo static
solver (:mod:`jawlab.solvers.static`) is the reference physics and this kernel is the
same physics written out by hand so that one equilibrium costs microseconds.

Physics (identical to :mod:`jawlab.model.mjcf` and :mod:`jawlab.solvers.balance`)
--------------------------------------------------------------------
The mandible is one rigid body with pose ``(t, R)``: translation of the centre of
mass from its unloaded position ``c0`` and rotation ``R`` from the unloaded
orientation.  A mandible point with unloaded position ``p0`` has lever arm
``r = R (p0 - c0)`` and world position ``p = c0 + t + r``.  Forces on the mandible:

* muscle k: ``a_k F_k u`` with ``u`` the unit vector from the (moving) insertion
  to the (fixed) origin;
* the two TMJs and the food: zero-rest-length isotropic springs ``-K (p - p0)``;
* the weight ``m g`` along -y at the centre of mass.

Equilibrium is zero net force and zero net moment about the centre of mass, six
equations in six unknowns.  Newton's method works in ``(t, dtheta)`` with the
rotation updated multiplicatively, ``R <- expm(skew(dtheta)) R`` (kept as a unit
quaternion), so the kinematics are exact at any rotation; the Jacobian is
analytic.  Writing ``dF = -A dp`` for one point force (``A = K I`` for a spring,
``A = (a F / L)(I - u u^T)`` for a muscle of length ``L``) and ``dp = dt - S_r dtheta``
with ``S_r = skew(r)``, its contribution to the Jacobian of (force, moment) is::

    dF/dt = -A        dF/dtheta = A S_r
    dM/dt = -S_r A    dM/dtheta = S_F S_r + S_r A S_r

and ``dM/dt = (dF/dtheta)^T`` because ``A`` is symmetric and ``S_r`` skew.  The
term ``S_F S_r`` (the force turning with the body) makes the Jacobian
non-symmetric, as the muscles are follower forces.

Algorithm (fast path, :func:`_newton`)
--------------------------------------
Every case starts from the unloaded pose.  There every muscle's wrench and
stiffness are proportional to its activation (its direction and length do not
depend on it) and the springs are at rest, so the wrench and the exact Jacobian at
the unloaded pose are ``g0 + sum_k a_k G_k`` and ``J0 + sum_k a_k M_k``: nine parts
computed once per parameter set (:func:`_linearise`) and weighted by each
activation row.  The first step, the linear prediction, is therefore the same
Newton step as before without evaluating the model.  The second is a Newton step
with the exact Jacobian at the prediction; further steps are chord steps that reuse
its LU factorisation, evaluating only the wrench, for as long as each shrinks the
step at least :data:`_CHORD_RATIO`-fold, and take a fresh exact Jacobian where one
does not.  The rotation is updated by ``q <- normalise(q + (0, dtheta/2) q)``, a
rotation by ``dtheta`` to first order, which is all Newton's method needs.  The
wrench and Jacobian evaluations treat the eight muscles as one branch-free map over
eight lanes (structure of arrays in one per-set scratch vector, an idle muscle being
a zero force), which LLVM vectorises, and sum the lanes in a fixed order; the
activation-weighted sum of the linear parts is likewise one branch-free map.  The
Jacobian is close to negative definite, so it is factorised without row exchanges
(:func:`_lu6_fast`) unless a pivot comes out non-negative or small, when the matrix
is rebuilt and factorised with partial pivoting.  The per-case functions allocate
nothing and are compiled without numba's reference counting (``_nrt=False``), and
the batch loops hand them per-set copies of a row rather than views of the shared
arrays: otherwise every call would update, atomically and across threads, the
reference counts of its array arguments, which cost more than the arithmetic.

The result is exact in the same sense as plain Newton's: the Jacobian only steers
the iteration, while convergence is still judged on the true net wrench (force
below :data:`FORCE_TOL` and moment below :data:`MOMENT_TOL`, or a step below
:data:`STEP_TOL` once the chord iteration contracts at least 20-fold per step), and a
root rotated past :data:`MAX_ROTATION` is still refused.  The previous algorithm
(the exact Jacobian at every step, :func:`_newton_reference`, exposed as
``_solve_reference``) finds the same roots to within about 1e-9 N.

Each case starts from something determined by its own parameter set and
activation row only, so each result depends only on those: never on the batch it
is in, nor on thread scheduling (bit-identical reruns).

Packed parameter layout (SI units, left-side landmarks, world frame, unloaded pose)
-----------------------------------------------------------------------------------
``pack_params`` returns a float64 vector of length :data:`N_PACKED`; :data:`LAYOUT`
maps each field to its slice, named after the parameter file's dotted keys (but
in metres, not centimetres):

=================================  ==================  =====
field                              index               unit
=================================  ==================  =====
``mandible.centre_of_mass``        0:3                 m
``mandible.mass``                  3                   kg
``gravity``                        4                   m/s^2
``tmj.stiffness``                  5                   N/m
``food.stiffness``                 6                   N/m
``tmj.position`` (left condyle)    7:10                m
``tooth`` (left bite point)        10:13               m
``muscles.<name>.max_force``       13 + 7i             N
``muscles.<name>.origin``          14 + 7i:17 + 7i     m
``muscles.<name>.insertion``       17 + 7i:20 + 7i     m
=================================  ==================  =====

with ``i`` the muscle's index in :data:`jawlab.model.params.MUSCLE_NAMES`.  Right-side
landmarks are mirror images (x -> -x) and activations are in
:data:`jawlab.model.patterns.ACTUATORS` order.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import njit, prange

from jawlab.model.directions import DIRECTIONS, LOCATIONS
from jawlab.model.params import MUSCLE_NAMES, JawParams
from jawlab.model.patterns import ACTUATORS
from jawlab.solvers.checks import MAX_ROTATION, check_activation
from jawlab.solvers.result import NotSettledError

# ---------------------------------------------------------------- packed layout
_COM, _MASS, _GRAVITY, _K_TMJ, _K_FOOD, _TMJ, _BITE, _MUSCLES = 0, 3, 4, 5, 6, 7, 10, 13
_MUSCLE_STRIDE = 7  # max_force, origin (3), insertion (3)
N_MUSCLES = len(MUSCLE_NAMES)
N_ACTUATORS = len(ACTUATORS)
assert N_ACTUATORS == 8  # the fast path unrolls over the eight actuators
N_PACKED = _MUSCLES + _MUSCLE_STRIDE * N_MUSCLES


def _layout() -> dict[str, slice]:
    out = {
        "mandible.centre_of_mass": slice(_COM, _COM + 3),
        "mandible.mass": slice(_MASS, _MASS + 1),
        "gravity": slice(_GRAVITY, _GRAVITY + 1),
        "tmj.stiffness": slice(_K_TMJ, _K_TMJ + 1),
        "food.stiffness": slice(_K_FOOD, _K_FOOD + 1),
        "tmj.position": slice(_TMJ, _TMJ + 3),
        "tooth": slice(_BITE, _BITE + 3),
    }
    for i, name in enumerate(MUSCLE_NAMES):
        base = _MUSCLES + _MUSCLE_STRIDE * i
        out[f"muscles.{name}.max_force"] = slice(base, base + 1)
        out[f"muscles.{name}.origin"] = slice(base + 1, base + 4)
        out[f"muscles.{name}.insertion"] = slice(base + 4, base + 7)
    return out


#: Field name -> slice of the packed vector (see the module docstring for units).
LAYOUT: dict[str, slice] = _layout()

# ------------------------------------------------- expanded geometry (kernel-internal)
# Per parameter set the kernel expands the packed vector into both sides' landmarks:
# lever arms at the unloaded pose of the 11 mandible points (8 insertions in actuator
# order, left condyle, right condyle, bite point), the 8 muscle origins, 8 forces.
_N_POINTS = N_ACTUATORS + 3
_G_R0 = 0  # (11, 3) p0 - c0, m
_G_ORIGIN = _G_R0 + 3 * _N_POINTS  # (8, 3) world origins, m
_G_FORCE = _G_ORIGIN + 3 * N_ACTUATORS  # (8,) max force, N
_G_COM = _G_FORCE + N_ACTUATORS  # (3,) c0, m
_G_K = _G_COM + 3  # (3,) stiffness of left TMJ, right TMJ, food, N/m
_G_WEIGHT = _G_K + 3  # m g, N
_N_GEOM = _G_WEIGHT + 1
_CONDYLE_LEFT, _CONDYLE_RIGHT, _BITE_POINT = N_ACTUATORS, N_ACTUATORS + 1, N_ACTUATORS + 2

# ------------------------------------------------------------------ convergence
FORCE_TOL = 1e-9  # N, max-norm of the net force
MOMENT_TOL = 1e-10  # N m, max-norm of the net moment (1e-9 N at a 10 cm lever arm)
STEP_TOL = 1e-12  # m and rad, max-norm of a Newton step
_COS_HALF_MAX = float(np.cos(MAX_ROTATION / 2))
MAX_ITER = 50  # Newton typically needs 3-4
_PROBE_STEP = 1e-7  # m or rad; see _newton_reference
#: A chord step that shrinks by less than this factor asks for a fresh Jacobian.
_CHORD_RATIO = 0.05

# Peak reduction order: location (tooth, tmj_left, tmj_right) x direction.
_DIR_AXIS = np.array([DIRECTIONS[d][0] for d in DIRECTIONS], dtype=np.int64)
_DIR_SIGN = np.array([DIRECTIONS[d][1] for d in DIRECTIONS], dtype=np.float64)
assert LOCATIONS == ("tooth", "tmj_left", "tmj_right")  # the kernel's output order


def pack_params(params: JawParams, tooth: str) -> np.ndarray:
    """Flat float64 vector of everything the kernel needs (SI), layout in :data:`LAYOUT`.

    Parameters
    ----------
    params : JawParams
        Validated parameters.
    tooth : str
        Bite point name; raises :class:`jawlab.model.params.ParameterError` if unknown.

    Returns
    -------
    numpy.ndarray
        Shape ``(N_PACKED,)``; lengths in m, forces in N, stiffness in N/m, mass in kg.
    """
    out = np.empty(N_PACKED)
    out[LAYOUT["mandible.centre_of_mass"]] = params.centre_of_mass
    out[_MASS] = params.mass
    out[_GRAVITY] = params.gravity
    out[_K_TMJ] = params.tmj_stiffness
    out[_K_FOOD] = params.food_stiffness
    out[LAYOUT["tmj.position"]] = params.tmj_left
    out[LAYOUT["tooth"]] = params.tooth(tooth)
    for name in MUSCLE_NAMES:
        out[LAYOUT[f"muscles.{name}.max_force"]] = params.max_force(name)
        out[LAYOUT[f"muscles.{name}.origin"]] = params.origin(name)
        out[LAYOUT[f"muscles.{name}.insertion"]] = params.insertion(name)
    return out


# =============================================================== numba kernels
@njit(cache=True, _nrt=False)
def _expand(p, geom):
    """Fill ``geom`` (_N_GEOM,) from one packed vector ``p``: both sides' landmarks."""
    for k in range(N_ACTUATORS):
        base = _MUSCLES + _MUSCLE_STRIDE * (k // 2)
        sign = 1.0 if k % 2 == 0 else -1.0  # actuators alternate left, right
        geom[_G_FORCE + k] = p[base]
        for j in range(3):
            s = sign if j == 0 else 1.0
            geom[_G_ORIGIN + 3 * k + j] = s * p[base + 1 + j]
            geom[_G_R0 + 3 * k + j] = s * p[base + 4 + j] - p[_COM + j]
    for j in range(3):
        s = -1.0 if j == 0 else 1.0
        geom[_G_R0 + 3 * _CONDYLE_LEFT + j] = p[_TMJ + j] - p[_COM + j]
        geom[_G_R0 + 3 * _CONDYLE_RIGHT + j] = s * p[_TMJ + j] - p[_COM + j]
        geom[_G_R0 + 3 * _BITE_POINT + j] = p[_BITE + j] - p[_COM + j]
        geom[_G_COM + j] = p[_COM + j]
    geom[_G_K] = p[_K_TMJ]
    geom[_G_K + 1] = p[_K_TMJ]
    geom[_G_K + 2] = p[_K_FOOD]
    geom[_G_WEIGHT] = p[_MASS] * p[_GRAVITY]


@njit(cache=True, _nrt=False)
def _quat_to_mat(q, rot):
    """Rotation matrix (row-major 9) of the unit quaternion ``q`` (w, x, y, z)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    rot[0] = 1.0 - 2.0 * (y * y + z * z)
    rot[1] = 2.0 * (x * y - w * z)
    rot[2] = 2.0 * (x * z + w * y)
    rot[3] = 2.0 * (x * y + w * z)
    rot[4] = 1.0 - 2.0 * (x * x + z * z)
    rot[5] = 2.0 * (y * z - w * x)
    rot[6] = 2.0 * (x * z - w * y)
    rot[7] = 2.0 * (y * z + w * x)
    rot[8] = 1.0 - 2.0 * (x * x + y * y)


@njit(cache=True, _nrt=False)
def _rotate_world(q, vx, vy, vz):
    """``q <- quat(v) * q``: rotate by the world-frame rotation vector ``v`` (rad)."""
    angle = np.sqrt(vx * vx + vy * vy + vz * vz)
    # sin(angle/2)/angle, whose Taylor series is exact to rounding below 1e-4 rad.
    sinc = 0.5 - angle * angle / 48.0 if angle < 1e-4 else np.sin(0.5 * angle) / angle
    aw, ax, ay, az = np.cos(0.5 * angle), vx * sinc, vy * sinc, vz * sinc
    bw, bx, by, bz = q[0], q[1], q[2], q[3]
    w = aw * bw - ax * bx - ay * by - az * bz
    x = aw * bx + ax * bw + ay * bz - az * by
    y = aw * by - ax * bz + ay * bw + az * bx
    z = aw * bz + ax * by - ay * bx + az * bw
    # Renormalise so rounding never accumulates into a non-rotation.
    norm = np.sqrt(w * w + x * x + y * y + z * z)
    q[0], q[1], q[2], q[3] = w / norm, x / norm, y / norm, z / norm


@njit(cache=True, _nrt=False)
def _quat_to_rotvec(q, out):
    """Rotation vector (rad) of the unit quaternion ``q``, angle in [0, pi]."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    if w < 0.0:  # q and -q are the same rotation; take the short way round
        w, x, y, z = -w, -x, -y, -z
    s = np.sqrt(x * x + y * y + z * z)
    scale = 2.0 if s < 1e-12 else 2.0 * np.arctan2(s, w) / s
    out[0], out[1], out[2] = x * scale, y * scale, z * scale


@njit(cache=True, _nrt=False)
def _add_point(g, jac, want_jac, rx, ry, rz, fx, fy, fz, alpha, ux, uy, uz):
    """Add one point force ``F`` at lever arm ``r`` to the wrench ``g`` and, if asked,
    its stiffness to ``jac`` (see the module docstring).

    ``dF = -alpha (I - u u^T) dp``: ``u = 0`` gives an isotropic spring of stiffness
    ``alpha``; a muscle has ``alpha = force / length`` and its unit vector ``u``.
    Only the three blocks ``dF/dt``, ``dF/dtheta`` and ``dM/dtheta`` are written;
    ``dM/dt`` is the transpose of ``dF/dtheta`` and filled in by :func:`_wrench`.
    """
    g[0] += fx
    g[1] += fy
    g[2] += fz
    g[3] += ry * fz - rz * fy
    g[4] += rz * fx - rx * fz
    g[5] += rx * fy - ry * fx
    if not want_jac:
        return
    r = (rx, ry, rz)
    f = (fx, fy, fz)
    u = (ux, uy, uz)
    w = (ry * uz - rz * uy, rz * ux - rx * uz, rx * uy - ry * ux)  # r x u
    fr = fx * rx + fy * ry + fz * rz
    rr = rx * rx + ry * ry + rz * rz
    # skew(r) row by row
    s = ((0.0, -rz, ry), (rz, 0.0, -rx), (-ry, rx, 0.0))
    for i in range(3):
        for j in range(3):
            d = 1.0 if i == j else 0.0
            # dF/dt = -A with A = alpha (I - u u^T)
            jac[i, j] -= alpha * (d - u[i] * u[j])
            # dF/dtheta = A S_r = alpha (S_r + u w^T), since u^T S_r = -w^T
            jac[i, 3 + j] += alpha * (s[i][j] + u[i] * w[j])
            # dM/dtheta = S_F S_r + S_r A S_r = r F^T - (F.r) I + alpha (S_r^2 + w w^T)
            jac[3 + i, 3 + j] += (
                r[i] * f[j] - fr * d + alpha * (r[i] * r[j] - rr * d + w[i] * w[j])
            )


@njit(cache=True, _nrt=False)
def _wrench(geom, act, t, rot, g, jac, want_jac):
    """Net force (N) and moment about the centre of mass (N m) on the mandible at pose
    ``(t, rot)`` into ``g[0:6]``; with ``want_jac`` also their Jacobian (6, 6) with
    respect to ``(t, dtheta)`` into ``jac[:, 0:6]``."""
    for i in range(6):
        g[i] = 0.0
        if want_jac:
            for j in range(6):
                jac[i, j] = 0.0
    g[1] = -geom[_G_WEIGHT]
    tx, ty, tz = t[0], t[1], t[2]
    cx, cy, cz = geom[_G_COM] + tx, geom[_G_COM + 1] + ty, geom[_G_COM + 2] + tz
    for k in range(_N_POINTS):
        is_muscle = k < N_ACTUATORS
        if is_muscle and act[k] == 0.0:  # an idle muscle adds neither force nor stiffness
            continue
        b = _G_R0 + 3 * k
        x0, y0, z0 = geom[b], geom[b + 1], geom[b + 2]
        rx = rot[0] * x0 + rot[1] * y0 + rot[2] * z0
        ry = rot[3] * x0 + rot[4] * y0 + rot[5] * z0
        rz = rot[6] * x0 + rot[7] * y0 + rot[8] * z0
        if is_muscle:
            o = _G_ORIGIN + 3 * k
            dx = geom[o] - (cx + rx)
            dy = geom[o + 1] - (cy + ry)
            dz = geom[o + 2] - (cz + rz)
            inv_length = 1.0 / np.sqrt(dx * dx + dy * dy + dz * dz)
            force = act[k] * geom[_G_FORCE + k]
            ux, uy, uz = dx * inv_length, dy * inv_length, dz * inv_length
            _add_point(g, jac, want_jac, rx, ry, rz, force * ux, force * uy, force * uz,
                       force * inv_length, ux, uy, uz)
        else:
            stiff = geom[_G_K + k - N_ACTUATORS]
            # the spring's stretch p - p0 = t + r - r0
            _add_point(g, jac, want_jac, rx, ry, rz, -stiff * (tx + rx - x0),
                       -stiff * (ty + ry - y0), -stiff * (tz + rz - z0), stiff, 0.0, 0.0, 0.0)
    if want_jac:
        for i in range(3):
            for j in range(3):
                jac[3 + i, j] = jac[j, 3 + i]


@njit(cache=True, _nrt=False)
def _solve6(jac, g, dx):
    """Solve ``jac[:, :6] dx = -g`` by Gaussian elimination with partial pivoting,
    overwriting ``jac``.  False if the matrix is singular or not finite."""
    for i in range(6):
        jac[i, 6] = -g[i]
    for c in range(6):
        piv, best = c, abs(jac[c, c])
        for i in range(c + 1, 6):
            if abs(jac[i, c]) > best:
                piv, best = i, abs(jac[i, c])
        if not best > 0.0 or not np.isfinite(best):
            return False
        if piv != c:
            for j in range(c, 7):
                jac[c, j], jac[piv, j] = jac[piv, j], jac[c, j]
        inv = 1.0 / jac[c, c]
        for i in range(c + 1, 6):
            factor = jac[i, c] * inv
            if factor != 0.0:
                for j in range(c + 1, 7):
                    jac[i, j] -= factor * jac[c, j]
    for i in range(5, -1, -1):
        acc = jac[i, 6]
        for j in range(i + 1, 6):
            acc -= jac[i, j] * dx[j]
        dx[i] = acc / jac[i, i]
    return True


@njit(cache=True, _nrt=False)
def _settled(g):
    """Net force and moment both below tolerance (False for NaN)."""
    for i in range(3):
        if not abs(g[i]) < FORCE_TOL or not abs(g[3 + i]) < MOMENT_TOL:
            return False
    return True


@njit(cache=True, _nrt=False)
def _newton_reference(geom, act, max_iter, t, q, rot, g, jac, dx):
    """Plain Newton from the unloaded pose with the exact Jacobian at every step (the
    previous algorithm, kept as the reference the fast path is tested against).

    Equilibrium pose ``(t, q)``; ``rot`` holds R(q) on return.

    Returns the number of Newton steps taken, or -1 if not converged within
    ``max_iter`` evaluations (or the Jacobian became singular or not finite).
    Converged means the net wrench is below tolerance, or the last step was below
    :data:`STEP_TOL` (the limit rounding allows).
    """
    for i in range(3):
        t[i] = 0.0
    q[0], q[1], q[2], q[3] = 1.0, 0.0, 0.0, 0.0
    _quat_to_mat(q, rot)
    step = np.inf
    for it in range(max_iter):
        # Newton converges quadratically: after a small step the wrench is probably
        # settled, so check it before paying for the Jacobian.
        if step < _PROBE_STEP:
            _wrench(geom, act, t, rot, g, jac, False)
            if _settled(g):
                return it if abs(q[0]) >= _COS_HALF_MAX else -1
        _wrench(geom, act, t, rot, g, jac, True)
        if _settled(g):
            return it if abs(q[0]) >= _COS_HALF_MAX else -1
        if not _solve6(jac, g, dx):
            return -1
        t[0] += dx[0]
        t[1] += dx[1]
        t[2] += dx[2]
        _rotate_world(q, dx[3], dx[4], dx[5])
        _quat_to_mat(q, rot)
        step = 0.0
        for i in range(6):
            step = max(step, abs(dx[i]))
        if not step < np.inf:
            return -1
        if step < STEP_TOL:
            return it + 1 if abs(q[0]) >= _COS_HALF_MAX else -1
    return -1


# ------------------------------------------------------- fast path (what the API runs)
_FAST = {'contract'}  # fused multiply-add only: no reassociation, NaN and inf kept
_N_LIN = 1 + N_ACTUATORS  # idle part, then one part per muscle at unit activation


@njit(cache=True)
def _linearise(geom, lin):
    """Wrench and Jacobian at the unloaded pose, split by muscle, into ``lin`` (9, 6, 7).

    At the unloaded pose every muscle's wrench and stiffness are proportional to its
    activation (its direction and length do not depend on it) and the springs are at
    rest, so ``J(0, a) = lin[0] + sum_k a_k lin[1 + k]`` (columns 0:6) and likewise the
    wrench (column 6): ``lin[0]`` is the springs and the weight, ``lin[1 + k]`` muscle
    ``k`` at full activation.  Depends on this parameter set only.
    """
    zero3 = np.zeros(3)
    ident = np.array([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0])
    act = np.zeros(N_ACTUATORS)
    g, jac = np.empty(6), np.empty((6, 7))
    _wrench(geom, act, zero3, ident, g, jac, True)  # springs and weight only
    for i in range(6):
        for j in range(6):
            lin[0, i, j] = jac[i, j]
        lin[0, i, 6] = g[i]
    for k in range(N_ACTUATORS):
        b = _G_R0 + 3 * k
        o = _G_ORIGIN + 3 * k
        rx, ry, rz = geom[b], geom[b + 1], geom[b + 2]
        dx = geom[o] - (geom[_G_COM] + rx)
        dy = geom[o + 1] - (geom[_G_COM + 1] + ry)
        dz = geom[o + 2] - (geom[_G_COM + 2] + rz)
        inv_length = 1.0 / np.sqrt(dx * dx + dy * dy + dz * dz)
        force = geom[_G_FORCE + k]
        ux, uy, uz = dx * inv_length, dy * inv_length, dz * inv_length
        for i in range(6):
            g[i] = 0.0
            for j in range(6):
                jac[i, j] = 0.0
        _add_point(g, jac, True, rx, ry, rz, force * ux, force * uy, force * uz,
                   force * inv_length, ux, uy, uz)
        for i in range(3):
            for j in range(3):
                jac[3 + i, j] = jac[j, 3 + i]
        for i in range(6):
            for j in range(6):
                lin[1 + k, i, j] = jac[i, j]
            lin[1 + k, i, 6] = g[i]


#: A pivot of the unpivoted elimination is kept if negative and at least this
#: fraction of its column's diagonal entry before elimination.
_PIVOT_KEEP = 1e-3


@njit(cache=True, fastmath=_FAST, _nrt=False)
def _lu6_fast(a, perm):
    """:func:`_lu6` without pivoting, for a matrix close to negative definite as the
    Jacobian is (elimination then needs no row exchanges).  False, with ``a``
    spoilt, unless every pivot is negative and at least :data:`_PIVOT_KEEP` times
    its diagonal entry before elimination (no small pivot, nothing non-finite): the
    caller then rebuilds ``a`` and factorises with :func:`_lu6`.  Uses ``a[:, 6]``
    as scratch."""
    for i in range(6):
        perm[i] = i
        a[i, 6] = _PIVOT_KEEP * a[i, i]
    ok = True
    for c in range(6):
        piv = a[c, c]
        ok = ok & (piv < a[c, 6]) & (a[c, 6] < 0.0) & (piv > -np.inf)  # no branches
        inv = 1.0 / piv
        a[c, c] = inv
        for i in range(c + 1, 6):
            factor = a[i, c] * inv
            a[i, c] = factor
            for j in range(c + 1, 6):
                a[i, j] -= factor * a[c, j]
    return ok


@njit(cache=True, fastmath=_FAST, _nrt=False)
def _lu6(a, perm):
    """LU factorisation with partial pivoting of ``a[:, :6]`` in place (unit lower
    factor below the diagonal, reciprocal pivots on it, ``perm`` the row order).
    False if the matrix is singular or not finite."""
    for i in range(6):
        perm[i] = i
    for c in range(6):
        piv, best = c, abs(a[c, c])
        for i in range(c + 1, 6):
            if abs(a[i, c]) > best:
                piv, best = i, abs(a[i, c])
        if not best > 0.0 or not best < np.inf:
            return False
        if piv != c:
            for j in range(6):
                a[c, j], a[piv, j] = a[piv, j], a[c, j]
            perm[c], perm[piv] = perm[piv], perm[c]
        inv = 1.0 / a[c, c]
        a[c, c] = inv
        for i in range(c + 1, 6):
            factor = a[i, c] * inv
            a[i, c] = factor
            if factor != 0.0:
                for j in range(c + 1, 6):
                    a[i, j] -= factor * a[c, j]
    return True


@njit(cache=True, fastmath=_FAST, _nrt=False)
def _lu_step(a, perm, g, dx):
    """``dx = -J^-1 g`` with ``J`` factorised by :func:`_lu6`; returns max |dx|
    (``inf`` or NaN if not finite)."""
    for i in range(6):
        acc = -g[perm[i]]
        for j in range(i):
            acc -= a[i, j] * dx[j]
        dx[i] = acc
    step = 0.0
    for i in range(5, -1, -1):
        acc = dx[i]
        for j in range(i + 1, 6):
            acc -= a[i, j] * dx[j]
        dx[i] = acc * a[i, i]
        step = max(step, abs(dx[i]))
    return step if step == step else np.inf


@njit(cache=True, fastmath=_FAST, _nrt=False)
def _spring_kinematics(geom, k, tx, ty, tz, rot):
    """Lever arm and force of spring point ``k`` (a condyle or the bite point)."""
    b = _G_R0 + 3 * k
    x0, y0, z0 = geom[b], geom[b + 1], geom[b + 2]
    rx = rot[0] * x0 + rot[1] * y0 + rot[2] * z0
    ry = rot[3] * x0 + rot[4] * y0 + rot[5] * z0
    rz = rot[6] * x0 + rot[7] * y0 + rot[8] * z0
    stiff = geom[_G_K + k - N_ACTUATORS]
    return (rx, ry, rz, -stiff * (tx + rx - x0), -stiff * (ty + ry - y0),
            -stiff * (tz + rz - z0), stiff)


_VEC = {"cache": True, "fastmath": _FAST, "error_model": "numpy", "_nrt": False}
# Lanes: the fast path's per-set scratch, rows of 8 (one lane per actuator) in one
# flat array, so that the per-muscle loops are maps over lanes with constant offsets
# (no aliasing to check) that LLVM vectorises.  Rows: lever arms x, y, z and origins
# x, y, z at the unloaded pose, max force, this case's force (activation x max force),
# then the per-lane terms summed by _wrench_only and _wrench_jac.
_L_R0, _L_ORIGIN, _L_FMAX, _L_FORCE, _L_TERMS = 0, 24, 48, 56, 64
_N_TERMS = 41  # wrench (6) and Jacobian (35) terms per lane
_N_LANES = _L_TERMS + 8 * _N_TERMS


@njit(**_VEC)
def _lanes_init(geom, lanes):
    """The geometry rows of ``lanes`` (_N_LANES,) from this set's ``geom``."""
    for k in range(N_ACTUATORS):
        for j in range(3):
            lanes[_L_R0 + 8 * j + k] = geom[_G_R0 + 3 * k + j]
            lanes[_L_ORIGIN + 8 * j + k] = geom[_G_ORIGIN + 3 * k + j]
        lanes[_L_FMAX + k] = geom[_G_FORCE + k]


@njit(**_VEC)
def _lanes_act(lanes, act):
    """This case's muscle forces (N) into ``lanes``."""
    for k in range(N_ACTUATORS):
        lanes[_L_FORCE + k] = act[k] * lanes[_L_FMAX + k]


@njit(**_VEC)
def _lanes_sum(lanes, row):
    """Sum of the eight lanes of term ``row``, as a fixed tree (4 + 4, 2 + 2, 1 + 1)."""
    b = _L_TERMS + 8 * row
    for k in range(4):
        lanes[b + k] += lanes[b + k + 4]
    return (lanes[b] + lanes[b + 2]) + (lanes[b + 1] + lanes[b + 3])


@njit(**_VEC)
def _wrench_only(geom, lanes, t, rot, g):
    """Net wrench at ``(t, rot)`` into ``g`` (the physics of :func:`_wrench`), the
    eight muscles as one branch-free map over lanes (an idle muscle has zero force),
    then summed lane by lane in a fixed order.  ``lanes`` from :func:`_lanes_init`
    and :func:`_lanes_act`."""
    tx, ty, tz = t[0], t[1], t[2]
    cx, cy, cz = geom[_G_COM] + tx, geom[_G_COM + 1] + ty, geom[_G_COM + 2] + tz
    r0, r1, r2, r3, r4, r5, r6, r7, r8 = (rot[0], rot[1], rot[2], rot[3], rot[4], rot[5],
                                          rot[6], rot[7], rot[8])
    for k in range(N_ACTUATORS):
        x0, y0, z0 = lanes[_L_R0 + k], lanes[_L_R0 + 8 + k], lanes[_L_R0 + 16 + k]
        rx = r0 * x0 + r1 * y0 + r2 * z0
        ry = r3 * x0 + r4 * y0 + r5 * z0
        rz = r6 * x0 + r7 * y0 + r8 * z0
        dx = lanes[_L_ORIGIN + k] - (cx + rx)
        dy = lanes[_L_ORIGIN + 8 + k] - (cy + ry)
        dz = lanes[_L_ORIGIN + 16 + k] - (cz + rz)
        scale = lanes[_L_FORCE + k] / np.sqrt(dx * dx + dy * dy + dz * dz)
        px, py, pz = scale * dx, scale * dy, scale * dz
        lanes[_L_TERMS + k] = px
        lanes[_L_TERMS + 8 + k] = py
        lanes[_L_TERMS + 16 + k] = pz
        lanes[_L_TERMS + 24 + k] = ry * pz - rz * py
        lanes[_L_TERMS + 32 + k] = rz * px - rx * pz
        lanes[_L_TERMS + 40 + k] = rx * py - ry * px
    fx, fy, fz = _lanes_sum(lanes, 0), _lanes_sum(lanes, 1), _lanes_sum(lanes, 2)
    mx, my, mz = _lanes_sum(lanes, 3), _lanes_sum(lanes, 4), _lanes_sum(lanes, 5)
    fy -= geom[_G_WEIGHT]
    for k in range(N_ACTUATORS, _N_POINTS):
        rx, ry, rz, px, py, pz, _ = _spring_kinematics(geom, k, tx, ty, tz, rot)
        fx += px
        fy += py
        fz += pz
        mx += ry * pz - rz * py
        my += rz * px - rx * pz
        mz += rx * py - ry * px
    g[0], g[1], g[2], g[3], g[4], g[5] = fx, fy, fz, mx, my, mz


@njit(cache=True, fastmath=_FAST, _nrt=False)
def _retract(q, vx, vy, vz):
    """``q <- normalise(q + quat(0, v/2) * q)``: a rotation by the world-frame vector
    ``v`` to first order (angle ``2 atan(|v|/2)``), without trigonometry."""
    hx, hy, hz = 0.5 * vx, 0.5 * vy, 0.5 * vz
    bw, bx, by, bz = q[0], q[1], q[2], q[3]
    w = bw - hx * bx - hy * by - hz * bz
    x = bx + hx * bw + hy * bz - hz * by
    y = by - hx * bz + hy * bw + hz * bx
    z = bz + hx * by - hy * bx + hz * bw
    inv = 1.0 / np.sqrt(w * w + x * x + y * y + z * z)
    q[0], q[1], q[2], q[3] = w * inv, x * inv, y * inv, z * inv


@njit(**_VEC)
def _wrench_jac(geom, lanes, t, rot, g, jac):
    """Net wrench and its Jacobian at ``(t, rot)``, equal to :func:`_wrench` with
    ``want_jac`` to rounding, but accumulated as sums of a few outer products: per
    point ``dF/dt = -alpha (I - u u^T)``, ``dF/dtheta = alpha (S_r + u w^T)``,
    ``dM/dtheta = r F^T - (F.r) I + alpha (r r^T - (r.r) I + w w^T)``, ``w = r x u``.
    The muscles' terms are a branch-free map over lanes, summed as in
    :func:`_wrench_only`."""
    tx, ty, tz = t[0], t[1], t[2]
    cx, cy, cz = geom[_G_COM] + tx, geom[_G_COM + 1] + ty, geom[_G_COM + 2] + tz
    r0, r1, r2, r3, r4, r5, r6, r7, r8 = (rot[0], rot[1], rot[2], rot[3], rot[4], rot[5],
                                          rot[6], rot[7], rot[8])
    for k in range(N_ACTUATORS):
        x0, y0, z0 = lanes[_L_R0 + k], lanes[_L_R0 + 8 + k], lanes[_L_R0 + 16 + k]
        rx = r0 * x0 + r1 * y0 + r2 * z0
        ry = r3 * x0 + r4 * y0 + r5 * z0
        rz = r6 * x0 + r7 * y0 + r8 * z0
        dx = lanes[_L_ORIGIN + k] - (cx + rx)
        dy = lanes[_L_ORIGIN + 8 + k] - (cy + ry)
        dz = lanes[_L_ORIGIN + 16 + k] - (cz + rz)
        inv_length = 1.0 / np.sqrt(dx * dx + dy * dy + dz * dz)
        alpha = lanes[_L_FORCE + k] * inv_length  # force / length
        ux, uy, uz = dx * inv_length, dy * inv_length, dz * inv_length
        px, py, pz = alpha * dx, alpha * dy, alpha * dz
        wx, wy, wz = ry * uz - rz * uy, rz * ux - rx * uz, rx * uy - ry * ux
        aux, auy, auz = alpha * ux, alpha * uy, alpha * uz
        awx, awy, awz = alpha * wx, alpha * wy, alpha * wz
        arx_, ary_, arz_ = alpha * rx, alpha * ry, alpha * rz
        lanes[_L_TERMS + 0 + k] = px  # fx
        lanes[_L_TERMS + 8 + k] = py  # fy
        lanes[_L_TERMS + 16 + k] = pz  # fz
        lanes[_L_TERMS + 24 + k] = ry * pz - rz * py  # mx
        lanes[_L_TERMS + 32 + k] = rz * px - rx * pz  # my
        lanes[_L_TERMS + 40 + k] = rx * py - ry * px  # mz
        lanes[_L_TERMS + 48 + k] = alpha  # s_a
        lanes[_L_TERMS + 56 + k] = arx_  # arx
        lanes[_L_TERMS + 64 + k] = ary_  # ary
        lanes[_L_TERMS + 72 + k] = arz_  # arz
        lanes[_L_TERMS + 80 + k] = aux * ux  # uu00
        lanes[_L_TERMS + 88 + k] = aux * uy  # uu01
        lanes[_L_TERMS + 96 + k] = aux * uz  # uu02
        lanes[_L_TERMS + 104 + k] = auy * uy  # uu11
        lanes[_L_TERMS + 112 + k] = auy * uz  # uu12
        lanes[_L_TERMS + 120 + k] = auz * uz  # uu22
        lanes[_L_TERMS + 128 + k] = aux * wx  # uw00
        lanes[_L_TERMS + 136 + k] = aux * wy  # uw01
        lanes[_L_TERMS + 144 + k] = aux * wz  # uw02
        lanes[_L_TERMS + 152 + k] = auy * wx  # uw10
        lanes[_L_TERMS + 160 + k] = auy * wy  # uw11
        lanes[_L_TERMS + 168 + k] = auy * wz  # uw12
        lanes[_L_TERMS + 176 + k] = auz * wx  # uw20
        lanes[_L_TERMS + 184 + k] = auz * wy  # uw21
        lanes[_L_TERMS + 192 + k] = auz * wz  # uw22
        lanes[_L_TERMS + 200 + k] = rx * px  # rf00
        lanes[_L_TERMS + 208 + k] = rx * py  # rf01
        lanes[_L_TERMS + 216 + k] = rx * pz  # rf02
        lanes[_L_TERMS + 224 + k] = ry * px  # rf10
        lanes[_L_TERMS + 232 + k] = ry * py  # rf11
        lanes[_L_TERMS + 240 + k] = ry * pz  # rf12
        lanes[_L_TERMS + 248 + k] = rz * px  # rf20
        lanes[_L_TERMS + 256 + k] = rz * py  # rf21
        lanes[_L_TERMS + 264 + k] = rz * pz  # rf22
        lanes[_L_TERMS + 272 + k] = arx_ * rx + awx * wx  # rr00
        lanes[_L_TERMS + 280 + k] = arx_ * ry + awx * wy  # rr01
        lanes[_L_TERMS + 288 + k] = arx_ * rz + awx * wz  # rr02
        lanes[_L_TERMS + 296 + k] = ary_ * ry + awy * wy  # rr11
        lanes[_L_TERMS + 304 + k] = ary_ * rz + awy * wz  # rr12
        lanes[_L_TERMS + 312 + k] = arz_ * rz + awz * wz  # rr22
        lanes[_L_TERMS + 320 + k] = px * rx + py * ry + pz * rz + arx_ * rx + ary_ * ry + arz_ * rz
    # sums over the muscles: wrench; sum alpha; sum alpha r; sum alpha u u^T
    # (symmetric); sum alpha u w^T; sum r F^T; sum alpha (r r^T + w w^T) (symmetric)
    # and the diagonal sum F.r + alpha r.r
    fx, fy, fz, mx = _lanes_sum(lanes, 0), _lanes_sum(lanes, 1), _lanes_sum(lanes, 2), _lanes_sum(lanes, 3)
    my, mz, s_a, arx = _lanes_sum(lanes, 4), _lanes_sum(lanes, 5), _lanes_sum(lanes, 6), _lanes_sum(lanes, 7)
    ary, arz, uu00, uu01 = _lanes_sum(lanes, 8), _lanes_sum(lanes, 9), _lanes_sum(lanes, 10), _lanes_sum(lanes, 11)
    uu02, uu11, uu12, uu22 = _lanes_sum(lanes, 12), _lanes_sum(lanes, 13), _lanes_sum(lanes, 14), _lanes_sum(lanes, 15)
    uw00, uw01, uw02, uw10 = _lanes_sum(lanes, 16), _lanes_sum(lanes, 17), _lanes_sum(lanes, 18), _lanes_sum(lanes, 19)
    uw11, uw12, uw20, uw21 = _lanes_sum(lanes, 20), _lanes_sum(lanes, 21), _lanes_sum(lanes, 22), _lanes_sum(lanes, 23)
    uw22, rf00, rf01, rf02 = _lanes_sum(lanes, 24), _lanes_sum(lanes, 25), _lanes_sum(lanes, 26), _lanes_sum(lanes, 27)
    rf10, rf11, rf12, rf20 = _lanes_sum(lanes, 28), _lanes_sum(lanes, 29), _lanes_sum(lanes, 30), _lanes_sum(lanes, 31)
    rf21, rf22, rr00, rr01 = _lanes_sum(lanes, 32), _lanes_sum(lanes, 33), _lanes_sum(lanes, 34), _lanes_sum(lanes, 35)
    rr02, rr11, rr12, rr22 = _lanes_sum(lanes, 36), _lanes_sum(lanes, 37), _lanes_sum(lanes, 38), _lanes_sum(lanes, 39)
    diag = _lanes_sum(lanes, 40)
    fy -= geom[_G_WEIGHT]
    for k in range(N_ACTUATORS, _N_POINTS):
        rx, ry, rz, px, py, pz, stiff = _spring_kinematics(geom, k, tx, ty, tz, rot)
        fx += px
        fy += py
        fz += pz
        mx += ry * pz - rz * py
        my += rz * px - rx * pz
        mz += rx * py - ry * px
        s_a += stiff
        arx_, ary_, arz_ = stiff * rx, stiff * ry, stiff * rz
        arx += arx_
        ary += ary_
        arz += arz_
        rf00 += rx * px
        rf01 += rx * py
        rf02 += rx * pz
        rf10 += ry * px
        rf11 += ry * py
        rf12 += ry * pz
        rf20 += rz * px
        rf21 += rz * py
        rf22 += rz * pz
        rr00 += arx_ * rx
        rr01 += arx_ * ry
        rr02 += arx_ * rz
        rr11 += ary_ * ry
        rr12 += ary_ * rz
        rr22 += arz_ * rz
        diag += px * rx + py * ry + pz * rz + arx_ * rx + ary_ * ry + arz_ * rz
    g[0], g[1], g[2], g[3], g[4], g[5] = fx, fy, fz, mx, my, mz
    # dF/dt = -sum alpha (I - u u^T)
    jac[0, 0], jac[0, 1], jac[0, 2] = uu00 - s_a, uu01, uu02
    jac[1, 0], jac[1, 1], jac[1, 2] = uu01, uu11 - s_a, uu12
    jac[2, 0], jac[2, 1], jac[2, 2] = uu02, uu12, uu22 - s_a
    # dF/dtheta = skew(sum alpha r) + sum alpha u w^T; dM/dt is its transpose
    jac[0, 3], jac[0, 4], jac[0, 5] = uw00, uw01 - arz, uw02 + ary
    jac[1, 3], jac[1, 4], jac[1, 5] = uw10 + arz, uw11, uw12 - arx
    jac[2, 3], jac[2, 4], jac[2, 5] = uw20 - ary, uw21 + arx, uw22
    for i in range(3):
        for j in range(3):
            jac[3 + i, j] = jac[j, 3 + i]
    # dM/dtheta = sum r F^T - (F.r) I + alpha (r r^T - (r.r) I + w w^T)
    jac[3, 3], jac[3, 4], jac[3, 5] = rf00 + rr00 - diag, rf01 + rr01, rf02 + rr02
    jac[4, 3], jac[4, 4], jac[4, 5] = rf10 + rr01, rf11 + rr11 - diag, rf12 + rr12
    jac[5, 3], jac[5, 4], jac[5, 5] = rf20 + rr02, rf21 + rr12, rf22 + rr22 - diag


@njit(cache=True, fastmath=_FAST, _nrt=False)
def _assemble(lin, act, flat):
    """``flat = lin[0] + sum_k act[k] lin[1 + k]``, term by term in muscle order, as
    one branch-free map over the 42 entries (an idle muscle adds an exact zero)."""
    a0, a1, a2, a3 = act[0], act[1], act[2], act[3]
    a4, a5, a6, a7 = act[4], act[5], act[6], act[7]
    for i in range(42):
        flat[i] = (((((((lin[0, i] + a0 * lin[1, i]) + a1 * lin[2, i]) + a2 * lin[3, i])
                      + a3 * lin[4, i]) + a4 * lin[5, i]) + a5 * lin[6, i]) + a6 * lin[7, i]
                   ) + a7 * lin[8, i]


@njit(cache=True, _nrt=False)
def _newton(geom, lin, lanes, act, max_iter, t, q, rot, g, lu, perm, dx):
    """Equilibrium pose ``(t, q)`` from the unloaded pose; ``rot`` holds R(q) on return.

    ``lin`` is this set's :func:`_linearise` (flattened to (9, 42)).  The first step
    is the linear solution at the unloaded pose, assembled from ``lin``; the second a
    Newton step with the exact Jacobian; then chord steps reuse that factorisation
    while each shrinks the step at least :data:`_CHORD_RATIO`-fold, and a fresh
    Jacobian is taken where one does not.  Returns the number of steps taken, or -1
    if not converged within ``max_iter`` steps (or a Jacobian became singular or not
    finite, or the root is turned over past :data:`MAX_ROTATION`).  Converged means
    the net wrench is below tolerance, or the last step was below :data:`STEP_TOL`.
    """
    for i in range(3):
        t[i] = 0.0
    q[0], q[1], q[2], q[3] = 1.0, 0.0, 0.0, 0.0
    _quat_to_mat(q, rot)
    # J(0, a) | g(0, a) as the per-set linear parts weighted by the activations
    _assemble(lin, act, lu.reshape(42))
    for i in range(6):
        g[i] = lu[i, 6]
    if _settled(g):
        return 0
    _lanes_act(lanes, act)
    refresh = False
    step = np.inf
    for it in range(max_iter):
        if it > 0:
            if refresh:
                _wrench_jac(geom, lanes, t, rot, g, lu)
            else:
                _wrench_only(geom, lanes, t, rot, g)
            if _settled(g):
                return it if abs(q[0]) >= _COS_HALF_MAX else -1
        # J(0, a) is exact at the unloaded pose: factorise it for the first step
        if (it == 0 or refresh) and not _lu6_fast(lu, perm):
            # a pivot unfit for elimination without row exchanges: rebuild, pivot
            if it == 0:
                _assemble(lin, act, lu.reshape(42))
            else:
                _wrench_jac(geom, lanes, t, rot, g, lu)
            if not _lu6(lu, perm):
                return -1
        new_step = _lu_step(lu, perm, g, dx)
        if not new_step < np.inf:
            return -1
        t[0] += dx[0]
        t[1] += dx[1]
        t[2] += dx[2]
        _retract(q, dx[3], dx[4], dx[5])
        _quat_to_mat(q, rot)
        if new_step < STEP_TOL:
            return it + 1 if abs(q[0]) >= _COS_HALF_MAX else -1
        # the exact Jacobian after the linear step; after that only where the chord
        # iteration (reusing the last factorisation) stops contracting fast
        refresh = it == 0 or new_step > _CHORD_RATIO * step
        step = new_step
    return -1


@njit(cache=True, _nrt=False)
def _spring_force(geom, t, rot, point, out):
    """Force (N) the spring end ``point`` exerts on the skull/food: ``K (p - p0)``."""
    b = _G_R0 + 3 * point
    stiff = geom[_G_K + point - N_ACTUATORS]
    for i in range(3):
        r = rot[3 * i] * geom[b] + rot[3 * i + 1] * geom[b + 1] + rot[3 * i + 2] * geom[b + 2]
        out[i] = stiff * (t[i] + r - geom[b + i])


@njit(cache=True, _nrt=False)
def _case(geom, lin, lanes, act, max_iter, reference, t, q, rot, g, jac, perm, dx):
    """One equilibrium by :func:`_newton`, or by :func:`_newton_reference` if asked."""
    if reference:
        return _newton_reference(geom, act, max_iter, t, q, rot, g, jac, dx)
    return _newton(geom, lin, lanes, act, max_iter, t, q, rot, g, jac, perm, dx)


@njit(cache=True)
def _solve_set(p, activation, max_iter, reference, food, tmj_l, tmj_r, trans, rotv, status):
    """All activation rows of one parameter set; outputs are this set's (n, 3) rows."""
    geom = np.empty(_N_GEOM)
    _expand(p, geom)
    lin3 = np.empty((_N_LIN, 6, 7))
    _linearise(geom, lin3)
    lin = lin3.reshape((_N_LIN, 42))
    lanes = np.empty(_N_LANES)
    _lanes_init(geom, lanes)
    t, q, rot = np.empty(3), np.empty(4), np.empty(9)
    g, jac, dx = np.empty(6), np.empty((6, 7)), np.empty(6)
    perm = np.empty(6, dtype=np.int64)
    # Per-case rows go through this set's own scratch rather than views of the shared
    # arrays, whose reference counts every thread would otherwise update per case.
    act, out = np.empty(N_ACTUATORS), np.empty(3)
    for j in range(activation.shape[0]):
        for k in range(N_ACTUATORS):
            act[k] = activation[j, k]
        status[j] = _case(geom, lin, lanes, act, max_iter, reference, t, q, rot, g, jac, perm,
                          dx)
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
                  status):
    for s in prange(packed.shape[0]):
        _solve_set(packed[s], activation, max_iter, reference, food[s], tmj_l[s], tmj_r[s], trans[s],
                   rotv[s], status[s])


@njit(cache=True)
def _peaks_set(p, activation, max_iter, reference, dir_axis, dir_sign, peaks):
    """Peaks (3, 5) of one parameter set; returns (failures, first failing row or -1)."""
    geom = np.empty(_N_GEOM)
    _expand(p, geom)
    lin3 = np.empty((_N_LIN, 6, 7))
    _linearise(geom, lin3)
    lin = lin3.reshape((_N_LIN, 42))
    lanes = np.empty(_N_LANES)
    _lanes_init(geom, lanes)
    t, q, rot = np.empty(3), np.empty(4), np.empty(9)
    g, jac, dx = np.empty(6), np.empty((6, 7)), np.empty(6)
    perm = np.empty(6, dtype=np.int64)
    force = np.empty(3)
    points = (_BITE_POINT, _CONDYLE_LEFT, _CONDYLE_RIGHT)  # LOCATIONS order
    for loc in range(3):
        for d in range(dir_axis.shape[0]):
            peaks[loc, d] = -np.inf
    failures, first = 0, -1
    act = np.empty(N_ACTUATORS)  # this set's copy of the row (see _solve_set)
    for j in range(activation.shape[0]):
        for k in range(N_ACTUATORS):
            act[k] = activation[j, k]
        if _case(geom, lin, lanes, act, max_iter, reference, t, q, rot, g, jac, perm, dx) < 0:
            failures += 1
            if first < 0:
                first = j
            continue
        for loc in range(3):
            _spring_force(geom, t, rot, points[loc], force)
            for d in range(dir_axis.shape[0]):
                value = dir_sign[d] * force[dir_axis[d]]
                if value > peaks[loc, d]:
                    peaks[loc, d] = value
    return failures, first


@njit(parallel=True, cache=True)
def _peaks_kernel(packed, activation, max_iter, reference, dir_axis, dir_sign, peaks, failures,
                  first):
    for s in prange(packed.shape[0]):
        failures[s], first[s] = _peaks_set(packed[s], activation, max_iter, reference, dir_axis,
                                           dir_sign, peaks[s])


@njit(cache=True)
def _tangent_steps(packed, which, activation, qpos, wrench, out_qpos, out_step):
    """One Newton step per case on a wrench measured elsewhere, with this kernel's
    analytic Jacobian.

    ``qpos`` (n, 7) are MuJoCo free-joint poses (centre of mass, body-to-world unit
    quaternion; the unloaded orientation is the identity, so the quaternion is the
    kernel's ``q``) and ``wrench`` (n, 6) MuJoCo's generalised force there: net force
    (world frame) and moment about the centre of mass in the *body* frame, which is
    rotated to the world frame so that the Jacobian of :func:`_wrench` applies.
    ``out_step`` is the max-norm of the step (m, rad), ``inf`` if the Jacobian is
    singular or not finite.
    """
    geom = np.empty(_N_GEOM)
    t, q, rot = np.empty(3), np.empty(4), np.empty(9)
    g, gw, jac, dx = np.empty(6), np.empty(6), np.empty((6, 7)), np.empty(6)
    for i in range(qpos.shape[0]):
        _expand(packed[which[i]], geom)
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
        _retract(q, dx[3], dx[4], dx[5])
        for j in range(4):
            out_qpos[i, 3 + j] = q[j]


@njit(cache=True)
def _wrench_at(p, act, t, q):
    """Net wrench (6,) and Jacobian (6, 6) at pose ``(t, q)`` for one packed vector
    (a test hook for the analytic Jacobian)."""
    geom = np.empty(_N_GEOM)
    _expand(p, geom)
    rot = np.empty(9)
    _quat_to_mat(q, rot)
    g, jac = np.empty(6), np.empty((6, 7))
    _wrench(geom, act, t, rot, g, jac, True)
    return g, jac[:, :6].copy()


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
    """:func:`solve_equilibria` by the plain Newton of :func:`_newton_reference` (exact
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
    if m == 1 and n:
        # One parameter set (the optimisers' calls, thousands of them): solved in this
        # thread, since waking numba's thread pool for one set costs more than the solve.
        _solve_set(packed[0], activation, max_iter, reference, out["food"][0],
                   out["tmj_left"][0], out["tmj_right"][0], out["translation"][0],
                   out["rotation"][0], status[0])
    elif m and n:
        _solve_kernel(packed, activation, max_iter, reference, out["food"], out["tmj_left"],
                      out["tmj_right"], out["translation"], out["rotation"], status)
    failed = status < 0
    if failed.any():
        s, j = np.argwhere(failed)[0]
        raise _not_settled(int(failed.sum()), m * n, (int(s), int(j)), activation, max_iter)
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
    packed = _check_packed(packed)
    activation = check_activation(activation)
    max_iter = _check_max_iter(_max_iter)
    if activation.shape[0] == 0:
        raise ValueError("peak_forces needs at least one activation row")
    m = packed.shape[0]
    peaks = np.empty((m, len(LOCATIONS), len(DIRECTIONS)))
    failures = np.zeros(m, dtype=np.int64)
    first = np.full(m, -1, dtype=np.int64)
    if m:
        _peaks_kernel(packed, activation, max_iter, False, _DIR_AXIS, _DIR_SIGN, peaks, failures,
                      first)
    if failures.any():
        s = int(np.argmax(failures > 0))
        raise _not_settled(int(failures.sum()), m * activation.shape[0], (s, int(first[s])),
                           activation, max_iter)
    return peaks


def tangent_steps(
    packed: np.ndarray, which: np.ndarray, activation: np.ndarray, qpos: np.ndarray,
    wrench: np.ndarray,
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

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        The stepped poses ``(n, 7)`` and each step's max-norm ``(n,)`` in m and rad
        (``inf``, pose unchanged, where the Jacobian is singular).
    """
    n = qpos.shape[0]
    out_qpos, out_step = np.empty((n, 7)), np.empty(n)
    if n:
        _tangent_steps(np.ascontiguousarray(packed, dtype=np.float64),
                       np.ascontiguousarray(which, dtype=np.int64),
                       np.ascontiguousarray(activation, dtype=np.float64),
                       np.ascontiguousarray(qpos, dtype=np.float64),
                       np.ascontiguousarray(wrench, dtype=np.float64), out_qpos, out_step)
    return out_qpos, out_step


def threads() -> int:
    """Threads the kernels run on (numba's pool; set with ``NUMBA_NUM_THREADS``)."""
    return numba.get_num_threads()
