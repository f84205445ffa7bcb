"""The numbers and verdict words of the discussion page (``notebooks/discussion.ipynb``):
the paper's claims on its Table 4, the two stiffnesses and the working side's share.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from jawlab.book import tables as report
from jawlab.book.chapters.scope import scope_words
from jawlab.book.pages import factor_text
from jawlab.book.prose import and_list
from jawlab.model.names import STIFFNESS_CASES, in_sentence, parameter_label
from jawlab.paper import scorecard as rr
from jawlab.paper.compare import FLAG_PERCENT, compare_table4

#: The food's stiffness "matters" (the intro's heading) when its one-at-a-time row moves a
#: peak at the tooth by at least this percentage of the best estimate.
FOOD_MATTERS_PCT = 5.0

#: Two stiffnesses' rows within this factor of each other move the peaks "about as much".
ABOUT_AS_MUCH_FACTOR = 1.5
#: The ratio's miss within this share of a stiffness's own effect: "nearly the same peaks" ...
RATIO_SAME_SHARE = 0.2
#: ... within this share: "similar peaks" (beyond it, "different peaks").
RATIO_SIMILAR_SHARE = 0.5


def _largest_change(demo, case: str, locations, factor: float | None = None) -> float:
    """The largest |change| (N) of any peak at ``locations`` in one case of a stiffness
    demonstration (at one ``factor`` or over all); nan where that model was left out."""
    sub = demo[(demo.case == case) & demo.location.isin(list(locations))]
    if factor is not None:
        sub = sub[np.isclose(sub.factor, factor)]
    return float(sub.change_N.abs().max()) if len(sub) else float("nan")


def discussion_numbers(*, ours, printed, rows, demo, demo_paper, ratio, peaks, is_paper
                       ) -> dict[str, Any]:
    """The discussion page's numbers and verdicts, by glue name.

    ``ours``/``printed``: our Table 4 and the paper's; ``rows``:
    :func:`jawlab.paper.scorecard.stiffness_rows`; ``demo``: :func:`~jawlab.experiments.
    stiffness.stiffness_demo` of this build and ``demo_paper`` the same with the paper's
    parameters (the same frame when ``is_paper``); ``ratio``: its
    :func:`~jawlab.experiments.stiffness.ratio_difference` (N per location); ``peaks``:
    this build's sweep.
    """
    scaling = _scaling_numbers(demo)
    return {**_table4_numbers(ours, printed), **_stiffness_rows_numbers(rows), **scaling,
            **_ratio_numbers(ratio, scaling), **_tmj_row_numbers(demo_paper, printed, rows,
                                                                 is_paper=is_paper),
            **_working_side_numbers(peaks), "params_scope": scope_words(is_paper)}


def _table4_numbers(ours, printed) -> dict[str, Any]:
    """Our Table 4 read as the paper reads its own: the reliability order, the inputs
    the antero-posterior forces turn on, and the *** cells of the food-stiffness row."""
    out: dict[str, Any] = {}
    order = rr.reliability_order(ours)
    ordered = order["vertical"] < order["lateral"] < order["antero-posterior"]
    out["order_verdict"] = "bear that ordering out" if ordered else "do not bear that ordering out"
    t4 = ours[(ours.location == "tooth") & ours.direction.isin(["protrusion", "retraction"])
              & (ours.parameter != "best_estimate")]
    top = t4.groupby("parameter").percent.max().sort_values(ascending=False).head(3)
    out["ap_inputs"] = and_list([in_sentence(parameter_label(p)) for p in top.index])
    m = compare_table4(ours, printed)
    food = m[m.parameter == "food_stiffness"]
    out["food_flags_ours"] = int((food.percent > FLAG_PERCENT).sum())
    out["food_flags_printed"] = int((food.published_percent > FLAG_PERCENT).sum())
    return out


def _stiffness_rows_numbers(rows) -> dict[str, Any]:
    """Table D3, the two stiffness rows by the paper's measure (range over the best
    estimate, %): food stiffness against TMJ stiffness, and whether it "matters"."""
    out: dict[str, Any] = {}
    # Table D3 (the two stiffness rows): the paper's measure, range over the best estimate.
    for name, key in (("food_stiffness", "food"), ("tmj_stiffness", "tmj")):
        r = rows[rows.parameter == name]
        out[f"{key}_pct_tooth"] = float(r[r.location == "tooth"].percent.max())
        out[f"{key}_pct_joint"] = float(r[r.location != "tooth"].percent.max())
    a, b = out["food_pct_tooth"], out["tmj_pct_tooth"]
    out["food_vs_tmj_words"] = ("about as much as"
                                if 1 / ABOUT_AS_MUCH_FACTOR <= a / b <= ABOUT_AS_MUCH_FACTOR
                                else "more than" if a > b else "less than")
    out["influence_words"] = {"about as much as": "about as influential as",
                              "more than": "more influential than",
                              "less than": "less influential than"}[out["food_vs_tmj_words"]]
    out["mirror_words"] = ("as ours does at the tooth" if out["food_vs_tmj_words"]
                           == "about as much as" else "which ours does not at the tooth")
    # The paper found no effect at all: "matters" once the row moves a peak by FOOD_MATTERS_PCT.
    out["food_heading"] = ("Food stiffness matters" if out["food_pct_tooth"] >= FOOD_MATTERS_PCT
                           else "Food stiffness matters little")
    return out


def _scaling_numbers(demo) -> dict[str, Any]:
    """Table D2, the stiffnesses scaled alone and together: the largest change of any
    peak (N), the second-order effect, and the scaled models left out."""
    out: dict[str, Any] = {}
    # Table D2's measure: the largest change of any peak from its best estimate.
    joints = ("tmj_left", "tmj_right")
    for case in ("food", "tmj"):
        out[f"{case}_tooth_change"] = _largest_change(demo, case, ("tooth",))
        out[f"{case}_tmj_change"] = _largest_change(demo, case, joints)
    factors = sorted(set(demo.factor))
    f_lo, f_hi = factors[0], factors[-1]

    def change(case, where, factor) -> float:  # nan where the scaled model was left out
        return _largest_change(demo, case, (where,) if isinstance(where, str) else where, factor)

    hi_t, lo_t = change("both", "tooth", f_hi), change("both", "tooth", f_lo)
    hi_j, lo_j = change("both", joints, f_hi), change("both", joints, f_lo)
    out.update(both_tooth_high=hi_t, both_tooth_low=lo_t, both_tmj_high=hi_j, both_tmj_low=lo_j)
    out["second_order_words"] = (
        "the second-order effect, larger when the springs are softer and the mandible "
        "rotates further" if lo_t > hi_t and lo_j > hi_j else "the second-order effect")
    out["joints_feel"] = ("The joint forces feel it more than the bite forces." if lo_j > lo_t
                          else "The bite forces feel it more than the joint forces.")
    lo_text, hi_text = factor_text(f_lo), factor_text(f_hi)
    if np.isnan([hi_t, lo_t, hi_j, lo_j]).any():
        have = [(f, t, j) for f, t, j in ((f_hi, hi_t, hi_j), (f_lo, lo_t, lo_j))
                if not np.isnan(t)]
        out["both_sentence"] = " ".join(
            [f"Scaling both stiffnesses together by a factor of {factor_text(f)} moves the "
             f"peaks at the tooth by at most {t:.1f} N and those at the joints by at most "
             f"{j:.1f} N." for f, t, j in have]
            + ["With this build's parameters, scaling both further leaves the model's validity "
               "domain (see the caption of Fig. D1), so the second-order effect is not "
               "measured at both ends here."])
    else:
        out["both_sentence"] = (
            f"Scaling both stiffnesses together by a factor of {hi_text} moves the peaks at the "
            f"tooth by at most {hi_t:.1f} N and those at the joints by at most {hi_j:.1f} N. "
            f"Scaling both by {lo_text} moves the tooth's peaks by up to {lo_t:.1f} N and the "
            f"joints' by up to {lo_j:.1f} N: {out['second_order_words']}. {out['joints_feel']}")
    left_out = demo.attrs.get("unsolvable", [])
    out["n_left_out"] = len(left_out)
    out["demo_coverage"] = (
        "Every scaled model reaches equilibrium inside the model's validity domain." if not
        left_out else
        f"With this build's parameters, {len(left_out)} of the scaled models leave the model's "
        "validity domain (a condyle would move further than a joint spring can stand for) and "
        "are left out: " + and_list([f"{STIFFNESS_CASES[c]} at {factor_text(f)}"
                                        for c, f, _ in left_out]) + ".")
    return out


def _ratio_numbers(ratio, changes) -> dict[str, Any]:
    """Does only the ratio of the stiffnesses matter?  The ratio's miss (``ratio``, N)
    beside either stiffness's own effect (``changes``: :func:`_scaling_numbers`), at the
    tooth and at the joints."""
    out: dict[str, Any] = {}
    alone = min(changes["food_tooth_change"], changes["tmj_tooth_change"])
    # The ratio's miss beside either stiffness's own effect there, at the tooth and joints.
    alone_joint = min(changes["food_tmj_change"], changes["tmj_tmj_change"])
    miss_joint = max(ratio["tmj_left"], ratio["tmj_right"])
    for key, share in (("", ratio["tooth"] / alone), ("_joint", miss_joint / alone_joint)):
        out[f"ratio_share{key}_pct"] = 100 * share
        out[f"ratio_words{key}"] = ("nearly the same peaks" if share <= RATIO_SAME_SHARE else
                                    "similar peaks" if share <= RATIO_SIMILAR_SHARE
                                    else "different peaks")
    return out


def _tmj_row_numbers(demo_paper, printed, rows, *, is_paper) -> dict[str, Any]:
    """The paper's TMJ-stiffness row reproduced with the paper's parameters (and with
    this build's, from ``rows``)."""
    out: dict[str, Any] = {}
    # The TMJ-stiffness row with the paper's parameters: the demonstration's TMJ case runs
    # over the paper's levels of that input, so its range is the row (computed, in a rerun,
    # with the paper's parameters).
    tmj_case = demo_paper[demo_paper.case == "tmj"]
    g = tmj_case.groupby(["location", "direction"]).force_N
    span = pd.DataFrame({"min_N": g.min(), "max_N": g.max()}).reset_index()
    pub = printed[printed.parameter == "tmj_stiffness"][["location", "direction", "min_N",
                                                         "max_N"]]
    both = span.merge(pub, on=["location", "direction"], suffixes=("", "_paper"))
    worst = float(np.maximum((both.min_N - both.min_N_paper).abs(),
                             (both.max_N - both.max_N_paper).abs()).max())
    out["tmj_row_worst_paper"] = worst
    build_worst = float(rows[rows.parameter == "tmj_stiffness"].worst_abs_diff_N.max())
    out["tmj_row_sentence"] = (
        f"With the paper's parameters this edition reproduces the paper's TMJ-stiffness row "
        f"to within {worst:.0f} N in every cell, with the food spring at the paper's "
        "best-estimate stiffness" + ("." if is_paper else
                                     f" (with this build's, to within {build_worst:.0f} N)."))
    return out


def _working_side_numbers(peaks) -> dict[str, Any]:
    """The working side's share at M1 against Smith's range, and Hylander's observation."""
    out: dict[str, Any] = {}
    # The working side's share at M1 against Smith's range, and Hylander's observation.
    wb = report.working_over_balancing(peaks, "M1", "occlusion")
    lo, hi = rr.SMITH_RATIO
    out["wb_m1"] = wb
    out["smith_words"] = ("lies below" if wb < lo else "lies above" if wb > hi else "lies within")
    out["hylander_words"] = ("the balancing side carrying more than the working side agrees"
                             if wb < 1 else
                             "the working side carrying at least as much as the balancing side "
                             "does not agree")
    return out
