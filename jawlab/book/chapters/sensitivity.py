"""The numbers and verdict words of the one-at-a-time chapter (``notebooks/sensitivity.ipynb``:
the paper's Tables 3-4 recomputed), from the Table 4 comparison and the design's tables
(:mod:`jawlab.book.oat_tables`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from jawlab.book.chapters.joints import one_sided_note
from jawlab.book.oat_tables import (
    cell_keys,
    cell_keys_list,
    cells_text,
    difference_matrix,
    flag_agreement,
    flagged_cells,
    stiffness_ratios,
)
from jawlab.book.pages import Prose
from jawlab.book.prose import agrees, and_list, as_much_phrase, counted
from jawlab.book.sensitivity_inputs import oat_levels
from jawlab.model.names import (
    DIRECTION_ADJECTIVES,
    TABLE4_DIRECTIONS,
    in_sentence,
    output_label,
    parameter_label,
)
from jawlab.model.patterns import N_PATTERNS
from jawlab.paper.compare import TOLERANCES_N, cell, row_max_percent

#: The larger of the two tolerances: a cell "within" the paper's is within this (N).
CELL_TOLERANCE_N = TOLERANCES_N[1]


def sensitivity_numbers(*, comparison, elapsed, params, size, solver, summary, tooth
                        ) -> dict[str, Any]:
    """Every number and phrase the one-at-a-time chapter's prose cites, by glue name:
    ``comparison`` is :func:`~jawlab.paper.compare.table4_comparison`, ``summary`` its
    :func:`~jawlab.paper.compare.table4_summary`, ``size`` the design's
    :func:`~jawlab.book.oat_tables.design_size`."""
    return {**_design_numbers(size, tooth=tooth, solver=solver, elapsed=elapsed),
            **_summary_numbers(comparison, summary),
            **_stiffness_rows_numbers(comparison, params),
            **_flag_numbers(comparison),
            **_difference_figure_numbers(comparison),
            **_right_joint_and_ranking_numbers(comparison)}


def joint_numbers(*, peak_rows, model: str) -> dict[str, Any]:
    """What the one-at-a-time page says of its joint model, by glue name: ``joint_note``,
    nothing for the paper's spring (an equilibrium for every case, the page as the
    paper's) and, for a one-sided joint, how many of the design's cases have no equilibrium
    (left out of every peak) and how many several, and the sets with none at all.
    ``peak_rows``: :meth:`~jawlab.experiments.oat.OATResult.peak_rows`, whose count columns
    are the same on every row of a set."""
    if model == "spring":
        return {"joint_note": Prose(""), "oat_without_equilibrium": 0, "oat_with_several": 0}
    none_col, several_col = "patterns_without_equilibrium", "patterns_with_several"
    per_set = peak_rows.groupby("set")[[none_col, several_col]].first()
    none, several = int(per_set[none_col].sum()), int(per_set[several_col].sum())
    empty = int((per_set[none_col] == N_PATTERNS).sum())
    detail = (f"A set leaves out between {int(per_set[none_col].min())} and "
              f"{int(per_set[none_col].max())} of its {N_PATTERNS} patterns"
              + (f"; {counted(empty, 'set')} {'has' if empty == 1 else 'have'} no equilibrium "
                 "at all, so no peak, and the ranges of Tables S3–S5 are over the other sets."
                 if empty else "."))
    note = one_sided_note(model, cases=f"the {N_PATTERNS * len(per_set):,} cases (a set and a "
                          "muscle pattern)", none=none, several=several,
                          left_out="left out of every peak of Tables S3–S5", detail=detail)
    return {"joint_note": note, "oat_without_equilibrium": none, "oat_with_several": several}


def _design_numbers(size, *, tooth, solver, elapsed) -> dict[str, Any]:
    """The design: its size (``size``: :func:`~jawlab.book.oat_tables.design_size`), the
    stiffness levels' steps, and what solved it in how long (``elapsed``, s)."""
    out: dict[str, Any] = {}
    out["tooth"] = tooth
    out["solver"] = solver
    out["elapsed_s"] = elapsed
    for key in ("sets", "varied_sets", "inputs", "landmarks", "stiffnesses", "points_per_landmark",
                "levels_per_stiffness", "centre_repeats", "patterns", "equilibria",
                "varied_equilibria"):
        out[f"size_{key}"] = size[key]
    stiff = oat_levels("tmj_stiffness")
    out["level_step"] = stiff[1] / stiff[0]
    out["level_span"] = stiff[-1] / stiff[0]
    return out


