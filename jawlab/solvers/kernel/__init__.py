"""Compiled static equilibrium of the jaw: Newton's method in numba, batched and parallel.

The global sensitivity analysis needs millions of equilibria; the MuJoCo static
solver (:mod:`jawlab.solvers.static`) is the reference physics and this kernel is the
same physics written out by hand so that one equilibrium costs microseconds.

The package's modules, one concern each (a module imports only those above it):

* :mod:`~jawlab.solvers.kernel.layout`: the packed parameter vector
  (:func:`pack_params`, :data:`LAYOUT`, units) and the per-set geometry it expands to;
* :mod:`~jawlab.solvers.kernel.convergence`: tolerances and the rotation limit;
* :mod:`~jawlab.solvers.kernel.pose`: the rotation as a unit quaternion;
* :mod:`~jawlab.solvers.kernel.forces`: the physics, the point forces (muscles, the
  TMJs' and the food's springs, the weight) and their analytic Jacobian;
* :mod:`~jawlab.solvers.kernel.reference`: plain Newton, the reference algorithm;
* :mod:`~jawlab.solvers.kernel.fast`: the fast algorithm (linear prediction, chord
  steps, LU without row exchanges) and its per-set linear parts;
* :mod:`~jawlab.solvers.kernel.block`: the fast algorithm for eight patterns at once,
  each a SIMD lane;
* :mod:`~jawlab.solvers.kernel.batch`: the batch loops and the public API with its
  input checks;
* :mod:`~jawlab.solvers.kernel.sensitivity`: one equilibrium's forces and their
  derivatives with respect to the activations (the optimisers' evaluations);
* :mod:`~jawlab.solvers.kernel._jit`: numba's flags, and a cache kept fresh across the
  package's files;
* ``python -m jawlab.solvers.kernel`` (:mod:`~jawlab.solvers.kernel.__main__`): every
  entry point compiled into that cache once, as ``make venv`` does.

The public names are those below; the others are each module's own.
"""

from __future__ import annotations

from jawlab.solvers.kernel import _jit  # noqa: F401  (the cache stamp, before any compile)

# _solve_reference: the reference algorithm's batch, for the registry's ``reference``
# setting, the tests and the benchmarks
from jawlab.solvers.kernel.batch import _solve_reference as _solve_reference
from jawlab.solvers.kernel.batch import (
    peak_forces,
    peak_forces_checked,
    solve_equilibria,
    tangent_steps,
    threads,
)
from jawlab.solvers.kernel.convergence import (
    FORCE_TOL,
    MAX_ITER,
    MAX_ROTATION,
    MOMENT_TOL,
    STEP_TOL,
)
from jawlab.solvers.kernel.layout import LAYOUT, N_ACTUATORS, N_MUSCLES, N_PACKED, pack_params
from jawlab.solvers.kernel.sensitivity import ForceSensitivity

__all__ = [
    "FORCE_TOL",
    "ForceSensitivity",
    "LAYOUT",
    "MAX_ITER",
    "MAX_ROTATION",
    "MOMENT_TOL",
    "N_ACTUATORS",
    "N_MUSCLES",
    "N_PACKED",
    "STEP_TOL",
    "pack_params",
    "peak_forces",
    "peak_forces_checked",
    "solve_equilibria",
    "tangent_steps",
    "threads",
]
