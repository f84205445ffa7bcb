"""Would screening the 256 patterns by the kernel's linear prediction save full solves?

Run: ``.venv/bin/python benchmarks/screen.py [--sets N] [--teeth I1,M1]``.

Each peak is a maximum over the 256 muscle patterns, and the kernel's first step is a linear
prediction of every pattern's pose.  If the converged forces lay within a known margin of the
prediction's, only the patterns whose predicted force comes within twice that margin of the
best could be the maximum, and only they would need Newton's further steps (issue 19's lead
"fewer full solves").  This script measures, on Sobol' rows of the paper's inputs at each
tooth, in this one run:

* what the prediction costs beside the full solve (the kernel stopped after its first step,
  against the whole iteration), which bounds what any screen could save;
* how far each pattern's converged forces lie from the prediction's, at the food and both
  condyles, against the size of the next chord step from the prediction (the estimate a
  margin would be built on: ``K (|dt| + |r| |dtheta|)``, spring stiffness ``K`` and lever
  arm ``r``), as the largest and the 99th-percentile ratio;
* for a margin of ``k`` chord-step estimates, how many patterns per set stay candidates for
  at least one of the 15 peaks, and in how many (set, peak) pairs the true maximum would have
  been screened out (a screen that must be exact cannot use such a margin).

It reaches into the kernel's block internals (``jawlab.solvers.kernel.block``) for the
prediction and the chord step; it changes nothing and asserts nothing.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from numba import njit, prange

from jawlab.experiments import global_sensitivity as gsa
from jawlab.model.directions import DIRECTIONS
from jawlab.model.params import default_params
from jawlab.model.patterns import activations
from jawlab.solvers.kernel.batch import _peaks_run, _set_scratch, _solve_kernel
from jawlab.solvers.kernel.block import (
    _B_DX,
    _B_G,
    _B_Q,
    _B_T,
    W,
    _block_lu_step,
    _block_wrench,
    _load_block,
    _newton_block,
)
from jawlab.solvers.kernel.convergence import MAX_ITER
from jawlab.solvers.kernel.forces import _spring_force
from jawlab.solvers.kernel.layout import _BITE_POINT, _CONDYLE_LEFT, _CONDYLE_RIGHT, _G_K, _G_R0
from jawlab.solvers.kernel.pose import _quat_to_mat

POINTS = (_BITE_POINT, _CONDYLE_LEFT, _CONDYLE_RIGHT)  # the kernel's LOCATIONS order


@njit(parallel=True)
def _predict(packed, activation, predicted, scale):
    """Each pattern's forces at the linear prediction (sets, rows, 3 points, 3) and the
    size of the chord step from it, in N at each point (sets, rows, 3)."""
    n = activation.shape[0]
    for s in prange(packed.shape[0]):
        geom, lin, t, q, rot, g, jac, dx, keep, S, P, a6, perm6, act = _set_scratch(packed[s])
        out = np.empty(3)
        for j0 in range(0, n, W):
            _load_block(activation, j0, S)
            _newton_block(geom, lin[0], S, P, 1, a6, perm6, act)  # the prediction only
            _block_wrench(geom, S, _B_G)  # the wrench there
            _block_lu_step(S, P)  # the chord step from it, with the prediction's factors
            for v in range(min(W, n - j0)):
                for i in range(3):
                    t[i] = S[_B_T + i * W + v]
                for i in range(4):
                    q[i] = S[_B_Q + i * W + v]
                _quat_to_mat(q, rot)
                step_t = np.sqrt(S[_B_DX + v] ** 2 + S[_B_DX + W + v] ** 2
                                 + S[_B_DX + 2 * W + v] ** 2)
                step_r = np.sqrt(S[_B_DX + 3 * W + v] ** 2 + S[_B_DX + 4 * W + v] ** 2
                                 + S[_B_DX + 5 * W + v] ** 2)
                for loc in range(3):
                    _spring_force(geom, t, rot, POINTS[loc], out)
                    for i in range(3):
                        predicted[s, j0 + v, loc, i] = out[i]
                    b = _G_R0 + 3 * POINTS[loc]
                    arm = np.sqrt(geom[b] ** 2 + geom[b + 1] ** 2 + geom[b + 2] ** 2)
                    k = geom[_G_K + 2] if loc == 0 else geom[_G_K + loc - 1]
                    scale[s, j0 + v, loc] = k * (step_t + arm * step_r)


def _seconds(packed, acts, max_iter, repeats=3):
    """Best of ``repeats`` wall times of the kernel's peaks stopped after ``max_iter`` steps."""
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        _peaks_run(packed, acts, max_iter, False)
        best = min(best, time.perf_counter() - t)
    return best


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--sets", type=int, default=64, help="Sobol' base sample size N "
                        "(N (k + 2) parameter sets per tooth)")
    parser.add_argument("--teeth", default="I1,M1")
    parser.add_argument("--margins", default="1,2,4,8")
    args = parser.parse_args()
    params, acts = default_params(), activations()
    X = gsa.sample("sobol", gsa.problem(), n=args.sets, seed=20040101)
    margins = [float(k) for k in args.margins.split(",")]
    for tooth in args.teeth.split(","):
        packed = gsa.pack_samples(params, tooth, X)
        m, n = len(packed), len(acts)
        predicted, scale = np.empty((m, n, 3, 3)), np.empty((m, n, 3))
        _predict(packed[:2], acts, predicted[:2], scale[:2])  # compile outside the timings
        _peaks_run(packed[:2], acts, 1, False)
        first = _seconds(packed, acts, 1)
        full = _seconds(packed, acts, MAX_ITER)
        _predict(packed, acts, predicted, scale)
        food, left, right, trans, rotv = (np.empty((m, n, 3)) for _ in range(5))
        status, eq = np.empty((m, n), np.int64), np.empty((m, n), np.int64)
        _solve_kernel(packed, acts, MAX_ITER, False, food, left, right, trans, rotv, status, eq)
        converged = np.stack([food, left, right], axis=2)
        error = np.abs(converged - predicted).max(axis=3)
        ratio = error / scale
        print(f"{tooth}: {m} sets x {n} patterns; the prediction alone {first:.2f} s, the "
              f"full solve {full:.2f} s ({first / full:.2f} of it)")
        print(f"  |converged - predicted| force, N: median {np.median(error):.2f}, "
              f"99th percentile {np.percentile(error, 99):.1f}, largest {error.max():.0f}; "
              f"over the chord-step estimate: 99th percentile {np.percentile(ratio, 99):.2f}, "
              f"largest {ratio.max():.2f}")
        for k in margins:
            union, missed = np.zeros((m, n), dtype=bool), 0
            for loc in range(3):
                for axis, sign in DIRECTIONS.values():
                    pred = sign * predicted[:, :, loc, axis]
                    true = sign * converged[:, :, loc, axis]
                    margin = k * scale[:, :, loc]
                    # a pattern can be the maximum only if its upper bound reaches the
                    # best lower bound of any pattern
                    keep = pred + margin >= (pred - margin).max(axis=1, keepdims=True)
                    union |= keep
                    missed += int((~keep[np.arange(m), true.argmax(axis=1)]).sum())
            candidates = union.sum(axis=1)
            print(f"  margin {k:g} x the estimate: {candidates.mean():.0f} of {n} patterns "
                  f"per set stay candidates (largest {candidates.max()}); the true maximum "
                  f"screened out in {missed} of {m * 15} (set, peak) pairs")


if __name__ == "__main__":
    main()
