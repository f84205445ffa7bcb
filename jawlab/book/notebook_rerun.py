"""``jawlab notebook NAME|all``: rerun notebooks of the book with other parameters.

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
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from jawlab.book import headline, provenance
from jawlab.book import rerun as edition
from jawlab.book.build import jupyter_book
from jawlab.book.execute_notebooks import (
    CACHE_DIR,
    CACHE_ENV,
    ProgressPrinter,
    default_workers,
    execute_all,
    execute_notebook,
    print_timing,
)
from jawlab.book.notebook_params import (
    check_values,
    collect_parameters,
    describe,
    notebook_parameters,
)
from jawlab.book.pages import (
    TABLE_DIR,  # the CSVs the notebooks write, next to each executed notebook
)
from jawlab.book.sources import (
    NOTEBOOK_DIR,
    PROVENANCE_PAGE,
    REFERENCES_PAGE,
    copy_sources,
    notebook_names,
    page_titles,
    project_root,
    stage_supplement,
)
from jawlab.book.supplement import MODEL_DIR, archive_name, write_supplement
from jawlab.errors import BookError, UsageError
from jawlab.outputs import OutputSet, check_out_dir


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
          command: str | None = None, out: OutputSet | None = None) -> Path | None:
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

    The outputs are one set (:class:`jawlab.outputs.OutputSet`; ``out``: one already
    claimed, else ``outdir`` is claimed here): everything is written into a staging folder
    inside ``outdir`` and renamed into place only once complete, so an interrupted or failed
    rerun leaves an earlier run's files as they were; a second run into the same folder
    meanwhile refuses, naming this one's PID.  The results store is not part of the set.
    """
    for n in names:
        if (outdir / f"{n}.ipynb").resolve().parent == (root / NOTEBOOK_DIR).resolve():
            raise UsageError(f"-o {outdir}: would overwrite the committed notebooks")
    claimed = out is None
    if out is None:
        out = OutputSet(outdir, "-o").claim()
    try:
        with out.writing():
            return _rerun_into(root, names, values, outdir, out.staging, html=html,
                               label=label, record=record, baseline=baseline,
                               command=command)
    finally:
        if claimed:
            out.release()


def _rerun_into(root: Path, names: Sequence[str], values: Mapping[str, Mapping[str, Any]],
                outdir: Path, stage: Path, *, html: bool, label: str,
                record: Mapping[str, Any] | None, baseline: Path | None,
                command: str | None) -> Path | None:
    """:func:`rerun`'s work, written into ``stage`` (moved to ``outdir`` afterwards)."""
    record = dict(record or edition.inputs_record({}, {}))
    changed = edition.is_changed(record)
    whole_book = set(names) == set(notebook_names(root))
    present = None if whole_book else {f"{NOTEBOOK_DIR}/{n}" for n in names} | {
        REFERENCES_PAGE}
    titles = page_titles(root)
    sources = stage / ".sources"  # the notebooks as this rerun executes them
    shutil.rmtree(sources, ignore_errors=True)
    jobs = []
    for n in names:
        dst = stage / f"{n}.ipynb"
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
        # kept=False: a failure discards the staging folder, so no line may point into it.
        seconds = execute_all(chapters, default_workers(len(chapters)) if chapters else 1,
                              env=env, progress=progress, kept=False,
                              report=lambda *a: print_timing(*a, **timing)) if chapters else {}
    # What made the results, the rerun's inputs included; then the page that says so.
    facts = provenance.collect(root, build_start=started, build_end=provenance.now(),
                               chapters_seconds=seconds, rerun=record)
    if command:
        facts["rebuild_command"] = command
    facts_path = provenance.write(stage / "provenance.json", facts)
    for src, dst, params in jobs:
        if dst.stem == PROVENANCE_PAGE:
            error, took = execute_notebook(
                src, dst, params, {**env, provenance.PROVENANCE_ENV: str(facts_path.resolve())},
                kept=False)
            print_timing(PROVENANCE_PAGE, took, error, **timing)
            if error:
                raise BookError(error)
    for _, dst, _ in jobs:
        _name_final_paths(dst, stage, outdir)
    if not html:
        return None
    work = stage / ".pages"
    shutil.rmtree(work, ignore_errors=True)
    # The staged sources and the Sphinx build stay in OUTDIR/.pages.
    staging = work / "src"
    copy_sources(root, staging)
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
        if (stage / folder).is_dir():
            shutil.copytree(stage / folder, nb_dir / folder, dirs_exist_ok=True)
    archive = None
    if whole_book:  # the whole book rerun: its own supplement archive, linked as in a build
        archive = archive_name(rerun=edition.record_hash(record) if changed else None)
    _stage_rerun_pages(staging, record if changed else None, present=present, titles=titles,
                       archive=archive)
    if archive is not None:
        stage_supplement(staging, write_supplement(root, staging, facts_path, stage / archive))
    built, output = jupyter_book(staging, work, strict=False,
                                 log=stage / "jupyter-book.log")
    target = stage / "html"
    shutil.rmtree(target, ignore_errors=True)
    shutil.move(built, target)  # the pages; the sources the log names stay in .pages
    log = stage / "jupyter-book.log"
    text = log.read_text("utf-8")
    # Sphinx names the output folder absolutely or relative to the working directory; the
    # log names the folders where they will be once the set is in place.
    final = outdir / "html"
    for where in sorted({str(built), os.path.relpath(built)}, key=len, reverse=True):
        text = text.replace(where, str(final))
    for where in sorted({str(stage.resolve()), str(stage), os.path.relpath(stage)}, key=len,
                        reverse=True):
        text = text.replace(where, str(outdir))
    log.write_text(text, "utf-8")
    warnings = sum("WARNING" in line for line in output.splitlines())
    if warnings:
        print(f"jawlab: {warnings} warning(s) while building the pages; see "
              f"{outdir / 'jupyter-book.log'}", file=sys.stderr)
    return outdir / "html"


