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
``all`` of them, i.e. the whole book) with other parameters into OUTDIR:
``OUTDIR/NAME.ipynb`` (executed), ``OUTDIR/tables/*.csv`` and the HTML pages in
``OUTDIR/html/``; its results store is ``OUTDIR/cache/`` (kept, so a rerun into the same
folder resumes) unless ``$JAWLAB_CACHE`` names another.  Bad input (an unknown notebook or
parameter name, a parameter value jawlab rejects, a ``--baseline`` that is not a default
build's or rerun's) exits with status 2 and one line.  A rerun that changes any input is an
edition of its own (:mod:`jawlab.book.rerun`): each of its pages opens with a banner naming
what changed, the pages with headline numbers end with them beside the paper's parameters'
(:mod:`jawlab.book.headline`), ``OUTDIR/provenance.json`` records the inputs, and a
whole-book rerun's supplement is named by a hash of them.

While chapters execute, both print a line per running chapter every
:data:`PROGRESS_EVERY` seconds (:class:`ProgressPrinter`: the step, cases done of total and
the time left, as each kernel reports them through ``jawlab.experiments.progress``), and a
closing line with each chapter's seconds.

The notebooks themselves hand their numbers, figures and tables to the prose
through :mod:`jawlab.book.pages`.
"""

from __future__ import annotations

import argparse
import ast
import io
import os
import re
import shutil
import subprocess
import sys
import threading
import time
import tokenize
from collections.abc import Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from jawlab.book import headline, provenance
from jawlab.book import rerun as edition
from jawlab.book.pages import (
    TABLE_DIR,  # the CSVs the notebooks write, next to each executed notebook
)
from jawlab.book.supplement import MODEL_DIR, archive_name, write_supplement
from jawlab.errors import BookError, UsageError
from jawlab.outputs import check_out_dir, make_out_dir

NOTEBOOK_DIR = "notebooks"
BOOK_FILES = ("_config.yml", "_toc.yml", "references.bib", "CITATION.cff")
BOOK_DIRS = ("book", "_static")
REFERENCES_PAGE = "book/references"  # the page holding the bibliography
#: Every notebook's parameters cell defines at least these (papermill's ``parameters`` tag).
COMMON_PARAMETERS = ("params_file", "overrides", "tooth", "solver", "workers", "scheduler")
#: s, per notebook cell: only against a hang.  The longest cell (the global chapter's
#: analyses) takes about four minutes on a quiet 2-core machine and can take four times
#: that on a busy one; 900 s was hit there.
CELL_TIMEOUT = 3600
#: The page reporting how the book was built: it runs last, once the others' times are known.
PROVENANCE_PAGE = "provenance"
#: Written in the book's sources where the supplement archive is linked; the staged copies
#: name the archive of this version (jawlab.book.supplement.archive_name).
SUPPLEMENT_MARKER = "jawlab-VERSION-supplement.zip"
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


def _usage_error(message: str) -> Exception:
    return UsageError(message)


# ------------------------------------------------------------------ the project
def project_root(start: Path | None = None) -> Path:
    """The source tree holding ``_toc.yml`` and ``notebooks/``: the current directory or
    one of its parents, else the checkout jawlab is installed from (editable install)."""
    candidates = []
    here = (start or Path.cwd()).resolve()
    candidates += [here, *here.parents]
    candidates.append(Path(__file__).resolve().parents[2])
    for c in candidates:
        if (c / "_toc.yml").is_file() and (c / NOTEBOOK_DIR).is_dir():
            return c
    raise _usage_error(
        "cannot find the book's sources (_toc.yml and notebooks/); run from a jawlab checkout"
    )


def notebook_names(root: Path) -> list[str]:
    """Names of the book's notebooks (``notebooks/NAME.ipynb``)."""
    return sorted(p.stem for p in (root / NOTEBOOK_DIR).glob("*.ipynb"))


@dataclass(frozen=True)
class Parameter:
    name: str
    default: Any
    help: str


def notebook_parameters(path: Path) -> dict[str, Parameter]:
    """The assignments of the notebook's cell tagged ``parameters``, with their literal
    defaults and the trailing comment of each line as help."""
    import nbformat

    nb = nbformat.read(path, as_version=4)
    cell = next((c for c in nb.cells if c.cell_type == "code"
                 and "parameters" in c.get("metadata", {}).get("tags", [])), None)
    if cell is None:
        raise BookError(f"{path}: no cell tagged 'parameters'")
    source = cell.source
    comments = {}
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT:
            comments[tok.start[0]] = tok.string.lstrip("#").strip()
    out = {}
    for node in ast.parse(source).body:
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(
                node.targets[0], ast.Name):
            name = node.targets[0].id
            try:
                default = ast.literal_eval(node.value)
            except ValueError as exc:
                raise BookError(f"{path}: parameter {name} is not a literal") from exc
            out[name] = Parameter(name, default, comments.get(node.lineno, ""))
    return out


# ------------------------------------------------------------------ parameters
def coerce_value(param: Parameter, text: str) -> Any:
    """A ``-p KEY VALUE`` string as the type of the parameter's default.

    Lists take one item per ``-p`` (so ``-p overrides tmj.stiffness=5e4`` may be repeated);
    a default of ``None`` takes a Python literal if the text is one, else the text.
    """
    default = param.default
    if isinstance(default, bool):
        if text.lower() in {"true", "1", "yes"}:
            return True
        if text.lower() in {"false", "0", "no"}:
            return False
        raise _usage_error(f"-p {param.name}: expected true or false, got {text!r}")
    if isinstance(default, int | float):
        try:
            return type(default)(text) if isinstance(default, float) else int(text)
        except ValueError:
            raise _usage_error(
                f"-p {param.name}: expected {type(default).__name__}, got {text!r}") from None
    if isinstance(default, str):
        return text
    if text == "None":
        return None
    try:
        value = ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text
    return value if isinstance(value, int | float | bool | str) else text


def collect_parameters(
    declared: Mapping[str, Parameter],
    pairs: Sequence[Sequence[str]] = (),
    *,
    params_file: str | None = None,
    sets: Sequence[str] = (),
) -> dict[str, Any]:
    """Parameter values from ``-p KEY VALUE`` pairs, ``--params`` and ``--set``.

    Only parameters that differ from the notebook's defaults are returned (papermill
    injects exactly those).  Unknown names are usage errors.
    """
    values: dict[str, Any] = {}
    for key, text in pairs:
        if key not in declared:
            known = ", ".join(declared)
            raise _usage_error(f"-p {key}: unknown parameter (known: {known})")
        param = declared[key]
        if isinstance(param.default, list):
            values.setdefault(key, list(param.default)).append(text)
        else:
            values[key] = coerce_value(param, text)
    if params_file is not None:
        values["params_file"] = params_file
    if sets:
        values["overrides"] = [*values.get("overrides", declared["overrides"].default), *sets]
    if values.get("params_file") is not None:
        # The kernel runs in the output folder: make a relative path absolute here.
        values["params_file"] = str(Path(values["params_file"]).expanduser().resolve())
    return values


def check_values(values: Mapping[str, Any], defaults: Mapping[str, Parameter],
                 solvers: Sequence[str]) -> None:
    """Reject, before any kernel starts, values that jawlab itself would reject;
    ``solvers``: the registered solvers' names (the command line passes them)."""
    from jawlab.model.params import load_params

    def value(name: str) -> Any:
        return values[name] if name in values else defaults[name].default

    params = load_params(value("params_file"), value("overrides"))  # ParameterError -> exit 2
    params.tooth(value("tooth"))
    if value("solver") not in solvers:
        raise _usage_error(f"-p solver: {value('solver')!r} is not one of {', '.join(solvers)}")
    workers = value("workers")
    if workers is not None and (not isinstance(workers, int) or isinstance(workers, bool)
                                or workers < 1):
        raise _usage_error(f"-p workers: expected a positive integer or None, got {workers!r}")


# ------------------------------------------------------------------ execution
def _kernel_environment() -> None:
    """Kernels started from here run this interpreter (the venv's), quietly."""
    share = str(Path(sys.prefix) / "share" / "jupyter")
    paths = os.environ.get("JUPYTER_PATH", "")
    if share not in paths.split(os.pathsep):
        os.environ["JUPYTER_PATH"] = os.pathsep.join(p for p in (share, paths) if p)
    os.environ.setdefault("PYDEVD_DISABLE_FILE_VALIDATION", "1")  # debugpy's frozen-module note
    os.environ["MPLBACKEND"] = "module://matplotlib_inline.backend_inline"


def execute_notebook(src: Path, dst: Path, parameters: Mapping[str, Any] | None = None,
                     env: Mapping[str, str] | None = None) -> tuple[str | None, float]:
    """Execute ``src`` into ``dst`` (cwd: dst's folder), with ``env`` added to the kernel's
    environment.  Returns (None on success, else one line; seconds taken)."""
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
    t0 = time.perf_counter()
    try:
        papermill.execute_notebook(
            str(src), str(dst), parameters=dict(parameters or {}), cwd=str(dst.parent),
            kernel_name="python3", progress_bar=False, log_output=False,
            request_save_on_cell_execute=False, execution_timeout=CELL_TIMEOUT,
            # The kernel's own log (e.g. ipykernel's note on local TCP sockets) is noise here.
            extra_arguments=["--IPKernelApp.log_level=CRITICAL"],
        )
    except PapermillExecutionError as exc:
        error = f"{src.stem}: cell {exc.exec_count} raised {exc.ename}: {exc.evalue} (see {dst})"
        return error, time.perf_counter() - t0
    except CellTimeoutError:
        return (f"{src.stem}: a cell ran longer than {CELL_TIMEOUT} s (a busy or slow machine, "
                "or sizes too large for it: rerun when it is quieter, or with smaller sizes, "
                f"e.g. -p sobol_n 256; see {dst})"), time.perf_counter() - t0
    except DeadKernelError:
        return (f"{src.stem}: the notebook's kernel died (out of memory, or killed); see "
                f"{dst}"), time.perf_counter() - t0
    finally:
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
                progress: ProgressPrinter | None = None) -> dict[str, float]:
    """Execute notebooks, ``workers`` at a time, each starting only once the notebooks it
    runs after (``after``, default :data:`RUNS_AFTER`; names are the executed files' stems)
    have finished.  ``env`` is added to every kernel's environment; ``report(name, seconds,
    error)`` is called as each one ends; ``progress`` prints how each is getting on.
    Returns the seconds each took; raises
    :class:`BookError` listing the failures (a notebook whose dependency failed still runs:
    it computes what the store lacks)."""
    from jawlab.book.build import execute_notebook  # by its importable name, also under ``-m``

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
            finished(name, execute_notebook(*by_name[name], env_of(name)))
    else:
        done: set[str] = set()
        with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
            running: dict = {}
            waiting = list(order)
            while waiting or running:
                for name in [n for n in waiting if needs[n] <= done][: workers - len(running)]:
                    waiting.remove(name)
                    running[pool.submit(execute_notebook, *by_name[name], env_of(name))] = name
                complete, _ = wait(running, return_when=FIRST_COMPLETED)
                for future in complete:
                    name = running.pop(future)
                    finished(name, future.result())
                    done.add(name)
    if errors:
        raise BookError("; ".join(errors))
    return seconds


def _print_timing(name: str, seconds: float, error: str | None, *, prefix: str = "jawlab.book",
                  stream=None) -> None:
    print(f"{prefix}: {'FAILED' if error else 'executed'} {name} in {seconds:.0f} s",
          file=stream or sys.stdout, flush=True)


def default_workers(n: int) -> int:
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    return max(1, min(n, cores))


# ------------------------------------------------------------------ Jupyter Book
def _copy_sources(root: Path, staging: Path) -> None:
    staging.mkdir(parents=True, exist_ok=True)
    for name in BOOK_FILES:
        shutil.copy2(root / name, staging / name)
    for name in BOOK_DIRS:
        shutil.copytree(root / name, staging / name, dirs_exist_ok=True)
    _stage_repository(root, staging)


def _stage_repository(root: Path, staging: Path) -> None:
    """With a public address set (``repository.url`` in ``_config.yml``), the staged
    configuration shows the repository button; without one, none."""
    import yaml

    from jawlab.book.provenance import repository_url

    url = repository_url(root)
    if not url:
        return
    config = yaml.safe_load((staging / "_config.yml").read_text("utf-8"))
    config.setdefault("html", {})["use_repository_button"] = True
    theme = config.setdefault("sphinx", {}).setdefault("config", {}).setdefault(
        "html_theme_options", {})
    theme["use_repository_button"] = True
    theme["repository_url"] = url
    config.setdefault("parse", {}).setdefault("myst_substitutions", {})["get_the_code"] = (
        f"The project's public repository is <{url}>; the supplement archive holds the same "
        "source as committed.")
    (staging / "_config.yml").write_text(yaml.safe_dump(config, sort_keys=False), "utf-8")


def _stage_supplement(staging: Path, archive: Path) -> None:
    """Put the archive where the staged pages link it, under its versioned name."""
    shutil.copy2(archive, staging / "book" / archive.name)
    for page in (staging / "book").glob("*.md"):
        text = page.read_text("utf-8")
        if SUPPLEMENT_MARKER in text:
            page.write_text(text.replace(SUPPLEMENT_MARKER, archive.name), "utf-8")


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
    _copy_sources(root, staging)
    if execute:
        env = {CACHE_ENV: str(build_cache(root).resolve())}
        jobs = [(root / NOTEBOOK_DIR / f"{n}.ipynb", staging / NOTEBOOK_DIR / f"{n}.ipynb", {})
                for n in chapters]
        with ProgressPrinter() as progress:
            seconds = execute_all(jobs, workers or default_workers(len(jobs)), env=env,
                                  report=_print_timing, progress=progress)
        # The results are complete: record how they were made, then the page that says so.
        facts = provenance.collect(root, build_start=started, build_end=provenance.now(),
                                   chapters_seconds=seconds)
        provenance.write(facts_path, facts)
        if PROVENANCE_PAGE in names:
            src = root / NOTEBOOK_DIR / f"{PROVENANCE_PAGE}.ipynb"
            error, took = execute_notebook(
                src, staging / NOTEBOOK_DIR / src.name, {},
                {**env, provenance.PROVENANCE_ENV: str(facts_path.resolve())})
            _print_timing(PROVENANCE_PAGE, took, error)
            if error:
                raise BookError(error)
        print(f"jawlab.book: executed {len(names)} notebooks into {staging.relative_to(root)}/ "
              f"in {time.perf_counter() - t0:.0f} s", flush=True)
    if not facts_path.is_file():
        raise BookError(f"{facts_path} is missing: build once without --no-execute")
    archive = write_supplement(root, staging, facts_path, build_dir / archive_name())
    _stage_supplement(staging, archive)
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


def _rerun_config(root: Path, staging: Path, label: str, *, whole_book: bool) -> None:
    import yaml

    config = yaml.safe_load((root / "_config.yml").read_text("utf-8"))
    config["title"] = f"{config.get('title', 'jawlab')} — rerun: {label}"
    if not whole_book:
        # Links to the pages a one-page rerun leaves out are plain text already
        # (jawlab.book.rerun.unlink_missing); this keeps any other such link quiet.
        sphinx = config.setdefault("sphinx", {}).setdefault("config", {})
        sphinx["suppress_warnings"] = [*sphinx.get("suppress_warnings", ["myst.domains"]),
                                       "ref.doc"]
    (staging / "_config.yml").write_text(yaml.safe_dump(config, sort_keys=False), "utf-8")


def _toc_pages(toc: Path) -> list[str]:
    """Every page of a ``_toc.yml`` (paths from the book's root, no suffix)."""
    import yaml

    found: list[str] = []

    def walk(node: Any) -> None:
        if isinstance(node, dict):
            for key in ("root", "file"):
                if isinstance(node.get(key), str):
                    found.append(str(Path(node[key]).with_suffix("")))
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for value in node:
                walk(value)

    walk(yaml.safe_load(toc.read_text("utf-8")))
    return found


def page_titles(root: Path) -> dict[str, str]:
    """Each page of the book by its path (``notebooks/peaks``, ``book/rerun``): its title."""
    out = {}
    for page in _toc_pages(root / "_toc.yml"):
        for suffix in (".md", ".ipynb"):
            source = root / f"{page}{suffix}"
            if source.is_file():
                title = edition.page_title(source)
                if title:
                    out[page] = title
    return out


#: Written into the cite page of a whole-book rerun, under its banner.
CITE_RERUN = ("This book is a rerun of jawlab {version} with the inputs above: cite it as "
              "such, with its supplement archive `{archive}`, whose `provenance.json` records "
              "them.")
#: Appended to the intro of a whole-book rerun: every page's side-by-side table, glued
#: by the provenance page (which runs last).
INTRO_SIDE_BY_SIDE = f"""({edition.INTRO_LABEL})=
## This rerun beside the paper's parameters

Each page's headline numbers, in this rerun and with the paper's parameters, as every
page shows its own at its end; the difference is this rerun's minus the paper's. Pages
whose values with the paper's parameters were not computed (they cost as much as the page;
`--baseline DIR` reads them from a default build): {{glue:text}}`/notebooks/{PROVENANCE_PAGE}.ipynb::rerun_not_computed:s`.
Their rerun values are on the pages, and in the table's download.

```{{glue}} rerun_side_by_side
:doc: ../notebooks/{PROVENANCE_PAGE}.ipynb
```

{{download}}`Download as CSV <../notebooks/tables/{headline.GATHERED_TABLE}>`
"""


def rerun(root: Path, names: Sequence[str], values: Mapping[str, Mapping[str, Any]],
          outdir: Path, *, html: bool = True, label: str = "",
          record: Mapping[str, Any] | None = None, baseline: Path | None = None,
          command: str | None = None) -> Path | None:
    """Execute ``names`` with per-notebook ``values`` into ``outdir`` (in dependency order,
    sharing the results store ``outdir/cache`` or ``$JAWLAB_CACHE``); then (``html``) build
    their pages into ``outdir/html`` (from sources staged in ``outdir/.pages``, kept so that
    the paths in ``outdir/jupyter-book.log`` exist).  The committed notebooks and ``_build``
    are untouched.

    ``record`` (:func:`jawlab.book.rerun.inputs_record`): what differs from the paper's
    inputs.  When something does, every page opens with a banner naming it, the pages with
    headline numbers (:data:`jawlab.book.headline.PAGES`) end with them beside the paper's
    parameters' (computed where cheap, else read from ``baseline``, the tables folder of a
    default build or rerun), and ``outdir/provenance.json`` records it (its ``"rerun"``).
    """
    make_out_dir(outdir, "-o")
    record = dict(record or edition.inputs_record({}, {}))
    changed = edition.is_changed(record)
    whole_book = set(names) == set(notebook_names(root))
    present = None if whole_book else {f"{NOTEBOOK_DIR}/{n}" for n in names} | {
        REFERENCES_PAGE}
    titles = page_titles(root)
    sources = outdir / ".sources"  # the notebooks as this rerun executes them
    shutil.rmtree(sources, ignore_errors=True)
    jobs = []
    for n in names:
        dst = outdir / f"{n}.ipynb"
        if dst.resolve().parent == (root / NOTEBOOK_DIR).resolve():
            raise _usage_error(f"-o {outdir}: would overwrite the committed notebooks")
        tail = []
        if changed and n in headline.PAGES:
            tail = headline.side_by_side_cells(
                n, baseline=None if baseline is None else str(baseline),
                compute=headline.CHEAP_BASELINES.get(n, ""))
        link = (f"{{ref}}`at the end of this page <{edition.SIDE_BY_SIDE_LABEL.format(page=n)}>`"
                if tail else None)
        banner = edition.banner_text(record, n, side_by_side=link) if changed else None
        src = edition.prepare_notebook(root / NOTEBOOK_DIR / f"{n}.ipynb",
                                       sources / f"{n}.ipynb", banner=banner,
                                       page=f"{NOTEBOOK_DIR}/{n}", present=present,
                                       titles=titles, tail=tail)
        jobs.append((src, dst, values[n]))
    cache = os.environ.get(CACHE_ENV) or str((outdir / CACHE_DIR).resolve())
    env = {CACHE_ENV: cache}
    started = provenance.now()
    chapters = [j for j in jobs if j[1].stem != PROVENANCE_PAGE]
    timing = {"prefix": "jawlab", "stream": sys.stderr}
    with ProgressPrinter("jawlab", sys.stderr) as progress:
        seconds = execute_all(chapters, default_workers(len(chapters)) if chapters else 1,
                              env=env, progress=progress,
                              report=lambda *a: _print_timing(*a, **timing)) if chapters else {}
    # What made the results, the rerun's inputs included; then the page that says so.
    facts = provenance.collect(root, build_start=started, build_end=provenance.now(),
                               chapters_seconds=seconds, rerun=record)
    if command:
        facts["rebuild_command"] = command
    facts_path = provenance.write(outdir / "provenance.json", facts)
    for src, dst, params in jobs:
        if dst.stem == PROVENANCE_PAGE:
            error, took = execute_notebook(
                src, dst, params, {**env, provenance.PROVENANCE_ENV: str(facts_path.resolve())})
            _print_timing(PROVENANCE_PAGE, took, error, **timing)
            if error:
                raise BookError(error)
    if not html:
        return None
    work = outdir / ".pages"
    shutil.rmtree(work, ignore_errors=True)
    # The staged sources and the Sphinx build stay in OUTDIR/.pages.
    staging = work / "src"
    _copy_sources(root, staging)
    _rerun_config(root, staging, label or ", ".join(names), whole_book=whole_book)
    if not whole_book:
        # The notebook(s), and the bibliography their citations point to.
        chapters_toc = [f"{NOTEBOOK_DIR}/{n}" for n in names[1:]] + [REFERENCES_PAGE]
        (staging / "_toc.yml").write_text(
            f"format: jb-book\nroot: {NOTEBOOK_DIR}/{names[0]}\nchapters:\n"
            + "".join(f"  - file: {c}\n" for c in chapters_toc), "utf-8")
    nb_dir = staging / NOTEBOOK_DIR
    nb_dir.mkdir(parents=True, exist_ok=True)
    for _, dst, _ in jobs:
        shutil.copy2(dst, nb_dir / dst.name)
    for folder in (TABLE_DIR, MODEL_DIR):  # what the pages offer for download
        if (outdir / folder).is_dir():
            shutil.copytree(outdir / folder, nb_dir / folder, dirs_exist_ok=True)
    archive = None
    if whole_book:  # the whole book rerun: its own supplement archive, linked as in a build
        archive = archive_name(rerun=edition.record_hash(record) if changed else None)
    _stage_rerun_pages(staging, record if changed else None, present=present, titles=titles,
                       archive=archive)
    if archive is not None:
        _stage_supplement(staging, write_supplement(root, staging, facts_path, outdir / archive))
    built, output = jupyter_book(staging, work, strict=False,
                                 log=outdir / "jupyter-book.log")
    target = outdir / "html"
    shutil.rmtree(target, ignore_errors=True)
    shutil.move(built, target)  # the pages; the sources the log names stay in .pages
    log = outdir / "jupyter-book.log"
    text = log.read_text("utf-8")
    # Sphinx names the output folder absolutely or relative to the working directory.
    for where in {str(built), os.path.relpath(built)}:
        text = text.replace(where, str(target))
    log.write_text(text, "utf-8")
    warnings = sum("WARNING" in line for line in output.splitlines())
    if warnings:
        print(f"jawlab: {warnings} warning(s) while building the pages; see "
              f"{outdir / 'jupyter-book.log'}", file=sys.stderr)
    return target


def _stage_rerun_pages(staging: Path, record: Mapping[str, Any] | None, *,
                       present: set[str] | None, titles: Mapping[str, str],
                       archive: str | None) -> None:
    """The staged markdown pages of a rerun: the banner under each title (``record`` None:
    nothing changed, none), the intro's gathered side-by-side table and the cite page's
    note (a whole-book rerun), and links to pages left out as plain text (``present``)."""
    from jawlab import __version__

    for page in sorted((staging / "book").glob("*.md")):
        name = f"book/{page.stem}"
        if present is not None and name not in present:
            continue
        extra = append = ""
        if record is not None and name == "book/cite" and archive:
            extra = CITE_RERUN.format(version=__version__, archive=archive)
        if record is not None and name == "book/intro" and present is None:
            append = INTRO_SIDE_BY_SIDE
        banner = None if record is None else edition.banner_text(
            record, extra=extra, side_by_side=(
                f"{{ref}}`on the introduction <{edition.INTRO_LABEL}>`" if present is None
                else None))
        edition.prepare_markdown(page, banner=banner, page=name, present=present,
                                 titles=titles, append=append)


# ------------------------------------------------------------------ command line
def add_notebook_command(sub: argparse._SubParsersAction, solvers: Sequence[str]) -> None:
    """Register ``jawlab notebook`` (called by :func:`jawlab.cli.build_parser`, which passes
    the registered solvers' names for the ``solver`` parameter's check)."""
    p = sub.add_parser(
        "notebook",
        help="rerun one of the book's notebooks (or 'all') with other parameters",
        description="Execute a notebook of the book with other parameters into OUTDIR "
        "(OUTDIR/NAME.ipynb, OUTDIR/tables/*.csv, OUTDIR/html/), leaving the committed "
        "book untouched.  Example: jawlab notebook peaks -p tooth P4 "
        "-p overrides tmj.stiffness=5e4 -o out/peaks-P4",
    )
    p.add_argument("name", metavar="NAME", help="notebook name (e.g. peaks) or 'all'")
    p.add_argument("-p", "--parameter", dest="pairs", nargs=2, action="append", default=[],
                   metavar=("KEY", "VALUE"),
                   help="set a notebook parameter (repeatable; list parameters such as "
                   "overrides take one item per -p)")
    p.add_argument("--params", metavar="FILE",
                   help="TOML parameter file, sets params_file (default: none)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="one model parameter override, appended to overrides (repeatable)")
    p.add_argument("-o", "--output", default="out", metavar="OUTDIR",
                   help="output folder (default: out)")
    p.add_argument("--no-html", action="store_true", help="only execute, skip the HTML pages")
    p.add_argument("--baseline", metavar="DIR",
                   help="where to read the paper's parameters' values shown beside this "
                   "rerun's, for the pages where computing them costs as much as the page: "
                   "_build/executed of make book, or the folder of a rerun with the paper's "
                   "parameters (default: computed only where cheap)")
    p.add_argument("--list-parameters", action="store_true",
                   help="print the notebook's parameters and defaults, then exit")
    p.set_defaults(func=cmd_notebook, solvers=tuple(solvers))


def cmd_notebook(args: argparse.Namespace) -> None:
    root = project_root()
    available = notebook_names(root)
    if args.name == "all":
        names = available
    elif args.name in available:
        names = [args.name]
    else:
        raise _usage_error(
            f"unknown notebook {args.name!r} (choose from {', '.join(available)}, or all)")
    declared = {n: notebook_parameters(root / NOTEBOOK_DIR / f"{n}.ipynb") for n in names}
    if args.list_parameters:
        for n in names:
            print(f"{n}:")
            for prm in declared[n].values():
                print(f"  {prm.name} = {prm.default!r}" + (f"  # {prm.help}" if prm.help else ""))
        return
    known = {k: v for d in declared.values() for k, v in d.items()}
    values = collect_parameters(known, args.pairs, params_file=args.params, sets=args.sets)
    check_values(values, known, args.solvers)
    per_notebook = {n: {k: v for k, v in values.items() if k in declared[n]} for n in names}
    baseline = None if args.baseline is None else headline.baseline_tables(args.baseline)
    record = edition.inputs_record(
        per_notebook, {n: {k: p.default for k, p in declared[n].items()} for n in names})
    outdir = check_out_dir(args.output, "-o")
    label = "; ".join(
        ", ".join(map(str, v)) if isinstance(v, list) else f"{k}={v}" for k, v in values.items()
    ) or "defaults"
    try:
        html = rerun(root, names, per_notebook, outdir, html=not args.no_html, label=label,
                     record=record, baseline=baseline, command=_command(args))
    except BookError as exc:
        print(f"jawlab: error: {exc}", file=sys.stderr)
        raise SystemExit(1) from None
    for n in names:
        print(outdir / f"{n}.ipynb")
    if html is not None:
        for n in names:
            print(html / NOTEBOOK_DIR / f"{n}.html")


def _command(args: argparse.Namespace) -> str:
    """The ``jawlab notebook`` command that makes this rerun again (the parameter file
    by its name: its content is recorded beside it)."""
    import shlex

    words = ["jawlab", "notebook", args.name]
    if args.params:
        words += ["--params", Path(args.params).name]
    for text in args.sets:
        words += ["--set", text]
    for key, value in args.pairs:
        words += ["-p", key, value]
    if args.baseline:
        words += ["--baseline", args.baseline]
    return shlex.join([*words, "-o", args.output])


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
    return 0


if __name__ == "__main__":
    sys.exit(main())