def _summary_numbers(comparison, summary) -> dict[str, Any]:
    """How close jawlab's Table 4 comes to the paper's (``summary``), its worst cell, and
    whether the differences are what two implementations of one model give."""
    out: dict[str, Any] = {}
    tol = CELL_TOLERANCE_N
    for key, value in summary.items():
        out[f"s_{key}"] = value
    where = output_label(summary["worst_location"], summary["worst_direction"])
    out["s_worst_cell"] = f"{parameter_label(summary['worst_parameter'])}, {in_sentence(where)}"
    worst = cell(comparison, summary["worst_parameter"], summary["worst_location"],
                 summary["worst_direction"])
    out["worst_pub_min"] = worst.published_min_N
    out["worst_pub_max"] = worst.published_max_N
    out["worst_min"] = worst.min_N
    out["worst_max"] = worst.max_N
    # Are the differences from the paper what two implementations of one model give?
    small = (summary["worst_abs_diff_N"] <= tol and summary["best_worst_abs_diff_N"] <= tol)
    out["agreement_clause"] = (
        "the rest are of the size one expects from two implementations of the same model "
        "solved to a tolerance" if small else
        f"the largest, up to {summary['worst_abs_diff_N']:.1f} N outside the food-stiffness "
        f"row and {summary['best_worst_abs_diff_N']:.1f} N at the best estimate, are more than "
        f"{tol:.0f} N: they are differences between this run's model and the paper's")
    return out


