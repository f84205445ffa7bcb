"""Ctrl-C and SIGTERM, from the first moment of a command to its last: exit 130, one line.

The ``jawlab`` console script (:mod:`jawlab.__main__`) installs this first, before
anything heavy is imported: the command line's own module loads numpy, pandas, MuJoCo and numba, which
takes seconds, and Python's default handling would print a traceback for a Ctrl-C in
that time (and die silently with status -15 for a SIGTERM).

* While the command starts (imports, parsing its arguments: nothing to clean up yet) a
  signal prints ``jawlab: interrupted`` and exits 130 at once.
* Once it runs (:func:`running`), the first signal ends every process this one started
  (:func:`kill_descendants`: local workers, Jupyter kernels, which run in sessions of their
  own, the multiprocessing resource tracker) and raises :class:`KeyboardInterrupt` in the
  main thread, so that output folders are unlocked and staging files removed on the way
  out; the command line catches it and prints the one line.  If that has not
  ended the process within :data:`GRACE` seconds (a library that swallowed the exception,
  a cleanup that blocks) a watchdog thread does it; later signals are ignored meanwhile.

A leaf module (the standard library only): the command line, the executors and the
book's notebook runner use it.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import warnings

EXIT_INTERRUPTED = 130
#: s from the first signal to a forced exit: the contract is an exit within 3 s.
GRACE = 2.0
SIGNALS = (signal.SIGINT, signal.SIGTERM)

_lock = threading.Lock()
_state = {"phase": "starting", "signalled": False, "said": False, "owned": False,
          "prog": "jawlab", "deferred": 0, "pending": False}


def say_interrupted(prog: str | None = None) -> None:
    """Print the one line (once per process, whoever calls first)."""
    with _lock:
        if _state["said"]:
            return
        _state["said"] = True
    try:
        sys.stderr.write(f"{prog or _state['prog']}: interrupted\n")
        sys.stderr.flush()
    except (OSError, ValueError):  # stderr closed: the exit status still says it
        pass


def _children_table() -> dict[int, list[int]]:
    """ppid -> pids of every live process (from /proc; empty where there is none)."""
    table: dict[int, list[int]] = {}
    try:
        names = os.listdir("/proc")
    except OSError:
        return table
    for name in names:
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/stat", "rb") as fh:
                fields = fh.read().rsplit(b")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if fields and fields[0] not in (b"Z", b"X"):
            table.setdefault(int(fields[1]), []).append(int(name))
    return table


def descendants(root: int | None = None) -> list[int]:
    """Every live process descended from ``root`` (default: this one), parents first."""
    root = os.getpid() if root is None else root
    table = _children_table()
    out: list[int] = []
    todo = [root]
    while todo:
        for child in table.get(todo.pop(), []):
            if child not in out:
                out.append(child)
                todo.append(child)
    return out


def _resource_tracker() -> int | None:
    """The PID of this process's multiprocessing resource tracker, if it started one."""
    module = sys.modules.get("multiprocessing.resource_tracker")
    tracker = getattr(module, "_resource_tracker", None)
    pid = getattr(tracker, "_pid", None)
    return pid if isinstance(pid, int) else None


def kill_descendants(root: int | None = None, *, include_root: bool = False,
                     keep: frozenset[int] = frozenset()) -> int:
    """SIGKILL every process descended from ``root`` (default: this process), and the
    process group of any that leads one (a Jupyter kernel starts a session of its own,
    and its own workers stay in it).  Twice, for children started meanwhile.  Returns how
    many were signalled.  Where there is no /proc, multiprocessing's children only."""
    me = os.getpid()
    root = me if root is None else root
    killed = 0
    for _ in range(2):
        found = descendants(root)
        if include_root and root != me:
            found.insert(0, root)
        if not found and not os.path.isdir("/proc"):
            import multiprocessing

            for child in multiprocessing.active_children():
                child.kill()
                killed += 1
            return killed
        for pid in found:
            if pid == me or pid in keep:
                continue
            try:
                if os.getpgid(pid) == pid and pid != os.getpgid(me):
                    os.killpg(pid, signal.SIGKILL)
                else:
                    os.kill(pid, signal.SIGKILL)
                killed += 1
            except OSError:  # gone already, or not ours
                pass
        if not found:
            break
    return killed


def exit_now() -> None:
    say_interrupted()
    try:
        sys.stdout.flush()
    except (OSError, ValueError):
        pass
    # Nothing more reaches stderr: the watchdog may end the command while its main thread
    # is still unwinding, and that thread would warn about the children killed below
    # (multiprocessing: "resource_tracker: process died unexpectedly, relaunching").
    try:
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 2)
    except OSError:
        pass
    kill_descendants()
    os._exit(EXIT_INTERRUPTED)


