"""Equilibria per second: the MuJoCo solvers against naive stepping, the kernel against plain Newton.

The batched dynamic and static solvers against naive stepping, and the compiled kernel's
fast path beside the algorithm before it.

Run: ``make bench`` or ``.venv/bin/python benchmarks/solvers.py [--kernel-sets N]``.
Prints figures measured in this one run; targets (2-core machine): static <= 40 us and
dynamic <= 200 us per equilibrium per core, both >= 100x faster than naive.  The kernel
rows solve ``N`` perturbed parameter sets (Sobol' rows of the paper's inputs) x 256
patterns at M1 by the fast path (patterns as SIMD lanes) and by plain Newton (an exact
Jacobian at every step, the algorithm before the fast path), both as CPU time per
equilibrium (user + system of every thread over equilibria), and their ratio.  The batched
rows are the best of five repeats on warm models; the one-off cost of preparing a
model (compiling it, and for the dynamic solver measuring its stiffness and
choosing its damping and step) is printed separately, with what it adds per
equilibrium when a model serves 256 patterns.
"""

from __future__ import annotations

import argparse
import os
import time

import mujoco
import numpy as np

from jawlab.model.compiled import CompiledJaw, default_threads
from jawlab.model.params import default_params
from jawlab.model.patterns import activations
from jawlab.solvers.dynamic import DynamicOptions, dynamic_model
from jawlab.solvers.registry import solve_many
from jawlab.solvers.static import residual_model


def naive(
    jaw: CompiledJaw, activation: np.ndarray, options: DynamicOptions, *, tuned: bool = False
) -> np.ndarray:
    """One pattern at a time: a Python ``mj_step`` loop until settled (same tolerances).

    ``tuned=False`` steps the model exactly as exported (tendon damping only, so the
    springs' sideways modes ring); ``tuned=True`` uses the dynamic solver's copy
    with its settling damping and time step, to separate batching from tuning.
    """
    m = dynamic_model(jaw) if tuned else mujoco.MjModel.from_xml_string(jaw.xml)
    d = mujoco.MjData(m)
    out = []
    for a in activation:
        mujoco.mj_resetData(m, d)
        while True:
            d.ctrl[:] = a * min(d.time / options.ramp_time, 1.0)
            mujoco.mj_step(m, d)
            if d.time < options.ramp_time:
                continue
            f = d.qfrc_passive + d.qfrc_actuator - d.qfrc_bias
            if (np.linalg.norm(d.qvel[:3]) < options.speed_tol
                    and np.linalg.norm(f[:3]) < options.force_tol
                    and np.linalg.norm(f[3:]) < options.moment_tol):
                break
            if d.time > 30.0:
                raise RuntimeError("naive stepping did not settle")
        out.append(d.qpos.copy())
    return np.array(out)


def timed(fn, *args, repeat: int = 3, **kwargs) -> float:
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn(*args, **kwargs)
        best = min(best, time.perf_counter() - t)
    return best


def kernel_rows(params, activation: np.ndarray, sets: int, repeat: int = 3) -> list[tuple]:
    """(name, CPU s per equilibrium) of the kernel's fast path and of plain Newton, on the
    same batch: ``sets`` Sobol' rows of the paper's inputs at M1 x the patterns."""
    from jawlab.experiments import global_sensitivity as gsa
    from jawlab.solvers import kernel

    spec = gsa.problem()
    n = 2  # Saltelli's design has N (D + 2) rows, N a power of two
    while n * (spec["num_vars"] + 2) < sets:
        n *= 2
    X = gsa.sample("sobol", spec, n=n, seed=1)[:sets]
    packed = gsa.pack_samples(params, "M1", X)
    n = len(packed) * len(activation)
    rows = []
    for name, fn in (("kernel, fast path (lanes)", kernel.peak_forces),
                     ("kernel, plain Newton", kernel._solve_reference)):
        fn(packed[:2], activation)  # compiled, or loaded from numba's cache
        best = np.inf
        for _ in range(repeat):
            t = os.times()
            fn(packed, activation)
            t2 = os.times()
            best = min(best, (t2.user - t.user) + (t2.system - t.system))
        rows.append((name, best / n))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kernel-sets", type=int, default=512, metavar="N",
                        help="parameter sets of the kernel rows (default 512)")
    args = parser.parse_args()
    if args.kernel_sets < 1:
        parser.error("--kernel-sets must be at least 1")
    params = default_params()
    cores = default_threads()
    a = activations()
    t = time.perf_counter()
    jaws = [CompiledJaw(params, tooth) for tooth in params.teeth]
    t_compile = (time.perf_counter() - t) / len(jaws)
    t = time.perf_counter()
    for jaw in jaws:
        residual_model(jaw)
    t_static_setup = (time.perf_counter() - t) / len(jaws)
    t = time.perf_counter()
    for jaw in jaws:
        dynamic_model(jaw)
    t_dynamic_setup = (time.perf_counter() - t) / len(jaws)
    n = len(jaws) * len(a)
    solve_many(jaws, a, solver="static")  # warm up (thread pools, numba's cache)
    solve_many(jaws, a, solver="dynamic")
    t_static = timed(solve_many, jaws, a, solver="static", repeat=5)
    t_dynamic = timed(solve_many, jaws, a, solver="dynamic", repeat=5)
    sample = a[::32]
    # The naive loops run on one core; extrapolate their time per equilibrium to n.
    t_naive = timed(naive, jaws[5], sample, DynamicOptions(), repeat=1) / len(sample) * n
    t_tuned = timed(naive, jaws[5], sample, DynamicOptions(), repeat=1, tuned=True) / len(sample) * n
    rows = [
        ("naive: plain model, loop", t_naive, 1),
        ("naive: tuned model, loop", t_tuned, 1),
        ("dynamic, batched", t_dynamic, cores),
        ("static Newton, batched", t_static, cores),
    ]
    print(f"{n} equilibria (8 teeth x 256 patterns); batched rows use {cores} cores")
    print(f"{'method':<26}{'wall s':>9}{'eq/s':>10}{'us/eq/core':>12}{'core-time vs naive':>20}")
    for name, t, used in rows:
        per_core = t / n * used * 1e6
        speedup = (t_naive / n * 1e6) / per_core
        print(f"{name:<26}{t:>9.3f}{n / t:>10.0f}{per_core:>12.1f}{speedup:>19.0f}x")
    print(f"(naive rows: {len(sample)} patterns at M1 on one core, extrapolated to {n})")
    per = len(a)
    print(f"one-off per model: compile {t_compile * 1e3:.1f} ms; static copy "
          f"{t_static_setup * 1e3:.1f} ms (+{t_static_setup / per * 1e6:.0f} us/eq over {per}); "
          f"dynamic copy incl. stiffness and schedule {t_dynamic_setup * 1e3:.1f} ms "
          f"(+{t_dynamic_setup / per * 1e6:.0f} us/eq)")
    kernel = kernel_rows(params, a, args.kernel_sets)
    print(f"compiled kernel, {args.kernel_sets} parameter sets x {len(a)} patterns at M1, "
          f"CPU time per equilibrium (load average {os.getloadavg()[0]:.2f}):")
    for name, cpu in kernel:
        print(f"  {name:<28}{cpu * 1e6:>8.3f} us/eq/core")
    print(f"  plain Newton / fast path: {kernel[1][1] / kernel[0][1]:.2f}x")


if __name__ == "__main__":
    main()
