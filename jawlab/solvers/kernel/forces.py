"""The forces on the mandible and their Jacobian, the physics every path of the kernel
shares (the reference Newton, the tangent steps of MuJoCo's static solver, and the
linear parts of the fast path; :mod:`jawlab.solvers.kernel.block` writes the same
terms out for the fast path, patterns as lanes).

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

Where a force law lives
-----------------------
A point force is its force on the mandible at the current pose and its stiffness
``A``, which :func:`_add_point` writes into the wrench and Jacobian in the form
``A = alpha (I - u u^T)`` (``u = 0`` isotropic; a stiffness along a normal ``n`` only,
``K n n^T``, is two such terms, ``alpha = K, u = 0`` and ``alpha = -K, u = n``).  The
muscles' law is written out where it is used (here in :func:`_wrench`, and in
:mod:`~jawlab.solvers.kernel.block` and :mod:`~jawlab.solvers.kernel.fast` for the fast
path).  The springs' law (the two TMJs and the food) is one function,
:func:`_spring_law` (:func:`_spring_stiffness`, then :func:`_spring_pull`), which every
path calls: :func:`_wrench` (the reference Newton, MuJoCo's tangent steps, the fast path's
linear parts), :func:`jawlab.solvers.kernel.block._block_springs` (the fast path, its two
pieces apart) and :func:`_spring_force` (the reported forces).  A joint model is a new
body for those two pieces, plus, if its stiffness is not isotropic, its ``A`` in the two
Jacobians that take the law's ``alpha`` (:func:`_wrench`, and
:func:`jawlab.solvers.kernel.block._block_springs`); :func:`jawlab.solvers.kernel.fast._linearise`
assumes the springs at rest exert no force at the unloaded pose.
"""

from __future__ import annotations

import numpy as np

from jawlab.solvers.checks import MAX_DISPLACEMENT
from jawlab.solvers.kernel._jit import njit
from jawlab.solvers.kernel.layout import (
    _G_COM,
    _G_FORCE,
    _G_K,
    _G_NORMAL,
    _G_ON,
    _G_ORIGIN,
    _G_R0,
    _G_WEIGHT,
    _N_GEOM,
    _N_POINTS,
    N_ACTUATORS,
    _expand,
)
from jawlab.solvers.kernel.pose import _quat_to_mat


@njit(_nrt=False)
def _spring_stiffness(geom, point):
    """Stiffness (N/m) of the spring at ``point`` in the contact set held (see
    :func:`_spring_law`)."""
    return geom[_G_K + point - N_ACTUATORS] * geom[_G_ON + point - N_ACTUATORS]


@njit(_nrt=False)
def _spring_pull(stiff, sx, sy, sz):
    """Force on the mandible (N) of a spring of stiffness ``stiff`` at stretch ``s``
    (m), and ``stiff`` (see :func:`_spring_law`)."""
    return -stiff * sx, -stiff * sy, -stiff * sz, stiff


