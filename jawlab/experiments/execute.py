"""Where the work runs: local worker processes, or an existing dask.distributed cluster.

Every sweep hands the executor a function and a list of picklable tasks (chunks
of parameter sets, each tens of milliseconds or more of work); results come back
to the calling process, which stores them, so workers need no shared disk.

* :class:`LocalExecutor` - worker processes on this machine (default: one per
  core).  If a worker dies, the pool is rebuilt and its unfinished tasks rerun; if
  the calling process dies (even by SIGKILL), its workers exit within a second or
  so (:func:`_die_with_parent`).
* :class:`DaskExecutor` - the same tasks on a dask.distributed cluster, e.g. one
  started with ``dask scheduler`` / ``dask worker`` or by ``dask-jobqueue`` on
  SLURM.  Tasks from a lost worker are rescheduled by dask; a task that raises is
  retried ``retries`` times.  An address with a scheme dask does not know is bad
  input (:class:`ValueError`, before connecting); a refused connection fails at once;
  an address that accepts connections but sends no dask handshake (an HTTP server, a
  silent socket) fails after ``timeout`` seconds (``--connect-timeout`` /
  ``$JAWLAB_CONNECT_TIMEOUT``, default 10), and so does a scheduler lost mid-run (every
  chunk finished before is kept in the store); a cluster with no workers fails after
  ``worker_wait`` seconds (``--worker-wait`` / ``$JAWLAB_WORKER_WAIT``, default 60).

Pick one with :func:`make_executor` (``--workers`` / ``--scheduler`` /
``$JAWLAB_SCHEDULER``).
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import socket
import struct
import sys
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Protocol, runtime_checkable

from tqdm import tqdm

from jawlab import interrupts
from jawlab.experiments import progress
from jawlab.model.compiled import default_threads

OnResult = Callable[[int, Any], None]


@runtime_checkable
class Executor(Protocol):
    """Where an experiment's chunks of work run: what the experiments call on an executor.

    ``run(fn, tasks, on_result, desc)`` calls ``fn(task)`` for every task (in this
    process, in worker processes, on a cluster: ``fn`` and the tasks are picklable) and
    hands each result to ``on_result(index, result)`` in the calling process, as it
    arrives, in any order; it returns when every task is done, and raises
    :class:`ExecutionError` when the work cannot be completed.  ``desc`` labels the
    progress.  An executor of local worker processes says how many in ``workers`` (read
    where present: with several, each task is given one thread).  :class:`LocalExecutor`
    and :class:`DaskExecutor` are the two jawlab has; :func:`executor_for` picks one.
    """

    def run(self, fn: Callable[[Any], Any], tasks: Sequence, on_result: OnResult,
            desc: str = "") -> None: ...
SCHEDULER_ENV = "JAWLAB_SCHEDULER"
WORKER_WAIT_ENV = "JAWLAB_WORKER_WAIT"
DEFAULT_WORKER_WAIT = 60.0
CONNECT_TIMEOUT_ENV = "JAWLAB_CONNECT_TIMEOUT"
#: s; how long a scheduler may take to answer (and a lost one to come back).
DEFAULT_CONNECT_TIMEOUT = 10.0
#: Largest first dask message (its handshake) in bytes; more is not a dask scheduler.
_MAX_HANDSHAKE = 1 << 24
_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
_WATCH_INTERVAL = 0.5  # seconds between a worker's checks that its parent is alive


from jawlab.errors import ExecutionError  # noqa: E402  (re-exported)

#: Units whose plural is not the singular and an "s" (the book's progress lines).
_PLURALS = {"tooth": "teeth"}


def _progress(total: int, desc: str, quiet: bool, unit: str = "chunk"):
    """A progress bar on a terminal's stderr; elsewhere (a log, a pipe, a notebook's
    cell) a plain line every :data:`~jawlab.experiments.progress.LINE_EVERY` seconds
    instead, except inside the book's build, whose chapters report to their progress
    files and the build prints their lines."""
    terminal = sys.stderr.isatty()
    bar = tqdm(total=total, desc=desc, unit=unit, disable=quiet or not terminal,
               leave=False, dynamic_ncols=True)
    units = _PLURALS.get(unit, f"{unit}s")
    step = f"{desc or 'computing'} ({units})"
    plain = not quiet and not terminal and not os.environ.get(progress.PROGRESS_ENV)
    return progress.tracked(bar, step, total,  # the file: for the book's build
                            progress.plain_lines(step, total, stop=interrupts.interrupted)
                            if plain else None)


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


def _pid_exists(pid: int) -> bool:
    """Whether ``pid`` is a running process (a zombie, killed but not yet reaped, is not)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            stat = fh.read()
    except FileNotFoundError:
        return False
    except OSError:
        pass  # no /proc: ask the kernel
    else:
        return stat.rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # e.g. EPERM: it exists
        return True
    return True


