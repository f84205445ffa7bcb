"""Local worker processes die with the process that started them, SIGKILL included."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")

TASK = '''
import os, time

def sleep_task(folder):
    open(os.path.join(folder, str(os.getpid())), "w").close()
    time.sleep(120)
'''

DRIVER = '''
import multiprocessing, sys
from jawlab.experiments import execute
import sleeper

method, guard, folder = sys.argv[1:]
if method == "forkserver":
    execute._mp_context = lambda: multiprocessing.get_context("forkserver")
if guard == "watchdog":
    execute._PR_SET_PDEATHSIG = 0  # prctl(0, ...) fails: only the portable watchdog is left
execute.LocalExecutor(2, quiet=True).run(sleeper.sleep_task, [folder, folder], lambda i, r: None)
'''


def _stat(pid: int) -> tuple[str, int] | None:
    """(state, ppid) of a process, or None if it is gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text.rsplit(")", 1)[1].split()
    return fields[0], int(fields[1])


def _descendants(root: int) -> set[int]:
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and (st := _stat(int(entry.name))) is not None:
            children.setdefault(st[1], []).append(int(entry.name))
    found, todo = set(), [root]
    while todo:
        for child in children.get(todo.pop(), []):
            if child not in found:
                found.add(child)
                todo.append(child)
    return found


def _alive(pid: int) -> bool:
    st = _stat(pid)
    return st is not None and st[0] not in ("Z", "X")  # a zombie has exited


@pytest.mark.parametrize("guard", ["pdeathsig", "watchdog"])
@pytest.mark.parametrize("method", ["fork", "forkserver"])
def test_workers_exit_when_the_driver_is_killed(tmp_path, method, guard):
    (tmp_path / "sleeper.py").write_text(TASK)
    started = tmp_path / "started"
    started.mkdir()
    env = {**os.environ,
           "PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")])}
    driver = subprocess.Popen([sys.executable, "-c", DRIVER, method, guard, str(started)],
                              env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    workers: set[int] = set()
    try:
        deadline = time.monotonic() + 120
        while len(workers) < 2:
            assert driver.poll() is None, "driver ended early"
            assert time.monotonic() < deadline, "workers never started"
            time.sleep(0.1)
            workers = {int(p.name) for p in started.iterdir()}
        family = _descendants(driver.pid)  # workers, and the fork server if any
        assert workers <= family
        driver.send_signal(signal.SIGKILL)  # and left unreaped (a zombie) while we watch
        deadline = time.monotonic() + 5
        while (alive := {p for p in family if _alive(p)}) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not alive, f"still running 5 s after the driver was killed: {sorted(alive)}"
    finally:
        if driver.poll() is None:
            driver.kill()
            driver.wait()
        for pid in workers | _descendants(driver.pid):
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
