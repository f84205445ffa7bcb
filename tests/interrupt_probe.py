"""Interrupt a jawlab command at a chosen moment and see how it ends.

:func:`interrupt` starts a command in a session of its own, sends it SIGINT (to its
process group, as a terminal's Ctrl-C does) or SIGTERM (to its PID, as ``kill`` does)
at a moment (seconds after the start, or once the command has reported progress), and
returns the exit status, the seconds from the signal to the exit, the lines on stderr
and the processes it started that are still alive a moment after it exited (its whole
tree is watched from /proc while it runs: a Jupyter kernel starts a session of its own,
so a scan by session alone would miss it).  Survivors are killed before returning.

Run as a script it prints one line per case, for the before/after table::

    python tests/interrupt_probe.py --jawlab .venv/bin/jawlab --case oat-static
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path


def _stat(pid: int) -> tuple[int, int, int, str] | None:
    """(ppid, session id, start time, state) of a live process, None if gone."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            text = fh.read().decode(errors="replace")
    except OSError:
        return None
    rest = text.rsplit(")", 1)[1].split()
    return int(rest[1]), int(rest[3]), int(rest[19]), rest[0]


def _pids() -> list[int]:
    return [int(p) for p in os.listdir("/proc") if p.isdigit()]


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(
            errors="replace").strip()[:160]
    except OSError:
        return "?"


class TreeWatch:
    """Every process descended from ``root`` (or in its session) while it runs."""

    def __init__(self, root: int, every: float = 0.05):
        self.root, self.every = root, every
        self.seen: dict[int, int] = {}  # pid: start time
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    def scan(self) -> None:
        table = {pid: s for pid in _pids() if (s := _stat(pid)) is not None}
        family = {self.root} | set(self.seen)
        grew = True
        while grew:
            grew = False
            for pid, (ppid, sid, start, _) in table.items():
                if pid not in family and (ppid in family or sid == self.root):
                    family.add(pid)
                    self.seen[pid] = start
                    grew = True

    def _loop(self) -> None:
        while not self._stop.is_set():
            self.scan()
            time.sleep(self.every)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join()

    def running(self, word: str) -> bool:
        """Whether a process whose command line holds ``word`` runs in the tree."""
        return any(word in _cmdline(pid) for pid in list(self.seen))

    def alive(self) -> dict[int, str]:
        out = {}
        for pid, start in self.seen.items():
            s = _stat(pid)
            if s is not None and s[2] == start and s[3] not in ("Z", "X"):
                out[pid] = _cmdline(pid)
        return out


@dataclass
class Ending:
    returncode: int | None
    seconds: float | None  # from the signal to the exit (None: did not exit in time)
    stderr: list[str]
    survivors: dict[int, str] = field(default_factory=dict)
    sent: bool = True  # False: the command ended before the moment came
    before: int = 0  # lines on stderr before the signal (progress lines, say)

    @property
    def after(self) -> list[str]:
        """The lines on stderr after the signal."""
        return self.stderr[self.before:]

    def summary(self) -> str:
        sec = "timeout" if self.seconds is None else f"{self.seconds:.2f} s"
        return (f"exit {self.returncode}, {sec}, {len(self.stderr)} stderr line(s) "
                f"({len(self.after)} after the signal), "
                f"{len(self.survivors)} survivor(s)"
                + ("" if self.sent else " (ended before the signal)")
                + (f": {list(self.survivors.values())}" if self.survivors else "")
                + (f"; stderr: {self.after[:3]}" if self.after else ""))


def _progressed(path: Path) -> bool:
    try:
        content = json.loads(path.read_text("utf-8"))
        return any(s["done"] >= 1 for s in content["steps"].values())
    except (OSError, ValueError, KeyError, TypeError):
        return False


