"""The numbers and verdict words of the peaks chapter (``notebooks/peaks.ipynb``: the
paper's Figs 2-4, and how far the jaw moves).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from jawlab.book import tables as report
from jawlab.book.chapters.joints import one_sided_note
from jawlab.book.chapters.scope import scope_words
from jawlab.book.pages import Prose
from jawlab.book.prose import and_list, stiffer_word
from jawlab.model.patterns import N_PATTERNS
from jawlab.paper.scorecard import ALMOST_ALL, HALF_BAND


def peaks_numbers(*, peaks, wide, teeth, tooth, m1_paper_parameters, is_paper
                  ) -> dict[str, Any]:
    """The peaks page's numbers and verdicts on Figs 2-4 (and the intro's), by glue name.

    ``peaks``: :func:`jawlab.solvers.peaks.peak_table` of this build at every tooth;
    ``wide``: its :func:`~jawlab.paper.readings.peak_pivot` per location;
    ``m1_paper_parameters``: the peak occlusal force at M1 with the paper's parameters (N),
    computed (the same number as this build's when ``is_paper``).
    """

    out: dict[str, Any] = {}
    tooth_wide = wide["tooth"]
    ratio = report.occlusal_to_shear(peaks).set_index("tooth")["occlusion_over_max_shear"]
    n_dominant = int((ratio > 1).sum())
    out["n_occlusal_dominant"] = n_dominant
    out["occl_dominance"] = (
        "Occlusal force dominates at every tooth" if n_dominant == len(teeth) else
        f"Occlusal force exceeds every shearing force at {n_dominant} of the {len(teeth)} teeth")
    occl = tooth_wide["occlusion"].to_numpy(float)
    steps = np.diff(occl)
    out["occl_trend"] = ("rises steadily" if (steps > 0).all() else
                         "rises overall" if occl[-1] > occl[0] else
                         "falls steadily" if (steps < 0).all() else "falls overall")
    n_bal, n_tmj = report.balancing_larger(peaks)
    out["balancing_share_pct"] = 100.0 * n_bal / n_tmj
    holds = n_bal >= ALMOST_ALL * n_tmj
    out["balancing_verdict"] = (
        f"{'at least' if holds else 'short of'} the {100 * ALMOST_ALL:.0f} % the scorecard "
        "takes \u201calmost all\u201d to mean, so the paper's statement "
        f"{'holds' if holds else 'does not hold'} here")
    wb_m1 = report.working_over_balancing(peaks, "M1", "occlusion")
    lo, hi = HALF_BAND
    out["wb_ratio_m1"] = wb_m1
    out["wb_verdict"] = (f"{'within' if lo <= wb_m1 <= hi else 'outside'} the {lo:g}\u2013{hi:g} "
                         "the scorecard takes roughly one half to mean")
    at_m1 = (f"the working-side occlusal peak is {wb_m1:.2f} times the balancing-side one, "
             f"{out['wb_verdict']}")
    out["wb_sentence"] = (
        f"With the food at M1, where the paper reports roughly one half, {at_m1}." if tooth == "M1"
        else f"With the food at {tooth}, the working-side occlusal peak is "
             f"{report.working_over_balancing(peaks, tooth, 'occlusion'):.2f} times the "
             f"balancing-side one; at M1, where the paper reports roughly one half, {at_m1[4:]}.")
    m1 = report.peak_value(peaks, "M1", "tooth", "occlusion")
    out["m1_occlusion_paper"] = float(m1_paper_parameters)
    out["m1_intro"] = (f"{m1_paper_parameters:.1f} N" if is_paper else
                       f"{m1_paper_parameters:.1f} N (with this rerun's parameters, {m1:.1f} N)")
    out["params_scope"] = scope_words(is_paper)
    return out



def joint_numbers(*, peaks, teeth, model: str, poses=None, free_equilibria=None
                  ) -> dict[str, Any]:
    """What the peaks page says of its joint model, by glue name: ``joint_note``, nothing
    for the paper's spring (one equilibrium every pattern, the page as the paper's) and,
    for the one-sided joint, how many of the tooth-and-pattern combinations have no
    equilibrium (left out of every maximum) and how many several (the
    ``patterns_without_equilibrium`` and ``patterns_with_several`` of ``peaks``), how many
    of the peaks come from an equilibrium with a condyle free (``poses``: every tooth's
    :func:`~jawlab.experiments.joints.pose_table`, with ``tooth``) and how many such
    equilibria each tooth has (``free_equilibria``: tooth -> count)."""
    if model == "spring":
        return {"joint_note": Prose(""), "n_without_equilibrium": 0, "n_with_several": 0,
                "n_peaks_free": 0}
    per_tooth = peaks.groupby("tooth", sort=False)[
        ["patterns_without_equilibrium", "patterns_with_several"]].first()
    none = int(per_tooth.patterns_without_equilibrium.sum())
    several = int(per_tooth.patterns_with_several.sum())
    marked = int((poses.free != "none").sum())
    counts = and_list([f"{free_equilibria[t]} at {t}" for t in teeth])
    detail = (f"Of the {len(poses)} peaks, {marked} come from an equilibrium that leaves a "
              "condyle out of its fossa, the jaw turning on the other condyle or on the food "
              "(a superscript L, R or L + R in the tables, a ring in Figs 2–4); such equilibria "
              f"number {counts}. A peak reached so is a force of the model, not necessarily "
              "of a jaw whose condyles stay in their fossae.")
    note = one_sided_note(model, cases=f"the {N_PATTERNS * len(teeth)} combinations of tooth "
                          "and pattern", none=none, several=several,
                          left_out="left out of every maximum below", detail=detail)
    return {"joint_note": note, "n_without_equilibrium": none, "n_with_several": several,
            "n_peaks_free": marked}


def free_numbers(*, equilibria, free_patterns, free_travel_mm, free_rotation_deg, tooth
                 ) -> dict[str, Any]:
    """The displacement section's words for its joint model: ``disp_over``, the patterns
    its figures and tables count (all 256 under the paper's spring, ``equilibria`` None;
    under the one-sided joint those whose equilibrium seats both condyles; ``disp_legend``
    the same for Fig. P1's legend), and
    ``disp_free_note``, nothing for the spring and, for the one-sided joint, how many of
    the ``equilibria`` at ``tooth`` leave a condyle free, how far it travels and how far
    the mandible turns then (:class:`~jawlab.experiments.displacement.DisplacementSummary`)."""
    if equilibria is None:
        return {"disp_over": "the 256 patterns", "disp_legend": "the 256 patterns",
                "disp_free_note": Prose("")}
    out: dict[str, Any] = {"disp_over": "the patterns whose equilibrium seats both condyles",
                           "disp_legend": "the seated equilibria",
                           "disp_equilibria": equilibria, "disp_free_patterns": free_patterns}
    if free_patterns >= equilibria:
        # Nothing for the section to show (its numbers would all be NaN): say why, and what
        # to change, rather than fail on an empty maximum.
        raise ValueError(
            f"no equilibrium with the food at {tooth} keeps both condyles in their fossae "
            f"under this one-sided joint ({free_patterns} of {equilibria} leave one free), so "
            "the section on how far the jaw moves has nothing to show; rerun with another "
            "tooth (-p tooth) or another tmj.normal")
    if free_patterns == 0:
        out["disp_free_note"] = Prose(f"Under this rerun's one-sided joint, every one of the "
                                      f"{equilibria} patterns with an equilibrium with the food "
                                      f"at {tooth} keeps both condyles in their fossae.")
        return out
    out["disp_free_note"] = Prose(
        f"Under this rerun's one-sided joint, {free_patterns} of the {equilibria} patterns "
        f"with an equilibrium with the food at {tooth} leave a condyle out of its fossa: it "
        f"carries no force and travels up to {free_travel_mm:.1f} mm, while the mandible "
        f"pivots about the other condyle, turning by up to {free_rotation_deg:.1f}°. Those "
        "equilibria are not the small elastic movements this section is about, so its "
        "figures and tables count only the equilibria with both condyles seated (a dash in "
        "a table: none at that tooth or level; the joint chapter shows the others).")
    return out


#: Travers et al. (2000), in vivo (optoelectronic jaw tracking of 27 adult women): the mean
#: straight-line distance the condyles moved in maximum mouth opening (mm).
TRAVERS2000_OPENING_MM = 11.9
TRAVERS2000_SUBJECTS = 27


def displacement_numbers(*, by_tooth, by_stiffness, tooth, tmj_stiffness, food_stiffness,
                         paper_stiffnesses: bool = True) -> dict[str, Any]:
    """Every number the peaks chapter's "How far the jaw moves" section cites, by glue name.

    ``by_tooth`` and ``by_stiffness`` are the frames of
    :class:`jawlab.experiments.displacement.DisplacementSummary` (mm and degrees);
    ``tmj_stiffness`` and ``food_stiffness`` (N/m) the model's own;
    ``paper_stiffnesses``: whether both are the paper's.
    """
    out: dict[str, Any] = {"disp_tooth": tooth, "disp_k_tmj": tmj_stiffness,
                           "disp_k_food": food_stiffness}
    out["disp_scope"] = scope_words(paper_stiffnesses)
    word = stiffer_word(food_stiffness, tmj_stiffness)
    out["disp_food_vs_joint"] = f"{word} {'as' if word == 'as stiff' else 'than'} a joint's"
    peak = by_tooth[by_tooth.statistic == "peak"].set_index("tooth")
    every = by_tooth[by_tooth.statistic == "all_muscles"].set_index("tooth")
    condyles = ["condyle_left_mm", "condyle_right_mm"]
    side = {"condyle_left_mm": "working-side (left)", "condyle_right_mm": "balancing-side (right)"}

    at = peak.loc[tooth]
    out["disp_cond_peak"] = float(at[condyles].max())
    out["disp_cond_peak_side"] = side[at[condyles].astype(float).idxmax()]
    out["disp_cond_force"] = out["disp_cond_peak"] / 1e3 * tmj_stiffness
    out["disp_cond_all"] = float(every.loc[tooth, condyles].max())
    out["disp_up_peak"] = float(at.condyle_up_mm)
    out["disp_forward_peak"] = float(at.condyle_forward_mm)
    out["disp_bite_peak"] = float(at.bite_mm)
    out["disp_bite_all"] = float(every.loc[tooth, "bite_mm"])
    out["disp_rot_peak"] = float(at.rotation_deg)
    out["disp_rot_all"] = float(every.loc[tooth, "rotation_deg"])

    teeth_cond = peak[condyles].max(axis=1)
    out["disp_cond_teeth_min"] = float(teeth_cond.min())
    out["disp_cond_teeth_max"] = float(teeth_cond.max())
    out["disp_rot_teeth_max"] = float(peak.rotation_deg.max())
    out["disp_rot_teeth_max_tooth"] = str(peak.rotation_deg.idxmax())
    out["disp_bite_teeth_max"] = float(peak.bite_mm.max())

    out.update(_stiffness_displacement_numbers(by_stiffness, condyles))
    out["vivo_opening_mm"] = TRAVERS2000_OPENING_MM
    out["vivo_subjects"] = TRAVERS2000_SUBJECTS
    out["disp_soft_over_vivo"] = out["disp_cond_soft"] / TRAVERS2000_OPENING_MM
    out["disp_up_pct"] = 100 * out["disp_up_peak"] / TRAVERS2000_OPENING_MM

    out.update(_displacement_verdicts(out))
    return out


def _stiffness_displacement_numbers(by_stiffness, condyles: list[str]) -> dict[str, Any]:
    """The jaw's displacement at the softest and stiffest joint and food springs of the
    one-at-a-time levels (``by_stiffness``), and its log-log slope against the joint's."""
    out: dict[str, Any] = {}
    sp = by_stiffness[by_stiffness.statistic == "peak"]
    tmj = sp[sp.parameter == "tmj_stiffness"].sort_values("tmj_stiffness")
    food = sp[sp.parameter == "food_stiffness"].sort_values("food_stiffness")
    for name, row in (("soft", tmj.iloc[0]), ("stiff", tmj.iloc[-1])):
        out[f"disp_k_{name}"] = float(row.tmj_stiffness)
        out[f"disp_cond_{name}"] = float(row[condyles].max())
        out[f"disp_up_{name}"] = float(row.condyle_up_mm)
        out[f"disp_forward_{name}"] = float(row.condyle_forward_mm)
        out[f"disp_rot_{name}"] = float(row.rotation_deg)
        # the joint force behind it (a zero-rest-length spring: force = K x displacement)
        out[f"disp_force_{name}"] = out[f"disp_cond_{name}"] / 1e3 * out[f"disp_k_{name}"]
    # Halving the joint stiffness about doubles the displacement: the joint force barely changes.
    k = tmj.tmj_stiffness.to_numpy(dtype=float)
    d = tmj[condyles].max(axis=1).to_numpy(dtype=float)
    out["disp_slope"] = -float(np.polyfit(np.log(k), np.log(d), 1)[0])  # printed after "−"
    out["disp_food_soft"] = float(food.iloc[0].food_stiffness)
    out["disp_food_stiff"] = float(food.iloc[-1].food_stiffness)
    out["disp_bite_food_soft"] = float(food.iloc[0].bite_mm)
    out["disp_bite_food_stiff"] = float(food.iloc[-1].bite_mm)
    food_cond = food[condyles].max(axis=1)
    out["disp_cond_food_range"] = float(food_cond.max() - food_cond.min())
    return out


#: A log-log slope of displacement against joint stiffness within this of -1: the
#: displacement goes "almost as the inverse of" the stiffness.
INVERSE_SLOPE_TOLERANCE = 0.15
#: The joint force's span (log) under this share of the displacement's: "much less".
MUCH_LESS_SHARE = 0.25
#: Condyles moving by less than this share of their peak displacement move "hardly at all".
HARDLY_SHARE = 0.1


def _displacement_verdicts(out: dict[str, Any]) -> dict[str, Any]:
    """The section's verdict words, from the numbers already in ``out``."""
    v: dict[str, Any] = {}
    slope = out["disp_slope"]
    v["disp_slope_words"] = ("almost as the inverse of"
                             if abs(slope - 1) <= INVERSE_SLOPE_TOLERANCE else
                             "more slowly than the inverse of" if slope < 1 else
                             "faster than the inverse of")
    disp_span = np.log(out["disp_cond_soft"] / out["disp_cond_stiff"])
    force_span = abs(np.log(out["disp_force_stiff"] / out["disp_force_soft"]))
    v["disp_force_cmp"] = ("much less than" if force_span < MUCH_LESS_SHARE * abs(disp_span)
                           else "less than" if force_span < abs(disp_span) else "as much as")
    v["disp_food_cond_words"] = (
        "and the condyles hardly at all" if out["disp_cond_food_range"]
        < HARDLY_SHARE * out["disp_cond_peak"] else "and the condyles too")
    v["disp_mostly"] = ("mostly upward" if out["disp_up_peak"] >= out["disp_forward_peak"]
                        else "more forward than upward")
    return v


def table_p2_free_note(one_sided: bool) -> Prose:
    """The sentence Table P2's caption adds for its ``free`` column (a one-sided joint's),
    or nothing."""
    return Prose(" A superscript L, R or L + R on a force: the equilibrium giving that peak "
                 "leaves the left condyle, the right or both out of their fossae, and a free "
                 "condyle's force is exactly zero." if one_sided else "")