def _stiffness_rows_numbers(comparison, params) -> dict[str, Any]:
    """The food-stiffness row against the TMJ-stiffness row (same cells, ours), and the
    food-to-TMJ ratios the two rows visit (``params``: the best estimates)."""
    out: dict[str, Any] = {}
    tol = CELL_TOLERANCE_N
    # The food-stiffness row against the TMJ-stiffness row (same cells, ours).
    food = comparison[comparison.parameter == "food_stiffness"].set_index(["location", "direction"])
    tmj = comparison[comparison.parameter == "tmj_stiffness"].set_index(["location", "direction"])
    out["food_tooth_max"] = row_max_percent(comparison, "food_stiffness", "tooth")
    # The cell that maximum is of (the sentence that quotes it names its range).
    at_tooth = comparison[(comparison.parameter == "food_stiffness")
                          & (comparison.location == "tooth")]
    top = at_tooth.loc[at_tooth.percent.idxmax()]
    out["food_top_dir"] = DIRECTION_ADJECTIVES[top.direction]
    out["food_top_min_N"] = float(top.min_N)
    out["food_top_max_N"] = float(top.max_N)
    out["tmj_tooth_max"] = row_max_percent(comparison, "tmj_stiffness", "tooth")
    out["food_tmj_max"] = row_max_percent(comparison, "food_stiffness", "tmj_left")
    out["food_vs_tmj_tooth"] = (food.percent - tmj.percent).loc["tooth"].abs().max()
    out["food_vs_tmj_tooth_N"] = max((food.min_N - tmj.min_N).loc["tooth"].abs().max(),
                                     (food.max_N - tmj.max_N).loc["tooth"].abs().max())
    out["food_vs_tmj_joint"] = (food.percent - tmj.percent).loc["tmj_left"].abs().max()
    tmj_retr = cell(comparison, "tmj_stiffness", "tooth", "retraction")
    out["tmj_retr_min"] = tmj_retr.min_N
    out["tmj_retr_max"] = tmj_retr.max_N
    out["food_pub_tooth_max"] = row_max_percent(comparison, "food_stiffness", "tooth",
                                                source="published")
    out["food_pub_max"] = row_max_percent(comparison, "food_stiffness", source="published")
    # Does jawlab reproduce the paper's flat food row? By the page's own test of a cell:
    # every published cell of the row within the larger tolerance.
    food_pub = comparison[comparison.published & (comparison.parameter == "food_stiffness")]
    out["food_reproduces"] = ("reproduces" if (food_pub.worst_abs_diff_N <= tol).all()
                              else "does not reproduce")
    n_off = int((food_pub.worst_abs_diff_N > tol).sum())
    out["food_reproduces_sentence"] = (
        f"jawlab reproduces that row: each of its {len(food_pub)} cells is within {tol:.0f} N "
        "of the paper's." if not n_off else
        f"jawlab does not reproduce that row: {n_off} of its {len(food_pub)} cells differ "
        f"from the paper's by more than {tol:.0f} N.")
    out["food_vs_tmj_phrase"] = as_much_phrase(out["food_tooth_max"], out["tmj_tooth_max"])
    # The two rows "nearly coincide" where they differ by under COINCIDE_SHARE of the
    # larger row's largest percentage.
    scale = max(out["food_tooth_max"], out["tmj_tooth_max"])
    out["tooth_rows_coincide"] = ("they nearly do" if out["food_vs_tmj_tooth"]
                                  <= COINCIDE_SHARE * scale else "they do not")
    if out["food_vs_tmj_joint"] > out["food_vs_tmj_tooth"]:
        out["joint_clause"] = (
            f"At the joint they differ more (by up to {out['food_vs_tmj_joint']:.0f} "
            "percentage points), probably because the two routes to the same ratio leave the "
            "jaw displaced by different amounts, and the muscles' lines of action turn with "
            "the jaw.")
    else:
        out["joint_clause"] = (
            f"At the joint they differ no more (by up to {out['food_vs_tmj_joint']:.0f} "
            "percentage points).")
    ratios = stiffness_ratios(params)
    out["ratio_lo"] = ratios["food_row"][0]
    out["ratio_hi"] = ratios["food_row"][-1]
    same = np.allclose(ratios["food_row"], ratios["tmj_row"], rtol=1e-9)
    out["ratios_same"] = ("the same values in the opposite order, so to first order the "
                          "two rows should coincide" if same else
                          f"other values ({and_list([f'{r:g}' for r in ratios['tmj_row']])}), "
                          "so even to first order the two rows need not coincide")
    return out


def _flag_numbers(comparison) -> dict[str, Any]:
    """The *** cells of the paper and of jawlab, and jawlab's that the paper lacks."""
    out: dict[str, Any] = {}
    for key, value in flag_agreement(comparison).items():
        out[f"flags_{key}"] = value
    # jawlab's *** cells the paper lacks, the food-stiffness row apart (the page sets it
    # aside) and its own cells counted separately.
    ours = flagged_cells(comparison, "ours")
    paper_keys = cell_keys(flagged_cells(comparison, "published"))
    extra = ours[[k not in paper_keys for k in cell_keys_list(ours)]]
    food_extra = extra[extra.parameter == "food_stiffness"]
    out["flags_extra_other_text"] = cells_text(extra[extra.parameter != "food_stiffness"])
    out["flags_extra_food"] = len(food_extra)
    out["flags_extra_split"] = out["flags_extra_other_text"] + (
        "" if not len(food_extra) else
        "; and, in the food-stiffness row the paper leaves unmarked, "
        f"{counted(len(food_extra), 'cell')} ("
        + "; ".join(in_sentence(output_label(r.location, r.direction))
                    for r in food_extra.itertuples()) + ")")
    return out


def _difference_figure_numbers(comparison) -> dict[str, Any]:
    """Fig. S1's verdict: which rows stay within the tolerance in every published cell."""
    out: dict[str, Any] = {}
    tol = CELL_TOLERANCE_N
    # Fig. S1: which rows stay within the larger tolerance in every published cell.
    diff = difference_matrix(comparison)
    row_max = diff.max(axis=1)
    within = [p for p in diff.index if row_max[p] <= tol]
    beyond = [p for p in diff.index if row_max[p] > tol]
    out["fig_diff_within_keys"] = ";".join(within)
    out["fig_diff_beyond_keys"] = ";".join(beyond)
    out["fig_diff_verdict"] = _rows_within_text(within, beyond, row_max, tol)
    return out


