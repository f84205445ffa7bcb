"""Each page's headline numbers, read from the tables the page writes, and a rerun's
beside the paper's parameters.

A page's headline numbers are read from its own ``tables/*.csv`` (the files
:func:`jawlab.book.pages.write_table` writes), never recomputed here, so the side-by-side
table says exactly what the page's tables say:

=============  ==============================================================================
peaks          the 15 peaks with the food at the page's tooth and the occlusal peak at every
               tooth (``peaks-all.csv``)
sensitivity    Table 4's % column (``sensitivity-table4-comparison.csv``)
scorecard      every column of ``scorecard.csv`` whose name ends in ``mark``, per item
global         the total Sobol' index ST of the top three inputs of each headline output, in
               this rerun or with the paper's parameters (``global-sobol.csv``)
recruitment    the working over balancing joint load at the page's tooth, per bite force,
               bite and effort (``recruitment-levels-tooth.csv``)
=============  ==============================================================================

Interface (the rerun injects a call to :func:`show_side_by_side` at the end of each page
of :data:`PAGES`; the provenance page gathers them with :func:`gathered`):

- ``headlines(page, read, tooth) -> DataFrame``: columns :data:`HEADLINE_COLUMNS`, one row
  per headline quantity; ``read(csv_name) -> DataFrame | None``.
- ``side_by_side(rerun, paper) -> DataFrame``: columns :data:`SIDE_COLUMNS` (``paper`` None:
  the paper's values not computed).
- ``baseline_tables(folder) -> Path``: the tables of a default build or rerun, or
  :class:`~jawlab.errors.UsageError` (one line) for a folder that is not one.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from jawlab.book.tables import in_page_order
from jawlab.errors import UsageError
from jawlab.model.directions import HEADLINE
from jawlab.model.names import output_label, parameter_label

HEADLINE_COLUMNS = ["page", "key", "quantity", "unit", "value", "text", "rank"]
SIDE_COLUMNS = ["page", "quantity", "unit", "paper_value", "rerun_value", "difference",
                "paper_text", "rerun_text", "changed"]
#: Each page's side-by-side table, next to its other tables.
TABLE = "rerun-side-by-side-{page}.csv"
#: The intro's table of every page's (whole-book reruns).
GATHERED_TABLE = "rerun-side-by-side.csv"
#: Inputs shown per output in the global page's ranking (the top three, in either run).
TOP = 3

Reader = Callable[[str], pd.DataFrame | None]


def _row(page: str, key: str, quantity: str, unit: str, value: Any = np.nan, text: str = "",
         rank: float = np.nan) -> dict[str, Any]:
    return {"page": page, "key": key, "quantity": quantity, "unit": unit,
            "value": float(value) if value is not None else np.nan, "text": text,
            "rank": rank}


def _need(read: Reader, name: str) -> pd.DataFrame:
    frame = read(name)
    if frame is None:
        raise FileNotFoundError(name)
    return frame


def _peaks(read: Reader, tooth: str) -> list[dict]:
    peaks = _need(read, "peaks-all.csv")
    rows = []
    at = in_page_order(peaks[peaks.tooth == tooth])
    for r in at.itertuples():
        rows.append(_row("peaks", f"{r.location}/{r.direction}@{tooth}",
                         f"{output_label(r.location, r.direction)}, food at {tooth}", "N",
                         r.force_N))
    occlusal = peaks[(peaks.location == "tooth") & (peaks.direction == "occlusion")]
    for r in occlusal.itertuples():
        if r.tooth != tooth:
            rows.append(_row("peaks", f"tooth/occlusion@{r.tooth}",
                             f"{output_label('tooth', 'occlusion')}, food at {r.tooth}", "N",
                             r.force_N))
    return rows


def _sensitivity(read: Reader, tooth: str) -> list[dict]:
    table = _need(read, "sensitivity-table4-comparison.csv")
    table = table[table.parameter != "best_estimate"]
    return [_row("sensitivity", f"{r.parameter}/{r.location}/{r.direction}",
                 f"Table 4, {parameter_label(r.parameter)}: {output_label(r.location, r.direction)}",
                 "%", r.percent) for r in table.itertuples()]


def _scorecard(read: Reader, tooth: str) -> list[dict]:
    card = _need(read, "scorecard.csv")
    marks = [c for c in card.columns if c.endswith("mark")]
    return [_row("scorecard", f"{c}/{item}", f"{item}: {c.replace('_', ' ')}", "", text=str(v))
            for item, *values in card[["item", *marks]].itertuples(index=False)
            for c, v in zip(marks, values, strict=True)]


def _global(read: Reader, tooth: str) -> list[dict]:
    sobol = _need(read, "global-sobol.csv")
    rows = []
    for loc, d in HEADLINE:
        sub = sobol[(sobol.location == loc) & (sobol.direction == d)].sort_values(
            "ST", ascending=False, kind="stable")
        for rank, r in enumerate(sub.itertuples(), start=1):
            rows.append(_row("global", f"ST/{loc}/{d}/{r.parameter}",
                             f"ST of {r.input}: {output_label(loc, d)}", "", r.ST, rank=rank))
    return rows


def _recruitment(read: Reader, tooth: str) -> list[dict]:
    levels = _need(read, "recruitment-levels-tooth.csv")
    return [_row("recruitment", f"ratio/{r.fraction:g}/{r.bite}/{r.criterion}",
                 f"Working over balancing joint load, food at {tooth}: {r.fraction:.0%} of the "
                 f"largest bite, {r.bite.replace('_', ' ')}, effort {r.criterion}", "",
                 r.working_over_balancing) for r in levels.itertuples()]


#: The pages with headline numbers, and the tables each reads.
PAGES: dict[str, tuple[Callable[[Reader, str], list[dict]], tuple[str, ...]]] = {
    "peaks": (_peaks, ("peaks-all.csv",)),
    "sensitivity": (_sensitivity, ("sensitivity-table4-comparison.csv",)),
    "scorecard": (_scorecard, ("scorecard.csv",)),
    "global": (_global, ("global-sobol.csv",)),
    "recruitment": (_recruitment, ("recruitment-levels-tooth.csv",)),
}


def folder_reader(folder: str | Path) -> Reader:
    """Read ``folder/<name>`` (None if absent)."""
    folder = Path(folder)

    def read(name: str) -> pd.DataFrame | None:
        path = folder / name
        return pd.read_csv(path, keep_default_na=False, na_values=[""]) if path.is_file() else None

    return read


def frames_reader(frames: Mapping[str, pd.DataFrame]) -> Reader:
    """Read computed tables by their CSV names (as :func:`jawlab.book.pages.write_table`
    would write them)."""
    return lambda name: frames.get(name)


def headlines(page: str, read: Reader, tooth: str) -> pd.DataFrame:
    """The page's headline quantities (:data:`HEADLINE_COLUMNS`)."""
    make, _ = PAGES[page]
    return pd.DataFrame(make(read, tooth), columns=HEADLINE_COLUMNS)


