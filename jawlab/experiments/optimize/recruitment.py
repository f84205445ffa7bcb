"""Least-effort recruitment: the activations that put a given force on the food
(:func:`recruit`), and how far the muscles reach along a direction (:func:`reach`)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from jawlab.errors import NotSettledError
from jawlab.experiments.optimize.search import (
    _N,
    ACTIVATION_COLUMNS,
    BEST_VERTICES,
    RANDOM_STARTS,
    SEED,
    _maximise,
    _reference,
    _Search,
    _starts,
    minimize,
)
from jawlab.model.directions import free_components
from jawlab.model.params import JawParams
from jawlab.model.patterns import activations
from jawlab.solvers.registry import DEFAULT_SOLVER, get_solver

#: Criteria of :func:`recruit`: the sum of squared activations, or the largest one.
CRITERIA = ("sumsq", "minmax")
#: A recruitment counts as hitting its target within this (N, max-norm).
TARGET_TOL = 1e-6


def _recruit_once(search: _Search, target: np.ndarray, criterion: str, x0: np.ndarray,
                  scale: float, upper: float = 1.0, fixed: Sequence[int] = (0, 1, 2)):
    """One SLSQP run from ``x0`` (activations at most ``upper``), the target's components
    ``fixed`` prescribed: (objective, activation, miss in N) or None."""
    fixed = list(fixed)

    def constraint(x):
        forces = search.solve(x[:_N])
        return (forces[0, 0, fixed] - target[fixed]) / scale

    def constraint_jac(x):
        _, grad = search.sensitivity(x[:_N])
        jac = np.zeros((len(fixed), len(x)))
        jac[:, :_N] = grad[0, fixed] / scale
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
        forces = search.solve(a)
    except NotSettledError:
        return None
    miss = float(np.max(np.abs(forces[0, 0, fixed] - target[fixed])))
    value = float(a @ a) if criterion == "sumsq" else float(a.max())
    return value, a, miss


def _linear_start(search: _Search, target: np.ndarray, fixed: Sequence[int] = (0, 1, 2)
                  ) -> np.ndarray:
    """The least-norm activation of the forces linearised at half activation, clipped."""
    fixed = list(fixed)
    a0 = np.full(_N, 0.5)
    forces, grad = search.sensitivity(a0)
    step, *_ = np.linalg.lstsq(grad[0, fixed], target[fixed] - forces[0, fixed],
                               rcond=None)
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
        try:
            f, g = search.sensitivity(a)
        except NotSettledError:  # no equilibrium there (a one-sided joint): infeasible
            return 1e9, np.zeros(_N)
        return -float(f[0] @ e), -(e @ g[0])

    tops = []  # the distinct maxima of the component along e
    for x0 in starts:
        res = minimize(negative, x0, jac=True, method="L-BFGS-B", bounds=[(0.0, 1.0)] * _N,
                       options={"ftol": 1e-13, "gtol": 1e-9})
        if not any(np.allclose(res.x, t, atol=1e-6) for t in tops):
            tops.append(res.x)
    def off_ray(x):
        f = search.solve(x[:_N])
        return f[0, 0] - x[_N] * e

    def off_ray_jac(x):
        _, g = search.sensitivity(x[:_N])
        return np.hstack([g[0], -e[:, None]])

    best = -np.inf
    for top in tops:
        try:
            f = search.solve(top)
        except NotSettledError:
            continue
        x0 = np.append(top, f[0, 0] @ e)
        try:
            res = minimize(lambda x: (-x[_N], np.r_[np.zeros(_N), -1.0]), x0, jac=True,
                           method="SLSQP", bounds=[(0.0, 1.0)] * _N + [(None, None)],
                           constraints=[{"type": "eq", "fun": off_ray, "jac": off_ray_jac}],
                           options={"ftol": 1e-12, "maxiter": 200})
            a = np.clip(res.x[:_N], 0.0, 1.0)
            f = search.solve(a)
        except NotSettledError:  # the search crossed where the jaw has no equilibrium
            continue
        if np.linalg.norm(f[0, 0] - (f[0, 0] @ e) * e) < 1e-4:
            best = max(best, float(f[0, 0] @ e))
    return best


def recruit(params: JawParams, tooth: str, target_N: Sequence[float], *,
            criterion: str = "sumsq", solver: str = DEFAULT_SOLVER, free: str = ""
            ) -> pd.DataFrame:
    """The activations in [0, 1]^8 that put exactly ``target_N`` (N, the paper's axes: the
    force of the tooth on the food) on the food at equilibrium with the least effort:
    the sum of squared activations (``sumsq``) or the largest activation (``minmax``,
AnyBody's criterion; among its optima, the one of least sum of squares).

    ``free``: components of the target left free, e.g. ``"xz"``: only the occlusal
    component is prescribed and the food takes whatever shear the least effort gives
    (the free components' ``target_*_N`` are NaN).

    One row: ``target_{x,y,z}_N``, the force achieved ``food_{x,y,z}_N`` and the joints'
    forces ``tmj_{left,right}_{x,y,z}_N`` as solved again by ``solver``, the
    ``objective`` and the activations ``a_<actuator>``.  SLSQP on the kernel with exact
    gradients, from the least-norm linearised activation, the centre of the box and
    :data:`RANDOM_STARTS` seeded random points; the best start that hits the target wins.

    Raises
    ------
    ValueError
        An unknown criterion, a target that is not three finite numbers, or ``free``
        not a proper subset of ``xyz``.
    NotSettledError
        No activation reaches the target: the message gives the largest force the
        muscles can put on the food in that direction.
    """
    if criterion not in CRITERIA:
        raise ValueError(f"unknown criterion {criterion!r} (choose from {', '.join(CRITERIA)})")
    target = np.asarray(target_N, dtype=float)
    if target.shape != (3,) or not np.all(np.isfinite(target)):
        raise ValueError(f"the target must be three finite numbers (N), got {target_N!r}")
    free = free_components(free)
    fixed = [i for i, c in enumerate("xyz") if c not in free]
    tooth = params.bite_point(tooth)
    get_solver(solver)
    search = _Search(params, tooth)
    scale = max(float(np.linalg.norm(target[fixed])), 1.0)
    rng = np.random.default_rng(SEED)
    try:
        linear = [_linear_start(search, target, fixed)]
    except NotSettledError:  # no equilibrium at half activation (a one-sided joint)
        linear = []
    starts = [*linear, np.full(_N, 0.5), *(rng.random(_N) for _ in range(RANDOM_STARTS))]
    best = None
    for i, x0 in enumerate(starts):
        found = _recruit_once(search, target, criterion, x0, scale, fixed=fixed)
        if found and found[2] < TARGET_TOL and (best is None or found[0] < best[0] - 1e-12):
            best = found
        if i == 0 and best is None and not free:  # the linearised start missed: in reach?
            _unreachable(params, tooth, target, search, only_beyond=True)
    if best is None:
        # Where every start has failed (under a one-sided joint, a search that crosses
        # activations without an equilibrium stops), the vertices that push hardest along
        # the target, scaled down to its size: on/off patterns that have an equilibrium.
        for x0 in _scaled_vertices(search, target, fixed):
            found = _recruit_once(search, target, criterion, x0, scale, fixed=fixed)
            if found and found[2] < TARGET_TOL and (best is None or found[0] < best[0] - 1e-12):
                best = found
    if best is None:
        if free:
            _unreachable_component(tooth, target, fixed, search)
        _unreachable(params, tooth, target, search)
    objective, a, _ = best
    if criterion == "minmax":
        # The largest activation is the criterion; the others are free below it, so the
        # answer is made unique by the least sum of squares among the min-max optima.
        tied = _recruit_once(search, target, "sumsq", a, scale, upper=objective + 1e-9,
                             fixed=fixed)
        if tied and tied[2] < TARGET_TOL:
            a = tied[1]
    forces = _reference(params, tooth, a, solver)[0]
    if not np.isfinite(forces).all():
        raise NotSettledError(
            f"the recruited activations at {tooth} have an equilibrium by the kernel but "
            f"none by solver {solver!r} (tmj.model {params.tmj_model!r}); try --solver "
            "kernel, or a slightly different target")
    row = {f"target_{c}_N": float(v) if c not in free else np.nan
           for c, v in zip("xyz", target, strict=True)}
    row.update({f"food_{c}_N": float(v) for c, v in zip("xyz", forces[0], strict=True)})
    row["objective"] = objective
    for i, joint in enumerate(("tmj_left", "tmj_right"), start=1):
        row.update({f"{joint}_{c}_N": float(v) for c, v in zip("xyz", forces[i], strict=True)})
    row.update(dict(zip(ACTIVATION_COLUMNS, (float(v) for v in a), strict=True)))
    return pd.DataFrame([row])


def _scaled_vertices(search: _Search, target: np.ndarray, fixed: Sequence[int]
                     ) -> list[np.ndarray]:
    """The :data:`~jawlab.experiments.optimize.search.BEST_VERTICES` on/off patterns of
    the largest force along the target's prescribed components (among those with an
    equilibrium), each scaled by the target's size over that force (at most 1)."""
    fixed = list(fixed)
    size = float(np.linalg.norm(target[fixed]))
    if size == 0:
        return []
    along = search.vertex_forces[:, 0][:, fixed] @ (target[fixed] / size)
    order = [i for i in np.argsort(-along, kind="stable")[:BEST_VERTICES]
             if np.isfinite(along[i]) and along[i] > 0]
    return [activations()[i] * min(1.0, size / along[i]) for i in order]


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
        # reach_N: for tables of many targets (occlusal_recruitment) and the Python face.
        raise NotSettledError(
            f"the target {size:.2f} N is beyond the muscles' reach at {tooth}: the largest "
            f"force the tooth can put on the food along ({unit}) is {largest:.2f} N; try a "
            "smaller force in that direction", limit="reach", value=size, bound=largest,
            reach_N=largest)
    if only_beyond:
        return
    raise NotSettledError(
        f"no activation at {tooth} found that puts the target {size:.2f} N on the food "
        f"(the largest force along ({unit}) is {largest:.2f} N); try a slightly different "
        "target")


def _unreachable_component(tooth: str, target: np.ndarray, fixed: Sequence[int],
                           search: _Search):
    """Raise the one-line refusal of a target with free components: with one component
    prescribed, its range over graded activations; otherwise what to try."""
    names = "".join("xyz"[i] for i in fixed)
    if len(fixed) == 1:
        (axis,) = fixed
        vertices = activations()
        rng = np.random.default_rng(SEED)
        ends = []
        for sign in (1.0, -1.0):
            starts = _starts(vertices, sign * search.vertex_forces[:, 0, axis], rng)
            ends.append(sign * _maximise(search, 0, axis, sign, starts)[0])
        high, low = ends
        if low <= target[axis] <= high:
            raise NotSettledError(
                f"no activation at {tooth} found that puts the target's {names} component "
                f"{target[axis]:.2f} N on the food, although graded activations span "
                f"{low:.2f} to {high:.2f} N (the searches from every start failed); try a "
                "slightly different target")
        raise NotSettledError(
            f"the target's {names} component {target[axis]:.2f} N is beyond the muscles' "
            f"reach at {tooth}: over graded activations it spans {low:.2f} to {high:.2f} N; "
            "try a force inside that range")
    raise NotSettledError(
        f"no activation at {tooth} found that puts the target's {names} components on the "
        "food; try smaller components or fewer prescribed ones")
