"""The fast algorithm, what the API runs for the paper's spring: a linear prediction,
then Newton and chord steps with an LU factorisation that needs no row exchanges.
This module holds its per-set parts; :mod:`jawlab.solvers.kernel.block` runs it, many
patterns at once.

Algorithm (fast path, :func:`~jawlab.solvers.kernel.block._newton_block`)
---------------------------------------------------------------------------
Every case starts from the unloaded pose.  There every muscle's wrench and
stiffness are proportional to its activation (its direction and length do not
depend on it) and the springs are at rest, so the wrench and the exact Jacobian at
the unloaded pose are ``g0 + sum_k a_k G_k`` and ``J0 + sum_k a_k M_k``: nine parts
computed once per parameter set (:func:`_linearise`) and weighted by each
activation row (:func:`_assemble`).  The first step, the linear prediction, is
therefore the same Newton step as before without evaluating the model.  The second is
a Newton step with the exact Jacobian at the prediction; further steps are chord steps
that reuse its LU factorisation, evaluating only the wrench, for as long as each
shrinks the step at least :data:`_CHORD_RATIO`-fold, and take a fresh exact Jacobian
where one does not.  The rotation is updated by ``q <- normalise(q + (0, dtheta/2)
q)``, a rotation by ``dtheta`` to first order, which is all Newton's method needs.  The
Jacobian is close to negative definite, so it is factorised without row exchanges
unless a pivot comes out non-negative or smaller than :data:`_PIVOT_KEEP` of its
diagonal entry, when it is factorised with partial pivoting (:func:`_lu6`).

The result is exact in the same sense as plain Newton's: the Jacobian only steers
the iteration, while convergence is still judged on the true net wrench (force
below :data:`FORCE_TOL` and moment below :data:`MOMENT_TOL`, or a step below
:data:`STEP_TOL` once the chord iteration contracts at least 20-fold per step), and a
root rotated past :data:`MAX_ROTATION` is still refused (all four in
:mod:`jawlab.solvers.kernel.convergence`).  The previous algorithm (the exact Jacobian
at every step, :mod:`jawlab.solvers.kernel.reference`, exposed as ``_solve_reference``)
finds the same roots to within about 1e-9 N.
"""

from __future__ import annotations

import numpy as np

from jawlab.solvers.kernel._jit import njit
from jawlab.solvers.kernel.forces import _add_point, _wrench
from jawlab.solvers.kernel.layout import _G_COM, _G_FORCE, _G_ORIGIN, _G_R0, N_ACTUATORS

_N_LIN = 1 + N_ACTUATORS  # idle part, then one part per muscle at unit activation


#: A chord step that shrinks by less than this factor asks for a fresh Jacobian.
_CHORD_RATIO = 0.05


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


#: A pivot of the elimination without row exchanges is kept if negative and at least
#: this fraction of its column's diagonal entry before elimination.
_PIVOT_KEEP = 1e-3


@njit(cache=True, _nrt=False)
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


@njit(cache=True, _nrt=False)
def _assemble(lin, act, flat):
    """``flat = lin[0] + sum_k act[k] lin[1 + k]``, term by term in muscle order, as
    one branch-free map over the 42 entries (an idle muscle adds an exact zero)."""
    a0, a1, a2, a3 = act[0], act[1], act[2], act[3]
    a4, a5, a6, a7 = act[4], act[5], act[6], act[7]
    for i in range(42):
        flat[i] = (((((((lin[0, i] + a0 * lin[1, i]) + a1 * lin[2, i]) + a2 * lin[3, i])
                      + a3 * lin[4, i]) + a4 * lin[5, i]) + a5 * lin[6, i]) + a6 * lin[7, i]
                   ) + a7 * lin[8, i]