def side_by_side(rerun: pd.DataFrame, paper: pd.DataFrame | None) -> pd.DataFrame:
    """The rerun's headline quantities beside the paper's parameters' (matched by key; a
    ranked quantity is kept if it is in the top :data:`TOP` of either).  ``difference`` is
    rerun minus paper; ``changed`` says whether a text value (a mark) differs, or a number
    as the page shows it (:func:`shown_number`): a peak that moved by 1e-11 N is the same
    peak to the reader, and "changed" beside two equal numbers would not be true."""
    if paper is None:
        paper = rerun.iloc[0:0]
    both = rerun.merge(paper[["key", "value", "text", "rank"]], on="key", how="left",
                       suffixes=("", "_paper"))
    ranked = both["rank"].notna() | both["rank_paper"].notna()
    keep = ~ranked | (both["rank"] <= TOP) | (both["rank_paper"] <= TOP)
    both = both[keep]
    texts = both.text.astype(str) != ""
    paper_text = both.text_paper.fillna("").astype(str)
    out = pd.DataFrame({
        "page": both.page, "quantity": both.quantity, "unit": both.unit,
        "paper_value": both.value_paper, "rerun_value": both.value,
        "difference": both.value - both.value_paper,
        "paper_text": paper_text, "rerun_text": both.text.astype(str),
        "changed": pd.array([(t != p) if p else pd.NA for t, p in zip(both.text, paper_text,
                                                                      strict=True)]
                            if len(both) else [], dtype="boolean"),
    })
    out.loc[~texts, "changed"] = pd.NA
    if len(out):
        numeric = ~texts & out.paper_value.notna()
        out.loc[numeric, "changed"] = [
            shown_number(r, u) != shown_number(p, u) for r, p, u in
            zip(out.rerun_value[numeric], out.paper_value[numeric], out.unit[numeric],
                strict=True)]
    return out.reset_index(drop=True)[SIDE_COLUMNS]


