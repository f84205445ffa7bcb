"""What makes a rerun an edition in its own right: the record of what it changed, the
banner each of its pages opens with, and the pages' text adapted to the pages it has.

``jawlab notebook NAME|all`` (:func:`jawlab.book.notebook_rerun.rerun`) calls these on *copies* of
the book's sources before executing them; the committed notebooks and the default build
(``make book``) are never touched and carry none of it.

The record (:func:`inputs_record`) is what ``provenance.json`` of a rerun keeps under
``"rerun"`` and what the supplement's name hashes (:func:`record_hash`): every ``--set``
override with its value and the paper's, the ``--params`` file (name, SHA-256, content and
the keys it changes) and every notebook parameter that differs from its default.  The
paper's values are read from :mod:`jawlab.model.params` (the defaults against
``load_params(params_file, overrides)``), never typed.
"""

from __future__ import annotations

import copy
import hashlib
import json
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from jawlab.model.params import default_params, load_params, parse_override

#: Notebook parameters that carry the model's inputs: reported as such, not as parameters.
MODEL_INPUTS = ("params_file", "overrides")
#: Where each page's side-by-side table is, to link from its banner (a label per page:
#: labels are unique across a book).
SIDE_BY_SIDE_LABEL = "rerun-side-by-side-{page}"
#: The intro's gathered table (whole-book reruns).
INTRO_LABEL = "rerun-side-by-side"


