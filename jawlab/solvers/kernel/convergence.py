"""When a case has converged: the tolerances on the net wrench and the step, the
iteration limit and the rotation past which a root is refused (both Newton methods')."""

from __future__ import annotations

import numpy as np

from jawlab.solvers.checks import MAX_ROTATION
from jawlab.solvers.kernel._jit import njit

FORCE_TOL = 1e-9  # N, max-norm of the net force
MOMENT_TOL = 1e-10  # N m, max-norm of the net moment (1e-9 N at a 10 cm lever arm)
STEP_TOL = 1e-12  # m and rad, max-norm of a Newton step
_COS_HALF_MAX = float(np.cos(MAX_ROTATION / 2))
MAX_ITER = 50  # Newton typically needs 3-4


@njit(cache=True, _nrt=False)
def _settled(g):
    """Net force and moment both below tolerance (False for NaN)."""
    for i in range(3):
        if not abs(g[i]) < FORCE_TOL or not abs(g[3 + i]) < MOMENT_TOL:
            return False
    return True
