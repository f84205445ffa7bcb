"""The reference algorithm: plain Newton from the unloaded pose with the exact Jacobian at
every step (the previous algorithm, kept as the reference the fast path of
:mod:`jawlab.solvers.kernel.fast` is tested against; exposed as ``_solve_reference``).

The rotation is updated exactly, ``R <- expm(skew(dtheta)) R`` (kept as a unit
quaternion), and the linear systems are solved by Gaussian elimination with partial
pivoting (:func:`_solve6`, also the solve of :func:`jawlab.solvers.kernel.tangent_steps`).
"""

from __future__ import annotations

import numpy as np

from jawlab.solvers.kernel._jit import njit
from jawlab.solvers.kernel.convergence import _COS_HALF_MAX, STEP_TOL, _settled
from jawlab.solvers.kernel.forces import _wrench
from jawlab.solvers.kernel.pose import _quat_to_mat, _rotate_world

_PROBE_STEP = 1e-7  # m or rad; see _newton_reference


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
def _newton_reference(geom, act, max_iter, t, q, rot, g, jac, dx):
    """Plain Newton from the unloaded pose with the exact Jacobian at every step (the
    previous algorithm, kept as the reference the fast path is tested against).

    Equilibrium pose ``(t, q)``; ``rot`` holds R(q) on return.

    Returns the number of Newton steps taken, or -1 if not converged within
    ``max_iter`` evaluations (or the Jacobian became singular or not finite).
    Converged means the net wrench is below tolerance, or the last step was below
    :data:`~jawlab.solvers.kernel.convergence.STEP_TOL` (the limit rounding allows).
    """
    for i in range(3):
        t[i] = 0.0
    q[0], q[1], q[2], q[3] = 1.0, 0.0, 0.0, 0.0
    return _newton_from(geom, act, max_iter, t, q, rot, g, jac, dx)


@njit(cache=True, _nrt=False)
def _newton_from(geom, act, max_iter, t, q, rot, g, jac, dx):
    """:func:`_newton_reference` from the pose ``(t, q)`` given instead of the unloaded one
    (``benchmarks/unilateral_continuation.py`` starts each stage from the last one's root);
    the same steps, tests and return value."""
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
