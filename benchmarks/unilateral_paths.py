"""Where the one-sided joint's kernel spends its Newton steps, and whether a contact set could
be given up early.

Run: ``.venv/bin/python benchmarks/unilateral_paths.py [--teeth I1,C1,P4,M1,M3]``.

With ``tmj.model = "unilateral"`` the kernel solves every pattern once per contact set (both
condyles seated, left only, right only, neither) by plain Newton from rest, up to
``MAX_ITER`` steps, and keeps the roots that are consistent with their set
(:func:`jawlab.solvers.kernel.batch._row`).  This script counts, at the paper's parameters and
two contrasts (a joint four times laxer, a bolus ten times softer), for every pattern and set:

* the Newton steps taken, split into the sets that converge to a consistent root, converge
  to a root the set does not allow, or fail (run to ``MAX_ITER``);
* for an "excursion" rule (give the set up once an iterate has turned further than
  ``--turn`` rad or moved further than ``--travel`` m), the steps it would save and the
  consistent roots it would lose (a root the full iteration reaches after such an
  excursion): a rule that loses any changes which patterns have an equilibrium, and every
  solver would have to apply it.

It re-runs each set's Newton with a growing step limit to see every iterate (the function
returns its iterate when it stops): a few seconds.  It changes nothing and asserts nothing.
"""

from __future__ import annotations

import argparse

import numpy as np

from jawlab.model.compiled import quat_to_rotvec
from jawlab.model.params import load_params
from jawlab.model.patterns import activations
from jawlab.solvers.kernel.convergence import MAX_ITER
from jawlab.solvers.kernel.forces import _contact_consistent
from jawlab.solvers.kernel.layout import _N_GEOM, _expand, _set_contact, pack_params
from jawlab.solvers.kernel.reference import _newton_reference


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--teeth", default="I1,C1,P4,M1,M3")
    parser.add_argument("--turn", type=float, default=1.0, help="rad (MAX_ROTATION is 1.0)")
    parser.add_argument("--travel", type=float, default=0.25, help="m")
    args = parser.parse_args()
    base = load_params(None, ['tmj.model="unilateral"'])
    cases = {"paper": [], "tmj/4": [f"tmj.stiffness={base.tmj_stiffness / 4!r}"],
             "food/10": [f"food.stiffness={base.food_stiffness / 10!r}"]}
    acts = activations()
    steps = {"consistent": 0, "inconsistent": 0, "failed": 0}
    saved, lost, longest = 0, [], 0
    t, q, rot = np.empty(3), np.empty(4), np.empty(9)
    g, jac, dx = np.empty(6), np.empty((6, 7)), np.empty(6)
    for name, overrides in cases.items():
        params = load_params(None, ['tmj.model="unilateral"', *overrides])
        for tooth in args.teeth.split(","):
            geom = np.empty(_N_GEOM)
            _expand(pack_params(params, tooth), geom)
            for j in range(len(acts)):
                for c in range(4):
                    _set_contact(geom, c)
                    it = _newton_reference(geom, acts[j].copy(), MAX_ITER, t, q, rot, g, jac, dx)
                    ok = it >= 0 and _contact_consistent(geom, t, rot)
                    taken = it if it >= 0 else MAX_ITER
                    steps["consistent" if ok else "inconsistent" if it >= 0 else "failed"] += taken
                    if ok:
                        longest = max(longest, it)
                    for k in range(1, taken + 1):
                        _newton_reference(geom, acts[j].copy(), k, t, q, rot, g, jac, dx)
                        turn = np.linalg.norm(quat_to_rotvec(q))  # NaN where not finite: far
                        far = not (np.all(np.abs(t) <= args.travel) and turn <= args.turn)
                        if far:
                            saved += taken - k
                            if ok:
                                lost.append((name, tooth, j, c))
                            break
    total = sum(steps.values())
    print(f"Newton steps over {len(cases)} parameter sets x {len(args.teeth.split(','))} teeth "
          f"x {len(acts)} patterns x 4 contact sets: {total}")
    for kind, n in steps.items():
        what = {"consistent": "converge to a consistent root",
                "inconsistent": "converge to a root their set does not allow",
                "failed": "fail (run to MAX_ITER)"}[kind]
        print(f"  sets that {what}: {n} ({n / total:.0%})")
    print(f"  the longest consistent solve: {longest} steps (MAX_ITER {MAX_ITER})")
    print(f"excursion rule (turn > {args.turn} rad or travel > {args.travel} m): would save "
          f"{saved} steps ({saved / total:.0%}) and lose {len(lost)} consistent roots")
    for name, tooth, j, c in lost[:10]:
        print(f"  lost: {name}, {tooth}, pattern {j}, contact set {c}")


if __name__ == "__main__":
    main()
