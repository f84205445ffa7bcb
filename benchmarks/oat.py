"""Wall time of the paper's full one-at-a-time analysis at M1 (254 parameter sets x 256
patterns = 65,024 equilibria), static and dynamic, on local processes and on a local
dask.distributed cluster, side by side.  Every run starts from an empty results store.

Run: ``.venv/bin/python benchmarks/oat.py``.  Targets (2 cores): static <= 10 s,
dynamic <= 60 s; the compiled kernel (``--solver kernel``): the 65,024 equilibria in at
most 0.2 s of compute, with its one-off costs (importing numba and loading the compiled
kernel from its cache, or compiling it) printed separately.  The kernel rows run in this
process (it is parallel over every core), as ``jawlab sensitivity oat --solver kernel``
does by default; their wall time also holds building and validating the 254 parameter
sets and writing the results store, which the "compute" column leaves out.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time

import numpy as np
from distributed import LocalCluster

from jawlab.experiments import oat, oat_design
from jawlab.experiments.execute import DaskExecutor, LocalExecutor
from jawlab.model.compiled import default_threads
from jawlab.model.params import default_params


def run(executor, solver: str) -> tuple[float, int]:
    with tempfile.TemporaryDirectory() as store:
        t = time.perf_counter()
        result = oat(default_params(), solver=solver, executor=executor, store_root=store)
        return time.perf_counter() - t, result.results.food.shape[0] * 256


def main() -> None:
    cores = default_threads()
    rows = []
    with LocalCluster(n_workers=cores, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        for solver in ("static", "dynamic"):
            for name, executor in (
                (f"local, {cores} processes", LocalExecutor(cores, quiet=True)),
                (f"dask LocalCluster, {cores} workers", DaskExecutor(cluster.scheduler_address,
                                                                      quiet=True)),
            ):
                seconds, n = run(executor, solver)
                rows.append((solver, name, seconds, n))
    print(f"{'solver':<9}{'executor':<32}{'wall s':>9}{'equilibria/s':>14}")
    for solver, name, seconds, n in rows:
        print(f"{solver:<9}{name:<32}{seconds:>9.2f}{n / seconds:>14.0f}")
    print(f"({rows[0][3]} equilibria per run)")
    kernel_rows()


def kernel_rows() -> None:
    """The kernel: one-off costs in a fresh process, then the warm analysis and its compute."""
    code = ("import time; t = time.perf_counter(); from jawlab.solvers import kernel, registry; "
            "import numpy as np; from jawlab.model import default_params, activations; "
            "t1 = time.perf_counter(); p = np.stack([kernel.pack_params(default_params(), 'M1')]); "
            "kernel.solve_equilibria(p, activations()[:1]); t2 = time.perf_counter(); "
            "print(t1 - t, t2 - t1)")
    imported, first = map(float, subprocess.run([sys.executable, "-c", code], check=True,
                                                capture_output=True, text=True).stdout.split())
    from jawlab.model.patterns import activations
    from jawlab.solvers import kernel

    params = default_params()
    packed = np.stack([kernel.pack_params(s.apply(params), "M1") for s in oat_design(params)])
    kernel.solve_equilibria(packed, activations())  # warm (this process)
    compute = min(_timed(lambda: kernel.solve_equilibria(packed, activations()))
                  for _ in range(5))
    run(LocalExecutor(1, quiet=True), "kernel")  # warm the whole path once
    wall = min(run(LocalExecutor(1, quiet=True), "kernel")[0] for _ in range(3))
    print(f"kernel   {'in this process, every core':<32}{wall:>9.2f}"
          f"{packed.shape[0] * 256 / wall:>14.0f}")
    print(f"kernel compute (solve_equilibria on the 254 sets x 256): {compute:.3f} s "
          f"({compute / (packed.shape[0] * 256) * 1e6 * default_threads():.2f} us/eq/core); "
          f"target <= 0.2 s")
    print(f"kernel one-off, fresh process: import {imported:.2f} s, first call (cache load "
          f"or compile) {first:.2f} s")


def _timed(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


if __name__ == "__main__":
    main()
