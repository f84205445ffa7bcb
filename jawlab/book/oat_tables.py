"""Tables of the one-at-a-time chapter (``notebooks/sensitivity.ipynb``: the paper's Tables 3-4).

The inputs are :meth:`jawlab.experiments.cases.OATResult.design_table` and the Table 4
comparison of :func:`jawlab.paper.compare.table4_comparison`; the outputs are
:class:`pandas.DataFrame` or plain Python values, so that the same values feed a figure, a
downloadable CSV and the glued prose (:mod:`jawlab.book.chapters.sensitivity`).

Published values (the paper's Table 4, :mod:`jawlab.paper.published`) are only ever placed
beside jawlab's own, never computed with.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from jawlab.book import sensitivity_inputs as si
from jawlab.model.inputs import OAT_PARAMETERS, Group, paper_groups
from jawlab.model.names import (
    DIRECTION_ADJECTIVES,
    STIFFNESS_LABELS,
    TABLE4_DIRECTIONS,
    in_sentence,
    output_label,
    parameter_label,
)
from jawlab.model.params import JawParams
from jawlab.paper.compare import PUBLISHED_LOCATIONS


# ------------------------------------------------------------------ Table 3: the design
def table3(groups: Sequence[Group] | None = None) -> pd.DataFrame:
    """The paper's Table 3 as jawlab reads it: each landmark's half-range per axis (cm)."""
    groups = paper_groups() if groups is None else groups
    rows = [{"landmark": g.label, "x_cm": h[0], "y_cm": h[1], "z_cm": h[2]}
            for g in groups if g.kind == "landmark" for h in [g.entry["half_range"]]]
    return pd.DataFrame(rows)


def stiffness_levels(params: JawParams) -> pd.DataFrame:
    """The stiffness levels of the one-at-a-time design (N/m), with the best estimate."""
    rows = []
    for name in si.STIFFNESSES:
        levels = si.groups()[name].levels
        row = {"parameter": STIFFNESS_LABELS[name],
               "best_estimate_N_per_m": si.stiffness_value(params, name)}
        row.update({f"level_{i + 1}": v for i, v in enumerate(levels)})
        rows.append(row)
    return pd.DataFrame(rows)


def design_size(design_table: pd.DataFrame, params: JawParams, patterns: int = 256
                ) -> dict[str, int]:
    """Counts of an :meth:`jawlab.experiments.cases.OATResult.design_table`.

    ``sets``: parameter sets solved (the best estimate once, then every level of every
    input); ``varied_sets``: the sets that vary one input (what the paper counts);
    ``centre_repeats``: varied sets equal to the best estimate (a landmark grid's centre,
    a stiffness level equal to ``params``' value); ``equilibria``: sets x ``patterns``.
    """
    groups = si.groups()
    varied = design_table[design_table.parameter != "best_estimate"]
    repeats = 0
    for row in varied.itertuples(index=False):
        overrides = json.loads(row.overrides)
        key = groups[row.parameter].key
        repeats += bool(np.allclose(overrides[key], params.get(key)))
    per = varied.groupby("parameter").size()
    landmark_points = per.reindex([p for p in si.LANDMARKS if p in per.index])
    stiffness_points = per.reindex([p for p in si.STIFFNESSES if p in per.index])
    return {
        "sets": len(design_table),
        "varied_sets": len(varied),
        "inputs": int(per.size),
        "landmarks": int(landmark_points.size),
        "stiffnesses": int(stiffness_points.size),
        "points_per_landmark": int(landmark_points.max()) if landmark_points.size else 0,
        "levels_per_stiffness": int(stiffness_points.max()) if stiffness_points.size else 0,
        "centre_repeats": repeats,
        "patterns": patterns,
        "equilibria": len(design_table) * patterns,
        "varied_equilibria": len(varied) * patterns,
    }


def stiffness_ratios(params: JawParams) -> dict[str, list[float]]:
    """The food-to-TMJ stiffness ratios the one-at-a-time design visits: along the food
    row (food levels over the TMJ best estimate) and along the TMJ row (the food best
    estimate over the TMJ levels), each in increasing order."""
    groups = si.groups()
    food = [lv / params.tmj_stiffness for lv in groups["food_stiffness"].levels]
    tmj = [params.food_stiffness / lv for lv in groups["tmj_stiffness"].levels]
    return {"food_row": sorted(food), "tmj_row": sorted(tmj)}


def flagged_cells(comparison: pd.DataFrame, source: str = "ours",
                  locations: Sequence[str] = PUBLISHED_LOCATIONS) -> pd.DataFrame:
    """The Table 4 cells marked *** (percent > 90) by jawlab or (``source="published"``)
    by the paper, at ``locations``."""
    col = "flag" if source == "ours" else "published_flag"
    sub = comparison[comparison.location.isin(locations)
                     & (comparison.parameter != "best_estimate")]
    return sub[sub[col].astype("boolean").fillna(False).astype(bool)].reset_index(drop=True)


def cells_text(cells: pd.DataFrame) -> str:
    """``temporalis origin (tooth, retractive), ...`` for the prose."""
    return "; ".join(f"{in_sentence(parameter_label(r.parameter))} "
                     f"({in_sentence(output_label(r.location, r.direction))})"
                     for r in cells.itertuples()) or "none"


def cell_keys_list(cells: pd.DataFrame) -> list[tuple[str, str, str]]:
    """(parameter, location, direction) of each row, in order."""
    return list(zip(cells.parameter, cells.location, cells.direction, strict=True))


def cell_keys(cells: pd.DataFrame) -> set[tuple[str, str, str]]:
    """(parameter, location, direction) of the rows, as a set."""
    return set(cell_keys_list(cells))


def flag_agreement(comparison: pd.DataFrame,
                   locations: Sequence[str] = PUBLISHED_LOCATIONS) -> dict[str, Any]:
    """The *** cells of both: how many the paper marks, how many of those jawlab marks
    too, and (as text for the prose) the paper's cells, jawlab's extra ones and the
    paper's that jawlab misses."""
    ours = flagged_cells(comparison, "ours", locations)
    paper = flagged_cells(comparison, "published", locations)
    common = cell_keys(ours) & cell_keys(paper)
    extra = ours[[k not in common for k in cell_keys_list(ours)]]
    missing = paper[[k not in common for k in cell_keys_list(paper)]]
    return {"paper": len(paper), "ours": len(ours), "common": len(common),
            "extra": len(extra), "missing": len(missing), "paper_text": cells_text(paper),
            "extra_text": cells_text(extra), "missing_text": cells_text(missing)}


MINUS = "\u2212"


def _signed(value: float, digits: int = 1) -> str:
    """``-0.3`` -> ``−0.3`` (a true minus sign), ``0.2`` -> ``+0.2``."""
    return f"{value:+.{digits}f}".replace("-", MINUS)


NO_BREAK_DASH = "\u2060–\u2060"  # an en dash that a browser will not break a line at


def _fixed(value: float, digits: int) -> str:
    """``value`` to ``digits`` decimals, a value that rounds to zero without a sign (a
    one-sided joint's peak of −1e-13 N printed "-0")."""
    text = f"{value:.{digits}f}"
    return text[1:] if text.startswith("-") and float(text) == 0 else text


def _range_text(lo: float, hi: float, digits: int) -> str:
    return f"{_fixed(lo, digits)}{NO_BREAK_DASH}{_fixed(hi, digits)}"


def _percent_text(pct: float, flag: bool) -> str:
    if not np.isfinite(pct):
        return ""
    return f"{pct:.0f}" + ("\u00a0***" if flag else "")


def table4_display(comparison: pd.DataFrame, location: str) -> pd.DataFrame:
    """One location of Table 4 for reading: a row per input and direction (the paper's
    order), with the paper's range and percentage (if published), jawlab's, and the
    differences of the minimum and the maximum (jawlab minus paper, N).

    Ranges read ``min–max`` in whole newtons, as the paper printed them (the differences
    keep a decimal); percentages are range ÷ best estimate, with ``***`` above
    90 %.  The best-estimate row gives the unperturbed peak.  The input's name is written
    on the first of its rows only.
    """
    sub = comparison[comparison.location == location]
    published = bool(sub.published.any())
    rows = []
    for parameter in ("best_estimate", *OAT_PARAMETERS):
        p = sub[sub.parameter == parameter].set_index("direction")
        if p.empty:
            continue
        best = parameter == "best_estimate"
        for k, d in enumerate(d for d in TABLE4_DIRECTIONS if d in p.index):
            r = p.loc[d]
            row = {"input": parameter_label(parameter) if k == 0 else "",
                   "direction": DIRECTION_ADJECTIVES[d].capitalize()}
            if published:
                row["paper_N"] = (f"{r.published_min_N:.0f}" if best else
                                  _range_text(r.published_min_N, r.published_max_N, 0))
                row["paper_percent"] = "" if best else _percent_text(
                    r.published_percent, bool(r.published_flag))
            row["jawlab_N"] = (_fixed(r.min_N, 0) if best else _range_text(r.min_N, r.max_N, 0))
            row["jawlab_percent"] = "" if best else _percent_text(r.percent, bool(r.flag))
            if published:
                row["difference_N"] = (_signed(r.diff_min_N) if best else
                                       f"{_signed(r.diff_min_N)}\u202f/\u202f{_signed(r.diff_max_N)}")
            rows.append(row)
    return pd.DataFrame(rows)


def table4_tidy(comparison: pd.DataFrame, location: str) -> pd.DataFrame:
    """The data of :func:`table4_display` at ``location``, one row per input and direction,
    numbers as numbers (N, %): what its CSV download holds."""
    sub = comparison[comparison.location == location]
    cols = ["parameter", "direction", "published_min_N", "published_max_N",
            "published_percent", "min_N", "max_N", "percent", "diff_min_N", "diff_max_N"]
    return sub[cols].rename(columns={"percent": "jawlab_percent", "min_N": "jawlab_min_N",
                                     "max_N": "jawlab_max_N"}).reset_index(drop=True)


def difference_matrix(comparison: pd.DataFrame, value: str = "worst_abs_diff_N") -> pd.DataFrame:
    """Published cells as a matrix for a heat map: a row per Table 4 parameter (paper's
    order, best estimate first), a column per (location, direction)."""
    pub = comparison[comparison.published]
    wide = pub.pivot_table(index="parameter", columns=["location", "direction"], values=value,
                           sort=False)
    rows = [p for p in ("best_estimate", *OAT_PARAMETERS) if p in wide.index]
    cols = [(loc, d) for loc in PUBLISHED_LOCATIONS for d in TABLE4_DIRECTIONS
            if (loc, d) in wide.columns]
    return wide.loc[rows, cols]

