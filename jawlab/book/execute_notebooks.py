"""Executing the book's notebooks: one with papermill (:func:`execute_notebook`), several
at once in dependency order (:func:`execute_all`), and the progress lines printed while
they run (:class:`ProgressPrinter`).

Notebooks run ``workers`` at a time in dependency order (:data:`RUNS_AFTER`): the
chapters that compute start first, the ones that summarise them (the scorecard, the
discussion) only once the chapters whose results they read have finished.  While they
execute, a line per running chapter every :data:`PROGRESS_EVERY` seconds (the step, cases
done of total and the time left, as each kernel reports them through
``jawlab.experiments.progress``), and a line with each chapter's seconds as it ends.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
import threading
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from jawlab import interrupts
from jawlab.errors import BookError

#: s, per notebook cell: only against a hang.  The longest cell (the global chapter's
#: analyses) takes about four minutes on a quiet 2-core machine and can take four times
#: that on a busy one; 900 s was hit there.
CELL_TIMEOUT = 3600
CACHE_DIR = "cache"  # the results store of a build (_build/cache) or of a rerun (OUTDIR/cache)
CACHE_ENV = "JAWLAB_CACHE"  # read by jawlab.experiments.store.default_root in every kernel
#: Notebooks that summarise results other chapters compute: each starts only once the
#: notebooks listed have finished, and then reads their results from the shared store
#: instead of computing them again.  (Those not listed depend on nothing.)
RUNS_AFTER: dict[str, tuple[str, ...]] = {
    "scorecard": ("sensitivity", "contributions", "peaks", "validation", "model"),
    "discussion": ("sensitivity", "global", "peaks", "validation"),
    "recruitment": ("sensitivity", "peaks"),
}
#: The longest-running chapters: started first, so that the others fill in beside them.
START_FIRST = ("sensitivity", "global")
#: Names the file each chapter's kernel reports its progress to; the same name as
#: ``jawlab.experiments.progress.PROGRESS_ENV`` (the book may not import that layer; a
#: test checks that they agree).
PROGRESS_ENV = "JAWLAB_PROGRESS"
PROGRESS_EVERY = 15.0  # s: a line per running chapter at least (and at most) this often
PROGRESS_POLL = 3.0  # s between two reads of the chapters' progress files


def _kernel_environment() -> None:
    """Kernels started from here run this interpreter (the venv's), quietly."""
    share = str(Path(sys.prefix) / "share" / "jupyter")
    paths = os.environ.get("JUPYTER_PATH", "")
    if share not in paths.split(os.pathsep):
        os.environ["JUPYTER_PATH"] = os.pathsep.join(p for p in (share, paths) if p)
    os.environ.setdefault("PYDEVD_DISABLE_FILE_VALIDATION", "1")  # debugpy's frozen-module note
    os.environ["MPLBACKEND"] = "module://matplotlib_inline.backend_inline"
    # matplotlib's font list from this venv's own matplotlib, not the user's shared cache:
    # a list written elsewhere (another matplotlib, or one caught half-installed) lacks
    # the bundled fonts, every figure then warns on stderr and the strict build fails.
    os.environ.setdefault("MPLCONFIGDIR", str(Path(sys.prefix) / "var" / "matplotlib"))


def _ipc_kernel_manager(folder: str) -> type:
    """A kernel manager whose kernel talks over Unix sockets in ``folder``, not TCP ports.

    Over TCP, jupyter_client picks five free ports, releases them and hands them to the
    kernel, which binds them a moment later: two kernels started at once from different
    processes (the book runs two notebooks at a time, a test several) can pick the same
    port, and the second kernel dies with "Address already in use" and is reported as
    "Kernel didn't respond in 60 seconds" (papermill issue 511).  Socket files in a folder
    of this execution's own cannot collide."""
    from jupyter_client.manager import AsyncKernelManager

    class IpcKernelManager(AsyncKernelManager):
        def __init__(self, **kwargs: Any) -> None:
            super().__init__(**kwargs)
            self.transport = "ipc"
            self.ip = os.path.join(folder, "kernel")

    return IpcKernelManager


def execute_notebook(src: Path, dst: Path, parameters: Mapping[str, Any] | None = None,
                     env: Mapping[str, str] | None = None, *,
                     kept: bool = True) -> tuple[str | None, float]:
    """Execute ``src`` into ``dst`` (cwd: dst's folder), with ``env`` added to the kernel's
    environment.  Returns (None on success, else one line; seconds taken).  ``kept``: the
    failed notebook stays at ``dst`` afterwards, so the line points to it (a rerun discards
    its staging folder on failure, and a path that leads nowhere would only mislead)."""
    import logging

    import papermill
    from nbclient.exceptions import CellTimeoutError, DeadKernelError
    from papermill.exceptions import PapermillExecutionError

    # papermill logs a timeout or a dead kernel itself, before raising: the one line below
    # says it instead.
    logging.getLogger("papermill").setLevel(logging.CRITICAL)

    _kernel_environment()
    dst.parent.mkdir(parents=True, exist_ok=True)
    saved = {k: os.environ.get(k) for k in (env or {})}
    os.environ.update(env or {})  # the kernel inherits this process's environment
    # Short (a Unix socket's path is limited to about 100 bytes) and this execution's own.
    sockets = tempfile.mkdtemp(prefix="jawlab-kernel-")
    t0 = time.perf_counter()
    try:
        papermill.execute_notebook(
            str(src), str(dst), parameters=dict(parameters or {}), cwd=str(dst.parent),
            kernel_name="python3", progress_bar=False, log_output=False,
            request_save_on_cell_execute=False, execution_timeout=CELL_TIMEOUT,
            kernel_manager_class=_ipc_kernel_manager(sockets),
            # The kernel's own log is noise here.
            extra_arguments=["--IPKernelApp.log_level=CRITICAL"],
        )
    except PapermillExecutionError as exc:
        error = (f"{src.stem}: cell {exc.exec_count} raised {exc.ename}: {exc.evalue}"
                 + (f" (see {dst})" if kept else ""))
        return error, time.perf_counter() - t0
    except CellTimeoutError:
        return (f"{src.stem}: a cell ran longer than {CELL_TIMEOUT} s (a busy or slow machine, "
                "or sizes too large for it: rerun when it is quieter, or with smaller sizes, "
                f"e.g. -p sobol_n 256{f'; see {dst}' if kept else ''})"), time.perf_counter() - t0
    except DeadKernelError:
        return (f"{src.stem}: the notebook's kernel died (out of memory, or killed)"
                + (f"; see {dst}" if kept else "")), time.perf_counter() - t0
    finally:
        shutil.rmtree(sockets, ignore_errors=True)
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
    return None, time.perf_counter() - t0


def execution_order(names: Sequence[str],
                    after: Mapping[str, Sequence[str]] | None = None) -> list[str]:
    """``names`` in an order that respects ``after`` (default :data:`RUNS_AFTER`; a
    dependency not among ``names`` is ignored): :data:`START_FIRST` first, then the rest in
    the order given.  Raises :class:`BookError` on a cycle."""
    after = RUNS_AFTER if after is None else after
    rank = {n: (START_FIRST.index(n) if n in START_FIRST else len(START_FIRST), i)
            for i, n in enumerate(names)}
    needs = {n: {d for d in after.get(n, ()) if d in rank and d != n} for n in names}
    order: list[str] = []
    while len(order) < len(names):
        ready = [n for n in names if n not in order and needs[n] <= set(order)]
        if not ready:
            raise BookError("notebooks depend on each other in a cycle: "
                            + ", ".join(n for n in names if n not in order))
        order.append(min(ready, key=rank.__getitem__))
    return order


class ProgressPrinter:
    """Prints, while chapters execute, one line per running chapter every ``every`` seconds:
    the step its kernel last reported (``$JAWLAB_PROGRESS``, written by
    ``jawlab.experiments.progress.report``), cases done of total and the time left, or only
    that it is running and for how long.  Use it in a ``with``; :meth:`env` gives a
    chapter's kernel its progress file, :meth:`started` / :meth:`finished` bracket it."""

    def __init__(self, prefix: str = "jawlab.book", stream=None, *,
                 every: float = PROGRESS_EVERY, poll: float = PROGRESS_POLL):
        import tempfile

        self.prefix, self.stream = prefix, stream
        self.every, self.poll = every, poll
        self.folder = Path(tempfile.mkdtemp(prefix="jawlab-progress-"))
        self._running: dict[str, tuple[float, float]] = {}  # name: (started, last line)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="jawlab-progress", daemon=True)

    def __enter__(self) -> ProgressPrinter:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()
        shutil.rmtree(self.folder, ignore_errors=True)

    def path(self, name: str) -> Path:
        return self.folder / f"{name}.json"

    def env(self, name: str) -> dict[str, str]:
        return {PROGRESS_ENV: str(self.path(name))}

    def started(self, name: str) -> None:
        with self._lock:
            now = time.monotonic()
            self._running[name] = (now, now)

    def finished(self, name: str) -> None:
        with self._lock:
            self._running.pop(name, None)

    def lines(self, now: float | None = None) -> list[str]:
        """The lines due now (and mark them printed)."""
        now = time.monotonic() if now is None else now
        out = []
        with self._lock:
            for name, (t0, last) in list(self._running.items()):
                if now - last < self.every:
                    continue
                self._running[name] = (t0, now)
                what = progress_line(self.path(name))
                out.append(f"{self.prefix}: {name}: "
                           + (f"{what}; running {now - t0:.0f} s" if what
                              else f"running, {now - t0:.0f} s"))
        return out

    def _loop(self) -> None:
        while not self._stop.wait(self.poll):
            for line in self.lines():
                print(line, file=self.stream or sys.stdout, flush=True)


def progress_line(path: Path) -> str | None:
    """What a chapter's progress file says, in a few words: the step last reported, its
    cases done of total and the estimated time left (None if nothing was reported)."""
    import json

    try:
        content = json.loads(Path(path).read_text("utf-8"))
        state = content["steps"][content["last"]]
        text = f"{content['last']}, {state['done']} of {state['total']} done"
    except (OSError, ValueError, KeyError, TypeError):
        return None
    left = state.get("seconds_left")
    if left is not None and state["done"] < state["total"]:
        text += f", about {left:.0f} s left in this step"
    return text


def execute_all(jobs: Sequence[tuple[Path, Path, Mapping[str, Any]]], workers: int, *,
                after: Mapping[str, Sequence[str]] | None = None,
                env: Mapping[str, str] | None = None, report=None,
                progress: ProgressPrinter | None = None, kept: bool = True) -> dict[str, float]:
    """Execute notebooks, ``workers`` at a time, each starting only once the notebooks it
    runs after (``after``, default :data:`RUNS_AFTER`; names are the executed files' stems)
    have finished.  ``env`` is added to every kernel's environment; ``report(name, seconds,
    error)`` is called as each one ends; ``progress`` prints how each is getting on;
    ``kept``: a failed notebook stays where it was written (:func:`execute_notebook`).
    Returns the seconds each took; raises
    :class:`BookError` listing the failures (a notebook whose dependency failed still runs:
    it computes what the store lacks)."""
    from jawlab.book.execute_notebooks import execute_notebook  # by its importable name

    by_name = {dst.stem: (src, dst, dict(params)) for src, dst, params in jobs}
    order = execution_order(list(by_name), after)
    after = RUNS_AFTER if after is None else after
    needs = {n: {d for d in after.get(n, ()) if d in by_name and d != n} for n in order}
    seconds: dict[str, float] = {}
    errors: list[str] = []

    def env_of(name: str) -> dict[str, str]:
        if progress is not None:
            progress.started(name)
        return {**(env or {}), **(progress.env(name) if progress is not None else {})}

    def finished(name: str, result: tuple[str | None, float]) -> None:
        if progress is not None:
            progress.finished(name)
        error, took = result
        seconds[name] = took
        if error:
            errors.append(error)
        if report is not None:
            report(name, took, error)

    if workers <= 1 or len(order) <= 1:
        for name in order:
            finished(name, execute_notebook(*by_name[name], env_of(name), kept=kept))
    else:
        done: set[str] = set()
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"),
                                   initializer=interrupts.in_worker)
        try:
            running: dict = {}
            waiting = list(order)
            while waiting or running:
                for name in [n for n in waiting if needs[n] <= done][: workers - len(running)]:
                    waiting.remove(name)
                    running[pool.submit(execute_notebook, *by_name[name], env_of(name),
                                        kept=kept)] = name
                complete, _ = wait(running, return_when=FIRST_COMPLETED)
                for future in complete:
                    name = running.pop(future)
                    finished(name, future.result())
                    done.add(name)
        except BaseException:
            # Interrupted: the notebooks running are not waited for (minutes); their
            # workers and the kernels those started (each in a session of its own) end now.
            for process in list((getattr(pool, "_processes", None) or {}).values()):
                if process.pid is not None:
                    interrupts.kill_descendants(process.pid, include_root=True)
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown(wait=True)
    if errors:
        raise BookError("; ".join(errors))
    return seconds


def print_timing(name: str, seconds: float, error: str | None, *, prefix: str = "jawlab.book",
                  stream=None) -> None:
    print(f"{prefix}: {'FAILED' if error else 'executed'} {name} in {seconds:.0f} s",
          file=stream or sys.stdout, flush=True)


def default_workers(n: int) -> int:
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    return max(1, min(n, cores))

