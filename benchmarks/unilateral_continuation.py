"""Would continuation make the one-sided joint's verdicts robust to rounding?

Run: ``.venv/bin/python benchmarks/unilateral_continuation.py [--stages 16] [--n 8]``.

Today every solver finds each contact set's root by Newton's method from the unloaded pose
(:func:`jawlab.solvers.kernel.batch._row`), and a far root that Newton reaches only after
many steps can be reached under one rounding and not another: a pattern then has an
equilibrium (or several) under one solver only.  Continuation ramps the activations from 0
to the pattern's in ``--stages`` equal steps, each stage's Newton (at most 20 steps)
starting from the previous stage's root, as the dynamic solver's ramp does physically, and
keeps a set's root only if every stage converged.

For Sobol' rows of the paper's inputs at I1, P4 and M1, each row solved twice - as the
global analyses pack it, and packed again from its parameter set (the two vectors differ by
about 1e-17 m) - it prints how many patterns change verdict (no equilibrium / one /
several) between the two, under each method, and the counts of patterns without an
equilibrium and with several; then, at the paper's parameters at every tooth, the counts
under each method and how many patterns change their first consistent set (whose forces
are reported).  It changes nothing and asserts nothing.
"""

from __future__ import annotations

import argparse

import numpy as np
from numba import njit

from jawlab.experiments import global_sensitivity as gsa
from jawlab.model.params import load_params
from jawlab.model.patterns import activations
from jawlab.solvers.kernel.convergence import MAX_ITER
from jawlab.solvers.kernel.forces import _contact_consistent
from jawlab.solvers.kernel.layout import _N_GEOM, _expand, _set_contact, pack_params
from jawlab.solvers.kernel.reference import _newton_from, _newton_reference

PER_STAGE = 20  # Newton steps a stage may take


@njit
def _verdicts(p, acts, stages):
    """(patterns, 4) consistent roots per contact set: plain Newton from rest, and
    continuation."""
    geom = np.empty(_N_GEOM)
    _expand(p, geom)
    n, nu = acts.shape
    plain = np.zeros((n, 4), np.bool_)
    cont = np.zeros((n, 4), np.bool_)
    t, q, rot = np.empty(3), np.empty(4), np.empty(9)
    g, jac, dx, a = np.empty(6), np.empty((6, 7)), np.empty(6), np.empty(nu)
    for j in range(n):
        for c in range(4):
            _set_contact(geom, c)
            it = _newton_reference(geom, acts[j].copy(), MAX_ITER, t, q, rot, g, jac, dx)
            plain[j, c] = it >= 0 and _contact_consistent(geom, t, rot)
            t[:] = 0.0
            q[0], q[1], q[2], q[3] = 1.0, 0.0, 0.0, 0.0
            ok = True
            for k in range(1, stages + 1):
                for m in range(nu):
                    a[m] = acts[j, m] * k / stages
                if _newton_from(geom, a, PER_STAGE, t, q, rot, g, jac, dx) < 0:
                    ok = False
                    break
            cont[j, c] = ok and _contact_consistent(geom, t, rot)
    return plain, cont


def _kind(found: np.ndarray) -> np.ndarray:
    """0 no equilibrium, 1 one, 2 several, per pattern."""
    return np.minimum(found.sum(axis=1), 2)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--stages", type=int, default=16)
    parser.add_argument("--n", type=int, default=8, help="Sobol' base sample (power of two)")
    args = parser.parse_args()
    acts = activations()
    base = load_params(None, ['tmj.model="unilateral"'])
    factors = gsa.factors_for("paper")
    X = gsa.sample("sobol", gsa.problem(factors), n=args.n, seed=20040101)
    print(f"continuation: {args.stages} stages of at most {PER_STAGE} Newton steps; "
          f"plain: Newton from rest, at most {MAX_ITER} steps")
    for tooth in ("I1", "P4", "M1"):
        vectors = gsa.pack_samples(base, tooth, X, factors)
        again = np.stack([pack_params(gsa.apply_row(base, r, factors), tooth) for r in X])
        flips = {"plain": 0, "continuation": 0}
        counts = {"plain": [0, 0], "continuation": [0, 0]}
        for i in range(len(X)):
            one = _verdicts(vectors[i], acts, args.stages)
            two = _verdicts(again[i], acts, args.stages)
            for m, key in enumerate(flips):
                flips[key] += int((_kind(one[m]) != _kind(two[m])).sum())
                counts[key][0] += int((_kind(one[m]) == 0).sum())
                counts[key][1] += int((_kind(one[m]) == 2).sum())
        print(f"{tooth}: {len(X)} rows x {len(acts)} patterns; verdicts changed by a 1e-17 m "
              f"repacking: plain {flips['plain']}, continuation {flips['continuation']}; "
              f"without an equilibrium / with several: plain {counts['plain'][0]} / "
              f"{counts['plain'][1]}, continuation {counts['continuation'][0]} / "
              f"{counts['continuation'][1]}")
    print("paper's parameters (without an equilibrium, with several; plain -> continuation):")
    for tooth in base.teeth:
        plain, cont = _verdicts(pack_params(base, tooth), acts, args.stages)
        first = [np.where(m.any(axis=1), m.argmax(axis=1), -1) for m in (plain, cont)]
        print(f"  {tooth}: {int((_kind(plain) == 0).sum())} -> {int((_kind(cont) == 0).sum())}, "
              f"{int((_kind(plain) == 2).sum())} -> {int((_kind(cont) == 2).sum())}; "
              f"first consistent set changed in {int((first[0] != first[1]).sum())} patterns")


if __name__ == "__main__":
    main()
