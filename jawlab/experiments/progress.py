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


def tracked(bar, step: str, total: int):
    """``bar`` (a tqdm progress bar, shown or not) whose ``update`` also reports ``step``."""
    count = [0]
    update = bar.update

    def reporting_update(n: int = 1):
        count[0] += n
        report(step, count[0], total)
        return update(n)

    bar.update = reporting_update
    report(step, 0, total)
    return bar
