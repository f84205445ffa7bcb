"""The numbers and verdict words of the chapter "The joint and the living jaw"
(``notebooks/joints.ipynb``), from :func:`jawlab.experiments.joints.compare_joints` and
the comparison rules of :mod:`jawlab.paper.joints`.
"""

from __future__ import annotations

from typing import Any

import pandas as pd

from jawlab.book.pages import Prose
from jawlab.book.prose import and_list, counted
from jawlab.model.names import DIRECTION_ADJECTIVES, DIRECTION_ORDER, LOCATION_SHORT
from jawlab.model.patterns import N_PATTERNS
from jawlab.paper import joints as rules

#: A peak "moves" with the joint when it changes by more than this (N): the solvers agree
#: to 0.01 N, and the tables print whole newtons.
MOVED_N = 0.5
#: A recruitment's working over balancing ratio "changes" by more than this.
RATIO_MOVED = 1e-3
#: Two models' forces are "the same" within this (N).
SAME_N = 0.5
#: The joint models' names on the page.
MODEL_LABELS = {"spring": "spring", "unilateral": "one-sided"}


def model_label(model: str) -> str:
    return MODEL_LABELS.get(model, model)


def one_sided_note(model: str, *, cases: str, none: int, several: int, left_out: str,
                   detail: str = "") -> Prose:
    """What a page computed for the paper's spring says when its joints are one-sided:
    ``none`` of ``cases`` (words: "the 2048 combinations of tooth and pattern") have no
    static equilibrium and are ``left_out`` ("left out of every maximum below"), and
    ``several`` have more than one; ``detail``: a sentence more (may be empty)."""
    return Prose(
        f"This rerun's joints are one-sided (tmj.model {model}): a condyle pulled away from "
        f"its fossa carries no force. Of {cases}, {none:,} have no static equilibrium (no "
        "choice of joints pressed in and left free holds the mandible within the model's "
        f"validity domain) and are {left_out}, and {several:,} have more than one, of which "
        "the first is used, in the order both joints pressed in, the left alone, the right "
        "alone, neither (the chapter on the joint and the living jaw explains both)."
        f"{' ' + detail if detail else ''}")


def outputs_phrase(pairs) -> str:
    """(location, direction) pairs in words, grouped by location: ``the tooth's right
    force; the left TMJ's occlusal and retractive forces`` (``none`` if empty)."""
    by_location: dict[str, list[str]] = {}
    for location, direction in pairs:
        by_location.setdefault(location, []).append(direction)
    parts = []
    for location in LOCATION_SHORT:
        if location in by_location:
            got = [d for d in DIRECTION_ORDER if d in by_location[location]]
            side = LOCATION_SHORT[location].split()[0].lower()
            name = "the tooth" if location == "tooth" else f"the {side} TMJ"
            noun = "force" if len(got) == 1 else "forces"
            parts.append(f"{name}'s {and_list([DIRECTION_ADJECTIVES[d] for d in got])} {noun}")
    return "; ".join(parts) or "none"


def _pulling(recruitment: pd.DataFrame) -> pd.Series:
    """Recruitments (rows) that pull a condyle from the skull (a joint's vertical force
    on the skull below zero)."""
    return (recruitment.tmj_left_y_N < 0) | (recruitment.tmj_right_y_N < 0)


def _counts(out: dict, comparison, base: str, other: str, tooth: str) -> None:
    per_tooth = comparison.peaks.drop_duplicates(["model", "tooth"]).set_index(["model", "tooth"])
    one, spring = per_tooth.loc[other], per_tooth.loc[base]
    none, several = one.patterns_without_equilibrium, one.patterns_with_several
    for key, t in (("I1", "I1"), ("tooth", tooth)):
        out[f"none_{key}"] = int(none[t])
        out[f"several_{key}"] = int(several[t])
        out[f"pulling_{key}"] = int(spring.patterns_pulling[t])
        # A pattern whose spring equilibrium pulls has no seated equilibrium: it has none,
        # or one with a condyle free.
        out[f"refound_{key}"] = int(spring.patterns_pulling[t] - none[t])
        out[f"free_{key}"] = int(one.equilibria_with_a_free_condyle[t])
        out[f"turn_free_{key}"] = float(one.largest_rotation_free_deg[t])
        out[f"turn_seated_{key}"] = float(one.largest_rotation_engaged_deg[t])
        out[f"turn_spring_{key}"] = float(spring.largest_rotation_engaged_deg[t])
    out["none_most"], out["none_most_tooth"] = int(none.max()), str(none.idxmax())
    out["none_least"], out["none_least_tooth"] = int(none.min()), str(none.idxmin())
    out["several_total"] = int(several.sum())
    out["several_phrase"] = counted(out["several_total"], "pattern-and-tooth case")
    out["turn_free_most"] = float(one.largest_rotation_free_deg.max())
    out["turn_free_most_tooth"] = str(one.largest_rotation_free_deg.idxmax())
    out["turn_spring_most"] = float(spring.largest_rotation_engaged_deg.max())


