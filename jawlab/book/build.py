"""The book: execute the notebooks with papermill, then build them with Jupyter Book 1.x.

``python -m jawlab.book build`` (what ``make book`` runs)

1. copies the book's sources (``_config.yml``, ``_toc.yml``, ``references.bib``,
   ``book/``) into ``_build/executed/`` and executes every notebook of
   ``notebooks/`` there with papermill at its defaults (the committed notebooks
   are never written to).  Every notebook of a build shares one results store,
   ``_build/cache/`` (``$JAWLAB_CACHE`` in its kernel), emptied at the start of
   the build: a result one chapter computes, another reads.  Notebooks run
   ``workers`` at a time in dependency order (:data:`RUNS_AFTER`): the chapters
   that compute start first, the ones that summarise them (the scorecard, the
   discussion) only once the chapters whose results they read have finished;
2. runs ``jupyter-book build`` on that tree with ``-W -n --keep-going`` (any
   warning fails the build; myst-nb does not execute anything,
   ``execute_notebooks: off``), which writes ``_build/html/index.html``;
3. checks the HTML: no error output, no traceback, no stderr, nothing fetched
   from the network.

``jawlab notebook NAME -p KEY VALUE ... -o OUTDIR`` reruns one notebook (or

The pieces: :mod:`jawlab.book.sources` (the checkout's sources and their staged copies),
:mod:`jawlab.book.execute_notebooks` (papermill, the order, the progress lines),
:mod:`jawlab.book.notebook_params` (the notebooks' parameters) and
:mod:`jawlab.book.notebook_rerun` (``jawlab notebook``: a rerun with other parameters).
The notebooks themselves hand their numbers, figures and tables to the prose
through :mod:`jawlab.book.pages`.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from jawlab import interrupts
from jawlab.book import provenance
from jawlab.book.execute_notebooks import (
    CACHE_DIR,
    CACHE_ENV,
    ProgressPrinter,
    default_workers,
    execute_all,
    execute_notebook,
    print_timing,
)
from jawlab.book.sources import (
    NOTEBOOK_DIR,
    PROVENANCE_PAGE,
    copy_sources,
    notebook_names,
    project_root,
    stage_supplement,
)
from jawlab.book.supplement import archive_name, write_supplement
from jawlab.errors import BookError, UsageError


# ------------------------------------------------------------------ Jupyter Book
def jupyter_book(src: Path, path_output: Path, *, strict: bool, log: Path | None = None
                 ) -> tuple[Path, str]:
    """``jupyter-book build SRC --path-output OUT`` (fresh environment); returns the HTML
    folder (``OUT/_build/html``) and the build's output.  ``strict`` adds ``-W -n --keep-going``."""
    cmd = [sys.executable, "-c",
           "import sys; from jupyter_book.cli.main import main; sys.exit(main())",
           "build", str(src), "--path-output", str(path_output), "--all"]
    if strict:
        cmd += ["-W", "-n", "--keep-going"]
    env = dict(os.environ, PYDEVD_DISABLE_FILE_VALIDATION="1")
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    output = proc.stdout + proc.stderr
    if log is not None:
        log.write_text(output, "utf-8")
    html = path_output / "_build" / "html"
    if proc.returncode != 0:
        warnings = [ln for ln in output.splitlines() if "WARNING" in ln or "ERROR" in ln]
        detail = "\n".join(warnings[:20]) or output[-3000:]
        raise BookError(f"jupyter-book build failed (exit {proc.returncode}):\n{detail}")
    return html, output


_BAD_HTML = {
    "an error output": re.compile(r'class="[^"]*\boutput (?:traceback|error)\b'),
    "stderr output": re.compile(r'class="[^"]*\boutput stderr\b'),
    "a traceback": re.compile(r"Traceback \(most recent call last\)"),
    "a failed glue": re.compile(r"glue(?:_ref)?\]|Glue reference"),
    "a network script or style": re.compile(
        r'<(?:script|link)\b[^>]*(?:src|href)="(?:https?:)?//[^"]*"', re.IGNORECASE),
}


def check_html(html: Path) -> list[str]:
    """Problems a reader would see in the built pages (empty if none)."""
    problems = []
    if not (html / "index.html").is_file():
        return [f"{html}/index.html is missing"]
    for page in sorted(html.rglob("*.html")):
        if "_static" in page.parts:
            continue
        text = page.read_text("utf-8", errors="replace")
        for what, pattern in _BAD_HTML.items():
            if pattern.search(text):
                problems.append(f"{page.relative_to(html)} shows {what}")
    return problems


def _lock_build(build_dir: Path):
    """An exclusive lock on ``_build``, held while the returned file is open (use it in a
    ``with``; the process ending also releases it): a second ``make book`` in the same tree
    waits instead of deleting the first one's executed notebooks and results store."""
    import fcntl

    build_dir.mkdir(parents=True, exist_ok=True)
    fh = open(build_dir / ".build.lock", "w")  # kept open: it is the lock
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        print("jawlab.book: another build is running in this tree; waiting for it to finish",
              flush=True)
        fcntl.flock(fh, fcntl.LOCK_EX)
    return fh


