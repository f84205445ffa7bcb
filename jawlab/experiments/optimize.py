"""Graded activation: what the on/off patterns miss, and the least effort for a given bite.

The paper finds its peak forces over the 256 on/off muscle patterns, assuming that a
maximum over continuous activations in [0, 1]^8 lies at one of them (a vertex of the
box).  With constant-force muscles the forces would be linear in the activations, and
a linear function's maximum over a box *is* at a vertex; the model is not quite linear
(the mandible moves, turning the muscles' lines of action and lever arms), so the
graded maxima can lie above the vertices.  :func:`max_forces` measures by how much.
:func:`recruit` solves the inverse problem: the activations that put a given force on
the food with the least effort (AnyBody's min-max criterion, or the sum of squares).

Both search with the compiled kernel (about a millisecond an equilibrium from Python)
and exact gradients from the equilibrium sensitivity: at equilibrium the net wrench
``W(q, a)`` on the mandible is zero, so ``J dq + B da = 0`` with ``J = dW/dq`` the
tangent stiffness and ``B = dW/da`` (column k: muscle k's wrench at unit activation,
the wrench being linear in the activations at a fixed pose), and a spring force
``F = K (p - p0)`` at lever arm ``r`` changes by ``K (dt - S_r dtheta)``; hence
``dF/da = -K [I, -S_r] J^-1 B``.  ``J`` and ``B`` come from the numpy balance
(:func:`jawlab.solvers.balance.wrench_and_stiffness`), not the kernel.  The optima are
then solved again by the chosen solver (MuJoCo static by default, the reference, inside
the validity domain) and those forces are the ones reported.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd
from scipy.optimize import minimize

from jawlab.errors import NotSettledError
from jawlab.model.compiled import quat_to_mat, rotvec_to_quat
from jawlab.model.directions import DIRECTIONS, LOCATIONS
from jawlab.model.params import JawParams
from jawlab.model.patterns import ACTUATORS, activations
from jawlab.solvers import balance, kernel
from jawlab.solvers.registry import DEFAULT_SOLVER, get_solver, solve_cases_now

#: The activation columns of every table here, in actuator order.
ACTIVATION_COLUMNS = tuple(f"a_{name}" for name in ACTUATORS)
#: Criteria of :func:`recruit`: the sum of squared activations, or the largest one.
CRITERIA = ("sumsq", "minmax")
#: Seeded random starts added to the structured ones (fixed seed: reproducible).
RANDOM_STARTS = 2
SEED = 20040101
#: A recruitment counts as hitting its target within this (N, max-norm).
TARGET_TOL = 1e-6
#: Indices of the three spring points in :func:`jawlab.solvers.balance.geometry`'s ``r0``,
#: in :data:`LOCATIONS` order (tooth = bite point, then the left and right condyle).
_POINTS = (10, 8, 9)
_N = len(ACTUATORS)


def _skew(v: np.ndarray) -> np.ndarray:
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


class _Search:
    """One case for the optimisers: forces by the kernel, gradients by the sensitivity."""

    def __init__(self, params: JawParams, tooth: str):
        self.packed = kernel.pack_params(params, tooth)[None]
        self.geom = balance.geometry([(params, tooth)])
        self.stiffness = np.array([self.geom["stiffness"][0, 2], *self.geom["stiffness"][0, :2]])
        self.evaluations = 0
        # The 256 on/off patterns through the registry's kernel: a case outside the
        # validity domain is refused here, in one line naming the limit, before any search.
        self.vertex_forces = _reference(params, tooth, activations(), "kernel")

    def solve(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Forces (n, 3 locations, 3) and poses (n, 7) for activation rows ``a`` (n, 8)."""
        a = np.clip(np.atleast_2d(np.asarray(a, dtype=float)), 0.0, 1.0)
        out = kernel.solve_equilibria(self.packed, a)
        self.evaluations += len(a)
        forces = np.stack([out[k][0] for k in ("food", "tmj_left", "tmj_right")], axis=1)
        qpos = np.concatenate([self.geom["c0"][0] + out["translation"][0],
                               rotvec_to_quat(out["rotation"][0])], axis=1)
        return forces, qpos

    def sensitivity(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Forces (3, 3) at activation ``a`` (8,) and their derivatives (3, 3, 8) in N."""
        a = np.clip(np.asarray(a, dtype=float), 0.0, 1.0)
        forces, qpos = self.solve(a)
        rows = np.vstack([a, np.zeros(_N), np.eye(_N)])  # J at a; B = W(e_k) - W(0)
        f, m, jac = balance.wrench_and_stiffness(
            self.geom, np.broadcast_to(qpos[0], (len(rows), 7))[None], rows)
        wrench = np.concatenate([f[0], m[0]], axis=1)  # (10, 6)
        b = (wrench[2:] - wrench[1]).T  # (6, 8)
        dq = -np.linalg.solve(jac[0, 0], b)  # (6, 8): d(translation, rotation)/da
        rot = quat_to_mat(qpos[:1, 3:])[0]
        grad = np.empty((len(LOCATIONS), 3, _N))
        for i, point in enumerate(_POINTS):
            lever = rot @ self.geom["r0"][0, point]
            grad[i] = self.stiffness[i] * (dq[:3] - _skew(lever) @ dq[3:])
        return forces[0], grad


def _reference(params: JawParams, tooth: str, a: np.ndarray, solver: str) -> np.ndarray:
    """Forces (n, 3 locations, 3) of activation rows ``a`` by the registered ``solver``
    (inside the validity domain)."""
    (eq,) = solve_cases_now([(params, tooth)], np.clip(np.atleast_2d(a), 0.0, 1.0),
                            solver=solver)
    return np.stack([eq.food, eq.tmj_left, eq.tmj_right], axis=1)


def _starts(vertices: np.ndarray, values: np.ndarray, rng: np.random.Generator,
            best: int = 3) -> list[np.ndarray]:
    order = np.argsort(-values, kind="stable")[:best]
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


def max_forces(params: JawParams, tooth: str = "M1", *, solver: str = DEFAULT_SOLVER
               ) -> pd.DataFrame:
    """The largest force at each location and in each direction over graded activations.

    One row per location (tooth, tmj_left, tmj_right) and direction (the paper's five):
    ``vertex_N`` the peak over the 256 on/off patterns, ``graded_N`` over [0, 1]^8 and
    ``gap_N`` their difference (N), then the optimal activations ``a_<actuator>``.  The
    search runs on the kernel from the three best vertices, the centre of the box and
    :data:`RANDOM_STARTS` seeded random points; the vertices and the optima are solved by
    ``solver`` and its forces are reported, so ``graded_N >= vertex_N`` always (where the
    solver's optimum falls short of its best vertex, which only rounding could do, the
    vertex is reported) and the activations reproduce ``graded_N``.
    """
    params.tooth(tooth)
    get_solver(solver)  # an unknown solver is refused before the search
    search = _Search(params, tooth)
    vertices = activations()
    kernel_forces = search.vertex_forces
    ref_vertices = (kernel_forces if solver == "kernel"
                    else _reference(params, tooth, vertices, solver))
    rng = np.random.default_rng(SEED)
    keys, optima = [], []
    for loc, location in enumerate(LOCATIONS):
        for direction, (axis, sign) in DIRECTIONS.items():
            starts = _starts(vertices, sign * kernel_forces[:, loc, axis], rng)
            _, a = _maximise(search, loc, axis, sign, starts)
            keys.append((loc, location, direction, axis, sign))
            optima.append(a)
    ref_optima = _reference(params, tooth, np.array(optima), solver)
    rows = []
    for (loc, location, direction, axis, sign), a, forces in zip(keys, optima, ref_optima,
                                                                  strict=True):
        values = sign * ref_vertices[:, loc, axis]
        best = int(np.argmax(values))
        vertex, graded = float(values[best]), float(sign * forces[loc, axis])
        if graded < vertex:
            a, graded = vertices[best], vertex
        rows.append({"location": location, "direction": direction, "vertex_N": vertex,
                     "graded_N": graded, "gap_N": graded - vertex,
                     **dict(zip(ACTIVATION_COLUMNS, (float(v) for v in a), strict=True))})
    return pd.DataFrame(rows)


# ------------------------------------------------------------------ recruitment
def _recruit_once(search: _Search, target: np.ndarray, criterion: str, x0: np.ndarray,
                  scale: float, upper: float = 1.0):
    """One SLSQP run from ``x0`` (activations at most ``upper``): (objective, activation,
    miss in N) or None."""

    def constraint(x):
        forces, _ = search.solve(x[:_N])
        return (forces[0, 0] - target) / scale

    def constraint_jac(x):
        _, grad = search.sensitivity(x[:_N])
        jac = np.zeros((3, len(x)))
        jac[:, :_N] = grad[0] / scale
        return jac

    cons = [{"type": "eq", "fun": constraint, "jac": constraint_jac}]
    if criterion == "sumsq":
        x0 = np.clip(np.asarray(x0, dtype=float), 0.0, upper)
        bounds = [(0.0, upper)] * _N

        def objective(x):
            return float(x @ x), 2 * x
    else:
        x0 = np.append(x0, np.max(x0))
        bounds = [(0.0, 1.0)] * (_N + 1)
        cons.append({"type": "ineq", "fun": lambda x: x[_N] - x[:_N],
                     "jac": lambda x: np.hstack([-np.eye(_N), np.ones((_N, 1))])})

        def objective(x):
            grad = np.zeros(_N + 1)
            grad[_N] = 1.0
            return float(x[_N]), grad
    try:
        res = minimize(objective, x0, jac=True, method="SLSQP", bounds=bounds,
                       constraints=cons, options={"ftol": 1e-12, "maxiter": 200})
        a = np.clip(res.x[:_N], 0.0, upper)
        forces, _ = search.solve(a)
    except NotSettledError:
        return None
    miss = float(np.max(np.abs(forces[0, 0] - target)))
    value = float(a @ a) if criterion == "sumsq" else float(a.max())
    return value, a, miss


def _linear_start(search: _Search, target: np.ndarray) -> np.ndarray:
    """The least-norm activation of the forces linearised at half activation, clipped."""
    a0 = np.full(_N, 0.5)
    forces, grad = search.sensitivity(a0)
    step, *_ = np.linalg.lstsq(grad[0], target - forces[0, 0], rcond=None)
    return np.clip(a0 + step, 0.0, 1.0)


def reach(params: JawParams, tooth: str, direction: Sequence[float], *,
          search: _Search | None = None) -> float:
    """The largest force (N) the tooth can put on the food exactly along ``direction``
    (a vector on the paper's axes): the largest ``s`` with ``food(a) = s e`` for some
    ``a`` in [0, 1]^8, ``e`` the unit vector; found by SLSQP from the activations that
    maximise the force's component along ``e`` (an upper bound on the reach)."""
    search = search or _Search(params, tooth)
    e = np.asarray(direction, dtype=float)
    e = e / np.linalg.norm(e)
    vertices = activations()
    along = search.vertex_forces[:, 0] @ e
    rng = np.random.default_rng(SEED)
    starts = _starts(vertices, along, rng)

    def negative(a):
        f, g = search.sensitivity(a)
        return -float(f[0] @ e), -(e @ g[0])

    tops = []  # the distinct maxima of the component along e
    for x0 in starts:
        res = minimize(negative, x0, jac=True, method="L-BFGS-B", bounds=[(0.0, 1.0)] * _N,
                       options={"ftol": 1e-13, "gtol": 1e-9})
        if not any(np.allclose(res.x, t, atol=1e-6) for t in tops):
            tops.append(res.x)
    best = -np.inf
    for top in tops:
        f, _ = search.solve(top)
        x0 = np.append(top, f[0, 0] @ e)

        def off_ray(x):
            f, _ = search.solve(x[:_N])
            return f[0, 0] - x[_N] * e

        def off_ray_jac(x):
            _, g = search.sensitivity(x[:_N])
            return np.hstack([g[0], -e[:, None]])

        res = minimize(lambda x: (-x[_N], np.r_[np.zeros(_N), -1.0]), x0, jac=True,
                       method="SLSQP", bounds=[(0.0, 1.0)] * _N + [(None, None)],
                       constraints=[{"type": "eq", "fun": off_ray, "jac": off_ray_jac}],
                       options={"ftol": 1e-12, "maxiter": 200})
        a = np.clip(res.x[:_N], 0.0, 1.0)
        f, _ = search.solve(a)
        if np.linalg.norm(f[0, 0] - (f[0, 0] @ e) * e) < 1e-4:
            best = max(best, float(f[0, 0] @ e))
    return best


def recruit(params: JawParams, tooth: str, target_N: Sequence[float], *,
            criterion: str = "sumsq", solver: str = DEFAULT_SOLVER) -> pd.DataFrame:
    """The activations in [0, 1]^8 that put exactly ``target_N`` (N, the paper's axes: the
    force of the tooth on the food) on the food at equilibrium with the least effort:
    the sum of squared activations (``sumsq``) or the largest activation (``minmax``,
AnyBody's criterion; among its optima, the one of least sum of squares).

    One row: ``target_{x,y,z}_N``, the force achieved ``food_{x,y,z}_N`` and the joints'
    forces ``tmj_{left,right}_{x,y,z}_N`` as solved again by ``solver``, the
    ``objective`` and the activations ``a_<actuator>``.  SLSQP on the kernel with exact
    gradients, from the least-norm linearised activation, the centre of the box and
    :data:`RANDOM_STARTS` seeded random points; the best start that hits the target wins.

    Raises
    ------
    ValueError
        An unknown criterion or a target that is not three finite numbers.
    NotSettledError
        No activation reaches the target: the message gives the largest force the
        muscles can put on the food in that direction.
    """
    if criterion not in CRITERIA:
        raise ValueError(f"unknown criterion {criterion!r} (choose from {', '.join(CRITERIA)})")
    target = np.asarray(target_N, dtype=float)
    if target.shape != (3,) or not np.all(np.isfinite(target)):
        raise ValueError(f"the target must be three finite numbers (N), got {target_N!r}")
    params.tooth(tooth)
    get_solver(solver)
    search = _Search(params, tooth)
    scale = max(float(np.linalg.norm(target)), 1.0)
    rng = np.random.default_rng(SEED)
    starts = [_linear_start(search, target), np.full(_N, 0.5),
              *(rng.random(_N) for _ in range(RANDOM_STARTS))]
    best = None
    for i, x0 in enumerate(starts):
        found = _recruit_once(search, target, criterion, x0, scale)
        if found and found[2] < TARGET_TOL and (best is None or found[0] < best[0] - 1e-12):
            best = found
        if i == 0 and best is None:  # the linearised start missed: is the target in reach?
            _unreachable(params, tooth, target, search, only_beyond=True)
    if best is None:
        _unreachable(params, tooth, target, search)
    objective, a, _ = best
    if criterion == "minmax":
        # The largest activation is the criterion; the others are free below it, so the
        # answer is made unique by the least sum of squares among the min-max optima.
        tied = _recruit_once(search, target, "sumsq", a, scale, upper=objective + 1e-9)
        if tied and tied[2] < TARGET_TOL:
            a = tied[1]
    forces = _reference(params, tooth, a, solver)[0]
    row = {f"target_{c}_N": float(v) for c, v in zip("xyz", target, strict=True)}
    row.update({f"food_{c}_N": float(v) for c, v in zip("xyz", forces[0], strict=True)})
    row["objective"] = objective
    for i, joint in enumerate(("tmj_left", "tmj_right"), start=1):
        row.update({f"{joint}_{c}_N": float(v) for c, v in zip("xyz", forces[i], strict=True)})
    row.update(dict(zip(ACTIVATION_COLUMNS, (float(v) for v in a), strict=True)))
    return pd.DataFrame([row])


def _unreachable(params: JawParams, tooth: str, target: np.ndarray, search: _Search,
                 only_beyond: bool = False):
    """Raise the one-line refusal of ``target``; ``only_beyond``: only if it is beyond
    the reach along its direction (then return if it is not)."""
    size = float(np.linalg.norm(target))
    if size == 0:
        if only_beyond:
            return
        raise NotSettledError(f"no activation at {tooth} leaves zero force on the food "
                              "(the jaw's weight rests on it); try a small occlusal force")
    largest = reach(params, tooth, target, search=search)
    unit = ", ".join(f"{v:.3f}" for v in target / size)
    if not largest > 0:
        raise NotSettledError(
            f"the muscles cannot put a force on the food along ({unit}) at {tooth}; try "
            "another direction (an occlusal force has +y)")
    if size > largest:
        raise NotSettledError(
            f"the target {size:.2f} N is beyond the muscles' reach at {tooth}: the largest "
            f"force the tooth can put on the food along ({unit}) is {largest:.2f} N; try a "
            "smaller force in that direction")
    if only_beyond:
        return
    raise NotSettledError(
        f"no activation at {tooth} found that puts the target {size:.2f} N on the food "
        f"(the largest force along ({unit}) is {largest:.2f} N); try a slightly different "
        "target")