def _right_joint_and_ranking_numbers(comparison) -> dict[str, Any]:
    """The right TMJ (jawlab only), and the paper's robustness ranking of the tooth
    forces tested on jawlab's and the paper's largest percentages."""
    out: dict[str, Any] = {}
    # The right TMJ (jawlab only) and the robustness ranking at the tooth.
    right = comparison[(comparison.location == "tmj_right")
                       & (comparison.parameter != "best_estimate")]
    top_right = right.loc[right.percent.idxmax()]
    out["right_max_pct"] = top_right.percent
    out["right_max_cell"] = (f"{in_sentence(parameter_label(top_right.parameter))}, "
                             f"{DIRECTION_ADJECTIVES[top_right.direction]}")
    out["right_flags"] = int(right.flag.astype(bool).sum())
    out["right_flags_text"] = (f"{counted(out['right_flags'], 'cell')} "
                               f"{agrees(out['right_flags'], 'passes', 'pass')}")
    out["right_flagged"] = cells_text(flagged_cells(comparison, locations=("tmj_right",)))
    at_tooth = comparison[(comparison.location == "tooth")
                          & ~comparison.parameter.isin(["best_estimate", "food_stiffness"])]
    for direction in TABLE4_DIRECTIONS:
        sub = at_tooth[at_tooth.direction == direction]
        out[f"tooth_max_{direction}"] = sub.percent.max()
        out[f"tooth_pub_max_{direction}"] = sub.published_percent.max()
    # The paper's ranking (occlusal force least sensitive, lateral more, antero-posterior
    # most), tested on the largest percentages at the tooth, food stiffness apart.
    out["ranking_verdict"] = ("holds" if robustness_ranking_holds(
        {d: out[f"tooth_max_{d}"] for d in TABLE4_DIRECTIONS}) else "does not hold")
    out["ranking_verdict_paper"] = ("holds" if robustness_ranking_holds(
        {d: out[f"tooth_pub_max_{d}"] for d in TABLE4_DIRECTIONS}) else "does not hold")
    return out


#: Two Table 4 rows "nearly coincide" where their percentages differ by less than this
#: share of the larger row's largest percentage.
COINCIDE_SHARE = 0.1


def robustness_ranking_holds(top: dict[str, float]) -> bool:
    """The paper's reading of its Table 4: the occlusal force's largest percentage below
    both lateral ones, and both lateral ones below both antero-posterior ones."""
    lateral = (top["left"], top["right"])
    return (top["occlusion"] < min(lateral)
            and max(lateral) < min(top["protrusion"], top["retraction"]))


def _rows_within_text(within: list[str], beyond: list[str], row_max, tol: float) -> str:
    """Fig. S1's verdict: the rows whose every published cell is within ``tol`` N of the
    paper's, the others and how far they go."""
    names = {p: in_sentence(parameter_label(p)) for p in [*within, *beyond]}
    worst = max(beyond, key=lambda p: row_max[p]) if beyond else None
    if not beyond:
        return f"Every row stays within {tol:.0f} N of the paper's."
    reach = (f"up to {row_max[worst]:.1f} N" if len(beyond) == 1 else
             f"up to {row_max[worst]:.1f} N ({names[worst]})")
    if not within:
        return f"No row stays within {tol:.0f} N of the paper's; the differences reach {reach}."
    if len(beyond) <= len(within):
        verb = agrees(len(beyond), "reaches", "reach")
        return (f"Every row but {and_list([names[p] for p in beyond])} stays within "
                f"{tol:.0f} N of the paper's; {'that row' if len(beyond) == 1 else 'those rows'}"
                f" {verb} {reach}.")
    return (f"Only {and_list([names[p] for p in within])} "
            f"{agrees(len(within), 'stays', 'stay')} within {tol:.0f} N of the paper's in "
            f"every cell; the other rows reach {reach}.")