def _peaks(out: dict, comparison, base: str, other: str, tooth: str) -> list[str]:
    """The peaks' numbers; returns the teeth whose largest occlusal force moves."""
    peaks = comparison.peaks
    for key, t in (("I1", "I1"), ("tooth", tooth)):
        wide = peaks[peaks.tooth == t].pivot_table(index=["location", "direction"],
                                                   columns="model", values="force_N")
        moved = wide[(wide[other] - wide[base]).abs() > MOVED_N]
        out[f"n_moved_{key}"] = len(moved)
    out["n_outputs"] = len(wide)
    one = peaks[peaks.model == other]
    loose = one[one.free.isin(["left", "right", "both"])]
    out["n_peaks"] = len(one)
    out["n_peaks_free"] = len(loose)
    out["n_peaks_free_turned"] = int((loose.rotation_deg > out["turn_spring_most"]).sum())
    occl = peaks[(peaks.location == "tooth") & (peaks.direction == "occlusion")]
    wide = occl.pivot_table(index="tooth", columns="model", values="force_N")
    moved = [t for t in wide.index if abs(wide.loc[t, other] - wide.loc[t, base]) > MOVED_N]
    teeth = list(dict.fromkeys(occl.tooth))
    tops = {m: str(wide[m].idxmax()) for m in (base, other)}
    out["top_sentence"] = (f"the model's largest occlusal force is instead at {tops[base]} under "
                           "both joints" if tops[base] == tops[other] else
                           f"the model's largest occlusal force is instead at {tops[base]} with "
                           f"the spring and {tops[other]} with the one-sided joint")
    if all(tops[m] == teeth[-1] for m in (base, other)):
        out["top_sentence"] += ", the last molar"
    for m in (base, other):
        out[f"occl_I1_{m}"] = float(wide.loc["I1", m])
        out[f"occl_M1_{m}"] = float(wide.loc["M1", m])
    if not moved:
        out["occl_sentence"] = ("At every tooth the pattern that bites hardest with the spring "
                                "presses both condyles into their fossae, so the largest "
                                "occlusal force is the same under both joints")
    else:
        rows = occl[(occl.model == other) & occl.tooth.isin(moved)].set_index("tooth")
        parts = []
        for t in moved:
            r = rows.loc[t]
            where = (f"with the {r.free} condyle free and the mandible turned by "
                     f"{r.rotation_deg:.0f}°" if r.free != "none"
                     else "with both condyles seated")
            parts.append(f"at {t} it is {wide.loc[t, other]:.0f} N against the spring's "
                         f"{wide.loc[t, base]:.0f} N, {where} (the largest with both seated: "
                         f"{r.seated_N:.0f} N)")
        out["occl_sentence"] = ("The largest occlusal force moves at " + and_list(moved) + ": "
                                + "; ".join(parts))
    return moved


def _survival(out: dict, survival: pd.DataFrame, base: str, other: str) -> None:
    for basis in ("statement", "numbers"):
        part = survival[survival.basis == basis]
        verdicts = part.verdict.value_counts()
        out[f"n_{basis}"] = len(part)
        for key, word in (("survive", rules.SURVIVES), ("depend", rules.DEPENDS),
                          ("fail", rules.FAILS)):
            out[f"n_{basis}_{key}"] = int(verdicts.get(word, 0))
        out[f"n_{basis}_hold_{base}"] = int(part[f"holds_{base}"].sum())
        out[f"n_{basis}_hold_{other}"] = int(part[f"holds_{other}"].sum())
    claims = survival[survival.basis == "statement"]
    lost = claims[claims[f"holds_{base}"] & ~claims[f"holds_{other}"]]
    gained = claims[~claims[f"holds_{base}"] & claims[f"holds_{other}"]]
    out["n_lost"], out["n_gained"] = len(lost), len(gained)
    out["lost_list"] = "; ".join(lost.short) or "none"
    out["gained_list"] = "; ".join(gained.short) or "none"


