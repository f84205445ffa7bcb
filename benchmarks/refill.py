"""Would refilling the kernel's SIMD lanes pay?  A lane whose pattern has stopped takes the
set's next pattern, instead of idling until the slowest of its block of eight has stopped.

Run: ``.venv/bin/python benchmarks/refill.py [--sets N] [--teeth I1,M1]``.

The spring's fast path (``jawlab.solvers.kernel.block``) solves a set's 256 patterns eight
at a time, each block iterating until its slowest lane has stopped: on the global chapter's
sets the blocks take 15-20 % more iterations than their patterns need (the block's largest
step count against the mean, printed below).  Refilling a free lane at once removes that
wait but puts the lanes out of step, and the block's costly parts are done for all eight
lanes whenever any one lane needs them: the wrench and Jacobian evaluation (the refilled
lane's second step, a lane whose chord step contracts too little) beside the wrench-only
evaluation of the others, and a factorisation.  So this script solves the same sets, in
this one run, with lanes refilled only once at least ``k`` of them are free (and when all
are: the last rows), for ``k`` = 1 (at once), 2, 4 and 8 (the kernel's blocks, the same
schedule by another route), and prints for each: seconds (the least of ``--repeat`` runs), microseconds per equilibrium per
core, iterations of the eight lanes per pattern, and whether every force equals the
kernel's to the bit (it must: each lane's arithmetic is its own row's).

It reaches into the kernel's block internals; it changes nothing and asserts nothing but
the bits.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from numba import njit, prange

from jawlab.experiments import global_sensitivity as gsa
from jawlab.model.params import default_params
from jawlab.model.patterns import activations
from jawlab.solvers import kernel
from jawlab.solvers.kernel import block as B
from jawlab.solvers.kernel.batch import _set_scratch
from jawlab.solvers.kernel.convergence import MAX_ITER, STEP_TOL
from jawlab.solvers.kernel.fast import _CHORD_RATIO, _assemble
from jawlab.solvers.kernel.forces import _spring_force
from jawlab.solvers.kernel.layout import _BITE_POINT, _CONDYLE_LEFT, _CONDYLE_RIGHT, _G_FORCE
from jawlab.solvers.kernel.pose import _quat_to_mat

W = B.W
P_IT = B.N_BLOCK_INT  # per lane: steps its row has taken
P_ROW = P_IT + W  # per lane: the row it holds (-1: none)
N_INT = P_ROW + W
POINTS = (_BITE_POINT, _CONDYLE_LEFT, _CONDYLE_RIGHT)


@njit
def _record(S, P, v, T, ROT, STATUS):
    j = P[P_ROW + v]
    for i in range(3):
        T[j, i] = S[B._B_T + i * W + v]
    for i in range(9):
        ROT[j, i] = S[B._B_R + i * W + v]
    STATUS[j] = P[B._P_STATUS + v]
    P[P_ROW + v] = -1


@njit
def _fill(geom, lin, activation, S, P, v, j, act, flat, unloaded, T, ROT, STATUS):
    """Rows j, j + 1, .. into free lane v until one needs steps; the next row not taken.
    A row's start is the kernel's: unloaded pose (``unloaded``: its rotation matrix),
    assembled wrench and Jacobian."""
    n = activation.shape[0]
    while j < n:
        for k in range(8):
            act[k] = activation[j, k]
            S[B._B_ACT + k * W + v] = act[k]
            S[B._B_FORCE + k * W + v] = act[k] * geom[_G_FORCE + k]
        for i in range(3):
            S[B._B_T + i * W + v] = 0.0
        S[B._B_Q + v] = 1.0
        for i in range(1, 4):
            S[B._B_Q + i * W + v] = 0.0
        for i in range(9):
            S[B._B_R + i * W + v] = unloaded[i]
        _assemble(lin, act, flat)
        for i in range(42):
            S[B._B_JAC + i * W + v] = flat[i]
        for i in range(6):
            S[B._B_G + i * W + v] = flat[7 * i + 6]
            P[B._P_PERM + i * W + v] = i
        S[B._B_REFRESH + v] = 1.0  # its first step factorises (the kernel's it == 0)
        S[B._B_STEP + v] = np.inf
        P[P_IT + v] = 0
        P[P_ROW + v] = j
        j += 1
        if B._lane_settled(S, v):
            B._lane_stop(S, P, v, 0)
            _record(S, P, v, T, ROT, STATUS)
        else:
            S[B._B_LIVE + v] = 1.0
            P[B._P_STATUS + v] = -1
            return j
    return j


@njit
def _stream(geom, lin, activation, S, P, a, perm, act, free_min, T, ROT, STATUS):
    """Every row of one set through W lanes, a free lane refilled once free_min lanes are
    free (or none is live); returns the lane-iterations (W per iteration)."""
    flat = np.empty(42)
    unloaded = np.empty(9)
    _quat_to_mat(np.array([1.0, 0.0, 0.0, 0.0]), unloaded)  # block._block_rot's arithmetic
    for v in range(W):
        S[B._B_LIVE + v] = 0.0
        P[P_ROW + v] = -1
        for i in range(3):
            S[B._B_T + i * W + v] = 0.0
        S[B._B_Q + v] = 1.0
        for i in range(1, 4):
            S[B._B_Q + i * W + v] = 0.0
        for k in range(8):
            S[B._B_FORCE + k * W + v] = 0.0
    B._block_rot(S)
    P[B._P_PIVOTED] = 0
    nxt = 0
    for v in range(W):
        nxt = _fill(geom, lin, activation, S, P, v, nxt, act, flat, unloaded, T, ROT,
                         STATUS)
    iterations = 0
    while True:
        live = 0
        for v in range(W):
            if S[B._B_LIVE + v] != 0.0:
                live += 1
        if live == 0:
            break
        iterations += 1
        B._block_factorise(S, P, 1, a, perm)  # lanes with refresh (a new row's too)
        B._block_lu_step(S, P)
        for v in range(W):
            if S[B._B_LIVE + v] != 0.0 and not S[B._B_NEW + v] < np.inf:
                B._lane_stop(S, P, v, -1)
        B._block_update(S)
        B._block_rot(S)
        need_only, need_jac = False, False
        for v in range(W):
            if S[B._B_LIVE + v] == 0.0:
                continue
            it = P[P_IT + v]
            new_step = S[B._B_NEW + v]
            if new_step < STEP_TOL:
                B._lane_stop(S, P, v, B._lane_upright(S, v, it + 1))
                continue
            S[B._B_REFRESH + v] = 1.0 if (it == 0 or new_step > _CHORD_RATIO * S[B._B_STEP + v]) else 0.0
            S[B._B_STEP + v] = new_step
            P[P_IT + v] = it + 1
            if it + 1 >= MAX_ITER:
                B._lane_stop(S, P, v, -1)
            elif S[B._B_REFRESH + v] != 0.0:
                need_jac = True
            else:
                need_only = True
        if need_only:
            B._block_wrench(geom, S, B._B_G)
        if need_jac:
            B._block_wrench_jac(geom, S)
            for v in range(W):
                if S[B._B_REFRESH + v] != 0.0:
                    for i in range(6):
                        S[B._B_G + i * W + v] = S[B._B_GJ + i * W + v]
        free, live = 0, 0
        for v in range(W):
            if S[B._B_LIVE + v] != 0.0 and B._lane_settled(S, v):
                B._lane_stop(S, P, v, B._lane_upright(S, v, P[P_IT + v]))
            if S[B._B_LIVE + v] == 0.0:
                free += 1
            else:
                live += 1
        if free >= free_min or live == 0:  # after the evaluation: a new row keeps its start
            for v in range(W):
                if S[B._B_LIVE + v] == 0.0:
                    if P[P_ROW + v] >= 0:
                        _record(S, P, v, T, ROT, STATUS)
                    nxt = _fill(geom, lin, activation, S, P, v, nxt, act, flat, unloaded, T,
                                ROT, STATUS)
    return iterations * W


@njit(parallel=True)
def _solve_refilled(packed, activation, free_min, forces, status, lane_iterations):
    n = activation.shape[0]
    for s in prange(packed.shape[0]):
        scratch = _set_scratch(packed[s])
        geom, lin, a6, perm6, act, S = scratch[0], scratch[1], scratch[11], scratch[12], scratch[13], scratch[9]
        P = np.empty(N_INT, dtype=np.int64)
        T, ROT = np.empty((n, 3)), np.empty((n, 9))
        lane_iterations[s] = _stream(geom, lin[0], activation, S, P, a6, perm6, act, free_min, T,
                                     ROT, status[s])
        out = np.empty(3)
        for j in range(n):
            for loc in range(3):
                _spring_force(geom, T[j], ROT[j], POINTS[loc], out)
                for i in range(3):
                    forces[s, j, loc, i] = out[i]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sets", type=int, default=4096, help="Sobol' rows of all inputs per tooth")
    parser.add_argument("--repeat", type=int, default=3, help="timings per variant (the least is shown)")
    parser.add_argument("--teeth", default="I1,M1")
    args = parser.parse_args()
    params, rows = default_params(), activations()
    factors = gsa.factors_for("all")
    per_n = len(factors) + 2  # Saltelli's rows per base point
    n_base = 1 << max(0, (max(1, args.sets // per_n) - 1).bit_length())  # a power of two
    X = gsa.sample("sobol", gsa.problem(factors), n=n_base, seed=3)
    for tooth in args.teeth.split(","):
        packed = gsa.pack_samples(params, tooth, X, factors)[: args.sets]
        m, n = packed.shape[0], rows.shape[0]
        kernel.solve_equilibria(packed[:2], rows)  # compiled before timing
        base = np.inf
        for _ in range(args.repeat):
            t = time.perf_counter()
            ref = kernel.solve_equilibria(packed, rows)
            base = min(base, time.perf_counter() - t)
        want = np.stack([ref["food"], ref["tmj_left"], ref["tmj_right"]], axis=2)
        print(f"{tooth}: {m} sets x {n} patterns, {kernel.threads()} threads")
        print(f"  kernel (blocks of {W})       {base:6.2f} s  "
              f"{base / (m * n) * 1e6 * kernel.threads():.3f} us/eq/core")
        for free_min in (1, 2, 4, W):
            forces = np.empty((m, n, 3, 3))
            status = np.empty((m, n), dtype=np.int64)
            lanes = np.empty(m, dtype=np.int64)
            _solve_refilled(packed[:2], rows, free_min, forces[:2], status[:2], lanes[:2])
            took = np.inf
            for _ in range(args.repeat):
                t = time.perf_counter()
                _solve_refilled(packed, rows, free_min, forces, status, lanes)
                took = min(took, time.perf_counter() - t)
            same = np.array_equal(forces, want)
            print(f"  refill at {free_min} free lane(s)  {took:6.2f} s  "
                  f"{took / (m * n) * 1e6 * kernel.threads():.3f} us/eq/core  "
                  f"{lanes.sum() / (m * n):.2f} lane-iterations per pattern (steps "
                  f"{status.clip(0).mean():.2f})  ratio {took / base:.2f}  "
                  f"{'bit-identical' if same else 'DIFFERENT from the kernel'}")


if __name__ == "__main__":
    main()