# ------------------------------------------------------------------ the record
def _flatten(doc: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in doc.items():
        if isinstance(value, Mapping):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _changes(before: Mapping[str, Any], after: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Every dotted key whose value differs, with both values (None: not in that set)."""
    a, b = _flatten(before), _flatten(after)
    keys = list(dict.fromkeys([*a, *b]))
    return [{"key": k, "value": b.get(k), "paper": a.get(k)} for k in keys if a.get(k) != b.get(k)]


def _differs(value: Any, default: Any) -> bool:
    return type(value) is not type(default) or value != default


def inputs_record(values: Mapping[str, Mapping[str, Any]],
                  defaults: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """What a rerun changed, as JSON-ready data.

    ``values``: per notebook, the parameters given (``collect_parameters``' result; the
    model inputs ``params_file`` and ``overrides`` are the same in every notebook that takes
    them); ``defaults``: per notebook, each parameter's default.

    Returns ``{"overrides": [{"text", "key", "value", "paper"}], "params_file": None |
    {"name", "sha256", "content", "changes": [{"key", "value", "paper"}]},
    "notebook_parameters": {notebook: {name: {"value", "default"}}}}``; all empty (and
    None) when nothing differs from the paper's inputs.
    """
    merged: dict[str, Any] = {}
    for given in values.values():
        for key in MODEL_INPUTS:
            if key in given:
                merged[key] = given[key]
    params_file = merged.get("params_file")
    overrides = list(merged.get("overrides") or [])
    paper = default_params().doc
    record: dict[str, Any] = {"overrides": [], "params_file": None, "notebook_parameters": {}}
    if params_file is not None:
        path = Path(params_file)
        data = path.read_bytes()
        record["params_file"] = {
            "name": path.name, "sha256": hashlib.sha256(data).hexdigest(),
            "content": data.decode("utf-8"),
            "changes": _changes(paper, load_params(params_file, []).doc)}
    if overrides:
        final = _flatten(load_params(params_file, overrides).doc)
        flat_paper = _flatten(paper)
        for text in overrides:
            parts, _ = parse_override(text)
            key = ".".join(parts)
            # A table given whole (``teeth.X=...`` is a value) or one value.
            record["overrides"].append({"text": text, "key": key, "value": final.get(key),
                                        "paper": flat_paper.get(key)})
    for notebook, given in values.items():
        changed = {name: {"value": copy.deepcopy(v), "default": defaults[notebook][name]}
                   for name, v in given.items()
                   if name not in MODEL_INPUTS and _differs(v, defaults[notebook][name])}
        if changed:
            record["notebook_parameters"][notebook] = changed
    return record


def is_changed(record: Mapping[str, Any] | None) -> bool:
    """Whether a record names any input that differs from the paper's."""
    return bool(record) and bool(record["overrides"] or record["params_file"]
                                 or record["notebook_parameters"])


def model_changed(record: Mapping[str, Any] | None) -> bool:
    """Whether the model's parameters differ from the paper's (not only a notebook's)."""
    return bool(record) and bool(record["overrides"] or record["params_file"])


def canonical_json(record: Mapping[str, Any]) -> str:
    return json.dumps(record, sort_keys=True, separators=(",", ":"), ensure_ascii=True)


def record_hash(record: Mapping[str, Any]) -> str:
    """SHA-256 (hex) of the record's canonical JSON: the same inputs give the same hash."""
    return hashlib.sha256(canonical_json(record).encode()).hexdigest()


# ------------------------------------------------------------------ the banner
def _value_text(value: Any) -> str:
    if value is None:
        return "—"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        if value.is_integer() and abs(value) < 1e15:
            return f"{value:,.0f}" if abs(value) >= 1e4 else f"{value:.0f}"
        return f"{value:g}"
    if isinstance(value, int):
        return f"{value:,d}" if abs(value) >= 1e4 else str(value)
    if isinstance(value, list):
        return "[" + ", ".join(_value_text(v) for v in value) + "]"
    return str(value)


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def input_rows(record: Mapping[str, Any], notebook: str | None = None) -> list[tuple[str, str, str]]:
    """(input, this rerun's value, the paper's/default value) for each changed input;
    ``notebook``: only that notebook's parameters (None: every notebook's, named)."""
    rows = []
    for o in record["overrides"]:
        rows.append((f"`{o['key']}` (`--set`)", _value_text(o["value"]), _value_text(o["paper"])))
    pf = record["params_file"]
    if pf is not None:
        for c in pf["changes"]:
            rows.append((f"`{c['key']}` (in `{pf['name']}`)", _value_text(c["value"]),
                         _value_text(c["paper"])))
    for nb, changed in record["notebook_parameters"].items():
        if notebook is not None and nb != notebook:
            continue
        where = "" if notebook is not None else f" of {nb}"
        for name, v in changed.items():
            rows.append((f"notebook parameter `{name}`{where}", _value_text(v["value"]),
                         _value_text(v["default"])))
    return rows


def banner_text(record: Mapping[str, Any], notebook: str | None = None, *,
                side_by_side: str | None = None, extra: str = "") -> str | None:
    """The admonition a rerun page opens with (MyST), or None when nothing differs from the
    paper's inputs.  ``side_by_side``: a MyST reference to where this rerun's headline numbers are shown
    beside the paper's parameters' (e.g. ``{ref}`at the end of this page <label>```); ``extra``: a last paragraph."""
    rows = input_rows(record, notebook)
    if not rows:
        return None
    lines = ["```{admonition} A rerun: these inputs differ from the paper's",
             ":class: warning jawlab-rerun-banner", "",
             "This page is part of a rerun made by `jawlab notebook` with the inputs below. "
             "Every number on it comes from this rerun, also where the text speaks of the "
             "paper's parameters, but the values the paper published, shown as the paper's.",
             "",
             "| Input | This rerun | The paper's (default) |", "|:---|---:|---:|"]
    units = "Model parameters in the parameter file's units (landmarks in cm, forces in N, " \
        "stiffness in N/m)."
    lines += [f"| {_cell(a)} | {_cell(b)} | {_cell(c)} |" for a, b, c in rows]
    if record["overrides"] or record["params_file"]:
        lines += ["", units]
    pf = record["params_file"]
    if pf is not None:
        lines += ["", f"The parameter file `{pf['name']}` has SHA-256 `{pf['sha256']}`" + (
                      "; it changes none of the paper's values." if not pf["changes"] else ".")]
    if side_by_side:
        lines += ["", f"This rerun's headline numbers are shown beside the paper's parameters' "
                  f"{side_by_side}."]
    if extra:
        lines += ["", extra]
    lines.append("```")
    return "\n".join(lines) + "\n"


def insert_after_title(markdown: str, block: str) -> str:
    """``markdown`` with ``block`` inserted right under its first level-1 heading (at the
    top if it has none)."""
    lines = markdown.split("\n")
    for i, line in enumerate(lines):
        if line.startswith("# "):
            return "\n".join([*lines[: i + 1], "", block.rstrip("\n"), "", *lines[i + 1:]])
    return block + "\n" + markdown


# ------------------------------------------------------------------ cross-references
_DOC_ROLE = re.compile(r"\{doc\}`(?:([^`<]*?)\s*<([^`>]+)>|([^`]+))`")


def page_title(source: Path) -> str | None:
    """The first level-1 heading of a page's source (.md or .ipynb)."""
    if source.suffix == ".ipynb":
        cells = json.loads(source.read_text("utf-8")).get("cells", [])
        text = "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "markdown")
    else:
        text = source.read_text("utf-8")
    for line in text.splitlines():
        if line.startswith("# "):
            return line[2:].strip()
    return None


def unlink_missing(text: str, page: str, present: set[str], titles: Mapping[str, str]) -> str:
    """``text`` (a page's markdown) with every ``{doc}`` role to a page not in ``present``
    replaced by the page's title in italics (a one-page rerun leaves the other pages out;
    Sphinx would print the raw target).  ``page``: this page's path from the book's root
    without suffix (``notebooks/peaks``); ``present``/``titles`` use the same paths."""
    base = page.rpartition("/")[0]

    def resolve(target: str) -> str:
        target = target.strip()
        if target.startswith("/"):
            return target.lstrip("/")
        parts = [p for p in f"{base}/{target}".split("/") if p and p != "."]
        out: list[str] = []
        for p in parts:
            if p == "..":
                if out:
                    out.pop()
            else:
                out.append(p)
        return "/".join(out)

    def replace(match: re.Match) -> str:
        label, target = (match.group(1), match.group(2)) if match.group(2) else (None,
                                                                                  match.group(3))
        path = resolve(target)
        if path in present:
            return match.group(0)
        shown = (label or "").strip() or titles.get(path) or path.rpartition("/")[2]
        return f"*{shown}*"

    return _DOC_ROLE.sub(replace, text)


# ------------------------------------------------------------------ notebooks
def prepare_notebook(src: Path, dst: Path, *, banner: str | None, page: str,
                     present: set[str] | None, titles: Mapping[str, str],
                     tail: Sequence[Mapping[str, Any]] = ()) -> Path:
    """Write ``src`` to ``dst`` as this rerun executes it: the banner under the title of its
    first markdown cell, cross-references to pages the rerun leaves out (``present`` not
    None) as plain text, and the ``tail`` cells (dicts of ``cell_type``, ``source`` and
    ``tags``) appended."""
    import nbformat

    nb = nbformat.read(src, as_version=4)
    first = next((c for c in nb.cells if c.cell_type == "markdown"), None)
    if banner and first is not None:
        first.source = insert_after_title(first.source, banner)
    if present is not None:
        for cell in nb.cells:
            if cell.cell_type == "markdown":
                cell.source = unlink_missing(cell.source, page, present, titles)
    for i, spec in enumerate(tail):
        make = nbformat.v4.new_markdown_cell if spec["cell_type"] == "markdown" else \
            nbformat.v4.new_code_cell
        cell = make(spec["source"], id=f"jawlab-rerun-{i}")
        if spec.get("tags"):
            cell.metadata["tags"] = list(spec["tags"])
        nb.cells.append(cell)
    dst.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, dst)
    return dst


def prepare_markdown(path: Path, *, banner: str | None, page: str, present: set[str] | None,
                     titles: Mapping[str, str], append: str = "") -> None:
    """The staged markdown page ``path`` rewritten in place, as :func:`prepare_notebook`."""
    text = path.read_text("utf-8")
    if banner:
        text = insert_after_title(text, banner)
    if present is not None:
        text = unlink_missing(text, page, present, titles)
    if append:
        text = text.rstrip("\n") + "\n\n" + append
    path.write_text(text, "utf-8")
