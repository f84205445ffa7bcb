"""Where the work runs: local worker processes, or an existing dask.distributed cluster.

Every sweep hands the executor a function and a list of picklable tasks (chunks
of parameter sets, each tens of milliseconds or more of work); results come back
to the calling process, which stores them, so workers need no shared disk.

* :class:`LocalExecutor` - worker processes on this machine (default: one per
  core).  If a worker dies, the pool is rebuilt and its unfinished tasks rerun.
* :class:`DaskExecutor` - the same tasks on a dask.distributed cluster, e.g. one
  started with ``dask scheduler`` / ``dask worker`` or by ``dask-jobqueue`` on
  SLURM.  Tasks from a lost worker are rescheduled by dask; a task that raises is
  retried ``retries`` times.

Pick one with :func:`make_executor` (``--workers`` / ``--scheduler`` /
``$JAWLAB_SCHEDULER``).
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from tqdm import tqdm

from jawlab.model.compiled import default_threads

OnResult = Callable[[int, Any], None]
SCHEDULER_ENV = "JAWLAB_SCHEDULER"


from jawlab.errors import ExecutionError  # noqa: E402  (re-exported)


def _progress(total: int, desc: str, quiet: bool):
    return tqdm(total=total, desc=desc, unit="chunk", disable=quiet or not sys.stderr.isatty(),
                leave=False, dynamic_ncols=True)


def _mp_context():
    """fork where it is safe, else forkserver.

    fork starts workers in milliseconds with jawlab already imported, and scripts need
    no ``__main__`` guard; it is safe while this process holds no thread pool (each
    MuJoCo solver closes its own).  Numba's OpenMP threads, once started, are not
    fork-safe, so after the compiled kernel has run here a fork server is used.
    """
    numba = sys.modules.get("numba")
    if numba is not None:
        try:
            numba.threading_layer()  # raises ValueError until a parallel kernel has run
        except ValueError:
            pass
        else:
            ctx = multiprocessing.get_context("forkserver")
            ctx.set_forkserver_preload(["jawlab.experiments.cases", "jawlab.experiments.global_sensitivity"])
            return ctx
    return multiprocessing.get_context("fork")


class LocalExecutor:
    """Worker processes on this machine; ``workers=1`` runs in this process."""

    def __init__(self, workers: int | None = None, *, quiet: bool = False, max_restarts: int = 3):
        self.workers = default_threads() if workers is None else int(workers)
        if self.workers < 1:
            raise ValueError("--workers must be at least 1")
        self.quiet = quiet
        self.max_restarts = max_restarts

    def describe(self) -> str:
        return f"{self.workers} local worker process{'es' if self.workers > 1 else ''}"

    def run(self, fn: Callable, tasks: Sequence, on_result: OnResult, desc: str = "") -> None:
        pending = dict(enumerate(tasks))
        with _progress(len(pending), desc, self.quiet) as bar:
            if self.workers == 1:
                for i, task in pending.items():
                    on_result(i, fn(task))
                    bar.update()
                return
            restarts = 0
            while pending:
                try:
                    self._run_pool(fn, pending, on_result, bar)
                except BrokenProcessPool:
                    restarts += 1
                    if restarts > self.max_restarts:
                        raise ExecutionError(
                            f"local workers died {restarts} times; {len(pending)} chunks unfinished"
                        ) from None

    def _run_pool(self, fn, pending: dict, on_result: OnResult, bar) -> None:
        with ProcessPoolExecutor(max_workers=min(self.workers, len(pending)),
                                 mp_context=_mp_context()) as pool:
            futures = {pool.submit(fn, task): i for i, task in pending.items()}
            while futures:
                done, _ = wait(futures, return_when=FIRST_COMPLETED)
                for fut in done:
                    i = futures.pop(fut)
                    result = fut.result()  # BrokenProcessPool propagates: rerun what is left
                    on_result(i, result)
                    del pending[i]
                    bar.update()


class DaskExecutor:
    """The same tasks on a running dask.distributed scheduler at ``address``."""

    def __init__(self, address: str, *, quiet: bool = False, retries: int = 3,
                 timeout: float = 20.0):
        self.address = address
        self.quiet = quiet
        self.retries = retries
        self.timeout = timeout

    def describe(self) -> str:
        return f"dask cluster at {self.address}"

    def run(self, fn: Callable, tasks: Sequence, on_result: OnResult, desc: str = "") -> None:
        from distributed import Client, as_completed

        try:
            client = Client(self.address, timeout=self.timeout, set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise ExecutionError(f"cannot reach the dask scheduler at {self.address}: {exc}") from None
        try:
            futures = client.map(fn, list(tasks), pure=False, retries=self.retries)
            index = {f.key: i for i, f in enumerate(futures)}
            with _progress(len(futures), desc, self.quiet) as bar:
                for fut, result in as_completed(futures, with_results=True, loop=client.loop):
                    on_result(index[fut.key], result)
                    bar.update()
        finally:
            client.close()


def make_executor(workers: int | None = None, scheduler: str | None = None, *,
                  quiet: bool = False) -> LocalExecutor | DaskExecutor:
    """``scheduler`` (or ``$JAWLAB_SCHEDULER``) selects a dask cluster; else local processes."""
    scheduler = scheduler or os.environ.get(SCHEDULER_ENV) or None
    if scheduler:
        if workers is not None:
            raise ValueError("give --workers or --scheduler, not both")
        return DaskExecutor(scheduler, quiet=quiet)
    return LocalExecutor(workers, quiet=quiet)