@njit(_nrt=False)
def _spring_law(geom, point, sx, sy, sz):
    """The law of the springs at the mandible's spring points (``point`` a condyle or the
    bite point): the force on the mandible (N) at stretch ``s = p - p0`` (m) and the
    stiffness ``alpha`` (N/m) of ``A = alpha I``.  It is two pieces,
    :func:`_spring_stiffness` (what the parameters and the contact set give) and
    :func:`_spring_pull` (the force at a stretch), so that the fast path reads the
    first once per spring, before its loop over the lanes.

    ``tmj.model = "spring"`` (the paper's): zero rest length, isotropic, ``F = -K s``.

    ``tmj.model = "unilateral"``: the same spring while the condyle is pressed into its
    fossa and no force at all while it is pulled away.  With ``n`` the fossa's unit
    normal pointing from the condyle into the skull (``tmj.normal``, default +y; the
    right joint's is the mirror image), the condyle is pressed in when ``s . n >= 0``,
    and then the force the condyle puts on the skull, ``K s`` (what jawlab reports as
    ``tmj_*_N``), has ``K s . n >= 0``: the joint pushes the skull along ``n`` and never
    pulls it back (with the default normal, ``tmj_*_y_N >= 0``).  Where ``s . n < 0`` the
    whole spring is off, tangential part included.

    The law has a kink (a jump, tangentially) on the plane ``s . n = 0``, where Newton's
    method would not converge quadratically, so it is solved by active sets: each
    solve holds a contact set (``geom[_G_ON + side]``, 1.0 engaged, 0.0 free; the food
    always 1.0), within which this law is smooth (``F = -K on s``), and
    :func:`_contact_consistent` then keeps the solutions whose condyles lie on the side
    of the plane their set assumed.  The multiplication by ``on`` is exact (1.0 or
    0.0), so the paper's spring, engaged everywhere, is the previous law to the bit."""
    return _spring_pull(_spring_stiffness(geom, point), sx, sy, sz)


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
            # the spring's stretch p - p0 = t + r - r0
            fx, fy, fz, stiff = _spring_law(geom, k, tx + rx - x0, ty + ry - y0, tz + rz - z0)
            _add_point(g, jac, want_jac, rx, ry, rz, fx, fy, fz, stiff, 0.0, 0.0, 0.0)
    if want_jac:
        for i in range(3):
            for j in range(3):
                jac[3 + i, j] = jac[j, 3 + i]


@njit(cache=True, _nrt=False)
def _condyle_press(geom, t, rot, side):
    """``(s . n, |s|)`` (m) of condyle ``side`` (0 left, 1 right) at pose ``(t, rot)``: how
    far it is pressed into its fossa along the normal (negative: pulled away), and how
    far it has moved."""
    b = _G_R0 + 3 * (N_ACTUATORS + side)
    x0, y0, z0 = geom[b], geom[b + 1], geom[b + 2]
    sx = t[0] + rot[0] * x0 + rot[1] * y0 + rot[2] * z0 - x0
    sy = t[1] + rot[3] * x0 + rot[4] * y0 + rot[5] * z0 - y0
    sz = t[2] + rot[6] * x0 + rot[7] * y0 + rot[8] * z0 - z0
    n = _G_NORMAL + 3 * side
    return (sx * geom[n] + sy * geom[n + 1] + sz * geom[n + 2],
            np.sqrt(sx * sx + sy * sy + sz * sz))


@njit(cache=True, _nrt=False)
def _contact_consistent(geom, t, rot):
    """Whether the equilibrium ``(t, rot)`` of the contact set held in ``geom`` is one of
    the unilateral law's (:func:`_spring_law`): every engaged condyle pressed in
    (``s . n >= 0``, the joint pushes), every free one on the free side (``s . n <= 0``)
    and within :data:`~jawlab.solvers.checks.MAX_DISPLACEMENT` of its rest position (a
    condyle that has left its fossa further is a jaw dislocated or opened, outside the
    validity domain: not an equilibrium of the model)."""
    for side in range(2):
        press, moved = _condyle_press(geom, t, rot, side)
        if geom[_G_ON + side] != 0.0:
            if not press >= 0.0:
                return False
        elif not (press <= 0.0 and moved <= MAX_DISPLACEMENT):
            return False
    return True


@njit(cache=True, _nrt=False)
def _spring_force(geom, t, rot, point, out):
    """Force (N) the spring end ``point`` exerts on the skull/food, the opposite of the
    law's force on the mandible: ``K (p - p0)`` for the paper's springs."""
    b = _G_R0 + 3 * point
    x0, y0, z0 = geom[b], geom[b + 1], geom[b + 2]
    rx = rot[0] * x0 + rot[1] * y0 + rot[2] * z0
    ry = rot[3] * x0 + rot[4] * y0 + rot[5] * z0
    rz = rot[6] * x0 + rot[7] * y0 + rot[8] * z0
    fx, fy, fz, _ = _spring_law(geom, point, t[0] + rx - x0, t[1] + ry - y0, t[2] + rz - z0)
    out[0], out[1], out[2] = -fx, -fy, -fz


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
