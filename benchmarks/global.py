"""Equilibria per second: MuJoCo static and dynamic solvers vs the compiled kernel.

Run: ``.venv/bin/python benchmarks/global.py [--sets 4096]``.  Prints figures measured
in this one run (no targets are asserted): wall time, equilibria per second and
microseconds per equilibrium per core for

(a) the MuJoCo static solver (:func:`jawlab.solvers.static.solve_static_many`),
(b) the MuJoCo dynamic solver (:func:`jawlab.solvers.dynamic.solve_dynamic_many`),
(c) the kernel's :func:`jawlab.solvers.kernel.solve_equilibria`,
(d) the kernel's fused :func:`jawlab.solvers.kernel.peak_forces`,
(e) the kernel's previous algorithm (plain Newton from the unloaded pose, exact
    Jacobian at every step; ``kernel._solve_reference``) on the same batch as (c),

each after a warm-up call, and the time each would need for the global sensitivity
analysis: 31,744 parameter sets x 256 patterns.  Then the one-at-a-time analysis'
size at M1 (254 parameter sets x 256 patterns) through ``solve_equilibria``, with its
one-off costs (import, loading the compiled cache or compiling) measured separately
in a fresh process.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from collections.abc import Callable

import numba
import numpy as np

from jawlab.experiments.designs import oat_design
from jawlab.model.compiled import CompiledJaw, default_threads
from jawlab.model.params import default_params
from jawlab.model.patterns import activations
from jawlab.solvers import kernel
from jawlab.solvers.dynamic import solve_dynamic_many
from jawlab.solvers.static import solve_static_many

GLOBAL_SETS = 31_744  # parameter sets of the global sensitivity analysis
PATTERNS = 256


def timed(fn: Callable[[], object], repeat: int) -> float:
    """Best wall time (s) of ``repeat`` calls, after one warm-up call."""
    fn()
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def kernel_batch(sets: int, seed: int = 0) -> np.ndarray:
    """``sets`` packed parameter sets: the eight teeth, with landmarks moved by up to
    +-5 mm and stiffnesses spread log-uniformly over the sensitivity analysis' range,
    so the Newton iteration counts are representative rather than all alike."""
    rng = np.random.default_rng(seed)
    params = default_params()
    base = np.stack([kernel.pack_params(params, t) for t in params.teeth])
    packed = base[np.arange(sets) % len(base)].copy()
    for field, where in kernel.LAYOUT.items():
        if where.stop - where.start == 3 and field != "mandible.centre_of_mass":
            packed[:, where] += rng.uniform(-5e-3, 5e-3, (sets, 3))
    for field in ("tmj.stiffness", "food.stiffness"):  # x 1/4 .. x 4
        packed[:, kernel.LAYOUT[field]] *= np.exp(rng.uniform(-np.log(4), np.log(4), (sets, 1)))
    return packed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sets", type=int, default=4096, help="parameter sets for the kernel")
    parser.add_argument("--mujoco-sets", type=int, default=8, help="parameter sets for MuJoCo")
    parser.add_argument("--repeat", type=int, default=3, help="timed calls (best is reported)")
    args = parser.parse_args()

    activation = activations()
    params = default_params()
    # The eight teeth share one centre of mass, which solve_*_many assumes of a batch.
    teeth = [params.teeth[i % len(params.teeth)] for i in range(args.mujoco_sets)]
    jaws = [CompiledJaw(params, t) for t in teeth]
    packed = kernel_batch(args.sets)
    mujoco_threads, numba_threads = default_threads(), kernel.threads()

    rows = []  # (name, equilibria, seconds, threads)
    n_mujoco = len(jaws) * PATTERNS
    rows.append(("MuJoCo static", n_mujoco, timed(
        lambda: solve_static_many(jaws, activation), args.repeat), mujoco_threads))
    rows.append(("MuJoCo dynamic", n_mujoco, timed(
        lambda: solve_dynamic_many(jaws, activation), 1), mujoco_threads))
    n_kernel = packed.shape[0] * PATTERNS
    # Warm-up on a small batch compiles (or loads the cache) without timing a huge call.
    kernel.solve_equilibria(packed[:2], activation)
    kernel.peak_forces(packed[:2], activation)
    rows.append(("kernel solve_equilibria", n_kernel, timed(
        lambda: kernel.solve_equilibria(packed, activation), args.repeat), numba_threads))
    rows.append(("kernel peak_forces", n_kernel, timed(
        lambda: kernel.peak_forces(packed, activation), args.repeat), numba_threads))
    kernel._solve_reference(packed[:2], activation)
    rows.append(("kernel old plain Newton", n_kernel, timed(
        lambda: kernel._solve_reference(packed, activation), args.repeat), numba_threads))

    fused = rows[3]  # kernel peak_forces
    fused_us = fused[2] * fused[3] / fused[1] * 1e6
    total = GLOBAL_SETS * PATTERNS
    print(f"threads: MuJoCo rollout {mujoco_threads}, numba {numba_threads} "
          f"(layer {numba.threading_layer()})")
    print(f"{'solver':<24} {'equilibria':>11} {'wall s':>8} {'eq/s':>11} "
          f"{'us/eq/core':>11} {'x peak_forces':>14} {'31744x256':>11}")
    for name, count, seconds, nthreads in rows:
        us = seconds * nthreads / count * 1e6
        projected = seconds / count * total
        print(f"{name:<24} {count:>11,} {seconds:>8.3f} {count / seconds:>11,.0f} "
              f"{us:>11.2f} {us / fused_us:>14.1f} {_duration(projected):>11}")
    new, old = rows[2][2], rows[-1][2]
    print(f"solve_equilibria: new / old plain Newton = {new / old:.2f} (same batch, same run)")
    oat(activation, args.repeat)


_FRESH = '''
import time
start = time.perf_counter()
import numpy as np
from jawlab.solvers import kernel
from jawlab.experiments.designs import oat_design
from jawlab.model.params import default_params
from jawlab.model.patterns import activations
imported = time.perf_counter()
params = default_params()
packed = np.stack([kernel.pack_params(s.apply(params), "M1") for s in oat_design(params)])
activation = activations()
t0 = time.perf_counter()
kernel.solve_equilibria(packed, activation)
t1 = time.perf_counter()
kernel.solve_equilibria(packed, activation)
t2 = time.perf_counter()
print(imported - start, (t1 - t0) - (t2 - t1), t2 - t1)
'''


def oat(activation: np.ndarray, repeat: int) -> None:
    """``solve_equilibria`` on the one-at-a-time design at M1 (254 sets x 256 patterns)."""
    params = default_params()
    packed = np.stack([kernel.pack_params(s.apply(params), "M1") for s in oat_design(params)])
    count = packed.shape[0] * activation.shape[0]
    seconds = timed(lambda: kernel.solve_equilibria(packed, activation), repeat)
    old = timed(lambda: kernel._solve_reference(packed, activation), repeat)
    fresh = subprocess.run([sys.executable, "-c", _FRESH], capture_output=True, text=True,
                           check=True).stdout.split()
    imported, first_extra, _ = (float(v) for v in fresh)
    nthreads = kernel.threads()
    print(f"OAT at M1: {packed.shape[0]} sets x {activation.shape[0]} patterns = {count:,} "
          f"equilibria, solve_equilibria (forces, translations, rotations) "
          f"{seconds:.3f} s compute ({seconds * nthreads / count * 1e6:.2f} us/eq/core; "
          f"old plain Newton {old:.3f} s, ratio {seconds / old:.2f})")
    print(f"  one-off in a fresh process: import jawlab.solvers.kernel {imported:.2f} s, "
          f"first call's extra (cache load or compile) {first_extra:.2f} s")


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.1f} s"
    if seconds < 7200:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"


if __name__ == "__main__":
    main()
