"""How far a long computation has got, for whoever started it.

The book's build runs each chapter in a kernel of its own and cannot see inside it.  It
names a file in ``$JAWLAB_PROGRESS`` for each chapter; :func:`report` writes there the
step being computed, how many of its cases are done, and an estimate of the time left.
Outside a build (no variable set) :func:`report` does nothing, at the cost of one
dictionary look-up.

The file is JSON, rewritten atomically (write a sibling, then rename) at most once a
second per step, so that a reader never sees half of it and a fast loop never waits on
the disk: ``{"steps": {STEP: {"done", "total", "started", "updated", "seconds_left"}},
"last": STEP}`` (times: seconds since the epoch).  The build reads it
(:func:`jawlab.book.execute_notebooks.progress_line`; the book may not import this layer, so the
variable's name is declared there too, and a test checks that the two agree).
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

PROGRESS_ENV = "JAWLAB_PROGRESS"
#: Seconds between two writes of the file for the same step (the last case always writes).
MIN_INTERVAL = 1.0

_steps: dict[str, dict[str, Any]] = {}
_written: dict[str, float] = {}


def report(step: str, done: int, total: int) -> None:
    """``done`` of ``total`` cases of ``step`` are computed (call it as each one ends, and
    with ``done=0`` as the step starts: the estimate of the time left counts from then)."""
    path = os.environ.get(PROGRESS_ENV)
    if not path:
        return
    now = time.time()
    state = _steps.get(step)
    if state is None or done < state["done"] or done == 0:
        state = _steps[step] = {"done": 0, "total": int(total), "started": now}
    state.update(done=int(done), total=int(total), updated=now)
    elapsed = now - state["started"]
    state["seconds_left"] = (elapsed / done * (total - done)) if 0 < done <= total else None
    last = _written.get(step, 0.0)
    if now - last < MIN_INTERVAL and 0 < done < total:
        return
    _written[step] = now
    _write(Path(path), {"steps": _steps, "last": step})


def _write(path: Path, content: dict[str, Any]) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(json.dumps(content), "utf-8")
        os.replace(tmp, path)
    except OSError:  # progress is a courtesy: never fail a computation over it
        pass


#: Seconds between two progress lines where there is no terminal to draw a bar on
#: (:func:`plain_lines`); the first comes after as long, so a short run prints only its
#: result.
LINE_EVERY = 15.0


def plain_lines(step: str, total: int, *, every: float | None = None, stream=None,
                clock=time.monotonic, stop=lambda: False):
    """``line(done)``, to call as cases end: writes ``jawlab: STEP: DONE of TOTAL done,
    about N s left`` to ``stream`` (default the current stderr) at most every ``every``
    seconds, the first only once ``every`` seconds have passed, none once ``stop()`` is
    true (an interrupt: its one line is the last).  For a long run whose stderr is a log,
    a pipe or a notebook's cell, where tqdm's bar is not drawn (it draws on a terminal
    only): before, such a run said nothing until it ended, minutes later."""
    import sys

    every = LINE_EVERY if every is None else every
    started = clock()
    last = [started]

    def line(done: int) -> None:
        now = clock()
        if now - last[0] < every or done >= total or stop():
            return
        last[0] = now
        text = f"jawlab: {step}: {done} of {total} done"
        if done > 0:
            text += f", about {_duration((now - started) / done * (total - done))} left"
        try:
            print(text, file=stream if stream is not None else sys.stderr, flush=True)
        except (OSError, ValueError):  # a closed pipe: progress is a courtesy
            pass

    return line


def _duration(seconds: float) -> str:
    """``42 s``, ``7 min``, ``2.5 h``: a time left as a reader reads it."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 90 * 60:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def tracked(bar, step: str, total: int, line=None):
    """``bar`` (a tqdm progress bar, shown or not) whose ``update`` also reports ``step``
    (and calls ``line(done)``, a :func:`plain_lines` reporter, if given)."""
    count = [0]
    update = bar.update

    def reporting_update(n: int = 1):
        count[0] += n
        report(step, count[0], total)
        if line is not None:
            line(count[0])
        return update(n)

    bar.update = reporting_update
    report(step, 0, total)
    return bar
