"""The numbers and verdict words of the graded-activation and recruitment chapter
(``notebooks/recruitment.ipynb``), from the tables of :mod:`jawlab.experiments.optimize`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from jawlab.book.prose import agrees, and_list, counted, percent_list
from jawlab.model.names import LOCATION_SHORT, in_sentence, parameter_label, side_label
from jawlab.model.patterns import REST

#: The on/off maxima "are" the maxima if graded activation gains less than this share.
GAIN_LIMIT = 0.01


def recruitment_numbers(*, maxforce, levels, pulls, oat_rows, comparison, peaks_sides,
                        teeth, tooth, fractions, oat_fraction, oat_target_N, criterion,
                        bite, half_band, smith_band, gap_shown, n_starts, seconds
                        ) -> dict[str, Any]:
    """Every number and phrase the graded-activation and recruitment chapter cites.

    ``maxforce``, ``levels``, ``pulls`` and ``oat_rows`` are the tables of
    :mod:`jawlab.experiments.optimize` (``max_forces_teeth``, ``occlusal_recruitment``,
    ``muscle_pulls``, ``recruitment_oat``); ``comparison`` has per input and joint the
    one-at-a-time percentage of the peak (``percent_peak``) and of the recruited load
    (``percent_recruited``); ``peaks_sides`` is
    :func:`jawlab.paper.readings.tmj_sides` of the peaks over the 256 patterns.
    """
    rest = pulls[pulls.actuator == REST].set_index("tooth")
    pulls = pulls[pulls.actuator != REST]
    out: dict[str, Any] = {"tooth": tooth, "n_teeth": len(teeth), "n_starts": n_starts,
                           "gap_shown": gap_shown, "levels_text": percent_list(fractions)}
    out.update(_gap_numbers(maxforce, teeth=teeth, gap_shown=gap_shown))
    out.update(_reach_numbers(levels, pulls=pulls, rest=rest, teeth=teeth, tooth=tooth,
                              fractions=fractions))
    out.update(_joint_numbers(levels, peaks_sides=peaks_sides, teeth=teeth, tooth=tooth,
                              fractions=fractions, half_band=half_band, smith_band=smith_band))
    out.update(_oat_numbers(oat_rows, comparison, oat_fraction=oat_fraction,
                            oat_target_N=oat_target_N, criterion=criterion, bite=bite))
    out.update({f"seconds_{k}": float(v) for k, v in seconds.items()})
    out["seconds_all"] = float(sum(seconds.values()))
    out.update(_gap_verdicts(out))
    out.update(_reach_verdicts(out, pulls=pulls, teeth=teeth))
    out.update(_joint_verdicts(out))
    out.update(_oat_verdicts(out, comparison=comparison))
    return out


def _gap_numbers(maxforce, *, teeth, gap_shown) -> dict[str, Any]:
    """The vertex gaps: how much graded activation gains over the best on/off pattern
    (``maxforce``: one row per tooth and output, its ``gap_N`` over ``vertex_N``)."""
    out: dict[str, Any] = {}
    out["n_maxima"] = len(maxforce)
    gapped = maxforce[maxforce.gap_N >= gap_shown]
    out["n_gaps"] = len(gapped)
    worst = maxforce.loc[maxforce.gap_N.idxmax()]
    out["gap_max"] = float(worst.gap_N)
    out["gap_max_tooth"] = str(worst.tooth)
    towards = {"left": "leftward", "right": "rightward", "occlusion": "occlusal",
                "protrusion": "protrusive", "retraction": "retractive"}
    out["gap_max_output"] = (f"{towards[worst.direction]} force at the "
                             f"{in_sentence(LOCATION_SHORT[worst.location])}")
    out["gap_max_pct"] = float(100 * worst.gap_N / abs(worst.vertex_N))
    # "holds": no maximum gains as much as GAIN_LIMIT of its on/off value
    gains = maxforce.gap_N / maxforce.vertex_N.abs()
    out["gain_limit_pct"] = 100 * GAIN_LIMIT
    out["gap_verdict"] = ("holds for this model" if (gains < GAIN_LIMIT).all()
                          else "does not hold everywhere for this model")
    out["gap_max_vertex"] = float(worst.vertex_N)
    out["gap_teeth"] = and_list([t for t in teeth if t in set(gapped.tooth)])
    out["gap_none_teeth"] = len([t for t in teeth if t not in set(gapped.tooth)])
    return out


def _reach_numbers(levels, *, pulls, rest, teeth, tooth, fractions) -> dict[str, Any]:
    """Recruitment at every tooth: the bites out of reach and why, which muscles pull
    the tooth back, and the shear the free bites leave (``rest``: the jaw's own weight)."""
    out: dict[str, Any] = {}
    out["n_recruitments"] = len(levels)
    missed = levels[~levels.reached]
    out["n_unreached"] = len(missed)
    out["n_unreached_occlusal"] = int((~levels.reached & (levels.bite == "free_shear")).sum())
    out["unreached_kinds"] = ("all of them straight bites" if not out["n_unreached_occlusal"]
                              else f"{out['n_unreached_occlusal']} of them free-shear bites")
    out["unreached_occlusal_phrase"] = (
        "none is out of reach" if not out["n_unreached_occlusal"]
        else f"{out['n_unreached_occlusal']} are out of reach")
    straight_missed = missed[missed.bite == "straight"]
    phrases = []
    for t in teeth:
        mine = sorted(straight_missed[straight_missed.tooth == t].fraction.unique())
        if mine:
            phrases.append(f"{t} at every level" if len(mine) == len(fractions)
                           else f"{t} at {percent_list(mine)}")
    out["unreached_straight"] = and_list(phrases)
    reach = straight_missed.groupby("tooth", sort=False).reach_N.max()
    out["reach_phrase"] = (
        "the largest straight bite is " + and_list([f"{v:.{1 if v < 10 else 0}f} N at {t}"
                                                      for t, v in reach.items()])
        if len(reach) else "every straight bite is found")
    out["n_actuators"] = int(pulls.actuator.nunique())
    if len(reach):  # the tooth where a straight bite is weakest, and why
        weakest = str(reach.idxmin())
        mine = pulls[pulls.tooth == weakest]
        out["weakest_tooth"] = weakest
        out["weakest_reach"] = float(reach.min())
        out["n_forward_weakest"] = int((mine.food_z_N > 0).sum())
        out["rest_back_weakest"] = float(-rest.food_z_N.get(weakest, np.nan))
    else:
        out["weakest_tooth"], out["weakest_reach"], out["n_forward_weakest"] = "none", 0.0, 0
        out["rest_back_weakest"] = 0.0
    at = pulls[pulls.tooth == tooth]
    back = at[at.food_z_N < 0].sort_values("food_z_N")
    out["back_tooth"] = and_list([in_sentence(side_label(a)) for a in back.actuator])
    out["back_tooth_first"] = in_sentence(side_label(back.actuator.iloc[0])) if len(back) else ""
    out["back_tooth_max"] = float(-back.food_z_N.min()) if len(back) else 0.0
    out["forward_tooth_sum"] = float(at[at.food_z_N > 0].food_z_N.sum())
    occlusal = levels[levels.reached & (levels.bite == "free_shear")]
    minmax = occlusal[occlusal.criterion == "minmax"]
    out["minmax_dev"] = float((minmax.objective - minmax.fraction).abs().max())
    shear = np.hypot(occlusal.food_x_N, occlusal.food_z_N) / occlusal.target_y_N
    out["shear_max_pct"] = float(100 * shear.max())
    out["shear_max_ratio"] = float(shear.max())  # the friction coefficient it would need
    out["shear_max_tooth"] = str(occlusal.loc[shear.idxmax()].tooth)
    return out


def _joint_numbers(levels, *, peaks_sides, teeth, tooth, fractions, half_band, smith_band
                   ) -> dict[str, Any]:
    """The working and balancing joints: their load ratio at ``tooth`` against the
    paper's "about half" (``half_band``) and Smith's range, and along the arcade."""
    out: dict[str, Any] = {}
    out["half_lo"], out["half_hi"] = (100 * v for v in half_band)
    out["smith_lo"], out["smith_hi"] = (100 * v for v in smith_band)
    here = levels[levels.reached & (levels.tooth == tooth)]
    for (b, c), grp in here.groupby(["bite", "criterion"], sort=False):
        lo, hi = (f"{v:.0f}" for v in (100 * grp.working_over_balancing).agg(["min", "max"]))
        out[f"ratio_{b}_{c}"] = lo if lo == hi else f"{lo}–{hi}"
    peak = peaks_sides[(peaks_sides.tooth == tooth) & (peaks_sides.direction == "occlusion")]
    out["ratio_peaks"] = float(100 * peak.working_over_balancing.iloc[0])
    groups = here.groupby(["bite", "criterion"], sort=False).working_over_balancing
    out["n_readings"] = groups.ngroups
    out["n_in_half"] = int(sum(g.between(*half_band).all() for _, g in groups))
    out["n_in_smith"] = int(sum(g.between(*smith_band).all() for _, g in groups))
    for key in ("n_in_half", "n_in_smith"):
        out[f"{key}_text"] = "none" if not out[key] else f"{out[key]:d}"
    out["ratio_all_lo"] = float(100 * here.working_over_balancing.min())
    out["ratio_all_hi"] = float(100 * here.working_over_balancing.max())
    # along the arcade: the shear-free sum-of-squares bite (found at every tooth) at the
    # middle force
    middle = sorted(fractions)[len(fractions) // 2]
    arcade = levels[levels.reached & (levels.bite == "free_shear") & (levels.criterion == "sumsq")
                    & np.isclose(levels.fraction, middle)].set_index("tooth")
    out["arcade_pct"] = 100 * middle
    out["arcade_first"], out["arcade_last"] = teeth[0], teeth[-1]
    out["ratio_arcade_first"] = float(100 * arcade.working_over_balancing.get(teeth[0], np.nan))
    out["ratio_arcade_last"] = float(100 * arcade.working_over_balancing.get(teeth[-1], np.nan))
    out["arcade_trend"] = ("falls" if out["ratio_arcade_last"] < out["ratio_arcade_first"]
                           else "rises")
    pulled = levels[levels.reached & (levels.tmj_left_load_N < 0)]
    out["n_pulled"] = len(pulled)
    out["pulled_teeth"] = and_list([t for t in teeth if t in set(pulled.tooth)])
    return out


def _oat_numbers(oat_rows, comparison, *, oat_fraction, oat_target_N, criterion, bite
                 ) -> dict[str, Any]:
    """The one-at-a-time design recruited: how much each input moves the joints' recruited
    load against how much it moves their peak (``comparison``)."""
    out: dict[str, Any] = {}
    out["oat_pct"] = 100 * oat_fraction
    out["oat_target"] = float(oat_target_N)
    out["oat_criterion"] = criterion
    out["oat_bite"] = bite
    out["oat_sets"] = len(oat_rows)
    out["oat_unreached"] = int((~oat_rows.reached).sum())
    out["oat_unreached_phrase"] = ("in every one of them" if not out["oat_unreached"] else
                                   f"in all but {out['oat_unreached']} of them")
    out["n_oat_inputs"] = int(comparison.parameter.nunique())
    for location, grp in comparison.groupby("location", sort=False):
        side = "left" if location == "tmj_left" else "right"
        top = grp.loc[grp.percent_recruited.idxmax()]
        out[f"oat_{side}_top"] = in_sentence(parameter_label(top.parameter))
        out[f"oat_{side}_top_pct"] = float(top.percent_recruited)
        out[f"oat_{side}_top_peak_pct"] = float(top.percent_peak)
        out[f"oat_{side}_rises"] = int((grp.percent_recruited > grp.percent_peak).sum())
        # the same ranges in newtons: the recruited load is far smaller than the peak
        out[f"oat_{side}_rises_N"] = int((grp.range_recruited_N > grp.range_peak_N).sum())
        out[f"oat_{side}_best_N"] = float(grp.best_recruited_N.iloc[0])
        out[f"oat_{side}_best_peak_N"] = float(grp.best_peak_N.iloc[0])
        out[f"oat_{side}_top_range_N"] = float(top.range_recruited_N)
        out[f"oat_{side}_top_range_peak_N"] = float(top.range_peak_N)
        rho = grp[["percent_peak", "percent_recruited"]].rank().corr().iloc[0, 1]
        out[f"oat_{side}_rho"] = float(rho)  # Spearman's: Pearson's of the ranks
        for p in ("tmj_stiffness", "food_stiffness"):
            row = grp[grp.parameter == p].iloc[0]
            out[f"oat_{side}_{p}"] = float(row.percent_recruited)
            out[f"oat_{side}_{p}_peak"] = float(row.percent_peak)
    out["rank_clause"] = ("rank similarly either way" if min(out["oat_left_rho"],
                                                              out["oat_right_rho"]) >= RANKS_SIMILAR
                          else "rank differently")
    rises = out["oat_left_rises"] + out["oat_right_rises"]
    out["oat_verdict"] = ("less secure than" if rises > out["n_oat_inputs"]
                          else "about as secure as")
    rises_N = out["oat_left_rises_N"] + out["oat_right_rises_N"]
    out["oat_verdict_N"] = ("larger" if rises_N > out["n_oat_inputs"] else "smaller")
    return out


#: Spearman's rho between the inputs' percentages of the peak and of the recruited load
#: at least this (at both joints): the inputs "rank similarly either way".
RANKS_SIMILAR = 0.7


#: Under the min/max effort, the largest activation "equals" the bite's fraction of the
#: largest force when it is within this of it (activations are fractions of 1).
MINMAX_LINEAR = 0.01
#: A recruited load under this share of the peak is "much smaller".
MUCH_SMALLER = 0.5


def _gap_verdicts(out: dict[str, Any]) -> dict[str, Any]:
    """The vertex gaps in words, from the numbers of :func:`_gap_numbers` in ``out``."""
    v: dict[str, Any] = {}
    n_gaps = out["n_gaps"]
    v["gaps_sentence"] = (
        f"No maximum of the {out['n_maxima']:,d} gains {out['gap_shown']:.3f} N or more: the "
        "searches found nothing above the best on/off pattern at any tooth." if not n_gaps
        else f"{n_gaps:,d} of the {out['n_maxima']:,d} maxima "
        f"{agrees(n_gaps, 'gains', 'gain')} {out['gap_shown']:.3f} N or more, at "
        + (f"every tooth ({out['gap_teeth']})." if not out["gap_none_teeth"] else
           f"{out['gap_teeth']}; at the other "
           f"{counted(out['gap_none_teeth'], 'tooth', 'teeth')} the searches found "
           "nothing above the best on/off pattern."))
    holds = out["gap_verdict"].startswith("holds")
    v["gap_reason"] = (
        f"(no maximum gains as much as {out['gain_limit_pct']:.0f} %): the jaw moves so little "
        "that the forces stay close to linear in the activations, and where they bend, they "
        "bend too little to move a maximum off a corner by much" if holds else
        f"(a maximum gains {out['gain_limit_pct']:.0f} % or more): the jaw moves enough on its "
        "springs for a maximum to lie inside the box, off the corners the paper searched")
    return v


def _reach_verdicts(out: dict[str, Any], *, pulls, teeth) -> dict[str, Any]:
    """Recruitment at every tooth in words: why the weakest straight bite is out of reach,
    and whether the min/max effort works as a linear model would."""
    v: dict[str, Any] = {}
    # Towards the back of the arcade, do the muscles pull the tooth back less?
    backward = -pulls[pulls.food_z_N < 0].groupby("tooth").food_z_N.sum()
    front, back = (float(backward.get(t, 0.0)) for t in (teeth[0], teeth[-1]))
    v["arcade_back_pull_clause"] = ("towards the back of the arcade less does" if back < front
                                    else "towards the back of the arcade no less does")
    if out["weakest_tooth"] != "none":
        n_fwd, n_all = out["n_forward_weakest"], out["n_actuators"]
        pull_back = ("the only pull back is the jaw's own weight resting on the food"
                     if n_fwd == n_all else
                     f"{counted(n_all - n_fwd, 'muscle')} "
                     f"{agrees(n_all - n_fwd, 'pulls', 'pull')} it back besides the jaw's "
                     "own weight resting on the food")
        v["weakest_sentence"] = (
            f"at {out['weakest_tooth']}, where the straight bite is weakest "
            f"({out['weakest_reach']:.1f} N), {n_fwd:d} of the {n_all:d} muscles push the "
            f"tooth forward, and {pull_back} ({out['rest_back_weakest']:.1f} N).")
    else:
        v["weakest_sentence"] = "here every straight bite is within reach."
    v["minmax_clause"] = (
        ": the muscles of the strongest pattern all work at that fraction, as they would if "
        "the forces were linear in the activations" if out["minmax_dev"] <= MINMAX_LINEAR else
        ", more than the forces' being linear in the activations would allow")
    return v


def _joint_verdicts(out: dict[str, Any]) -> dict[str, Any]:
    """The working and balancing joints in words: how many readings stay in each band,
    and the recruitments that pull the working-side condyle down."""
    v: dict[str, Any] = {}
    for key in ("n_in_half", "n_in_smith"):
        n = out[key]
        v[f"{key}_phrase"] = ("none stays" if not n else f"{n:d} {agrees(n, 'stays', 'stay')}")
    n_pulled = out["n_pulled"]
    v["pulled_sentence"] = (
        "In no recruitment is the working-side joint's load negative." if not n_pulled else
        f"In {counted(n_pulled, 'recruitment')} (at {out['pulled_teeth']}) the "
        "working-side joint's load is negative: its spring is in tension, the condyle pulled "
        "down and away from the skull.")
    return v


def _oat_verdicts(out: dict[str, Any], *, comparison) -> dict[str, Any]:
    """The one-at-a-time design recruited, in words: how many inputs matter more for the
    recruited load than for the peak, and whether the stiffnesses are among them."""
    v: dict[str, Any] = {}
    for side in ("left", "right"):
        n = out[f"oat_{side}_rises"]
        v[f"oat_{side}_rises_text"] = f"{n:d} of the {out['n_oat_inputs']:d} inputs " + (
            agrees(n, "matters", "matter"))
    share = out["oat_left_best_N"] / out["oat_left_best_peak_N"]
    small = abs(share) < MUCH_SMALLER
    v["loads_compare"] = ("But the percentages are of much smaller loads" if small else
                          "The percentages are of loads not much smaller than the peaks")
    left = comparison[comparison.location == "tmj_left"]
    median = float(left.percent_recruited.median())
    matter = [p for p in ("tmj_stiffness", "food_stiffness")
              if out[f"oat_left_{p}"] >= median]
    v["stiff_matter_clause"] = (
        "Both stiffnesses matter for the recruited load" if len(matter) == 2 else
        f"Of the two stiffnesses only {in_sentence(parameter_label(matter[0]))} is among the "
        "inputs that matter most for the recruited load" if matter else
        "Neither stiffness is among the inputs that matter most for the recruited load")
    v["stiff_matter_median"] = median
    v["stiff_share_tail"] = ("and a small working-side load shifts by a large fraction of "
                             "itself" if small else "and the working-side load shifts with them")
    v["oat_summary_tail"] = (
        "the uncertain inputs move a sub-maximal bite's small working-side load by a large "
        "fraction" if out["oat_verdict"].startswith("less") and small else
        "the uncertain inputs move a sub-maximal bite's joint loads by fractions like those "
        "of the peaks")
    return v
