"""``make book`` against its time before issue 19: a baseline and a candidate built in one run.

Run: ``.venv/bin/python benchmarks/book_budget.py [--baseline REF] [--candidate REF]
[--order baseline-first|candidate-first] [--repeat K] [--smoke]``, on a quiet machine.

Issue 19 asks for ``python -m jawlab.book build`` in at most 0.55x its time before the
issue, and the global chapter in at most 0.45x (issue 13's budget before it was 1.5x, against
``82dbb2a``).  ``--baseline`` defaults to ``ded3c6e``, the commit of main when issue 19 was
filed; ``--candidate`` defaults to ``HEAD`` of the repository this script lives in
(committed state only: uncommitted changes are not measured, and a note says so).

Each of the two is checked out into a temporary ``git worktree add --detach`` (removed
afterwards, also on Ctrl-C, SIGTERM or an error) and built there from scratch, one after
the other (alternating, ``--repeat`` times each, in the ``--order`` given):
``python -m jawlab.book build`` with this interpreter (``sys.executable``), the worktree as
working directory and ``PYTHONPATH``, an empty results store (``$JAWLAB_CACHE``, which
the build points at its own fresh ``_build/cache``), an empty numba cache
(``$NUMBA_CACHE_DIR``, so the compiled kernel is compiled in both builds, as in a fresh
checkout) and no dask scheduler (``$JAWLAB_SCHEDULER`` unset).  The worktree is new, so
its ``_build`` (executed notebooks, Sphinx doctrees, HTML) is too.

It prints, medians over the repeats:

* the wall seconds of each build, measured here around the whole command;
* each chapter's execution seconds side by side (from ``_build/provenance.json``'s
  ``chapters_seconds`` where the build writes it, else from its
  ``jawlab.book: executed NAME in N s`` lines, rounded to the second); a chapter present
  in one build only is shown as absent in the other;
* the execution phase (from the start until the build's ``executed N notebooks ...``
  line arrives: interpreter start, staging and every notebook, the provenance page
  included) and the rest, wall minus that phase: the supplement archive, Sphinx (the
  build's own ``built ... in S s`` figure beside it, whole seconds) and the HTML check;
* the CPU seconds (user + system) of each build and the processes it waited for, less
  sensitive than wall time to another process sharing the cores;
* the ratios candidate/baseline of the wall totals and of the global chapter, beside the
  issue's targets (0.55 and 0.45).

Nothing is asserted.  The machine's load average is printed before each build: another
process using the cores makes the ratio meaningless.  A build that fails prints its last
lines of output and the script exits 1 with one line.

``--smoke`` checks the machinery in seconds instead of minutes: in each worktree it
executes one small notebook (``--smoke-notebook``, default ``model``) through that tree's
own ``execute_all`` and timing lines, writes ``_build/provenance.json`` through its
provenance module where the tree has one, and skips Sphinx.  Its ratio means nothing.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BASELINE = "ded3c6e"  # main when issue 19 was filed
TARGET = 0.55  # issue 19's: the whole build at most 0.55x the baseline's
GLOBAL_TARGET = 0.45  # ... and the global chapter at most 0.45x
TAIL = 40  # lines of a failed build's output shown

EXECUTED = re.compile(r"^jawlab\.book: executed (\S+) in (\d+(?:\.\d+)?) s\s*$")
PHASE = re.compile(r"^jawlab\.book: executed \d+ notebooks into ")
BUILT = re.compile(r"^jawlab\.book: built \S+ in (\d+(?:\.\d+)?) s")

# Runs in the worktree in --smoke mode: one notebook through the tree's own build module
# (jawlab/book/build.py, or jawlab/book.py in older trees), printing the build's lines.
SMOKE = r"""
import importlib, sys, time
from pathlib import Path
import jawlab
try:
    b = importlib.import_module("jawlab.book.build")
except ImportError:
    b = importlib.import_module("jawlab.book")
name = sys.argv[1]
t0 = time.perf_counter()
root = b.project_root()
print("smoke: jawlab from", Path(jawlab.__file__).parent, flush=True)
staging = root / "_build" / "executed" / b.NOTEBOOK_DIR
started = getattr(b, "provenance", None) and b.provenance.now()
seconds = b.execute_all([(root / b.NOTEBOOK_DIR / f"{name}.ipynb", staging / f"{name}.ipynb", {})],
                        1, env={b.CACHE_ENV: str(b.build_cache(root).resolve())},
                        report=getattr(b, "print_timing", None) or b._print_timing)
if started:
    facts = b.provenance.collect(root, build_start=started, build_end=b.provenance.now(),
                                 chapters_seconds=seconds)
    b.provenance.write(root / "_build" / "provenance.json", facts)
print(f"jawlab.book: executed 1 notebooks into _build/executed/ in "
      f"{time.perf_counter() - t0:.0f} s", flush=True)
