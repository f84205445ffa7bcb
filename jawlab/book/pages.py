"""What a book notebook uses to hand its results to the page's prose.

Numbers go through myst-nb's ``glue`` as plain Python values (myst-nb formats
them with ``{glue:text}`name:.1f```; it cannot format numpy scalars), figures and
tables are glued for ``{glue:figure}``, and every table is also written as CSV
to ``tables/`` next to the executed notebook, for a ``{download}`` link.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

TABLE_DIR = "tables"
_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def sci_text(value: float, digits: int = 2) -> str:
    """``3.7e5`` -> ``3.7 × 10⁵`` (``digits`` significant figures)."""
    mantissa, exponent = f"{float(value):.{digits - 1}e}".split("e")
    exponent = str(int(exponent))
    if exponent == "0":
        return mantissa
    return f"{mantissa} × 10{exponent.translate(_SUPERSCRIPT)}"


def plain_number(value: float) -> str:
    """A table cell: ``100,000``, ``9.81``, ``1079.9``; below 10⁻³ in scientific notation."""
    value = float(value)
    if abs(value) >= 1e4:
        return f"{value:,.0f}"
    if 0 < abs(value) < 1e-3:
        return sci_text(value, 2)
    return f"{value:.6g}"


def glue_number(name: str, value: Any) -> None:
    """Glue a number for ``{glue:text}`name:.1f``` in the prose."""
    from myst_nb import glue

    if hasattr(value, "item"):
        value = value.item()
    glue(name, value, display=False)


def glue_value(name: str, value: Any) -> None:
    """Glue one entry of a chapter's numbers (:mod:`jawlab.book.chapters`): text as text
    (``{glue:text}`name```), numbers as plain Python numbers."""
    from myst_nb import glue

    if isinstance(value, str):
        glue(name, value, display=False)
    else:
        glue_number(name, value)


class Prose(str):
    """A glued note of one or more sentences, pasted as text of its paragraph with
    ``{glue:md}`name``` rather than in the bold of ``{glue:text}`` (a note of several
    lines read heavy in bold).  :func:`glue_value` glues it as any text (its text/plain
    is the string's); the empty note pastes nothing."""

    def _repr_markdown_(self) -> str:
        return str(self)


def glue_sci(name: str, value: float, digits: int = 2) -> None:
    """Glue a number as text in scientific notation (``1.3 × 10⁻⁴``), for
    ``{glue:text}`name```."""
    from myst_nb import glue

    glue(name, sci_text(value, digits), display=False)


def glue_figure(name: str, fig) -> None:
    """Glue a matplotlib figure for ``{glue:figure}`` and close it (no second copy)."""
    import matplotlib.pyplot as plt
    from myst_nb import glue

    glue(name, fig, display=False)
    plt.close(fig)


def table_path(csv: str) -> Path:
    """Where a notebook writes the CSV ``csv``: ``tables/`` next to it."""
    return Path(TABLE_DIR) / csv


#: Typographic characters the pages use that a CSV reader should never meet: the true
#: minus sign and the word joiner are written as "-" and nothing.
_CSV_PLAIN = str.maketrans({"\u2212": "-", "\u2060": ""})
#: Each table's columns, documented next to it (collected into the supplement's
#: ``tables/columns.csv``).
COLUMNS_SUFFIX = ".columns.json"


def tidy_for_csv(frame):
    """``frame`` as a downloadable table: text columns with typographic minus signs and
    word joiners replaced by plain characters (numbers stay numbers, at full precision)."""
    from pandas.api.types import is_bool_dtype, is_numeric_dtype

    out = frame.copy()
    for column in out.columns:
        if not (is_numeric_dtype(out[column]) or is_bool_dtype(out[column])):
            out[column] = out[column].map(
                lambda v: v.translate(_CSV_PLAIN) if isinstance(v, str) else v)
    return out


def write_table(frame, csv: str, labels: Mapping[str, str] | None = None) -> None:
    """Write ``frame`` (full precision, plain characters) to ``tables/<csv>`` next to the
    notebook, and its columns' documentation (the page's header for each, where it has
    one) to ``tables/<csv>.columns.json``."""
    import json

    path = table_path(csv)
    path.parent.mkdir(parents=True, exist_ok=True)
    tidy = tidy_for_csv(frame)
    tidy.to_csv(path, index=False)
    labels = dict(labels or {})
    doc = [{"column": str(c), "dtype": str(tidy[c].dtype),
            "label": str(labels.get(c, "")).translate(_CSV_PLAIN)} for c in tidy.columns]
    path.with_name(path.name + COLUMNS_SUFFIX).write_text(json.dumps(doc, indent=1), "utf-8")


def glue_table(name: str, frame, csv: str, formats: Mapping[str, Any] | None = None,
               labels: Mapping[str, str] | None = None, tidy=None,
               right: Sequence[str] = ()) -> None:
    """Write ``frame`` to ``tables/<csv>`` and glue it as a formatted HTML table.

    ``formats``: column -> format spec (e.g. ``"{:.1f}"``) or function; ``labels``: column -> header
    shown on the page (the CSV keeps the machine-friendly names).  ``tidy``: the data to
    download instead of ``frame``, where the page shows a display layout of it (text
    ranges, names on the first of several rows).  Numbers are aligned right, text left,
    but the text columns in ``right`` (numbers shown with a mark).
    """
    from myst_nb import glue
    from pandas.api.types import is_numeric_dtype

    write_table(frame if tidy is None else tidy, csv, labels)
    labels = dict(labels or {})
    shown = frame.rename(columns=labels)
    fmt = {labels.get(k, k): v for k, v in (formats or {}).items()}
    flush = {labels.get(k, k) for k in right}
    text = [c for c in shown.columns if not is_numeric_dtype(shown[c]) and c not in flush]
    numbers = [c for c in shown.columns if c not in text]
    styler = (shown.style.format(fmt, na_rep="–").hide(axis="index")
              .set_properties(subset=text, **{"text-align": "left"})
              .set_properties(subset=numbers, **{"text-align": "right"})
              .set_table_attributes('class="dataframe jawlab-table"'))
    glue(name, styler, display=False)


def factor_text(f: float) -> str:
    """``0.25`` -> ``¼``, ``4.0`` -> ``4``."""
    return {0.25: "¼", 0.5: "½"}.get(float(f), f"{float(f):g}")


def p_text(p: float) -> str:
    """A p-value for a table: ``3.2 × 10⁻⁹``; below double precision ``< 10⁻³⁰⁰``."""
    if not np.isfinite(p):
        return "–"
    return "< 10⁻³⁰⁰" if p < 1e-300 else sci_text(p, 2)