def _ranking(out: dict, comparison, ranking: pd.DataFrame, base: str, other: str) -> None:
    rho = ranking[f"rho_{other}"]
    out["rho_min"] = float(rho.min())
    low = ranking.loc[rho.idxmin()]
    out["rho_min_output"] = outputs_phrase([(low.location, low.direction)])
    differ = [r[f"top_{base}"][0] != r[f"top_{other}"][0] for _, r in ranking.iterrows()]
    clear = [d and r[f"clear_{base}"] and r[f"clear_{other}"]
             for d, (_, r) in zip(differ, ranking.iterrows(), strict=True)]
    out["n_ranked"] = len(ranking)
    out["n_top_differ"] = int(sum(differ))
    out["n_top_clear"] = int(sum(clear))
    out["top_clear_list"] = outputs_phrase(
        [(r.location, r.direction) for (_, r), c in zip(ranking.iterrows(), clear, strict=True)
         if c])
    out["top_clear_sentence"] = (
        "in none of them does the largest stand clear of the second under both joints "
        "(intervals apart): at this sample size they are ties" if not any(clear) else
        f"in {sum(clear)} the largest stands clear of the second under both joints "
        f"(intervals apart): {out['top_clear_list']}; the others are ties at this sample size")
    rows = comparison.sobol_rows.set_index("model")
    out["sobol_rows"] = int(rows.loc[other, "rows"])
    out["sobol_rows_none"] = int(rows.loc[other, "rows_without_equilibrium"])
    out["sobol_rows_several"] = int(rows.loc[other, "rows_with_several"])


def _recruitment(out: dict, comparison, base: str, other: str, tooth: str,
                 smith_band) -> None:
    rec = comparison.recruitment
    solved = rec[rec.reached.astype(bool)] if "reached" in rec else rec
    lo, hi = smith_band
    out["smith_lo"], out["smith_hi"] = 100 * lo, 100 * hi
    for m in (base, other):
        tried = rec[rec.model == m]
        here = solved[solved.model == m]
        at = here[here.tooth == tooth]
        out[f"tried_{m}"] = len(tried)
        out[f"recruited_{m}"] = len(here)
        out[f"pulling_{m}"] = int(_pulling(here).sum())
        out[f"in_smith_{m}"] = int(at.working_over_balancing.between(lo, hi).sum())
        out[f"n_at_tooth_{m}"] = len(at)
        for bite in ("straight", "free_shear"):
            ratio = 100 * at[at.bite == bite].working_over_balancing
            out[f"ratio_{bite}_lo_{m}"] = float(ratio.min())
            out[f"ratio_{bite}_hi_{m}"] = float(ratio.max())
    pulled = solved[(solved.model == base) & _pulling(solved)]
    if len(pulled):
        bites = sorted({b.replace("_", "-") for b in pulled.bite})
        left, right = (pulled.tmj_left_y_N < 0).sum(), (pulled.tmj_right_y_N < 0).sum()
        # The food is on the left: the left condyle is the working side's.
        side = ("the working-side (left) condyle in every one" if right == 0 else
                "the balancing-side (right) condyle in every one" if left == 0 else
                f"the working-side condyle in {left}, the balancing-side in {right}")
        out["pulling_sentence"] = (
            f"With the spring, {counted(len(pulled), 'of them pulls', 'of them pull')} a condyle "
            f"from the skull (at {and_list(list(dict.fromkeys(pulled.tooth)))}, in "
            f"{and_list(bites)} bites; {side})")
    else:
        out["pulling_sentence"] = "With the spring, none of them pulls a condyle from the skull"
    pivot = solved.pivot_table(index=["tooth", "fraction", "bite", "criterion"],
                               columns="model", values="working_over_balancing")
    both = pivot.dropna()
    out["n_ratio_moved"] = int(((both[other] - both[base]).abs() > RATIO_MOVED).sum())
    out["n_ratio_pairs"] = len(both)