def _name_final_paths(notebook: Path, stage: Path, outdir: Path) -> None:
    """papermill records where it read and wrote the notebook: the staging folder's paths,
    which are gone once the set is in place; name the folder they move to instead."""
    import nbformat

    nb = nbformat.read(notebook, as_version=4)
    record = nb.metadata.get("papermill", {})
    changed = False
    for key in ("input_path", "output_path"):
        value = record.get(key)
        if isinstance(value, str) and value.startswith(str(stage)):
            record[key] = str(outdir) + value[len(str(stage)):]
            changed = True
    if changed:
        nbformat.write(nb, notebook)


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
                   help="set a notebook parameter (repeatable; a list parameter such as "
                   "fractions or overrides takes comma-separated items, and repeated -p add "
                   "items; --list-parameters shows what each takes)")
    p.add_argument("--params", metavar="FILE",
                   help="TOML parameter file, sets params_file (default: none)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="one model parameter override, appended to overrides (repeatable)")
    p.add_argument("-o", "--out", dest="out", default="out", metavar="OUTDIR",
                   help="output folder (default: out)")
    # The old spelling, still accepted (the other commands' folders are --out too).
    p.add_argument("--output", dest="out", help=argparse.SUPPRESS)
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
        raise UsageError(
            f"unknown notebook {args.name!r} (choose from {', '.join(available)}, or all)")
    declared = {n: notebook_parameters(root / NOTEBOOK_DIR / f"{n}.ipynb") for n in names}
    if args.list_parameters:
        for n in names:
            print(f"{n}:")
            for prm in declared[n].values():
                print(f"  {prm.name} = {prm.default!r}" + (f"  # {prm.help}" if prm.help else "")
                      + f" [{describe(prm.name)}]")
        return
    known = {k: v for d in declared.values() for k, v in d.items()}
    values = collect_parameters(known, args.pairs, params_file=args.params, sets=args.sets)
    check_values(values, known, args.solvers, names[0] if len(names) == 1 else None)
    per_notebook = {n: {k: v for k, v in values.items() if k in declared[n]} for n in names}
    baseline = None if args.baseline is None else headline.baseline_tables(args.baseline)
    record = edition.inputs_record(
        per_notebook, {n: {k: p.default for k, p in declared[n].items()} for n in names})
    outdir = check_out_dir(args.out, "-o")
    out = OutputSet(outdir, "-o").claim()  # a second run into it refuses, naming this PID
    label = "; ".join(
        ", ".join(map(str, v)) if isinstance(v, list) else f"{k}={v}" for k, v in values.items()
    ) or "defaults"
    try:
        html = rerun(root, names, per_notebook, outdir, html=not args.no_html, label=label,
                     record=record, baseline=baseline, command=_command(args), out=out)
    except BookError as exc:
        print(f"jawlab: error: {exc}", file=sys.stderr)
        raise SystemExit(1) from None
    finally:
        out.release()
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
    return shlex.join([*words, "-o", args.out])

