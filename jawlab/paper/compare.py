"""The rules that compare jawlab's numbers with the paper's Table 4: one comparison,
cell by cell, and the counts the pages cite.  No computation of results here: the
inputs are jawlab's tables (:mod:`jawlab.experiments.oat`) and the published ones
(:mod:`jawlab.paper.published`)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from jawlab.model.directions import LOCATIONS
from jawlab.model.names import TABLE4_DIRECTIONS

#: Table 4's *** mark: a peak's range over its best estimate above this percentage.
FLAG_PERCENT = 90.0
#: Agreement bands for a published Table 4 cell (N).
TOLERANCES_N = (2.0, 5.0)
#: The locations the paper's Table 4 covers (jawlab adds the right TMJ).
PUBLISHED_LOCATIONS = ("tooth", "tmj_left")


def with_flags(table4: pd.DataFrame) -> pd.DataFrame:
    """A Table 4 (``percent`` per cell) with the paper's *** rule applied: ``flag``."""
    return table4.assign(flag=table4.percent > FLAG_PERCENT)


# ------------------------------------------------------------------ Table 4: comparison
def table4_comparison(ours: pd.DataFrame, published: pd.DataFrame) -> pd.DataFrame:
    """Every cell of Table 4, jawlab beside the paper, one row per
    (parameter, location, direction), in the paper's row and column order.

    ``ours``: :meth:`jawlab.experiments.cases.OATResult.table4` (all three locations);
    ``published``: :func:`jawlab.paper.published.table4`.  The best-estimate row is included
    (min = max = the unperturbed peak); right-TMJ rows have no published values.
    ``diff_*_N`` are jawlab minus paper; ``flags_agree`` compares the *** marks
    (percent > 90) and is missing where the paper has no value.
    """
    ours = with_flags(ours)
    best = ours.drop_duplicates(["location", "direction"])[["location", "direction", "best_N"]]
    best_rows = best.assign(parameter="best_estimate", min_N=best.best_N, max_N=best.best_N,
                            percent=np.nan, flag=False)
    allrows = pd.concat([best_rows, ours], ignore_index=True)
    pub = published.rename(columns={"min_N": "published_min_N", "max_N": "published_max_N",
                                    "percent": "published_percent"})
    pub["published_flag"] = pub.published_percent > FLAG_PERCENT
    pub.loc[pub.parameter == "best_estimate", "published_flag"] = False
    out = allrows.merge(pub, on=["parameter", "location", "direction"], how="left")
    out["published"] = out.published_min_N.notna()
    out["published_flag"] = out.published_flag.astype("boolean")
    out.loc[~out.published, "published_flag"] = pd.NA
    out["diff_min_N"] = out.min_N - out.published_min_N
    out["diff_max_N"] = out.max_N - out.published_max_N
    out["worst_abs_diff_N"] = out[["diff_min_N", "diff_max_N"]].abs().max(axis=1, skipna=False)
    out["diff_percent"] = out.percent - out.published_percent
    out["flags_agree"] = (out.flag == out.published_flag).astype("boolean")
    out.loc[~out.published, "flags_agree"] = pd.NA
    # The paper's rows in its order, then any rows beyond its table (ours).
    rows = list(dict.fromkeys([*published.parameter, *ours.parameter]))
    order = {p: i for i, p in enumerate(rows)}
    out = out.assign(
        _p=out.parameter.map(order), _l=out.location.map({k: i for i, k in enumerate(LOCATIONS)}),
        _d=out.direction.map({k: i for i, k in enumerate(TABLE4_DIRECTIONS)}),
    ).sort_values(["_l", "_p", "_d"]).drop(columns=["_p", "_l", "_d"])
    cols = ["parameter", "location", "direction", "published_min_N", "published_max_N",
            "published_percent", "published_flag", "min_N", "max_N", "best_N", "percent", "flag",
            "diff_min_N", "diff_max_N", "worst_abs_diff_N", "diff_percent", "flags_agree",
            "published"]
    return out[cols].reset_index(drop=True)