def _die_with_parent(driver: int, method: str) -> None:
    """Worker initializer: end this worker when the process that started the pool dies.

    A worker blocked on its task queue would otherwise outlive a driver killed by
    SIGKILL (no cleanup runs there), re-parented and idle forever.  On Linux the kernel
    sends SIGKILL when the parent exits (``PR_SET_PDEATHSIG``); elsewhere, and as a
    fallback, a daemon thread polls ``os.getppid()`` (a dead parent's children are
    re-parented at once, before it is reaped) and whether ``driver`` still exists.

    With fork the parent is ``driver``.  With forkserver it is the fork server, which
    outlives ``driver`` as long as any of its workers does (each holds the write end of
    its "alive" pipe): here the watch on ``driver`` ends the workers, and then the fork
    server sees EOF and exits, so the whole chain goes.
    """
    interrupts.in_worker()  # Ctrl-C reaches the whole group: the driver ends the workers
    try:
        if sys.platform.startswith("linux"):
            try:
                libc = ctypes.CDLL(None, use_errno=True)
                libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
            except (OSError, AttributeError):
                pass
        # Read after prctl: a parent that died before it took effect shows as re-parenting.
        parent = os.getppid()
        if (method == "fork" and parent != driver) or not _pid_exists(driver):
            os._exit(1)

        def watch() -> None:
            while True:
                time.sleep(_WATCH_INTERVAL)
                if os.getppid() != parent or not _pid_exists(driver):
                    os._exit(1)

        threading.Thread(target=watch, name="jawlab-parent-watch", daemon=True).start()
    except Exception:  # never break the pool over this
        pass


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
        ctx = _mp_context()
        pool = ProcessPoolExecutor(max_workers=min(self.workers, len(pending)), mp_context=ctx,
                                   initializer=_die_with_parent,
                                   initargs=(os.getpid(), ctx.get_start_method()))
        try:
            futures = {pool.submit(fn, task): i for i, task in pending.items()}
            while futures:
                done, _ = wait(futures, return_when=FIRST_COMPLETED)
                for fut in done:
                    i = futures.pop(fut)
                    result = fut.result()  # BrokenProcessPool propagates: rerun what is left
                    on_result(i, result)
                    del pending[i]
                    bar.update()
        except BaseException:
            # Interrupted (or failed): the chunks still running are not waited for (a
            # shutdown would finish them first, tens of seconds); the workers are ended.
            stop_pool(pool)
            raise
        pool.shutdown(wait=True)


def stop_pool(pool: ProcessPoolExecutor) -> None:
    """End a process pool now: its queued tasks cancelled, its workers (and anything they
    started) killed, no wait for the tasks they were running."""
    workers = list((getattr(pool, "_processes", None) or {}).values())
    for process in workers:
        if process.pid is not None:
            interrupts.kill_descendants(process.pid, include_root=True)
    pool.shutdown(wait=False, cancel_futures=True)


