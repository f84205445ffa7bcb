"""Wall time of the paper's full one-at-a-time analysis at M1 (254 parameter sets x 256
patterns = 65,024 equilibria), static and dynamic, on local processes and on a local
dask.distributed cluster, side by side.  Every run starts from an empty results store.

Run: ``.venv/bin/python benchmarks/oat.py``.  Targets (2 cores): static <= 10 s,
dynamic <= 60 s.
"""

from __future__ import annotations

import tempfile
import time

from distributed import LocalCluster

from jawlab.experiments import oat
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


if __name__ == "__main__":
    main()
