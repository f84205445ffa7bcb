"""Interrupts are prompt at any moment (issue 18, class 3).

Ctrl-C (SIGINT to the process group, as a terminal sends it) or SIGTERM (to the PID) at
any moment of a command, its first seconds of imports included, ends it with status 130
and one line, no traceback; with local workers within 3 s, and no process it started
(workers, Jupyter kernels, the multiprocessing resource tracker) outlives it.  Each case
runs the console script in a session of its own (:mod:`interrupt_probe`).
"""

from __future__ import annotations

import signal
import sys
import tomllib
from pathlib import Path

import pytest
from interrupt_probe import interrupt

from jawlab import interrupts

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = Path(sys.executable).parent / "jawlab"
#: The console script; without one (not installed), the same entry point by hand.
JAWLAB = [str(SCRIPT)] if SCRIPT.is_file() else [
    sys.executable, "-c", "import sys; from jawlab.__main__ import main; sys.exit(main())"]
SIGNALS = {"SIGINT": signal.SIGINT, "SIGTERM": signal.SIGTERM}


def _assert_clean(ending, within: float) -> None:
    assert ending.sent, f"the command ended before the signal: {ending.stderr}"
    assert ending.seconds is not None, f"no exit within the wait: {ending.summary()}"
    assert ending.returncode == 130, ending.summary()
    assert ending.after == ["jawlab: interrupted"], ending.stderr
    assert not any("Traceback" in line for line in ending.stderr), ending.stderr
    assert ending.seconds <= within, ending.summary()
    assert not ending.survivors, ending.summary()


def _python(code: str):
    """``code`` run by this Python in a process of its own (its status and output)."""
    import subprocess

    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)


def test_the_console_script_starts_with_the_signal_handling():
    """The entry point is the light module, not the command line's (which imports numpy,
    pandas, MuJoCo and numba before any handler could be installed)."""
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text("utf-8"))["project"]["scripts"]
    assert scripts["jawlab"] == "jawlab.__main__:main"
    if SCRIPT.is_file():  # an installed script made from an older pyproject is stale
        assert "from jawlab.__main__ import main" in SCRIPT.read_text("utf-8"), (
            f"{SCRIPT} is stale: reinstall (make venv, or pip install -e .)")
    code = ("import sys, jawlab.__main__\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('numpy', 'pandas', 'mujoco', 'numba')))")
    import subprocess

    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]", out


@pytest.mark.parametrize("sig", sorted(SIGNALS))
def test_an_interrupt_after_the_work_in_the_shutdown_is_one_line(sig, tmp_path):
    """A signal once the command has written its output, while the interpreter shuts down
    (its exit handlers: here one that sends the signal): status 130 and the one line.  It
    used to raise in the shutdown, and the process died of the signal (-2) saying nothing
    (a sweep interrupted as it ended)."""
    code = ("import atexit, os, signal, sys\n"
            f"atexit.register(lambda: os.kill(os.getpid(), {int(SIGNALS[sig])}))\n"
            "from jawlab.__main__ import main\n"
            f"sys.exit(main(['params', '-o', {str(tmp_path / 'p.toml')!r}]))\n")
    done = _python(code)
    assert (tmp_path / "p.toml").is_file()
    assert done.returncode == 130, (done.returncode, done.stderr)
    assert done.stderr.splitlines()[-1:] == ["jawlab: interrupted"], done.stderr
    assert "Traceback" not in done.stderr and "Exception" not in done.stderr, done.stderr


def test_an_interrupt_inside_a_finaliser_prints_no_traceback():
    """A signal while the garbage collector runs a finaliser or a weak reference's callback
    (a hostile run's sweep, signalled as it ended: 'Exception ignored in:
    WeakValueDictionary...remove' and a traceback before the one line).  The interrupt
    cannot unwind from there; it is dropped quietly, and the command still ends with the
    one line and 130."""
    code = ("import os, signal, sys\n"
            "from jawlab import interrupts\n"
            "interrupts.install('jawlab', owned=True)\n"
            "interrupts.running()\n"
            "class Dying:\n"
            "    def __del__(self): os.kill(os.getpid(), signal.SIGINT)\n"
            "Dying()  # its finaliser runs now, and the handler raises inside it\n"
            "interrupts.finish(0)\n")
    done = _python(code)
    assert (done.returncode, done.stderr) == (130, "jawlab: interrupted\n")


@pytest.mark.parametrize("sig", sorted(SIGNALS))
def test_no_signal_can_land_in_the_interpreters_teardown(sig, tmp_path):
    """Python's shutdown resets every signal to its default, then tears the modules down
    (a tenth of a second and more with numba and pandas loaded): a signal there killed a
    finished command by the signal, saying nothing (status -2, or -15; a hostile run hit
    it 10 times in 15, 1 to 100 ms after the 'wrote' line).  The command now ends before
    that teardown: an object that signals the process as the modules are torn down is
    never reached, and the command's own status stands."""
    code = ("import os, signal, sys\n"
            "class Late:\n"
            f"    def __del__(self): os.kill(os.getpid(), {int(SIGNALS[sig])})\n"
            "late = Late()  # a global of __main__: deleted in the modules' teardown\n"
            "from jawlab.__main__ import main\n"
            f"sys.exit(main(['params', '-o', {str(tmp_path / 'p.toml')!r}]))\n")
    done = _python(code)
    assert (done.returncode, done.stderr) == (0, "")
    assert (tmp_path / "p.toml").is_file()