class DaskExecutor:
    """The same tasks on a running dask.distributed scheduler at ``address``.

    ``address`` is checked at once (an unknown scheme is a :class:`ValueError`;
    ``option`` names where it came from in the message).  ``timeout`` bounds connecting
    to a scheduler that does not answer, and how long a lost one may take to come back;
    one that refuses the connection fails at once.  If the cluster has no workers for
    ``worker_wait`` seconds (at the start or after losing them all) the run fails,
    rather than waiting forever.
    """

    def __init__(self, address: str, *, quiet: bool = False, retries: int = 3,
                 timeout: float = DEFAULT_CONNECT_TIMEOUT,
                 worker_wait: float = DEFAULT_WORKER_WAIT, option: str = "--scheduler"):
        self.address = address
        self.scheme, self.location = _check_address(address, option)
        self.quiet = quiet
        self.retries = retries
        if not timeout > 0:
            raise ValueError(f"--connect-timeout: give a positive number of seconds, got {timeout}")
        self.timeout = float(timeout)
        if not worker_wait > 0:
            raise ValueError(f"--worker-wait: give a positive number of seconds, got {worker_wait}")
        self.worker_wait = float(worker_wait)

    def describe(self) -> str:
        return f"dask cluster at {self.address}"

    def run(self, fn: Callable, tasks: Sequence, on_result: OnResult, desc: str = "") -> None:
        from distributed import Client

        self._probe()
        try:
            client = Client(self.address, timeout=self.timeout, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ExecutionError(
                f"cannot reach the dask scheduler at {self.address} within {self.timeout:g} s "
                f"({_one_line(exc)}); check the address, or wait longer with "
                f"--connect-timeout / ${CONNECT_TIMEOUT_ENV}") from None
        try:
            futures = client.map(fn, list(tasks), pure=False, retries=self.retries)
            with _progress(len(futures), desc, self.quiet) as bar:
                self._collect(client, futures, on_result, bar)
        finally:
            try:
                client.close(timeout=min(self.timeout, 5.0))
            except Exception:  # a scheduler already gone: nothing to close politely
                pass

    def _lost(self, done: int, total: int) -> ExecutionError:
        return ExecutionError(
            f"lost the dask scheduler at {self.address} mid-run ({done} of {total} chunks "
            "finished and kept in the results store); restart it (or drop --scheduler) and "
            "run again to resume")

    def _collect(self, client, futures: list, on_result: OnResult, bar) -> None:
        """Hand each result to ``on_result`` as it arrives; fail if the cluster has had no
        workers for ``worker_wait`` seconds."""
        from distributed import as_completed

        index = {f.key: i for i, f in enumerate(futures)}
        results = as_completed(futures, with_results=True, loop=client.loop)
        poll = min(1.0, self.worker_wait / 4)
        seen = checked = time.monotonic()  # when the cluster last showed it had workers
        done = 0
        while not results.is_empty():
            if results.has_ready():
                for fut, result in results.next_batch(block=False):  # a failed task raises
                    # A scheduler that dies cancels every future: its "result" is the
                    # cancellation, never a result to store.
                    if fut.status != "finished" or isinstance(result, BaseException):
                        raise self._lost(done, len(futures))
                    on_result(index[fut.key], result)
                    done += 1
                    bar.update()
                seen = time.monotonic()
                continue
            time.sleep(0.02)
            now = time.monotonic()
            if now - checked < poll:
                continue
            checked = now
            if client.status in ("closing", "closed"):
                raise self._lost(done, len(futures))
            try:
                if client.nthreads():
                    seen = now
                    continue
            except Exception:  # the connection is gone (CommClosedError, cancelled ...)
                raise self._lost(done, len(futures)) from None
            if now - seen >= self.worker_wait:
                left = results.count()
                raise ExecutionError(
                    f"the dask scheduler at {self.address} has no workers (waited "
                    f"{self.worker_wait:g} s; {left} chunk{'s' if left != 1 else ''} "
                    f"unfinished); start some "
                    f"with 'dask worker {self.address}', or wait longer with --worker-wait / "
                    f"${WORKER_WAIT_ENV}")

    def _probe(self) -> None:
        """Fail at once if nothing listens at a TCP-based address (dask itself would retry
        a refused connection until ``timeout``)."""
        if self.scheme not in ("tcp", "tls", "ws", "wss"):
            return
        from distributed.comm.addressing import parse_host_port

        try:
            host, port = parse_host_port(self.location.split("/", 1)[0])
        except ValueError:
            return  # no port given: let dask apply its defaults
        hint = ("is 'dask scheduler' running there? check the address and port, or drop "
                "--scheduler (and $JAWLAB_SCHEDULER) to run on local processes")
        try:
            with socket.create_connection((host, port), timeout=min(self.timeout, 5.0)) as sock:
                if self.scheme == "tcp":
                    self._handshake(sock)
        except ConnectionRefusedError:
            raise ExecutionError(
                f"the dask scheduler at {self.address} refused the connection; {hint}") from None
        except socket.gaierror as exc:
            raise ExecutionError(
                f"cannot resolve the dask scheduler's host {host!r} ({exc.strerror}); "
                "check the address") from None
        except TimeoutError:
            pass  # slow or filtered: dask retries until its own timeout
        except OSError as exc:
            raise ExecutionError(
                f"cannot reach the dask scheduler at {self.address} ({exc.strerror}); {hint}"
            ) from None

    def _handshake(self, sock: socket.socket) -> None:
        """A dask scheduler speaks first: the length of its handshake message (8 bytes,
        little-endian).  Silence for ``timeout`` seconds, a closed connection, or bytes
        that are no such length (an HTTP or SSH server) mean it is no dask scheduler."""
        what = (f"check the address (is 'dask scheduler' listening on that port?), or wait "
                f"longer with --connect-timeout / ${CONNECT_TIMEOUT_ENV}")
        sock.settimeout(self.timeout)
        head = b""
        try:
            while len(head) < 8:
                part = sock.recv(8 - len(head))
                if not part:
                    raise ExecutionError(
                        f"{self.address} closed the connection without a dask handshake: "
                        f"not a dask scheduler; {what}")
                head += part
        except TimeoutError:
            raise ExecutionError(
                f"no dask scheduler answered at {self.address} within {self.timeout:g} s "
                f"(something accepts connections there but sends no dask handshake); {what}"
            ) from None
        (length,) = struct.unpack("<Q", head)
        if not 0 < length <= _MAX_HANDSHAKE:
            raise ExecutionError(f"{self.address} answered, but not as a dask scheduler; {what}")


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def _check_address(address: str, option: str = "--scheduler") -> tuple[str, str]:
    """(scheme, location) of a scheduler address; :class:`ValueError` naming ``option`` if
    dask cannot use it.  Without a scheme the address must be HOST:PORT (a lone word is
    a typo far more often than a host name)."""
    from distributed.comm.addressing import parse_address, parse_host_port
    from distributed.comm.registry import backends, get_backend

    example = "e.g. tcp://10.0.0.5:8786"
    if not address.strip() or any(c.isspace() for c in address):
        raise ValueError(f"{option} {address!r}: not a dask address, {example}")
    try:
        scheme, location = parse_address(address)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{option} {address}: not a dask address ({exc}), {example}") from None
    try:
        get_backend(scheme)
    except ValueError:
        raise ValueError(
            f"{option} {address}: unknown scheme {scheme!r} (dask knows "
            f"{', '.join(sorted(backends))}), {example}") from None
    if not location.strip(":/[]"):
        raise ValueError(f"{option} {address}: no host given, {example}")
    if scheme in ("tcp", "tls", "ws", "wss"):
        try:
            host, port = parse_host_port(location.split("/", 1)[0])
        except (TypeError, ValueError):
            host, port = "", None
        if "://" not in address and port is None:
            raise ValueError(f"{option} {address}: not a dask address (give "
                             f"scheme://host:port), {example}")
        if not host or (port is not None and not 0 < int(port) < 65536):
            raise ValueError(f"{option} {address}: not a host and port, {example}")
    return scheme, location


def _seconds_from_env(name: str, default: float, upper: float = float("inf")) -> float:
    """``$name`` as a positive number of seconds below ``upper`` if set, else ``default``."""
    text = os.environ.get(name, "").strip()
    if not text:
        return default
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0 < value < upper:
        raise ValueError(f"${name}: give a positive number of seconds, got {text!r}")
    return value


def worker_wait_default() -> float:
    """``$JAWLAB_WORKER_WAIT`` seconds if set, else 60."""
    return _seconds_from_env(WORKER_WAIT_ENV, DEFAULT_WORKER_WAIT)


def connect_timeout_default() -> float:
    """``$JAWLAB_CONNECT_TIMEOUT`` seconds if set, else 10."""
    return _seconds_from_env(CONNECT_TIMEOUT_ENV, DEFAULT_CONNECT_TIMEOUT, upper=1e6)


#: Local worker processes allowed per core: more only thrash (each holds a MuJoCo model
#: and its share of the results).
WORKERS_PER_CORE = 4


def max_workers() -> int:
    return WORKERS_PER_CORE * (os.cpu_count() or 1)


def kernel_in_process(solver: str, workers: int | None = None,
                      scheduler: str | None = None) -> bool:
    """Whether ``solver``'s work runs in this process: the compiled kernel, parallel over
    every core by itself, does unless worker processes (``workers``) or a cluster
    (``scheduler``) are asked for; every other solver runs on worker processes."""
    return solver == "kernel" and workers is None and not scheduler


def default_executor(solver: str) -> LocalExecutor:
    """The executor of an experiment called with none: this process for the kernel
    (:func:`kernel_in_process`), else one local worker process per core; never a cluster
    (a script asks for one with :func:`executor_for` or :func:`make_executor`)."""
    return LocalExecutor(1 if kernel_in_process(solver) else None)


def executor_for(solver: str, workers: int | None = None, scheduler: str | None = None, *,
                 quiet: bool = False, worker_wait: float | None = None,
                 connect_timeout: float | None = None) -> LocalExecutor | DaskExecutor:
    """Where a command's or a script's cases are solved: :func:`make_executor`, except that
    the compiled kernel, parallel over every core by itself, runs in this process unless
    workers or a scheduler are asked for.  Bad input raises :class:`UsageError` in the
    command line's words (``--workers``, ``--scheduler``)."""
    from jawlab.errors import UsageError

    if workers is not None and (isinstance(workers, bool) or workers < 1):
        raise UsageError("--workers must be at least 1")
    if workers is not None and workers > max_workers():
        raise UsageError(f"--workers {workers}: at most {max_workers()} "
                         f"({WORKERS_PER_CORE} per core, {os.cpu_count()} cores here)")
    if kernel_in_process(solver, workers, scheduler or os.environ.get(SCHEDULER_ENV, "").strip()):
        return LocalExecutor(1, quiet=quiet)
    try:
        return make_executor(workers, scheduler, quiet=quiet, worker_wait=worker_wait,
                             connect_timeout=connect_timeout)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def make_executor(workers: int | None = None, scheduler: str | None = None, *,
                  quiet: bool = False, worker_wait: float | None = None,
                  connect_timeout: float | None = None) -> LocalExecutor | DaskExecutor:
    """``scheduler`` (or ``$JAWLAB_SCHEDULER``) selects a dask cluster; else local processes.

    ``workers`` given with ``scheduler`` is bad input; given with ``$JAWLAB_SCHEDULER``
    set, the command line wins (local processes).  ``worker_wait`` (default
    ``$JAWLAB_WORKER_WAIT``, else 60 s): how long a cluster may have no workers before
    the run fails; ``connect_timeout`` (default ``$JAWLAB_CONNECT_TIMEOUT``, else 10 s):
    how long a scheduler may take to answer.  Bad input raises :class:`ValueError`.
    """
    option = "--scheduler"
    if not scheduler and workers is None and os.environ.get(SCHEDULER_ENV, "").strip():
        scheduler, option = os.environ[SCHEDULER_ENV].strip(), f"${SCHEDULER_ENV}"
    if scheduler:
        if workers is not None:
            raise ValueError("give --workers or --scheduler, not both")
        wait_s = worker_wait_default() if worker_wait is None else worker_wait
        timeout = connect_timeout_default() if connect_timeout is None else connect_timeout
        return DaskExecutor(scheduler, quiet=quiet, worker_wait=wait_s, timeout=timeout,
                            option=option)
    return LocalExecutor(workers, quiet=quiet)
