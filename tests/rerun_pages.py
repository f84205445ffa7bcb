"""The book's pages rerun under contrasting parameter sets, for the tests that hold each
page's glued claims to the page's own tables (a rerun must tell the truth: no sentence may
outlive the parameters it was written for).

Not a test module: ``tests/test_rerun_claims_*.py`` import it.  Each contrast is one change a
reader might make, chosen to move the results a long way from the paper's in different
directions (a laxer joint, a softer bolus, a stronger masseter).  The values are derived from
the default parameters, not typed.  Pages run at reduced sizes (:data:`SMALL`) wherever the
property under test (that the prose agrees with the tables beside it) does not depend on the
size of the design.

``rerun_page(name, contrast)`` executes the page, after the pages it reads results from
(``jawlab.book.execute_notebooks.RUNS_AFTER``), with the contrast's overrides, into a folder shared by the
contrast's pages (one results store per contrast, each page in a subfolder of its own with its
``tables/``), and returns a :class:`Page`.  Executions are cached for the test session.
"""

from __future__ import annotations

import ast
import atexit
import json
import shutil
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import pandas as pd

from jawlab.book import execute_notebooks as execution
from jawlab.book import notebook_params, sources
from jawlab.model.params import default_params

ROOT = Path(__file__).resolve().parents[1]
GLUE_PREFIX = "application/papermill.record/"


def _contrasts() -> dict[str, tuple[str, ...]]:
    p = default_params()
    return {
        # A joint four times laxer than the paper's: the forces shift toward the bolus.
        "tmj_25k": (f"tmj.stiffness={p.tmj_stiffness / 4!r}",),
        # A bolus ten times softer: the stiffness ratio moves the other way.
        "food_x0.1": (f"food.stiffness={p.food_stiffness / 10!r}",),
        # One muscle half as strong again: the pattern of contributions changes.
        "masseter_x1.5": (f"muscles.masseter.max_force={p.max_force('masseter') * 1.5!r}",),
    }


#: contrast name -> the ``--set`` overrides that make it.
CONTRASTS: dict[str, tuple[str, ...]] = _contrasts()
#: Contrasts of the joint model, rerun only on the pages that take one
#: (``jawlab.book.notebook_params.JOINT_MODEL_NOTEBOOKS``, but the joint chapter, which
#: sets the model itself): contrast name -> (overrides, pages).
JOINT_CONTRASTS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    # The one-sided joint: patterns without an equilibrium, condyles left free.
    "unilateral": (('tmj.model="unilateral"',), ("contributions", "model", "peaks",
                                                 "sensitivity")),
}


def overrides(contrast: str) -> tuple[str, ...]:
    """The ``--set`` overrides of ``contrast`` (of :data:`CONTRASTS` or
    :data:`JOINT_CONTRASTS`)."""
    if contrast in JOINT_CONTRASTS:
        return JOINT_CONTRASTS[contrast][0]
    if contrast not in CONTRASTS:
        known = ", ".join([*CONTRASTS, *JOINT_CONTRASTS])
        raise KeyError(f"unknown contrast {contrast!r} (known: {known})")
    return CONTRASTS[contrast]

#: Notebook parameters that make a page cheaper without changing what its prose claims
#: (that every glued word agrees with the tables beside it): the smallest designs the
#: pages take, the rule at every tooth stopped at its first N (so its "not met" branch is
#: exercised too), and the compiled kernel for every page that solves (the same physics as
#: MuJoCo static to 0.01 N, about a hundred times faster).  A contrast's nine pages then
#: take about 65 s on a quiet 2-core machine instead of about 100 s (global alone: 27 s
#: instead of 77 s).
SMALL: dict[str, dict[str, Any]] = {
    "global": {"morris_r": 4, "sobol_n": 128, "sobol_s2_n": 32, "rule_n_start": 64,
               "rule_n_max": 64},
    "validation": {"kernel_sets": 8, "kernel_dynamic_sets": 2},
    "joints": {"sobol_n": 64},
}
#: Pages no claim depends on: the build's record, and the API's examples.
NOT_RERUN = ("provenance", "api")
#: The solver of every page's design under a contrast (a page without a ``solver``
#: parameter is left as it is; the validation page runs every solver whatever it says).
SOLVER = "kernel"
#: Worker processes of every page's local executor: one, in the page's own kernel.  The
#: pages run two at a time, so a pool per page only added its start-up and its imports
#: to cores already busy (one contrast's pages: 89 s, and 76 s with one worker each).
WORKERS = 1