def interrupt(cmd: list[str], *, at: float | str, sig: int = signal.SIGINT,
              env: dict | None = None, cwd: str | None = None, wait: float = 60.0,
              settle: float = 1.0, first_line: str | None = None) -> Ending:
    """Run ``cmd``; at ``at`` (seconds after the start, ``"progress"``: once it has
    reported its first case done through ``$JAWLAB_PROGRESS``, or ``"line"``: once a line
    on stderr contains ``first_line``, ``"kernel"``: once a Jupyter kernel runs in its tree)
    send ``sig``; wait up to ``wait`` s for the exit."""
    progress = Path(tempfile.mkdtemp(prefix="jawlab-probe-")) / "progress.json"
    full_env = {**os.environ, **(env or {}), "JAWLAB_PROGRESS": str(progress)}
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            env=full_env, cwd=cwd, start_new_session=True)
    watch = TreeWatch(proc.pid)
    lines: list[str] = []
    line_seen = threading.Event()

    def read() -> None:
        for raw in proc.stderr:
            line = raw.decode(errors="replace").rstrip("\n")
            lines.append(line)
            if first_line and first_line in line:
                line_seen.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    deadline = t0 + wait
    sent = False
    before = 0
    while proc.poll() is None and time.monotonic() < deadline:
        now = time.monotonic()
        due = (now - t0 >= at if isinstance(at, float | int) else
               _progressed(progress) if at == "progress" else
               watch.running("ipykernel") if at == "kernel" else line_seen.is_set())
        if due:
            before = sum(1 for ln in lines if ln.strip())
            watch.scan()
            if sig == signal.SIGINT:
                os.killpg(proc.pid, sig)  # a terminal's Ctrl-C reaches the whole group
            else:
                os.kill(proc.pid, sig)
            sent = True
            break
        time.sleep(0.02)
    t_sig = time.monotonic()
    try:
        proc.wait(timeout=max(0.1, deadline - t_sig) if sent else 1.0)
        seconds = time.monotonic() - t_sig if sent else None
    except subprocess.TimeoutExpired:
        seconds = None
    time.sleep(settle)  # a worker that outlives its parent does so for longer than this
    watch.stop()
    survivors = watch.alive()
    for pid in survivors:
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
    if proc.poll() is None:
        proc.kill()
        proc.wait()
    reader.join(timeout=5)
    proc.stderr.close()
    return Ending(proc.returncode, seconds, [ln for ln in lines if ln.strip()], survivors,
                  sent, before)


CASES = {
    # name: (arguments after `jawlab`, moments)
    "import": (["peaks", "--teeth", "M1"], [0.05, 0.2, 0.5]),
    "oat-static": (["sensitivity", "oat", "--solver", "static", "--workers", "2",
                    "--out", "{tmp}/oat", "--cache", "{tmp}/cache"], [1.0, 3.0, "progress"]),
    "sweep-static": (["sweep", "--solver", "static", "--workers", "2", "-o", "{tmp}/sweep",
                      "--cache", "{tmp}/cache"],
                     [1.0, 3.0, "progress"]),
    "sobol-kernel": (["sensitivity", "sobol", "--n", "4096", "--out", "{tmp}/sobol", "--cache",
                      "{tmp}/cache"], [3.0, "progress", 12.0]),
    "notebook-one": (["notebook", "peaks", "--no-html", "-o", "{tmp}/nb"], [1.0, "kernel", 8.0]),
    "notebook-all": (["notebook", "all", "--no-html", "-o", "{tmp}/nball"], [1.0, "kernel", 20.0]),
}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--jawlab", required=True, help="the jawlab console script")
    parser.add_argument("--case", action="append", choices=sorted(CASES))
    parser.add_argument("--cwd", default=None)
    parser.add_argument("--signals", default="INT,TERM")
    args = parser.parse_args()
    for case in args.case or sorted(CASES):
        words, moments = CASES[case]
        for name in args.signals.split(","):
            sig = getattr(signal, f"SIG{name}")
            for at in moments:
                with tempfile.TemporaryDirectory(prefix="jawlab-probe-") as tmp:
                    cmd = [args.jawlab, *(w.format(tmp=tmp) for w in words)]
                    ending = interrupt(cmd, at=at, sig=sig, cwd=args.cwd, wait=120)
                print(f"{case:13s} SIG{name:4s} at {at!s:8s}: {ending.summary()}", flush=True)


if __name__ == "__main__":
    main()
