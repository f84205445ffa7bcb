"""The search behind the optimisations over graded activations: forces and their exact
gradients from the compiled kernel.

Every evaluation is one equilibrium and its sensitivity to the activations
(:class:`jawlab.solvers.kernel.sensitivity.ForceSensitivity`, about 20 us from Python):
at equilibrium the net wrench ``W(q, a)`` on the mandible is zero, so
``J dq + B da = 0`` with ``J = dW/dq`` the tangent stiffness and ``B = dW/da``, and a
spring force ``F = K (p - p0)`` at lever arm ``r`` changes by ``K (dt - [r]x dtheta)``.
(Until the sensitivity was compiled, ``J`` and ``B`` came from the numpy balance, about
a millisecond an evaluation, and a condyle the one-sided joint leaves free was given its
engaged spring's derivative.)  An activation with no equilibrium is infeasible to the
searches.  The optima are then solved again by the chosen solver (MuJoCo static by
default, the reference, inside the validity domain) and those forces are the ones
reported.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from jawlab.errors import NotSettledError
from jawlab.model.params import JawParams
from jawlab.model.patterns import ACTUATORS, activations
from jawlab.solvers import kernel
from jawlab.solvers.kernel import ForceSensitivity
from jawlab.solvers.registry import solve_cases_now
from jawlab.solvers.result import EQ_NONE


def minimize(*args, **kwargs):
    """:func:`scipy.optimize.minimize`, imported on first use: scipy.optimize is half a
    second of the start-up of every process that imports jawlab.experiments (each
    notebook kernel, worker and CLI call), and only the optimisations need it."""
    from scipy.optimize import minimize as scipy_minimize

    return scipy_minimize(*args, **kwargs)


#: The activation columns of every table here, in actuator order.
ACTIVATION_COLUMNS = tuple(f"a_{name}" for name in ACTUATORS)
#: Seeded random starts added to the structured ones (fixed seed: reproducible).
RANDOM_STARTS = 2
#: The on/off patterns a maximisation starts from, those of the largest value.
BEST_VERTICES = 3
#: Starts of each maximisation: the best vertices, the centre of the box, the random ones.
N_STARTS = BEST_VERTICES + 1 + RANDOM_STARTS
SEED = 20040101
_N = len(ACTUATORS)


class _Search:
    """One case for the optimisers: forces by the kernel, gradients by the sensitivity."""

    def __init__(self, params: JawParams, tooth: str):
        self.packed = kernel.pack_params(params, tooth)[None]
        self._sensitivity = ForceSensitivity(self.packed[0])
        self._opened = (f"no static equilibrium at this activation under tmj.model "
                        f"{params.tmj_model!r} (both condyles leave their fossae)")
        self.evaluations = 0
        # The 256 on/off patterns through the registry's kernel: a case outside the
        # validity domain is refused here, in one line naming the limit, before any search.
        self.vertex_forces = _reference(params, tooth, activations(), "kernel")

    def solve(self, a: np.ndarray) -> np.ndarray:
        """Forces (n, 3 locations, 3) for activation rows ``a`` (n, 8) (one row: its
        :meth:`sensitivity`'s forces, the same bits)."""
        a = np.clip(np.atleast_2d(np.asarray(a, dtype=float)), 0.0, 1.0)
        if len(a) == 1:
            return self.sensitivity(a[0])[0][None]
        out = kernel.solve_equilibria(self.packed, a)
        self.evaluations += len(a)
        if (out["equilibrium"][0] == EQ_NONE).any():
            raise NotSettledError(self._opened)
        return np.stack([out[k][0] for k in ("food", "tmj_left", "tmj_right")], axis=1)

    def sensitivity(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Forces (3, 3) at activation ``a`` (8,) and their derivatives (3, 3, 8) in N,
        compiled (:class:`~jawlab.solvers.kernel.sensitivity.ForceSensitivity`)."""
        a = np.clip(np.asarray(a, dtype=float), 0.0, 1.0)
        self.evaluations += 1
        try:
            return self._sensitivity(a)
        except NotSettledError as exc:
            if "no static equilibrium" in str(exc):
                # A one-sided joint's jaw that opens here: no forces, a region the searches
                # treat as infeasible (a penalty, or the start abandoned).
                raise NotSettledError(self._opened) from None
            raise


def _reference(params: JawParams, tooth: str, a: np.ndarray, solver: str) -> np.ndarray:
    """Forces (n, 3 locations, 3) of activation rows ``a`` by the registered ``solver``
    (inside the validity domain); NaN for a row with no equilibrium (a one-sided
    joint's)."""
    (eq,) = solve_cases_now([(params, tooth)], np.clip(np.atleast_2d(a), 0.0, 1.0),
                            solver=solver)
    return np.stack([eq.food, eq.tmj_left, eq.tmj_right], axis=1)


def _starts(vertices: np.ndarray, values: np.ndarray, rng: np.random.Generator,
            best: int = BEST_VERTICES) -> list[np.ndarray]:
    """The ``best`` vertices of the largest values (those with an equilibrium: NaN values
    sort last, and are left out), the centre of the box and the seeded random starts."""
    order = [i for i in np.argsort(-values, kind="stable")[:best] if np.isfinite(values[i])]
    return ([vertices[i] for i in order] + [np.full(_N, 0.5)]
            + [rng.random(_N) for _ in range(RANDOM_STARTS)])


def _maximise(search: _Search, loc: int, axis: int, sign: float,
              starts: Sequence[np.ndarray]) -> tuple[float, np.ndarray]:
    """The largest ``sign * force[loc, axis]`` over [0, 1]^8 by L-BFGS-B from each start
    (kernel values, exact gradients): (value, activation)."""

    def negative(a):
        try:
            forces, grad = search.sensitivity(a)
        except NotSettledError:
            return 1e9, np.zeros(_N)
        return -sign * forces[loc, axis], -sign * grad[loc, axis]

    best_value, best_a = -np.inf, None
    for x0 in starts:
        res = minimize(negative, np.asarray(x0, dtype=float), jac=True, method="L-BFGS-B",
                       bounds=[(0.0, 1.0)] * _N,
                       options={"ftol": 1e-13, "gtol": 1e-9, "maxiter": 200})
        value = -float(res.fun)
        if value > best_value:
            best_value, best_a = value, np.clip(res.x, 0.0, 1.0)
    return best_value, best_a