def table4_summary(comparison: pd.DataFrame, exclude: str = "food_stiffness") -> dict[str, Any]:
    """Counts and extremes of a :func:`table4_comparison` over its published cells.

    ``*_varied``: the perturbation cells outside the ``exclude`` row;
    ``*_with_best``: the same plus the best-estimate cells.  ``worst_*``: the varied cell
    (outside ``exclude``) with the largest |difference|.  ``excluded_*``: that row's largest
    percentage in jawlab and in the paper, and the cell it is in.
    """
    pub = comparison[comparison.published]
    varied = pub[(pub.parameter != "best_estimate") & (pub.parameter != exclude)]
    with_best = pub[pub.parameter != exclude]
    best = pub[pub.parameter == "best_estimate"]
    excluded = pub[pub.parameter == exclude]
    perturbed = pub[pub.parameter != "best_estimate"]
    lo, hi = TOLERANCES_N
    worst = varied.loc[varied.worst_abs_diff_N.idxmax()]
    out: dict[str, Any] = {
        "cells_published": len(pub),
        "cells_varied": len(varied),
        "cells_with_best": len(with_best),
        "within_lo_varied": int((varied.worst_abs_diff_N <= lo).sum()),
        "within_hi_varied": int((varied.worst_abs_diff_N <= hi).sum()),
        "within_lo_with_best": int((with_best.worst_abs_diff_N <= lo).sum()),
        "within_hi_with_best": int((with_best.worst_abs_diff_N <= hi).sum()),
        "best_worst_abs_diff_N": float(best.worst_abs_diff_N.max()),
        "worst_parameter": str(worst.parameter),
        "worst_location": str(worst.location),
        "worst_direction": str(worst.direction),
        "worst_diff_N": float(worst.diff_min_N if abs(worst.diff_min_N) >= abs(worst.diff_max_N)
                              else worst.diff_max_N),
        "worst_abs_diff_N": float(worst.worst_abs_diff_N),
        "max_abs_diff_percent_varied": float(varied.diff_percent.abs().max()),
        "flags_published": int(perturbed.published_flag.astype(bool).sum()),
        "flags_ours": int(perturbed.flag.sum()),
        "flags_agree": int(perturbed.flags_agree.astype(bool).sum()),
        "cells_perturbed": len(perturbed),
        "flags_agree_varied": int(varied.flags_agree.astype(bool).sum()),
    }
    if len(excluded):
        top = excluded.loc[excluded.percent.idxmax()]
        out.update({
            "excluded_max_percent": float(top.percent),
            "excluded_max_published_percent": float(excluded.published_percent.max()),
            "excluded_location": str(top.location), "excluded_direction": str(top.direction),
            "excluded_min_N": float(top.min_N), "excluded_max_N": float(top.max_N),
            "excluded_worst_abs_diff_N": float(excluded.worst_abs_diff_N.max()),
            "excluded_flags_ours": int(excluded.flag.sum()),
        })
    return out


def row_max_percent(comparison: pd.DataFrame, parameter: str, location: str | None = None,
                    source: str = "ours") -> float:
    """The largest percentage of one Table 4 row (jawlab's, or the paper's with
    ``source="published"``), over every direction of ``location`` (default: all)."""
    sub = comparison[comparison.parameter == parameter]
    if location is not None:
        sub = sub[sub.location == location]
    col = "percent" if source == "ours" else "published_percent"
    return float(sub[col].max())


def cell(comparison: pd.DataFrame, parameter: str, location: str, direction: str) -> pd.Series:
    """One row of a :func:`table4_comparison`."""
    sub = comparison[(comparison.parameter == parameter) & (comparison.location == location)
                     & (comparison.direction == direction)]
    if len(sub) != 1:
        raise KeyError(f"no Table 4 cell {parameter}/{location}/{direction}")
    return sub.iloc[0]


def compare_table4(ours: pd.DataFrame, published: pd.DataFrame) -> pd.DataFrame:
    """The published perturbation cells of :func:`table4_comparison` (the paper's table
    covers the tooth and the left TMJ), in its order."""
    out = table4_comparison(ours, published)
    out = out[out.published & (out.parameter != "best_estimate")]
    return out.drop(columns=["published"]).reset_index(drop=True)
