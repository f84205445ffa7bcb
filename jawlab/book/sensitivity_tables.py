"""Tables and summaries of the two sensitivity chapters, shaped from jawlab's results.

``notebooks/sensitivity.ipynb`` (the paper's one-at-a-time analysis, its Tables 3-4) and
``notebooks/global.ipynb`` (Morris and Sobol' over all 29 inputs at once) call these and
plot; nothing here solves the model or draws.  The inputs are the tidy tables that
:mod:`jawlab.experiments.cases`, :mod:`jawlab.experiments.inputs` and :mod:`jawlab.experiments.global_sensitivity`
return; the outputs are :class:`pandas.DataFrame` or plain Python numbers, so that the
same values feed a figure, a downloadable CSV and the glued prose.

Published values (the paper's Table 4, :mod:`jawlab.paper.published`) are only ever placed
beside jawlab's own, never computed with.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from jawlab.model.directions import (  # noqa: F401  (HEADLINE, ST_CONF_LIMIT: for the pages)
    HEADLINE,
    LOCATIONS,
    ST_CONF_LIMIT,
)
from jawlab.model.inputs import (  # noqa: F401  (OAT_PARAMETERS: for the pages)
    OAT_PARAMETERS,
    Factor,
    Group,
    all_factors,
    input_groups,
    paper_groups,
)
from jawlab.model.names import (  # noqa: F401  (re-exported for the pages)
    AXIS_NAMES,
    STIFFNESS_LABELS,
    TABLE4_DIRECTIONS,
    in_sentence,
    output_label,
    parameter_label,
)
from jawlab.model.names import DIRECTION_ADJECTIVES as DIRECTION_NAMES  # noqa: F401
from jawlab.model.names import LOCATION_SHORT as LOCATION_NAMES  # noqa: F401
from jawlab.model.params import JawParams
from jawlab.paper.compare import (  # noqa: F401  (re-exported for the pages)
    FLAG_PERCENT,
    PUBLISHED_LOCATIONS,
    TOLERANCES_N,
    cell,
    row_max_percent,
    table4_comparison,
    table4_summary,
)

#: The paper's Table 4 rows (the shipped ranges file), and their two kinds.
LANDMARKS = tuple(g.name for g in paper_groups() if g.kind == "landmark")
STIFFNESSES = tuple(g.name for g in paper_groups() if g.kind == "stiffness")
#: Percentiles bounding the "middle" of a sampled distribution (its central 90 %).
PERCENTILES = (5, 95)
#: An input is "influential" for an output where its total index ST reaches this (the
#: values Fig. G3 writes in).
ST_INFLUENTIAL = 0.05

# Some imports above are re-exported for the sensitivity pages (noqa: F401 on them).


@functools.cache
def _factors() -> dict[str, Factor]:
    """The shipped inputs by name (read once: labels are looked up per table row)."""
    return {f.name: f for f in all_factors(input_groups())}


@functools.cache
def _groups() -> dict[str, Group]:
    return {g.name: g for g in input_groups()}


def oat_levels(name: str) -> tuple:
    """The one-at-a-time levels of the input group ``name`` (values or landmark offsets)."""
    return _groups()[name].levels


def input_group(name: str) -> str:
    """The Table 4 row a global input belongs to: ``masseter_origin_z`` -> ``masseter_origin``."""
    try:
        return _factors()[name].group
    except KeyError:
        raise KeyError(f"not a global-sensitivity input: {name!r}") from None


def input_label(name: str) -> str:
    """``masseter_origin_z`` -> ``Masseter origin z``; ``tmj_stiffness`` -> ``TMJ stiffness``."""
    return _factors()[name].label


def _stiffness_value(params: JawParams, name: str) -> float:
    return float(params.get(_groups()[name].key))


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
    for name in STIFFNESSES:
        levels = _groups()[name].levels
        row = {"parameter": STIFFNESS_LABELS[name],
               "best_estimate_N_per_m": _stiffness_value(params, name)}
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
    import json

    groups = _groups()
    varied = design_table[design_table.parameter != "best_estimate"]
    repeats = 0
    for row in varied.itertuples(index=False):
        overrides = json.loads(row.overrides)
        key = groups[row.parameter].key
        repeats += bool(np.allclose(overrides[key], params.get(key)))
    per = varied.groupby("parameter").size()
    landmark_points = per.reindex([p for p in LANDMARKS if p in per.index])
    stiffness_points = per.reindex([p for p in STIFFNESSES if p in per.index])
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
    groups = _groups()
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


def _range_text(lo: float, hi: float, digits: int) -> str:
    return f"{lo:.{digits}f}{NO_BREAK_DASH}{hi:.{digits}f}"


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
                   "direction": DIRECTION_NAMES[d].capitalize()}
            if published:
                row["paper_N"] = (f"{r.published_min_N:.0f}" if best else
                                  _range_text(r.published_min_N, r.published_max_N, 0))
                row["paper_percent"] = "" if best else _percent_text(
                    r.published_percent, bool(r.published_flag))
            row["jawlab_N"] = (f"{r.min_N:.0f}" if best else _range_text(r.min_N, r.max_N, 0))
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


# ------------------------------------------------------------------ global: inputs
def global_inputs(params: JawParams, factors: Sequence[Factor], *, compact: bool = False
                  ) -> pd.DataFrame:
    """The inputs of a global analysis (:mod:`jawlab.model.inputs`), readable: the landmark,
    spring or muscle, the axis, the best estimate, the sampled range and its distribution.

    ``compact``: for a page, the landmark's name on its first row only and the axis as a
    single letter."""
    rows = []
    for f in factors:
        lo, hi = (f.value(b) for b in f.bounds)
        if f.how == "offset":
            axis = "xyz"[f.component]
            centre = float(params.vector_cm(f.key)[f.component])
            rows.append({"input": f.name, "parameter": parameter_label(f.group),
                         "axis": axis if compact else AXIS_NAMES[axis],
                         "best_estimate": centre, "lower": centre + lo, "upper": centre + hi,
                         "unit": "cm", "distribution": f.distribution})
        elif f.how == "scale":
            rows.append({"input": f.name, "parameter": f"{f.label} (× Table 1 force)",
                         "axis": "", "best_estimate": 1.0, "lower": lo, "upper": hi,
                         "unit": "factor", "distribution": f.distribution})
        else:
            rows.append({"input": f.name, "parameter": STIFFNESS_LABELS.get(f.group, f.label),
                         "axis": "", "best_estimate": float(params.get(f.key)), "lower": lo,
                         "upper": hi, "unit": f.unit, "distribution": f.distribution})
    out = pd.DataFrame(rows)
    if compact:
        out.loc[out.parameter.duplicated(), "parameter"] = ""
    return out


# ------------------------------------------------------------------ global: indices
def labelled(table: pd.DataFrame) -> pd.DataFrame:
    """``table`` with readable ``input`` and ``output`` columns added."""
    return table.assign(
        input=table.parameter.map(input_label),
        output=[output_label(a, b) for a, b in zip(table.location, table.direction, strict=True)])


def sobol_table(indices: pd.DataFrame) -> pd.DataFrame:
    """Sobol' indices with readable input and output names and the interaction part
    ``ST - S1`` of each input."""
    t = labelled(indices)
    return t.assign(interaction=t.ST - t.S1)[
        ["location", "direction", "output", "parameter", "input", "S1", "S1_conf", "ST",
         "ST_conf", "interaction"]]


def top_inputs(indices: pd.DataFrame, location: str, direction: str, k: int = 10,
               by: str = "ST") -> pd.DataFrame:
    """The ``k`` inputs with the largest ``by`` (``ST``, ``S1`` or ``mu_star``) for one output."""
    sub = indices[(indices.location == location) & (indices.direction == direction)]
    return labelled(sub.sort_values(by, ascending=False).head(k)).reset_index(drop=True)


def index_matrix(indices: pd.DataFrame, value: str = "ST",
                 outputs: Sequence[tuple[str, str]] | None = None) -> pd.DataFrame:
    """An index as a matrix: a row per input (problem order), a column per output
    (location, direction), for a heat map."""
    wide = indices.pivot_table(index="parameter", columns=["location", "direction"],
                               values=value, sort=False)
    names = list(dict.fromkeys(indices.parameter))
    if outputs is None:
        outputs = [(loc, d) for loc in LOCATIONS for d in TABLE4_DIRECTIONS]
    return wide.loc[names, [o for o in outputs if o in wide.columns]]


def output_summary(indices: pd.DataFrame, k: int = 3) -> pd.DataFrame:
    """Per output: the sum of the first-order indices, the share of variance left to
    interactions (1 - sum S1), the input with the largest ``ST - S1``, the largest
    ST confidence half-width, and the ``k`` inputs of largest ST."""
    rows = []
    for (loc, d), grp in indices.groupby(["location", "direction"], sort=False):
        grp = grp.assign(interaction=grp.ST - grp.S1).sort_values("ST", ascending=False)
        inter = grp.loc[grp.interaction.idxmax()]
        rows.append({
            "location": loc, "direction": d, "output": output_label(loc, d),
            "sum_S1": float(grp.S1.sum()), "interactions": float(1.0 - grp.S1.sum()),
            "max_interaction_input": input_label(inter.parameter),
            "max_interaction": float(inter.interaction),
            "max_ST_conf": float(grp.ST_conf.max()),
            "top_inputs": ", ".join(input_label(p) for p in grp.parameter.head(k)),
            **{f"top{i + 1}": input_label(p) for i, p in enumerate(grp.parameter.head(k))},
            **{f"top{i + 1}_ST": float(v) for i, v in enumerate(grp.ST.head(k))},
        })
    out = pd.DataFrame(rows)
    return _sort_outputs(out)


def strength_effect(paper: pd.DataFrame, with_strength: pd.DataFrame, spread_paper: pd.DataFrame,
                    spread_strength: pd.DataFrame, k: int = 3) -> pd.DataFrame:
    """What uncertain muscle strength changes, per output: the ``k`` inputs of largest ST
    over the paper's inputs and over all of them (muscle strength too), the muscle-strength
    input of largest ST, its ST and rank, the summed ST of the strength inputs, whether the
    first input changes, and the coefficient of variation of the peak force without and
    with muscle strength (``spread_*``: :func:`output_spread` of the two samples)."""
    strength = {f.name for f in all_factors(input_groups()) if f.kind == "muscle_strength"}
    rows = []
    for (loc, d), grp in with_strength.groupby(["location", "direction"], sort=False):
        grp = grp.sort_values("ST", ascending=False).reset_index(drop=True)
        base = paper[(paper.location == loc) & (paper.direction == d)].sort_values(
            "ST", ascending=False)
        is_strength = grp.parameter.isin(strength)
        top_s = grp[is_strength].iloc[0]
        cv0 = spread_paper[(spread_paper.location == loc) & (spread_paper.direction == d)].cv
        cv1 = spread_strength[(spread_strength.location == loc)
                              & (spread_strength.direction == d)].cv
        rows.append({
            "location": loc, "direction": d, "output": output_label(loc, d),
            "top_paper": ", ".join(input_label(p) for p in base.parameter.head(k)),
            "top_all": ", ".join(input_label(p) for p in grp.parameter.head(k)),
            "first_paper": input_label(base.parameter.iloc[0]),
            "first_all": input_label(grp.parameter.iloc[0]),
            "first_changes": bool(base.parameter.iloc[0] != grp.parameter.iloc[0]),
            "strength_input": input_label(top_s.parameter),
            "strength_ST": float(top_s.ST),
            "strength_rank": int(grp.index[grp.parameter == top_s.parameter][0]) + 1,
            "strength_sum_ST": float(grp[is_strength].ST.sum()),
            "cv_paper": float(cv0.iloc[0]), "cv_all": float(cv1.iloc[0]),
        })
    return _sort_outputs(pd.DataFrame(rows))


def _sort_outputs(frame: pd.DataFrame) -> pd.DataFrame:
    key = {o: i for i, o in enumerate((loc, d) for loc in LOCATIONS for d in TABLE4_DIRECTIONS)}
    order = [key[(a, b)] for a, b in zip(frame.location, frame.direction, strict=True)]
    return frame.assign(_o=order).sort_values("_o").drop(columns="_o").reset_index(drop=True)


def rank_of(indices: pd.DataFrame, location: str, direction: str, parameter: str,
            by: str = "ST") -> int:
    """1-based rank of ``parameter`` among the inputs for one output (1: largest ``by``)."""
    sub = indices[(indices.location == location) & (indices.direction == direction)]
    ordered = sub.sort_values(by, ascending=False).parameter.tolist()
    return ordered.index(parameter) + 1


def outputs_in_top(indices: pd.DataFrame, parameter: str, k: int = 3, by: str = "ST") -> int:
    """For how many outputs ``parameter`` is among the ``k`` inputs of largest ``by``."""
    return sum(rank_of(indices, loc, d, parameter, by) <= k
               for loc, d in indices[["location", "direction"]].drop_duplicates().itertuples(
                   index=False))


def group_indices(indices: pd.DataFrame, value: str = "ST") -> pd.DataFrame:
    """Per output and Table 4 parameter: the largest ``value`` over its x/y/z components
    (a stiffness is its own single component) and the component it belongs to."""
    t = indices.assign(group=indices.parameter.map(input_group))
    idx = t.groupby(["location", "direction", "group"], sort=False)[value].idxmax()
    top = t.loc[idx.to_numpy()]
    return top.rename(columns={value: f"max_{value}", "parameter": "component"})[
        ["location", "direction", "group", f"max_{value}", "component"]].reset_index(drop=True)


def negligible_inputs(morris: pd.DataFrame, outputs: Sequence[tuple[str, str]],
                      fraction: float = 0.05) -> list[str]:
    """Inputs whose Morris mu* stays below ``fraction`` of the largest mu* of the same
    output, for every one of ``outputs`` (problem order)."""
    keep = None
    for loc, d in outputs:
        sub = morris[(morris.location == loc) & (morris.direction == d)]
        small = set(sub.parameter[sub.mu_star < fraction * sub.mu_star.max()])
        keep = small if keep is None else keep & small
    return [p for p in dict.fromkeys(morris.parameter) if p in (keep or set())]


def s2_table(s2: pd.DataFrame) -> pd.DataFrame:
    """Second-order indices with readable names of both inputs and of the output."""
    return s2.assign(
        input_1=s2.parameter_1.map(input_label), input_2=s2.parameter_2.map(input_label),
        output=[output_label(a, b) for a, b in zip(s2.location, s2.direction, strict=True)])


def sigma_over_mu_star(morris: pd.DataFrame, outputs: Sequence[tuple[str, str]],
                       fraction: float = 0.05) -> pd.Series:
    """Morris sigma / mu* of every input that is not negligible (mu* at least ``fraction``
    of the output's largest), over ``outputs``."""
    parts = []
    for loc, d in outputs:
        sub = morris[(morris.location == loc) & (morris.direction == d)]
        sub = sub[sub.mu_star >= fraction * sub.mu_star.max()]
        parts.append(sub.sigma / sub.mu_star)
    return pd.concat(parts, ignore_index=True)


def design_rows(num_vars: int, *, morris_r: int, sobol_n: Sequence[int],
                second_order_n: Sequence[int] = ()) -> int:
    """Parameter sets of SALib's designs: Morris r (D + 1), Sobol' N (D + 2) without and
    N (2D + 2) with second-order indices, summed."""
    return (morris_r * (num_vars + 1) + sum(n * (num_vars + 2) for n in sobol_n)
            + sum(n * (2 * num_vars + 2) for n in second_order_n))


def significant_pairs(s2: pd.DataFrame) -> pd.DataFrame:
    """Second-order indices whose 95 % interval excludes zero on either side
    (``|S2| > S2_conf``: a negative estimate is an artefact of the estimator, but one whose
    interval is wholly below zero is as far from "no interaction" as one wholly above),
    largest |S2| first."""
    sig = s2[(s2.S2 - s2.S2_conf > 0) | (s2.S2 + s2.S2_conf < 0)]
    return sig.iloc[np.argsort(-sig.S2.abs().to_numpy(), kind="stable")].reset_index(drop=True)


def s2_inputs(indices: pd.DataFrame, significant: pd.DataFrame, k: int = 4,
              outputs: Sequence[tuple[str, str]] = HEADLINE, limit: int | None = None
              ) -> list[str]:
    """The inputs a second-order figure draws: the ``k`` largest-ST inputs of each of
    ``outputs`` and both inputs of every significant pair of those outputs (problem
    order), so that every significant pair is on the figure.

    ``limit``: at most this many inputs, for a figure that must stay legible: both inputs
    of the significant pairs in order of |S2| (``significant`` comes largest first) while
    they fit, then the largest-ST inputs; the pairs left out are in the page's CSV."""
    pairs = [(r.parameter_1, r.parameter_2) for r in significant.itertuples(index=False)
             if (r.location, r.direction) in set(outputs)]
    top = headline_inputs(indices, k, outputs)
    if limit is None:
        chosen = set(top).union(*pairs) if pairs else set(top)
    else:
        chosen: set[str] = set()
        for pair in pairs:
            if len(chosen | set(pair)) <= limit:
                chosen |= set(pair)
        by_st = indices[indices.parameter.isin(top)].groupby("parameter").ST.max()
        for p in by_st.sort_values(ascending=False, kind="stable").index:
            if len(chosen) < limit:
                chosen.add(p)
    return [p for p in dict.fromkeys(indices.parameter) if p in chosen]


def s2_matrix(s2: pd.DataFrame, location: str, direction: str,
              inputs: Sequence[str]) -> pd.DataFrame:
    """S2 of one output among ``inputs`` as a symmetric matrix (NaN on the diagonal)."""
    sub = s2[(s2.location == location) & (s2.direction == direction)]
    m = pd.DataFrame(np.nan, index=list(inputs), columns=list(inputs))
    for r in sub.itertuples(index=False):
        if r.parameter_1 in m.index and r.parameter_2 in m.index:
            m.loc[r.parameter_1, r.parameter_2] = r.S2
            m.loc[r.parameter_2, r.parameter_1] = r.S2
    return m


def headline_inputs(indices: pd.DataFrame, k: int = 4,
                    outputs: Sequence[tuple[str, str]] = HEADLINE) -> list[str]:
    """The union of the ``k`` largest-ST inputs of each of ``outputs`` (problem order)."""
    chosen = set()
    for loc, d in outputs:
        chosen.update(top_inputs(indices, loc, d, k).parameter)
    return [p for p in dict.fromkeys(indices.parameter) if p in chosen]


# ------------------------------------------------------------------ global: outputs
def output_spread(Y: np.ndarray, best: pd.DataFrame,
                  outputs: Sequence[tuple[str, str]]) -> pd.DataFrame:
    """How much each peak force varies over a sample of the inputs: mean, standard
    deviation, coefficient of variation, 5th-95th percentiles and the extremes (N),
    beside the best-estimate peak (``best``: location, direction, force_N)."""
    Y = np.asarray(Y, dtype=float)
    b = best.set_index(["location", "direction"]).force_N
    rows = []
    for j, (loc, d) in enumerate(outputs):
        y = Y[:, j]
        rows.append({
            "location": loc, "direction": d, "output": output_label(loc, d),
            "best_N": float(b[(loc, d)]), "mean_N": float(y.mean()), "sd_N": float(y.std(ddof=1)),
            "cv": float(y.std(ddof=1) / y.mean()), "p5_N": float(np.percentile(y, PERCENTILES[0])),
            "p95_N": float(np.percentile(y, PERCENTILES[1])), "min_N": float(y.min()),
            "max_N": float(y.max()),
            "p5_95_over_best": float((np.percentile(y, PERCENTILES[1])
                                      - np.percentile(y, PERCENTILES[0])) / b[(loc, d)]),
        })
    return _sort_outputs(pd.DataFrame(rows))


def oat_envelope(peak_rows: pd.DataFrame) -> pd.DataFrame:
    """The whole range of each peak over a one-at-a-time design: its smallest and largest
    value over every parameter set (``peak_rows``: :meth:`OATResult.peak_rows`)."""
    env = peak_rows.groupby(["location", "direction"], sort=False).force_N.agg(["min", "max"])
    return env.rename(columns={"min": "min_N", "max": "max_N"}).reset_index()


def best_peaks(table4: pd.DataFrame) -> pd.DataFrame:
    """The best-estimate peaks (location, direction, force_N) from an OAT Table 4."""
    t = table4.drop_duplicates(["location", "direction"])
    return t[["location", "direction"]].assign(force_N=t.best_N.to_numpy()).reset_index(drop=True)


def envelope_comparison(spread: pd.DataFrame, envelope: pd.DataFrame) -> pd.DataFrame:
    """Per output: the widest one-at-a-time range (``envelope``, :func:`oat_envelope`)
    beside the spread over the global sample (``spread``, :func:`output_spread`), all
    in N, with the ratios of the global 5-95 % range and of the global full range to
    the one-at-a-time range."""
    m = spread.merge(envelope.rename(columns={"min_N": "oat_min_N", "max_N": "oat_max_N"}),
                     on=["location", "direction"])
    m["oat_range_N"] = m.oat_max_N - m.oat_min_N
    m["global_p5_95_N"] = m.p95_N - m.p5_N
    m["global_range_N"] = m.max_N - m.min_N
    m["p5_95_over_oat"] = m.global_p5_95_N / m.oat_range_N
    m["range_over_oat"] = m.global_range_N / m.oat_range_N
    return m[["location", "direction", "output", "best_N", "oat_min_N", "oat_max_N",
              "oat_range_N", "p5_N", "p95_N", "global_p5_95_N", "min_N", "max_N",
              "global_range_N", "p5_95_over_oat", "range_over_oat"]]


# ------------------------------------------------------------------ convergence
def convergence_table(conv: pd.DataFrame) -> pd.DataFrame:
    """:func:`jawlab.experiments.global_sensitivity.convergence` widened: a row per output, the
    largest S1 and ST half-widths at each N, and the largest change of ST between them."""
    ns = sorted(conv.n.unique())
    if len(ns) != 2:
        raise ValueError(f"expected two sample sizes, got {ns}")
    small, large = ns
    a = conv[conv.n == small].set_index(["location", "direction"])
    b = conv[conv.n == large].set_index(["location", "direction"])
    out = pd.DataFrame({
        "max_S1_conf_small": a.max_S1_conf, "max_ST_conf_small": a.max_ST_conf,
        "max_S1_conf_large": b.max_S1_conf, "max_ST_conf_large": b.max_ST_conf,
        "max_ST_change": b.max_ST_change_to_2N, "headline": b.headline,
    }).reset_index()
    out.insert(2, "output", [output_label(x, y) for x, y in zip(out.location, out.direction,
                                                                strict=True)])
    out["n_small"], out["n_large"] = small, large
    return _sort_outputs(out)


def convergence_check(table: pd.DataFrame, limit: float = ST_CONF_LIMIT) -> dict[str, Any]:
    """Does the larger N of a :func:`convergence_table` meet the rule (ST half-width
    <= ``limit`` for every headline output)?  With the worst headline output and the
    halving of the half-widths from the smaller N."""
    head = table[table.headline]
    worst = head.loc[head.max_ST_conf_large.idxmax()]
    return {
        "n_small": int(table.n_small.iloc[0]), "n_large": int(table.n_large.iloc[0]),
        "holds": bool((head.max_ST_conf_large <= limit).all()),
        "holds_small": bool((head.max_ST_conf_small <= limit).all()),
        "worst_output": str(worst.output), "worst_conf": float(worst.max_ST_conf_large),
        "worst_conf_small": float(head.max_ST_conf_small.max()),
        "all_outputs_max_conf": float(table.max_ST_conf_large.max()),
        "all_outputs_worst": str(table.loc[table.max_ST_conf_large.idxmax()].output),
        "max_ST_change": float(head.max_ST_change.max()),
        "shrink_ratio": float((table.max_ST_conf_large / table.max_ST_conf_small).median()),
        "limit": limit,
    }


# ------------------------------------------------------------------ OAT against global
def oat_vs_global(oat_comparison: pd.DataFrame, indices: pd.DataFrame) -> pd.DataFrame:
    """Per output and Table 4 parameter: the one-at-a-time percentage (jawlab's and, where
    published, the paper's) beside the global total index (largest ST over the
    parameter's x/y/z components), with the ranks of each among the 11 parameters."""
    oat = oat_comparison[oat_comparison.parameter != "best_estimate"][
        ["parameter", "location", "direction", "percent", "published_percent"]]
    glob = group_indices(indices, "ST").rename(columns={"group": "parameter"})
    out = oat.merge(glob, on=["parameter", "location", "direction"], how="inner")
    grp = out.groupby(["location", "direction"], sort=False)
    out["rank_oat"] = grp.percent.rank(ascending=False, method="min")
    out["rank_published"] = grp.published_percent.rank(ascending=False, method="min")
    out["rank_global"] = grp.max_ST.rank(ascending=False, method="min")
    out["label"] = out.parameter.map(parameter_label)
    return out


def ranking_agreement(table: pd.DataFrame, exclude: Sequence[str] = ()) -> pd.DataFrame:
    """Per output of an :func:`oat_vs_global` table: Spearman's rank correlation between
    the global ST and jawlab's OAT percentage (and the paper's, where published), and the
    parameter each method ranks first; ``exclude``: Table 4 parameters left out."""
    from scipy.stats import spearmanr

    rows = []
    table = table[~table.parameter.isin(list(exclude))]
    for (loc, d), grp in table.groupby(["location", "direction"], sort=False):
        rho = float(spearmanr(grp.percent, grp.max_ST).statistic)
        pub = grp.published_percent
        rho_pub = (float(spearmanr(pub, grp.max_ST).statistic) if pub.notna().all()
                   and pub.nunique() > 1 else np.nan)
        rows.append({
            "location": loc, "direction": d, "output": output_label(loc, d),
            "rho_oat": rho, "rho_published": rho_pub,
            "top_oat": parameter_label(grp.loc[grp.percent.idxmax()].parameter),
            "top_global": parameter_label(grp.loc[grp.max_ST.idxmax()].parameter),
            "same_top": bool(grp.percent.idxmax() == grp.max_ST.idxmax()),
        })
    return _sort_outputs(pd.DataFrame(rows))


# ------------------------------------------------------------------ at every tooth
def teeth_inputs(indices: pd.DataFrame, threshold: float = ST_CONF_LIMIT,
                 value: str = "ST") -> list[str]:
    """The inputs (problem order) whose index reaches ``threshold`` for some output at
    some tooth of a per-tooth table (``tooth`` column, as
    :func:`jawlab.experiments.global_sensitivity.sobol_by_rule_teeth` returns)."""
    names = list(dict.fromkeys(indices.parameter))
    reach = set(indices.parameter[indices[value] >= threshold])
    return [p for p in names if p in reach]


def teeth_matrix(indices: pd.DataFrame, output: tuple[str, str], teeth: Sequence[str],
                 inputs: Sequence[str], value: str = "ST") -> pd.DataFrame:
    """An index of one output as a matrix: a row per input of ``inputs``, a column per
    tooth of ``teeth`` (in that order), for the input x tooth heat map."""
    loc, d = output
    one = indices[(indices.location == loc) & (indices.direction == d)]
    wide = one.pivot_table(index="parameter", columns="tooth", values=value, sort=False)
    return wide.loc[list(inputs), list(teeth)]


def teeth_leaders(indices: pd.DataFrame, teeth: Sequence[str],
                  outputs: Sequence[tuple[str, str]] = HEADLINE) -> pd.DataFrame:
    """Per tooth (in ``teeth`` order) and output: the input of largest ST and its ST, the
    runner-up, and whether the two are apart by more than the larger of their 95 %
    half-widths (``clear``; if not, which of them leads is within sampling error)."""
    rows = []
    for t in teeth:
        at = indices[indices.tooth == t]
        for loc, d in outputs:
            grp = at[(at.location == loc) & (at.direction == d)].sort_values(
                "ST", ascending=False, kind="stable")
            top, second = grp.iloc[0], grp.iloc[1]
            rows.append({"tooth": t, "location": loc, "direction": d,
                         "parameter": str(top.parameter), "input": input_label(top.parameter),
                         "ST": float(top.ST), "second": str(second.parameter),
                         "second_ST": float(second.ST),
                         "clear": bool(top.ST - second.ST > max(top.ST_conf, second.ST_conf))})
    return pd.DataFrame(rows)


def teeth_table(runs: dict[str, tuple[pd.DataFrame, pd.DataFrame]],
                outputs: Sequence[tuple[str, str]] = HEADLINE) -> pd.DataFrame:
    """One row per input set and tooth: the N the rule chose, whether it was met, the
    worst headline ST half-width, and per output the input of largest ST and its ST.
    ``runs``: input-set label -> (per-tooth summary, per-tooth indices) as
    :func:`jawlab.experiments.global_sensitivity.sobol_by_rule_teeth` returns them."""
    rows = []
    for label, (teeth, indices) in runs.items():
        lead = teeth_leaders(indices, list(teeth.tooth), outputs).set_index(["tooth",
                                                                             "direction"])
        for r in teeth.itertuples():
            row = {"inputs": label, "tooth": r.tooth, "n": int(r.n),
                   "converged": bool(r.converged), "worst_ST_conf": float(r.worst_ST_conf)}
            for _, d in outputs:
                top = lead.loc[(r.tooth, d)]
                row[f"top_{d}"] = top.input
                row[f"top_{d}_ST"] = float(top.ST)
            rows.append(row)
    return pd.DataFrame(rows)


def teeth_rank_agreement(indices: pd.DataFrame, reference: str,
                         outputs: Sequence[tuple[str, str]] = HEADLINE) -> pd.DataFrame:
    """Per tooth and output: Spearman's rank correlation, over the inputs, between the
    tooth's ST and those at the ``reference`` tooth (does its ranking hold there?)."""
    from scipy.stats import spearmanr

    rows = []
    for loc, d in outputs:
        one = indices[(indices.location == loc) & (indices.direction == d)]
        wide = one.pivot_table(index="parameter", columns="tooth", values="ST", sort=False)
        for t in dict.fromkeys(one.tooth):
            rho = (1.0 if t == reference else
                   float(spearmanr(wide[reference], wide[t]).statistic))
            rows.append({"tooth": t, "location": loc, "direction": d, "rho": rho})
    return pd.DataFrame(rows)


def tooth_runs(teeth: Sequence[str], values: Sequence[Any]) -> list[tuple[Any, list[str]]]:
    """Consecutive teeth sharing a value: ``(value, [teeth])`` in arcade order."""
    runs: list[tuple[Any, list[str]]] = []
    for t, v in zip(teeth, values, strict=True):
        if runs and runs[-1][0] == v:
            runs[-1][1].append(t)
        else:
            runs.append((v, [t]))
    return runs


def teeth_phrase(group: Sequence[str], every: Sequence[str]) -> str:
    """``[I1, I2, C1]`` -> ``from I1 to C1``; ``[M3]`` -> ``at M3``; all -> ``at every tooth``."""
    group = list(group)
    if group == list(every):
        return "at every tooth"
    if len(group) == 1:
        return f"at {group[0]}"
    if len(group) == 2:
        return f"at {group[0]} and {group[1]}"
    return f"from {group[0]} to {group[-1]}"


def and_list(items: Sequence[str]) -> str:
    """``[a, b, c]`` -> ``a, b and c``; ``[]`` -> ``none``."""
    items = list(items)
    if not items:
        return "none"
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def counted(n: int, noun: str, plural: str | None = None, *, zero: str = "no") -> str:
    """``(1, "cell")`` -> ``1 cell``, ``(3, "cell")`` -> ``3 cells``, ``(0, "cell")`` ->
    ``no cells`` (``zero``: the word for none; ``plural``: where it is not ``noun + "s"``)."""
    word = noun if n == 1 else (plural or noun + "s")
    return f"{zero if n == 0 else f'{n:,d}'} {word}"


def agrees(n: int, singular: str, plural: str) -> str:
    """The verb that agrees with a count: ``(1, "passes", "pass")`` -> ``passes``."""
    return singular if n == 1 else plural


def teeth_indices(runs: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Per-tooth index tables of several input sets as one, for download: an ``inputs``
    column (the set's label), then the tooth, readable names and the indices."""
    frames = [labelled(ind).assign(inputs=label) for label, ind in runs.items()]
    t = pd.concat(frames, ignore_index=True)
    return t[["inputs", "tooth", "location", "direction", "output", "parameter", "input", "S1",
              "S1_conf", "ST", "ST_conf"]]


def teeth_display(table: pd.DataFrame, outputs: Sequence[tuple[str, str]] = HEADLINE
                  ) -> pd.DataFrame:
    """:func:`teeth_table` as the page shows it: the input set named on its first row,
    whether the rule was met as yes/no, and each leading input with its ST."""
    first = ~table.inputs.duplicated()
    shown = table.assign(inputs=table.inputs.where(first, ""),
                         converged=table.converged.map({True: "yes", False: "no"}))
    for _, d in outputs:
        shown[f"top_{d}"] = [f"{name} ({st:.2f})" for name, st
                             in zip(table[f"top_{d}"], table[f"top_{d}_ST"], strict=True)]
    return shown[["inputs", "tooth", "n", "converged", "worst_ST_conf",
                  *[f"top_{d}" for _, d in outputs]]]