@dataclass
class Page:
    """One executed page: ``glue`` (name -> value: numbers as numbers, text as str, other
    objects as their text/plain form), ``tables`` (CSV file name -> DataFrame, the page's
    ``tables/*.csv``), ``markdown`` (the page's markdown cells, raw MyST, joined by blank
    lines), ``notebook`` (the executed notebook's path)."""

    name: str
    contrast: str
    notebook: Path
    glue: dict[str, Any] = field(default_factory=dict)
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    markdown: str = ""


def _value(text: str) -> Any:
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


def glue_values(notebook: Mapping[str, Any]) -> dict[str, Any]:
    """Every value the executed notebook glued (``myst_nb.glue(name, value)``), read from its
    outputs' text/plain representation."""
    out: dict[str, Any] = {}
    for cell in notebook.get("cells", []):
        for output in cell.get("outputs", []):
            meta = output.get("metadata", {}).get("scrapbook")
            if not meta:
                continue
            data = output.get("data", {})
            prefix = meta.get("mime_prefix", "")
            text = data.get(prefix + "text/plain")
            if isinstance(text, list):
                text = "".join(text)
            out[meta["name"]] = _value(text) if text is not None else None
    return out


def _markdown(notebook: Mapping[str, Any]) -> str:
    cells = [c for c in notebook.get("cells", []) if c.get("cell_type") == "markdown"]
    return "\n\n".join("".join(c["source"]) if isinstance(c["source"], list) else c["source"]
                       for c in cells)


@cache
def _folder(contrast: str) -> Path:
    folder = Path(tempfile.mkdtemp(prefix=f"jawlab-rerun-{contrast}-"))
    atexit.register(shutil.rmtree, folder, ignore_errors=True)  # a session's, not kept
    return folder


def _needed(name: str) -> list[str]:
    """The page and, first, every page it reads results from (transitively)."""
    order: list[str] = []

    def visit(n: str) -> None:
        for dep in execution.RUNS_AFTER.get(n, ()):
            visit(dep)
        if n not in order:
            order.append(n)

    visit(name)
    return order


_DONE: dict[tuple[str, str], Path] = {}


def _execute(names: list[str], contrast: str) -> None:
    folder = _folder(contrast)
    jobs = []
    for n in names:
        src = ROOT / sources.NOTEBOOK_DIR / f"{n}.ipynb"
        declared = notebook_params.notebook_parameters(src)
        values = {"overrides": list(overrides(contrast)),
                  **({"solver": SOLVER} if "solver" in declared else {}),
                  **({"workers": WORKERS} if "workers" in declared else {}),
                  **{k: v for k, v in SMALL.get(n, {}).items() if k in declared}}
        jobs.append((src, folder / n / f"{n}.ipynb", values))
    execution.execute_all(jobs, execution.default_workers(len(jobs)),
                          env={execution.CACHE_ENV: str(folder / execution.CACHE_DIR)})
    for _, dst, _ in jobs:
        _DONE[(dst.stem, contrast)] = dst


def rerun_page(name: str, contrast: str) -> Page:
    """``name`` (a notebook of ``notebooks/``) executed under the overrides of
    ``contrast`` (:func:`overrides`)."""
    overrides(contrast)  # a KeyError naming the known ones
    if contrast in JOINT_CONTRASTS and name not in JOINT_CONTRASTS[contrast][1]:
        raise KeyError(f"contrast {contrast!r} reruns only {JOINT_CONTRASTS[contrast][1]}")
    if (name, contrast) not in _DONE:
        # Every page of the contrast at once, two at a time in the book's order: the claims
        # tests ask for all of them, and one batch keeps both cores busy (page by page, the
        # pages a page reads would run alone before it).
        pages = (list(JOINT_CONTRASTS[contrast][1]) if contrast in JOINT_CONTRASTS else
                 [n for n in sources.notebook_names(ROOT) if n not in NOT_RERUN])
        _execute([n for n in sorted({*pages, *_needed(name)}) if (n, contrast) not in _DONE],
                 contrast)
    return _load(name, contrast)


@cache
def _load(name: str, contrast: str) -> Page:
    path = _DONE[(name, contrast)]
    nb = json.loads(path.read_text("utf-8"))
    tables = {p.name: pd.read_csv(p) for p in sorted((path.parent / "tables").glob("*.csv"))}
    return Page(name=name, contrast=contrast, notebook=path, glue=glue_values(nb),
                tables=tables, markdown=_markdown(nb))