@pytest.mark.parametrize("sig", sorted(SIGNALS))
@pytest.mark.parametrize("at", [0.2, 0.5])
def test_an_interrupt_during_the_imports_is_one_line(sig, at):
    """At 0.2 s and 0.5 s the command is still importing (numpy, pandas, MuJoCo, numba;
    about 0.8 s on a quiet 2-core machine, 2 s before the imports were made lazier, when
    this test signalled at 1 s): Python's default would print a KeyboardInterrupt
    traceback, or die of SIGTERM (-15).  The command, the dynamic solver at every tooth,
    outlasts the imports by a second or more (``peaks --teeth M1`` now ends in about one)."""
    ending = interrupt([*JAWLAB, "peaks", "--teeth", "all", "--solver", "dynamic"], at=at,
                       sig=SIGNALS[sig], wait=30)
    _assert_clean(ending, within=3.0)


@pytest.mark.parametrize("sig", sorted(SIGNALS))
def test_local_workers_end_within_three_seconds(sig, tmp_path):
    """`sensitivity oat --solver static --workers 2`, interrupted once its first chunk is
    done: the chunks still running are not finished first (they took 17-24 s), and no
    worker survives."""
    ending = interrupt([*JAWLAB, "sensitivity", "oat", "--solver", "static", "--workers", "2",
                        "--out", str(tmp_path / "oat"), "--cache", str(tmp_path / "cache")],
                       at="progress", sig=SIGNALS[sig],
                       wait=120)
    _assert_clean(ending, within=3.0)
    assert not (tmp_path / "oat" / "table4.csv").exists()


@pytest.mark.slow
@pytest.mark.parametrize("at", [1.0, "progress"])  # (a fixed 3 s raced the sweep's end)
def test_a_sweep_on_static_workers_ends_within_three_seconds(at, tmp_path):
    ending = interrupt([*JAWLAB, "sweep", "--solver", "static", "--workers", "2", "-o",
                        str(tmp_path / "sweep"), "--cache", str(tmp_path / "cache")], at=at,
                       sig=signal.SIGINT, wait=120)
    _assert_clean(ending, within=3.0)


@pytest.mark.slow
@pytest.mark.parametrize("sig", sorted(SIGNALS))
def test_one_notebook_ends_with_its_kernel(sig, tmp_path):
    """`jawlab notebook peaks`, interrupted while its kernel runs: within 5 s, and the
    kernel (in a session of its own, so no terminal signal reaches it) is gone."""
    ending = interrupt([*JAWLAB, "notebook", "peaks", "--no-html", "-o", str(tmp_path / "nb")],
                       at="kernel", sig=SIGNALS[sig], wait=120, settle=2.0)
    _assert_clean(ending, within=5.0)


@pytest.mark.slow
@pytest.mark.parametrize("at", ["kernel", 20.0])
def test_the_whole_book_on_sigterm_leaves_no_kernel_worker_or_tracker(at, tmp_path):
    """`jawlab notebook all` on SIGTERM: it ran forever, with the notebook workers, the
    resource tracker and an ipykernel spinning as orphans."""
    ending = interrupt([*JAWLAB, "notebook", "all", "--no-html", "-o", str(tmp_path / "all")],
                       at=at, sig=signal.SIGTERM, wait=120, settle=2.0)
    _assert_clean(ending, within=5.0)


def test_a_worker_ignores_the_terminals_ctrl_c():
    """A pool worker leaves Ctrl-C to the command (which ends it): otherwise each worker
    prints its own KeyboardInterrupt traceback."""
    import multiprocessing

    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(1, initializer=interrupts.in_worker) as pool:
        assert pool.apply(signal.getsignal, (signal.SIGINT,)) == signal.SIG_IGN
        assert pool.apply(signal.getsignal, (signal.SIGTERM,)) == signal.SIG_DFL


def test_kill_descendants_ends_a_grandchild_in_a_session_of_its_own():
    """As a Jupyter kernel started by a notebook worker: killed though it leads a session."""
    import subprocess
    import time

    code = ("import subprocess, sys, time\n"
            "k = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'], "
            "start_new_session=True)\n"
            "print(k.pid, flush=True)\ntime.sleep(60)\n")
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    grandchild = int(child.stdout.readline())
    try:
        assert interrupts.kill_descendants(child.pid, include_root=True) >= 2
        child.wait(timeout=5)
        for _ in range(50):
            try:
                with open(f"/proc/{grandchild}/stat") as fh:
                    state = fh.read().rsplit(")", 1)[1].split()[0]
            except FileNotFoundError:
                break
            if state in ("Z", "X"):
                break
            time.sleep(0.1)
        else:
            raise AssertionError("the grandchild survived")
    finally:
        child.kill()
        child.wait()
        child.stdout.close()