# ------------------------------------------------------------------ the baseline
def baseline_tables(folder: str | Path) -> Path:
    """The tables folder of a baseline made with the paper's model parameters: ``folder`` is
    the ``_build/executed`` tree of ``make book`` (tables in ``notebooks/tables``, its
    ``provenance.json`` one level up) or the folder of a rerun (``tables/``, ``provenance.json``).
    Anything else is a :class:`UsageError` naming the folder, in one line."""
    from jawlab.book.rerun import model_changed

    folder = Path(folder).expanduser()
    where = f"--baseline {folder}"
    if not folder.is_dir():
        raise UsageError(f"{where}: not a folder (give _build/executed of make book, or the "
                         "folder of a rerun with the paper's parameters)")
    layouts = ((folder / "notebooks" / "tables", folder.parent / "provenance.json"),
               (folder / "tables", folder / "provenance.json"))
    found = next((pair for pair in layouts if pair[0].is_dir()), None)
    if found is None:
        raise UsageError(f"{where}: has no tables/ (give _build/executed of make book, or the "
                         "folder of a rerun with the paper's parameters)")
    tables, facts = found
    if not facts.is_file():
        raise UsageError(f"{where}: no provenance.json beside it, so the parameters that made "
                         "it are not known")
    try:
        record = json.loads(facts.read_text("utf-8")).get("rerun")
    except (OSError, ValueError, AttributeError):
        raise UsageError(f"{where}: {facts.name} is not a jawlab provenance file") from None
    if model_changed(record):
        changed = [o["text"] for o in record["overrides"]]
        if record["params_file"]:
            changed.append(f"--params {record['params_file']['name']}")
        raise UsageError(f"{where}: made with other model parameters ({', '.join(changed)}); "
                         "a baseline has the paper's")
    if not any(tables.glob("*.csv")):
        raise UsageError(f"{where}: its tables/ holds no tables")
    return tables.resolve()


# ------------------------------------------------------------------ on the page
NOT_COMPUTED = ("not computed in this rerun (they cost as much as the page); rerun with "
                "`--baseline DIR`, DIR being `_build/executed` of `make book` or the folder of "
                "an earlier rerun with the paper's parameters")


#: Decimals a headline number is shown with, by unit (others: two).
DECIMALS = {"N": 1, "%": 0}


def shown_number(value: float, unit: str) -> str:
    """``value`` as the side-by-side table shows it ("–" if missing)."""
    if value != value:
        return "–"
    return f"{value:.{DECIMALS.get(unit, 2)}f}"


def _difference(rerun: float, paper: float, unit: str) -> str:
    """This rerun minus the paper's parameters' as the table shows them, signed ("0" for
    none, so that no "+0.0" or "−0.0" stands beside two equal numbers)."""
    if rerun != rerun or paper != paper:
        return "–"
    digits = DECIMALS.get(unit, 2)
    value = round(float(shown_number(rerun, unit)) - float(shown_number(paper, unit)), digits)
    if value == 0:
        return "0"
    return (f"{value:.{digits}f}" if value < 0 else f"+{value:.{digits}f}").replace("-", "\u2212")


def display_frame(table: pd.DataFrame, *, with_page: bool = False) -> pd.DataFrame:
    """The side-by-side table as the page shows it (text, one column per value)."""
    def shown(value, text, unit):
        return text if text else shown_number(value, unit)

    out = pd.DataFrame({
        "Quantity": [f"{q} ({u})" if u else q for q, u in zip(table.quantity, table.unit,
                                                               strict=True)],
        "Paper's parameters": [shown(v, t, u) if (t or v == v) else "not computed"
                               for v, t, u in zip(table.paper_value, table.paper_text,
                                                  table.unit, strict=True)],
        "This rerun": [shown(v, t, u) for v, t, u in zip(table.rerun_value, table.rerun_text,
                                                         table.unit, strict=True)],
        "Difference": [("changed" if c is True else "same" if c is False else "–") if t
                       else _difference(r, p, u)
                       for r, p, t, c, u in zip(table.rerun_value, table.paper_value,
                                                table.rerun_text, table.changed.astype(object),
                                                table.unit, strict=True)],
    })
    if with_page:
        out.insert(0, "Page", list(table.page))
    return out