def build_cache(root: Path) -> Path:
    """The results store every notebook of ``make book`` shares: ``_build/cache``."""
    return root / "_build" / CACHE_DIR


def build(root: Path, *, workers: int | None = None, execute: bool = True,
          keep_cache: bool = False) -> Path:
    """``make book``: execute every notebook at its defaults (sharing one results store,
    emptied first unless ``keep_cache``), build strictly, check the HTML."""
    with _lock_build(root / "_build"):
        return _build_locked(root, workers=workers, execute=execute, keep_cache=keep_cache)


def _build_locked(root: Path, *, workers: int | None, execute: bool, keep_cache: bool) -> Path:
    t0 = time.perf_counter()
    started = provenance.now()
    build_dir = root / "_build"
    staging = build_dir / "executed"
    facts_path = build_dir / "provenance.json"
    names = notebook_names(root)
    chapters = [n for n in names if n != PROVENANCE_PAGE]
    if execute:
        shutil.rmtree(staging, ignore_errors=True)
        if not keep_cache:
            shutil.rmtree(build_cache(root), ignore_errors=True)
    copy_sources(root, staging)
    if execute:
        env = {CACHE_ENV: str(build_cache(root).resolve())}
        jobs = [(root / NOTEBOOK_DIR / f"{n}.ipynb", staging / NOTEBOOK_DIR / f"{n}.ipynb", {})
                for n in chapters]
        with ProgressPrinter() as progress:
            seconds = execute_all(jobs, workers or default_workers(len(jobs)), env=env,
                                  report=print_timing, progress=progress)
        # The results are complete: record how they were made, then the page that says so.
        facts = provenance.collect(root, build_start=started, build_end=provenance.now(),
                                   chapters_seconds=seconds)
        provenance.write(facts_path, facts)
        if PROVENANCE_PAGE in names:
            src = root / NOTEBOOK_DIR / f"{PROVENANCE_PAGE}.ipynb"
            error, took = execute_notebook(
                src, staging / NOTEBOOK_DIR / src.name, {},
                {**env, provenance.PROVENANCE_ENV: str(facts_path.resolve())})
            print_timing(PROVENANCE_PAGE, took, error)
            if error:
                raise BookError(error)
        print(f"jawlab.book: executed {len(names)} notebooks into {staging.relative_to(root)}/ "
              f"in {time.perf_counter() - t0:.0f} s", flush=True)
    if not facts_path.is_file():
        raise BookError(f"{facts_path} is missing: build once without --no-execute")
    archive = write_supplement(root, staging, facts_path, build_dir / archive_name())
    stage_supplement(staging, archive)
    print(f"jawlab.book: wrote {archive.relative_to(root)} "
          f"({archive.stat().st_size / 1e6:.1f} MB)", flush=True)
    t1 = time.perf_counter()
    for stale in ("html", ".doctrees", "jupyter_execute"):
        shutil.rmtree(build_dir / stale, ignore_errors=True)
    html, _ = jupyter_book(staging, root, strict=True, log=build_dir / "jupyter-book.log")
    problems = check_html(html)
    if problems:
        raise BookError("the built book " + "; ".join(problems))
    print(f"jawlab.book: built {(html / 'index.html').relative_to(root)} in "
          f"{time.perf_counter() - t1:.0f} s (total {time.perf_counter() - t0:.0f} s)",
          flush=True)
    return html


# ------------------------------------------------------------------ command line
def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m jawlab.book",
                                     description="Build the jawlab book.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    p = sub.add_parser("build", help="execute the notebooks and build _build/html strictly")
    p.add_argument("--workers", type=int, default=None,
                   help="notebooks executed at once (default: one per core)")
    p.add_argument("--no-execute", action="store_true",
                   help="reuse _build/executed (only rebuild the pages)")
    p.add_argument("--keep-cache", action="store_true",
                   help="reuse the results in _build/cache instead of emptying it first "
                   "(faster; only safe if no jawlab code changed since they were computed)")
    p = sub.add_parser("check", help="check an existing _build/html for errors")
    args = parser.parse_args(argv)
    try:
        root = project_root()
        if args.command == "build":
            build(root, workers=args.workers, execute=not args.no_execute,
                  keep_cache=args.keep_cache)
        else:
            problems = check_html(root / "_build" / "html")
            if problems:
                raise BookError("; ".join(problems))
    except BookError as exc:
        print(f"jawlab.book: error: {exc}", file=sys.stderr)
        return 1
    except UsageError as exc:
        print(f"jawlab.book: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM: the kernels and workers end with it
        interrupts.kill_descendants()
        interrupts.say_interrupted("jawlab.book")
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