def finish(code: int):
    """End the command with status ``code`` once its work is done, with the signal
    handling still in place to the last: the exit handlers (:mod:`atexit`'s:
    multiprocessing's, tempfile's, logging's) run here, then the standard streams are
    flushed and the process ends without the rest of the interpreter's shutdown.  That
    rest first resets every signal to its default and then tears the modules down (a
    tenth of a second and more with numba and pandas loaded): a Ctrl-C in it killed the
    process by the signal (status -2, or -15 for SIGTERM) saying nothing.  Now a signal
    before the end is :func:`exit_now`'s one line and 130, and there is no window
    after."""
    import atexit

    starting()  # a signal from here on: the one line and 130 at once
    if interrupted():
        exit_now()
    # What the shutdown would run first, in its order: the wait for threads that are not
    # daemons (with the thread pools' own exit hooks), then the exit handlers.
    shutdown_threads = getattr(threading, "_shutdown", None)
    if shutdown_threads is not None and threading.current_thread() is threading.main_thread():
        shutdown_threads()
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe: the output went as far as it could
            pass
    if interrupted():
        exit_now()
    os._exit(code)


def _watchdog() -> None:
    timer = threading.Timer(GRACE, exit_now)
    timer.daemon = True
    timer.start()


def _on_signal(signum, frame) -> None:
    if _state["phase"] == "starting":
        exit_now()
    with _lock:
        again = _state["signalled"]
        _state["signalled"] = True
    if again:
        return  # the first one is being handled; the watchdog ends it if it stalls
    if _state["owned"]:
        _watchdog()
        # The children end now, not after the unwinding: a library's cleanup that waits
        # for them (papermill asking its kernel to shut down) then returns at once.  The
        # resource tracker stays until the exit (killed now, the unwinding would start
        # another and warn that it had died).
        tracker = _resource_tracker()
        # A tracker another thread is starting at this moment (a process pool's manager
        # thread, say) has no PID on record yet and dies with the rest; the thread then
        # starts another and warns, a second line on stderr.  The children were ended on
        # purpose, so that warning says nothing.
        warnings.filterwarnings("ignore", message="resource_tracker: process died unexpectedly",
                                category=UserWarning)
        kill_descendants(keep=frozenset() if tracker is None else frozenset({tracker}))
    if _state["deferred"]:
        _state["pending"] = True  # raised as the block ends (see deferred)
        return
    raise KeyboardInterrupt


@contextlib.contextmanager
def deferred():
    """A block of the main thread that a signal does not break into: the signal's
    :class:`KeyboardInterrupt` is raised as the block ends (the children are ended at once,
    as always, and the watchdog still ends a block that outlasts :data:`GRACE`).

    For short steps that an exception in their middle leaves broken rather than undone: an
    archive assembled in memory, say, whose zipfile objects then refuse to close and raise
    ValueError from the unwinding, which would replace the interrupt (and be reported as an
    internal error).  Elsewhere than the main thread, where no signal is raised, it does
    nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _state["deferred"] += 1
    try:
        yield
    finally:
        _state["deferred"] -= 1
    if not _state["deferred"] and _state["pending"]:
        _state["pending"] = False
        raise KeyboardInterrupt


def _unraisable(unraisable) -> None:
    """``sys.unraisablehook`` while the handling is installed: the KeyboardInterrupt that a
    signal raises inside a finaliser or a weak reference's callback (the garbage
    collector runs them wherever the main thread happens to be) cannot unwind anything,
    and Python printed it as 'Exception ignored in: ...' with a traceback.  Dropped: the
    signal has been handled all the same (children ended, the watchdog started), and the
    command still ends with the one line and 130.  Anything else goes to the previous
    hook."""
    if _state["signalled"] and isinstance(unraisable.exc_value, KeyboardInterrupt):
        return
    _state["unraisable"](unraisable)


def install(prog: str = "jawlab", *, owned: bool = True) -> dict:
    """Handle SIGINT and SIGTERM as the module docstring says; ``owned``: this process
    is the command (the console script), so a forced exit may end it.  Returns the
    previous handlers (for :func:`restore`); does nothing outside the main thread."""
    _state.update(prog=prog, owned=owned, signalled=False, said=False, deferred=0,
                  pending=False)
    previous = {}
    if threading.current_thread() is not threading.main_thread():
        return previous
    for sig in SIGNALS:
        previous[sig] = signal.signal(sig, _on_signal)
    if sys.unraisablehook is not _unraisable:
        _state["unraisable"] = sys.unraisablehook
        sys.unraisablehook = _unraisable
    return previous


def restore(previous: dict) -> None:
    for sig, handler in previous.items():
        signal.signal(sig, handler)
    if previous and sys.unraisablehook is _unraisable:
        sys.unraisablehook = _state.pop("unraisable")


def starting() -> None:
    """The command is (again) in its start: a signal exits at once."""
    _state["phase"] = "starting"


def running() -> None:
    """The command's work begins: a signal raises KeyboardInterrupt from now on."""
    _state["phase"] = "running"


def interrupted() -> bool:
    """Whether a signal has arrived since :func:`install`."""
    return bool(_state["signalled"])


def in_worker() -> None:
    """A worker process's start: Ctrl-C, which a terminal sends to the whole process
    group, is for the command to handle (it ends its workers); SIGTERM ends a worker
    quietly.  Without this a worker prints its own KeyboardInterrupt traceback."""
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
    except (ValueError, OSError):
        pass