def show_side_by_side(page: str, *, tooth: str, baseline: str | None = None,
                      computed: Mapping[str, pd.DataFrame] | None = None,
                      tables: str | Path = "tables") -> pd.DataFrame:
    """In a rerun's notebook, at the end of ``page``: its headline numbers (from its
    ``tables``) beside the paper's parameters' (``computed`` tables, else those of the
    ``baseline`` folder, else not computed).  Writes ``tables/`` :data:`TABLE` and glues the
    table as ``rerun_sbs_<page>`` and where the paper's values come from as
    ``rerun_sbs_source_<page>`` (the markdown cell the rerun appends shows both)."""
    from myst_nb import glue

    from jawlab.book.pages import glue_value, write_table

    try:
        rerun = headlines(page, folder_reader(tables), tooth)
    except FileNotFoundError as missing:  # the page no longer writes it: say so, do not fail
        rerun = pd.DataFrame([_row(page, "missing", f"(this page wrote no {missing})", "")],
                             columns=HEADLINE_COLUMNS)
    paper, source = None, NOT_COMPUTED
    if computed is not None:
        paper = headlines(page, frames_reader(computed), tooth)
        source = "computed in this rerun, at the paper's parameters and the notebook's defaults"
    elif baseline is not None:
        folder = Path(baseline)
        where = folder.parent.parent if folder.parent.name == "notebooks" else folder.parent
        try:
            paper = headlines(page, folder_reader(baseline), tooth)
            source = f"read from the tables of the baseline {where}"
        except FileNotFoundError as missing:
            source = f"not in the baseline {where} (it has no {missing}); " + NOT_COMPUTED
    table = side_by_side(rerun, paper)
    write_table(table, TABLE.format(page=page))
    glue(f"rerun_sbs_{page}", styled(display_frame(table)), display=False)
    glue_value(f"rerun_sbs_source_{page}", source)
    return table


def styled(frame: pd.DataFrame):
    """The side-by-side table for the page: names left, values right."""
    text = [c for c in frame.columns if c in ("Page", "Quantity")]
    return (frame.style.hide(axis="index")
            .set_properties(subset=text, **{"text-align": "left"})
            .set_properties(subset=[c for c in frame.columns if c not in text],
                            **{"text-align": "right"})
            .set_table_attributes('class="dataframe jawlab-table jawlab-rerun-table"'))


def side_by_side_cells(page: str, *, baseline: str | None, compute: str = "") -> list[dict]:
    """The cells a rerun appends to ``page``: a hidden code cell calling
    :func:`show_side_by_side` (after ``compute``, code that sets ``computed``, a dict of the
    paper's parameters' tables by CSV name), and the section that shows its table."""
    code = ("# This rerun beside the paper's parameters (added by jawlab notebook).\n"
            "from jawlab.book import headline as _headline\n\n"
            "computed = None\n" + compute
            + f"_headline.show_side_by_side({page!r}, tooth=tooth, baseline={baseline!r}, "
            "computed=computed)\n")
    label = f"rerun-side-by-side-{page}"
    text = (f"({label})=\n## This rerun beside the paper's parameters\n\n"
            f"```{{glue:figure}} rerun_sbs_{page}\n:name: tbl-{label}\n\n"
            "**This rerun beside the paper's parameters.** The page's headline numbers, read "
            "from its tables, in this rerun and with the paper's parameters; the difference is "
            "this rerun's minus the paper's. The paper's parameters' values: "
            f"{{glue:text}}`rerun_sbs_source_{page}`. "
            f"{{download}}`Download as CSV <tables/{TABLE.format(page=page)}>`\n```\n")
    return [{"cell_type": "code", "source": code, "tags": ["remove-cell"]},
            {"cell_type": "markdown", "source": text}]


#: Code that computes the paper's parameters' tables in the rerun, for the pages where that
#: is cheap (the tooth sweep at the defaults: seconds), keyed by page.
CHEAP_BASELINES = {
    "peaks": ("from jawlab import experiments as _experiments\n"
              "from jawlab.model.params import load_params as _load_params\n"
              "computed = {'peaks-all.csv': _experiments.sweep(_load_params(None, []), "
              "solver='static')}\n"),
}


def gathered(tables: str | Path = "tables", pages: tuple[str, ...] = tuple(PAGES)
             ) -> pd.DataFrame | None:
    """Every page's side-by-side table found in ``tables``, in page order (None if none)."""
    found = [pd.read_csv(Path(tables) / TABLE.format(page=p), keep_default_na=False,
                         na_values=[""], dtype={"paper_text": str, "rerun_text": str})
             for p in pages if (Path(tables) / TABLE.format(page=p)).is_file()]
    if not found:
        return None
    out = pd.concat(found, ignore_index=True)
    for c in ("paper_text", "rerun_text"):
        out[c] = out[c].fillna("")
    out["changed"] = out["changed"].astype("boolean")
    return out


def with_paper_values(table: pd.DataFrame) -> tuple[pd.DataFrame, list[str]]:
    """The rows of a gathered table whose paper's-parameters value is known, and the pages
    (in order) that have none (the intro lists those pages instead of their rows)."""
    known = table.paper_value.notna() | (table.paper_text.fillna("").astype(str) != "")
    pages = list(dict.fromkeys(table.page))
    have = set(table.page[known])
    return table[known].reset_index(drop=True), [p for p in pages if p not in have]