def _living(out: dict, living: pd.DataFrame, ratios: pd.DataFrame, base: str,
            other: str, moved: list[str]) -> None:
    dentate = living[~living.dentures_in_sample.astype(bool)]
    m1 = dentate[dentate.tooth == "M1"]
    for m in (base, other):
        out[f"m1_over_lo_{m}"] = float(m1[f"ratio_{m}"].min())
        out[f"m1_over_hi_{m}"] = float(m1[f"ratio_{m}"].max())
    out["m1_measured_lo"], out["m1_measured_hi"] = float(m1.mean_N.min()), float(m1.mean_N.max())
    out["n_dentate_sources"] = int(m1.key.nunique())
    i1 = living[living.tooth == "I1"]
    out["i1_measured_lo"], out["i1_measured_hi"] = float(i1.mean_N.min()), float(i1.mean_N.max())
    by_sex = living[living.sex.isin(["men", "women"])].pivot_table(
        index=["key", "tooth"], columns="sex", values="mean_N").dropna()
    out["sexes_phrase"] = ("men's means are larger than women's in every source that gives the "
                           "sexes apart" if (by_sex.men > by_sex.women).all()
                           else "men's means are not larger than women's in every source")
    model_ratio = ratios[ratios.kind == "model"].set_index("source").ratio
    measured = ratios[ratios.kind == "measured"].ratio
    band = ratios[ratios.kind == "measured (stated range)"].iloc[0]
    out["io_base"], out["io_other"] = float(model_ratio[base]), float(model_ratio[other])
    out["io_measured_lo"], out["io_measured_hi"] = float(measured.min()), float(measured.max())
    out["io_band_lo"], out["io_band_hi"] = 100 * float(band.low), 100 * float(band.high)
    same = all(abs(out[f"occl_{t}_{other}"] - out[f"occl_{t}_{base}"]) <= SAME_N
               for t in ("I1", "M1"))
    above = min(out[f"m1_over_lo_{m}"] for m in (base, other)) > 1
    steeper = min(out["io_base"], out["io_other"]) > out["io_measured_hi"]
    out["living_short"] = "the bite forces measured in adults cannot tell the joints apart"
    if same:
        verdict = ("These measurements cannot tell the two joints apart: at the incisor and "
                   "the first molar, the teeth they were taken at, both joints give the same "
                   "largest occlusal force")
    else:
        target = 0.5 * (out["io_measured_lo"] + out["io_measured_hi"])
        best = min((base, other), key=lambda m: abs(model_ratio[m] - target))
        verdict = (f"The {model_label(best)} joint's ratio of incisor to molar force is the "
                   "nearer to the measured one")
        out["living_short"] = (f"the {model_label(best)} joint comes nearer to the ratio of "
                               "incisor to molar force measured in adults")
    found = []
    if above:
        found.append("its first-molar force exceeds every mean measured in adults with their "
                     "own teeth")
    if steeper:
        found.append("its incisor force is a larger share of its molar force than in any of "
                     "the measurements")
    if found:
        verdict += "; under either joint the model's " + " and ".join(found).removeprefix("its ")
    out["living_verdict"] = verdict
    unmeasured = [t for t in moved if t not in set(living.tooth)]
    out["differ_sentence"] = (
        "The joints differ in the joints' own forces"
        + (f" and in the largest occlusal force at {and_list(unmeasured)}" if unmeasured else "")
        + (", where nothing was measured here" if len(unmeasured) == len(moved)
           else "; some of those teeth were measured"))


def joint_numbers(*, comparison, survival: pd.DataFrame, living: pd.DataFrame,
                  ratios: pd.DataFrame, ranking: pd.DataFrame, smith_band) -> dict[str, Any]:
    """Every number and phrase the chapter cites; ``comparison`` a
    :class:`~jawlab.experiments.joints.JointComparison` of the spring and one other model
    (``models[0]`` is the reference), ``survival`` :func:`jawlab.paper.joints.survival`,
    ``living`` :func:`~jawlab.paper.joints.bite_force_beside_living`, ``ratios``
    :func:`~jawlab.paper.joints.incisor_over_molar`, ``ranking``
    :func:`jawlab.experiments.joints.st_ranking`, ``smith_band`` (low, high) the working
    over balancing ratio the paper quotes from Smith (1978)."""
    base, other = comparison.models[0], comparison.models[1]
    tooth = comparison.tooth
    out: dict[str, Any] = {"base": base, "other": other, "tooth": tooth,
                           "sobol_n": comparison.sobol_n, "seed": comparison.seed,
                           "solver": comparison.solver, "n_patterns": N_PATTERNS,
                           "ratio_moved_by": RATIO_MOVED, "moved_by": MOVED_N}
    _counts(out, comparison, base, other, tooth)
    moved = _peaks(out, comparison, base, other, tooth)
    _survival(out, survival, base, other)
    _ranking(out, comparison, ranking, base, other)
    _recruitment(out, comparison, base, other, tooth, smith_band)
    _living(out, living, ratios, base, other, moved)
    return out