def test_a_swallowed_interrupt_still_ends_the_command_in_time():
    """A library that catches KeyboardInterrupt and carries on (or a cleanup that blocks):
    the watchdog ends the command GRACE seconds after the signal, with the one line."""
    code = ("import time\nfrom jawlab import interrupts\n"
            "interrupts.install('jawlab', owned=True)\ninterrupts.running()\n"
            "print('ready', flush=True)\n"
            "while True:\n"
            "    try:\n        time.sleep(60)\n"
            "    except KeyboardInterrupt:\n        pass\n")
    ending = interrupt([sys.executable, "-c", code], at=1.0, sig=signal.SIGTERM, wait=30)
    _assert_clean(ending, within=interrupts.GRACE + 1.0)


@pytest.mark.slow
@pytest.mark.parametrize("at", [0.3, "kernel"])
def test_the_book_build_on_sigterm_ends_with_its_kernels(at, tmp_path):
    """`python -m jawlab.book build` (make book), in a copy of the book's sources."""
    from book_copy import copy_of_the_book

    root = copy_of_the_book(tmp_path / "project")
    ending = interrupt([sys.executable, "-m", "jawlab.book", "build", "--workers", "2"], at=at,
                       sig=signal.SIGTERM, cwd=str(root), wait=120, settle=2.0)
    assert ending.sent and ending.returncode == 130, ending.summary()
    assert ending.after == ["jawlab.book: interrupted"], ending.stderr
    assert ending.seconds <= 5.0 and not ending.survivors, ending.summary()


def test_a_resource_tracker_started_as_the_signal_arrives_gives_no_second_line():
    """A process pool's manager thread may be starting the resource tracker when the signal
    arrives: it has spawned the tracker but not yet recorded its PID, so the handler ends it
    with the other children, and the thread, recording the PID and finding it dead, warns
    "resource_tracker: process died unexpectedly" on stderr (seen once in six runs of the
    book build interrupted after 0.3 s on a loaded machine).  Here the thread's half-done
    start is made by hand: the tracker runs, its PID is hidden while the signal is handled,
    then restored and checked."""
    import subprocess

    code = """
import os, signal
from multiprocessing import resource_tracker
from jawlab import interrupts
interrupts.install("probe", owned=True)
interrupts.running()
tracker = resource_tracker._resource_tracker
tracker.ensure_running()
pid, tracker._pid = tracker._pid, None  # spawned, not yet on record
try:
    os.kill(os.getpid(), signal.SIGTERM)
except KeyboardInterrupt:
    pass
tracker._pid = pid  # now on record, and dead
tracker.ensure_running()
print("ended", flush=True)
os._exit(0)
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    assert proc.stdout.strip() == "ended", proc.stderr
    assert proc.stderr == ""


def _signal_self() -> None:
    import os

    os.kill(os.getpid(), signal.SIGINT)


def test_a_deferred_block_finishes_and_then_raises_the_interrupt():
    previous = interrupts.install("probe", owned=False)
    interrupts.running()
    steps = []
    try:
        with pytest.raises(KeyboardInterrupt):
            with interrupts.deferred():
                _signal_self()
                steps.append("after the signal")
            steps.append("after the block")  # never: the interrupt is raised as it ends
    finally:
        interrupts.restore(previous)
    assert steps == ["after the signal"]


def test_an_interrupt_while_the_store_packs_an_archive_is_only_the_interrupt(monkeypatch):
    """Interrupted while packing a chunk (`sensitivity oat --workers 2` once its first chunk
    was done), the command said "internal error: ValueError: Can't close the ZIP file while
    there is an open writing handle on it" and Python printed "Exception ignored in ZipFile"
    lines: the signal had broken into a member being written.  The packing now finishes,
    then the interrupt is raised."""
    import numpy as np

    from jawlab.experiments import store

    copied = []
    real = store.shutil.copyfileobj

    def copy(src, dst):
        _signal_self()
        copied.append(real(src, dst))

    monkeypatch.setattr(store.shutil, "copyfileobj", copy)
    previous = interrupts.install("probe", owned=False)
    interrupts.running()
    try:
        with pytest.raises(KeyboardInterrupt):
            store._npz_bytes({"a": np.zeros(3), "b": np.ones(2)})
    finally:
        interrupts.restore(previous)
    assert len(copied) == 2


def test_an_error_of_the_unwinding_after_a_signal_is_the_interrupt_line(monkeypatch, capsys):
    """A cleanup that fails while an interrupt unwinds the command is the interrupt (exit
    130, one line), not an internal error."""
    from jawlab import cli

    def command(args):
        try:
            _signal_self()
        except KeyboardInterrupt:
            raise ValueError("a cleanup failed on the half-done step") from None

    monkeypatch.setattr(cli, "cmd_peaks", command)
    assert cli.main(["peaks", "--teeth", "M1"]) == 130
    assert capsys.readouterr().err.strip().splitlines() == ["jawlab: interrupted"]