print("jawlab.book: built _build/html/index.html in 0 s (smoke: no pages)", flush=True)
"""


class Failed(Exception):
    """A build (or git) failed: the message is one line; the output was printed."""


@dataclass
class Build:
    label: str
    commit: str
    wall: float
    chapters: dict[str, float]
    source: str  # where the chapters' seconds came from
    phase: float | None  # s from the start until the build's execution-phase line arrived
    sphinx: float | None  # the build's own "built ... in S s"
    cpu: float  # user + system s of the build and the processes it waited for
    load: tuple[float, float]  # 1-minute load average as the build started and ended
    notes: list[str] = field(default_factory=list)


def git(*args: str, cwd: Path = REPO) -> str:
    proc = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise Failed(f"git {' '.join(args)}: {proc.stderr.strip().splitlines()[-1:]}")
    return proc.stdout.strip()


def resolve(ref: str) -> str:
    try:
        return git("rev-parse", "--verify", "--quiet", f"{ref}^{{commit}}")
    except Failed:
        raise Failed(f"{ref!r} is not a commit of {REPO}") from None


def run_build(label: str, commit: str, work: Path, smoke: bool, notebook: str) -> Build:
    """Check ``commit`` out into a fresh worktree under ``work``, build it, remove it."""
    tree = work / f"{label}-tree"
    cache = work / f"{label}-cache"
    numba = work / f"{label}-numba"
    cache.mkdir()
    numba.mkdir()
    git("worktree", "add", "--detach", str(tree), commit)
    try:
        env = dict(os.environ, PYTHONPATH=str(tree), JAWLAB_CACHE=str(cache),
                   NUMBA_CACHE_DIR=str(numba))
        env.pop("JAWLAB_SCHEDULER", None)
        where = subprocess.run([sys.executable, "-c", "import jawlab; print(jawlab.__file__)"],
                               cwd=tree, env=env, capture_output=True, text=True)
        imported = Path(where.stdout.strip()).resolve()
        if where.returncode != 0 or not imported.is_relative_to(tree.resolve()):
            print(where.stdout + where.stderr, file=sys.stderr)
            raise Failed(f"{label}: the worktree's jawlab is not the one imported "
                         f"({where.stdout.strip() or 'import failed'})")
        cmd = ([sys.executable, "-c", SMOKE, notebook] if smoke
               else [sys.executable, "-m", "jawlab.book", "build"])
        load = os.getloadavg()
        print(f"[{label} {commit[:10]}] building (load average "
              f"{', '.join(f'{x:.2f}' for x in load)}) ...", flush=True)
        lines, tail, phase = [], deque(maxlen=TAIL), None
        used = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, cwd=tree, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, start_new_session=True)
        try:
            for line in proc.stdout:
                tail.append(line.rstrip("\n"))
                if line.startswith(("jawlab.book:", "smoke:")):
                    lines.append(line.rstrip("\n"))
                    if phase is None and PHASE.match(line):
                        phase = time.perf_counter() - t0
                    print(f"  {line.rstrip()}", flush=True)
            rc = proc.wait()
        except BaseException:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait()
            raise
        wall = time.perf_counter() - t0
        now = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = now.ru_utime + now.ru_stime - used.ru_utime - used.ru_stime
        loads = (load[0], os.getloadavg()[0])
        if rc != 0:
            print(f"--- last {len(tail)} lines of the {label} build ({commit[:10]}) ---",
                  file=sys.stderr)
            print("\n".join(tail), file=sys.stderr)
            raise Failed(f"the {label} build ({commit[:10]}) failed with exit status {rc}")
        build = parse(label, commit, wall, phase, lines, tree / "_build" / "provenance.json")
        build.cpu, build.load = cpu, loads
        return build
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=REPO,
                       capture_output=True)
        subprocess.run(["git", "worktree", "prune"], cwd=REPO, capture_output=True)


def parse(label: str, commit: str, wall: float, phase: float | None, lines: list[str],
          facts: Path) -> Build:
    printed = {m[1]: float(m[2]) for m in map(EXECUTED.match, lines) if m}
    sphinx = next((float(m[1]) for m in map(BUILT.match, lines) if m), None)
    chapters, source = dict(printed), "printed lines (whole seconds)"
    if facts.is_file():
        recorded = json.loads(facts.read_text("utf-8")).get("chapters_seconds")
        if recorded:
            chapters = {**printed, **{k: float(v) for k, v in recorded.items()}}
            extra = sorted(set(printed) - set(recorded))
            source = "_build/provenance.json" + (
                f" (+ printed lines for {', '.join(extra)})" if extra else "")
    return Build(label, commit, wall, chapters, source, phase, sphinx, 0.0, (0.0, 0.0))


def median(values: list[float | None]) -> float | None:
    present = [v for v in values if v is not None]
    return statistics.median(present) if present else None


def fmt(value: float | None, width: int = 12) -> str:
    return f"{'—':>{width}}" if value is None else f"{value:>{width}.1f}"


def report(runs: dict[str, list[Build]]) -> None:
    base, cand = runs["baseline"], runs["candidate"]
    k = len(base)
    print()
    print(f"baseline  {base[0].commit[:10]}   candidate {cand[0].commit[:10]}   "
          f"({k} build{'s' if k > 1 else ''} each, medians)")
    print(f"chapter seconds from: baseline {base[0].source}; candidate {cand[0].source}")
    if k > 1:
        print("wall s per build:  baseline " + ", ".join(f"{b.wall:.1f}" for b in base)
              + "   candidate " + ", ".join(f"{b.wall:.1f}" for b in cand))
    head = f"{'':<28}{'baseline s':>12}{'candidate s':>12}{'ratio':>8}"
    print()
    print(head)
    print("-" * len(head))

    def row(name: str, b: float | None, c: float | None) -> None:
        ratio = f"{c / b:>8.2f}" if b and c is not None else f"{'':>8}"
        print(f"{name:<28}{fmt(b)}{fmt(c)}{ratio}")

    names = list(dict.fromkeys([*base[0].chapters, *cand[0].chapters]))
    for name in names:
        b = median([r.chapters.get(name) for r in base])
        c = median([r.chapters.get(name) for r in cand])
        label = name + (" (candidate only)" if b is None else
                        " (baseline only)" if c is None else "")
        row(f"  {label}", b, c)
    row("  sum of chapters", median([sum(r.chapters.values()) for r in base]),
        median([sum(r.chapters.values()) for r in cand]))
    b_phase, c_phase = median([r.phase for r in base]), median([r.phase for r in cand])
    row("execution phase", b_phase, c_phase)
    b_rest = median([r.wall - r.phase if r.phase is not None else None for r in base])
    c_rest = median([r.wall - r.phase if r.phase is not None else None for r in cand])
    row("render: wall - execution", b_rest, c_rest)
    row("  of which Sphinx (printed)", median([r.sphinx for r in base]),
        median([r.sphinx for r in cand]))
    b_wall, c_wall = median([r.wall for r in base]), median([r.wall for r in cand])
    row("wall total", b_wall, c_wall)
    row("CPU s (user + system)", median([r.cpu for r in base]), median([r.cpu for r in cand]))
    print()
    for name, builds in (("baseline", base), ("candidate", cand)):
        print(f"1-minute load average, {name} builds (start -> end): "
              + ", ".join(f"{a:.1f} -> {b:.1f}" for a, b in (r.load for r in builds)))
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    if max(r.load[0] for r in base + cand) > 1.5 * cores:
        print(f"note: a build started with the load well above the {cores} cores: the machine "
              "was not quiet, and the wall ratio carries that (the CPU row less so)")
    print()
    print(f"candidate / baseline, wall total: {c_wall / b_wall:.2f}  "
          f"(issue 19's target: at most {TARGET})")
    b_global = median([r.chapters.get("global") for r in base])
    c_global = median([r.chapters.get("global") for r in cand])
    if b_global and c_global is not None:
        print(f"candidate / baseline, global chapter: {c_global / b_global:.2f}  "
              f"(issue 19's target: at most {GLOBAL_TARGET})")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default=BASELINE,
                        help=f"the ref before issue 19 (default: {BASELINE}, main when it "
                        "was filed; issue 13's was 82dbb2a)")
    parser.add_argument("--candidate", default="HEAD",
                        help="the ref measured against it (default: HEAD of this repository)")
    parser.add_argument("--order", choices=("baseline-first", "candidate-first"),
                        default="baseline-first", help="which builds first in each pair")
    parser.add_argument("--repeat", type=int, default=1, metavar="K",
                        help="builds of each, alternating (default: 1); medians reported")
    parser.add_argument("--smoke", action="store_true",
                        help="execute one notebook per tree instead of the whole book "
                        "(checks the machinery; the ratio means nothing)")
    parser.add_argument("--smoke-notebook", default="model", metavar="NAME",
                        help="the notebook --smoke executes (default: model)")
    args = parser.parse_args()
    if args.repeat < 1:
        parser.error("--repeat must be at least 1")

    def terminate(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, terminate)
    try:
        refs = {"baseline": resolve(args.baseline), "candidate": resolve(args.candidate)}
        if args.candidate == "HEAD" and git("status", "--porcelain", "--untracked-files=no"):
            print("note: uncommitted changes in this tree are not measured (HEAD is)")
        order = ["baseline", "candidate"]
        if args.order == "candidate-first":
            order.reverse()
        runs: dict[str, list[Build]] = {"baseline": [], "candidate": []}
        with tempfile.TemporaryDirectory(prefix="jawlab-book-budget-") as tmp:
            for i in range(args.repeat):
                for label in order:
                    work = Path(tmp) / f"{i}"
                    work.mkdir(exist_ok=True)
                    runs[label].append(run_build(label, refs[label], work, args.smoke,
                                                 args.smoke_notebook))
                    print(f"[{label}] wall {runs[label][-1].wall:.1f} s", flush=True)
        report(runs)
        if args.smoke:
            print("(--smoke: one notebook per tree and no Sphinx; the ratio means nothing)")
    except Failed as exc:
        print(f"book_budget: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("book_budget: interrupted; temporary worktrees removed", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
