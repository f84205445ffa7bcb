"""The numbers and verdict words of the global chapter (``notebooks/global.ipynb``), one
function per section of the page; the section "At every tooth" is
:mod:`jawlab.book.chapters.global_teeth`.

Each function takes the section's results (:mod:`jawlab.experiments.global_sensitivity`)
and the tables shaped from them (:mod:`jawlab.book.global_tables`) and returns its glue
names and values; the page glues every mapping.  The thresholds a verdict turns on are
the module's constants below, each saying what it decides.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from jawlab.book import global_tables as gt
from jawlab.book.chapters.sensitivity import robustness_ranking_holds
from jawlab.book.oat_tables import design_size
from jawlab.book.prose import agrees, as_much_phrase, size_phrase
from jawlab.book.sensitivity_inputs import input_group, input_label, strength_inputs
from jawlab.model.directions import HEADLINE
from jawlab.model.names import (
    DIRECTION_ADJECTIVES,
    LOCATION_SHORT,
    TABLE4_DIRECTIONS,
    in_sentence,
    output_label,
)
from jawlab.model.patterns import N_PATTERNS
from jawlab.paper.compare import FLAG_PERCENT, row_max_percent

#: Morris sigma at least this share of mu* (median over the inputs that matter) means an
#: input's effect changes across the input space.
SIGMA_SUBSTANTIAL = 0.5
#: The protrusive force is "governed by a single input" when its runner-up's ST is below
#: this share of its leader's (else it is only "led by" that input).
SINGLE_INPUT_SHARE = 0.5
#: The share of a tooth force's variance left to interactions (1 - sum S1) below which
#: the page calls the joint effects "a modest part of the whole".
INTERACTIONS_MODEST = 0.25
#: A worst ST half-width at the smaller N below the limit by less than this share of the
#: limit is "just within" it.
JUST_WITHIN_SHARE = 0.1
#: Spearman's rho at least this large: two rankings are "broadly the same".
RHO_SIMILAR = 0.7
#: Two stiffnesses' ST closer than this are what the ratio argument expects.
ST_GAP_SMALL = 0.05
#: A 5th percentile below this share of the best estimate is "close to none at all".
NEAR_ZERO_SHARE = 0.25
#: The Table 4 rows whose origins and laxity the paper says dominate the tooth forces
#: (food stiffness is the joint's laxity's twin in this model).
DOMINANT_GROUPS = frozenset({"temporalis_origin", "masseter_origin", "tmj_stiffness",
                             "food_stiffness"})
#: "An input among the ``TOP_K`` of largest ST" of an output, as the page counts it.
TOP_K = 3


def _row(table, location: str, direction: str):
    """The row of a per-output ``table`` for one output."""
    return table[(table.location == location) & (table.direction == direction)].iloc[0]


def _tooth_cv_percent(spread) -> dict[str, float]:
    """Each tooth force's coefficient of variation over the sample (%), by direction."""
    return {d: 100 * _row(spread, "tooth", d).cv for d in TABLE4_DIRECTIONS}


# -------------------------------------------------------------------------------------- The inputs
def inputs_numbers(*, tooth, spec, inputs, sobol, oat_result, params) -> dict[str, Any]:
    """"The inputs": what is uncertain, at which tooth, and the paper's design beside it.

    ``spec``: the SALib problem of the paper's inputs; ``inputs``: its
    :func:`~jawlab.book.global_tables.global_inputs`; ``sobol``: the Sobol' run (for its
    outputs); ``oat_result``: the one-at-a-time design of the comparison.
    """
    return {
        "tooth": tooth,
        "n_inputs": spec["num_vars"],
        "n_landmark_inputs": sum(inputs.unit == "cm"),
        "n_outputs": sobol.Y.shape[1],
        "n_groups": len({input_group(p) for p in spec["names"]}),
        "oat_equilibria": design_size(oat_result.design_table(), params)["equilibria"],
    }


def totals_numbers(*, spec, morris_r, sobol_n, sobol_s2_n, reused_half, strength,
                   extra_rows: int = 0, seconds) -> dict[str, Any]:
    """The page's totals: parameter sets and equilibria solved by all its runs, and the
    seconds they took (``seconds``: per run).

    ``reused_half``: whether the N/2 convergence run is the first half of the N-point
    sequence (solved once); ``strength``: the Sobol' run with muscle strength too;
    ``extra_rows``: parameter sets solved by the page's other runs (the analysis at every
    tooth), counted as their time is in ``seconds``.
    """
    sobol_sizes = (sobol_n,) if reused_half else (sobol_n // 2, sobol_n)
    rows_all = gt.design_rows(spec["num_vars"], morris_r=morris_r, sobol_n=sobol_sizes,
                              second_order_n=(sobol_s2_n,)) + len(strength.X) + extra_rows
    return {"rows_all": rows_all, "equilibria_all": rows_all * N_PATTERNS,
            "seconds_all": sum(seconds.values()), "seconds_sobol": seconds["sobol"]}


# ------------------------------------------------------------------------------- Screening: Morris
def morris_numbers(*, morris, morris_r, tooth_outputs) -> dict[str, Any]:
    """"Screening": the Morris design, the inputs negligible at the tooth, the leading
    input of each tooth force and whether effects change across the input space."""
    out: dict[str, Any] = {"morris_r": morris_r, "morris_rows": len(morris.X)}
    negligible = gt.negligible_inputs(morris.indices, tooth_outputs)
    out["n_negligible"] = len(negligible)
    out["sigma_ratio"] = gt.sigma_over_mu_star(morris.indices, tooth_outputs).median()
    out["negligible"] = ", ".join(in_sentence(input_label(p)) for p in negligible) or "none"
    for d in TABLE4_DIRECTIONS:
        t = gt.top_inputs(morris.indices, "tooth", d, k=1, by="mu_star").iloc[0]
        out[f"morris_top_{d}"] = in_sentence(t.input)
        out[f"morris_top_{d}_mu"] = t.mu_star
    out["sigma_clause"] = (
        "an input's effect changes from one part of the input space to another, through "
        "nonlinearity or through interaction with other inputs"
        if out["sigma_ratio"] >= SIGMA_SUBSTANTIAL else
        "the inputs' effects change little from one part of the input space to another")
    return out


# ------------------------------------------------------------------------- Variance shares: Sobol'
def sobol_numbers(*, sobol, sobol_n, summary, spread) -> dict[str, Any]:
    """"Variance shares": the Sobol' design, the inputs of largest ST of each headline
    force, how many inputs are influential, and what leads the protrusive force.

    ``summary``: :func:`~jawlab.book.global_tables.output_summary` of ``sobol``;
    ``spread``: :func:`~jawlab.book.global_tables.output_spread` of its sample.
    """
    out: dict[str, Any] = {"sobol_n": sobol_n, "sobol_rows": len(sobol.X)}
    for loc, d in HEADLINE:
        row = _row(summary, loc, d)
        for i in range(1, TOP_K + 1):
            out[f"{d}_top{i}"] = in_sentence(row[f"top{i}"])
            out[f"{d}_top{i}_ST"] = row[f"top{i}_ST"]
        out[f"{d}_max_conf"] = row.max_ST_conf
    ind = sobol.indices
    out["st_annotate"] = gt.ST_INFLUENTIAL
    out["n_influential"] = int((ind.groupby("parameter").ST.max() >= gt.ST_INFLUENTIAL).sum())
    # The protrusive force: one input or several, and is it the masseter's origin?
    protr = ind[(ind.location == "tooth") & (ind.direction == "protrusion")].sort_values(
        "ST", ascending=False)
    first, second = protr.iloc[0], protr.iloc[1]
    out["protrusion_governed"] = ("governed by a single input,"
                                  if second.ST < SINGLE_INPUT_SHARE * first.ST else "led by")
    masseter = input_group(first.parameter) == "masseter_origin"
    out["protrusion_masseter_clause"] = (
        "which is the paper's finding that the masseter's origin decides whether the muscle "
        "pushes the tooth forward or back" if masseter else
        "where the paper found that the masseter's origin decides whether the muscle pushes "
        "the tooth forward or back")
    tooth_cv = _tooth_cv_percent(spread)
    cv = tooth_cv["occlusion"]
    out["occlusion_cv_clause"] = (
        f"but its spread is the smallest of the five tooth forces' to begin with (CV "
        f"{cv:.0f} %, Table G2)" if min(tooth_cv, key=tooth_cv.get) == "occlusion" else
        f"and its spread is not the smallest of the tooth forces' (CV {cv:.0f} "
        "%, Table G2)")
    return out


# ------------------------------------------------------------------------------------ Interactions
def interaction_numbers(*, summary, indices, s2, significant, spec, sobol_s2_n
                        ) -> dict[str, Any]:
    """"Interactions": the variance left to joint effects (1 - sum S1), the input that
    interacts most, and the second-order run's pairs.

    ``indices``: :func:`~jawlab.book.global_tables.sobol_table`; ``s2``: the second-order
    indices and ``significant`` their :func:`~jawlab.book.global_tables.significant_pairs`.
    """
    out: dict[str, Any] = {}
    for loc, d in HEADLINE:
        out[f"{d}_interactions"] = _row(summary, loc, d).interactions
    out["interactions_min"] = summary.interactions.min()
    out["interactions_max"] = summary.interactions.max()
    out["interactions_max_output"] = in_sentence(
        summary.sort_values("interactions").iloc[-1].output)
    inter = indices.sort_values("interaction", ascending=False).iloc[0]
    out["inter_top"] = inter.interaction
    out["inter_top_S1"] = inter.S1
    out["inter_top_ST"] = inter.ST
    out["inter_top_input"] = in_sentence(inter.input)
    out["inter_top_output"] = in_sentence(inter.output)
    tooth_inter = max(out[f"{d}_interactions"] for _, d in HEADLINE)
    out["interactions_clause"] = (
        "the paper was right that inputs act together, but at the tooth the joint effects "
        "are a modest part of the whole" if tooth_inter < INTERACTIONS_MODEST else
        "the paper was right that inputs act together, and at the tooth the joint effects "
        "are a large part of the whole")
    # The second-order run.
    out["s2_n"] = sobol_s2_n
    out["s2_rows"] = gt.design_rows(spec["num_vars"], morris_r=0, sobol_n=(),
                                    second_order_n=(sobol_s2_n,))
    n_sig = len(significant)
    out["s2_pairs"] = len(s2)
    out["s2_significant"] = n_sig
    s2_top = s2.sort_values("S2", ascending=False).iloc[0]
    out["s2_top"] = s2_top.S2
    out["s2_top_conf"] = s2_top.S2_conf
    out["s2_top_pair"] = (f"{in_sentence(input_label(s2_top.parameter_1))} with "
                          f"{in_sentence(input_label(s2_top.parameter_2))}")
    out["s2_top_output"] = in_sentence(output_label(s2_top.location, s2_top.direction))
    out["s2_conf_median"] = s2.S2_conf.median()
    out["s2_significant_text"] = (
        f"{'none has' if n_sig == 0 else f'{n_sig:,d} ' + agrees(n_sig, 'has', 'have')}")
    out["s2_clause"] = ("so no single pair stands out: the interaction variance is spread "
                        "over many pairs, none resolved from zero" if n_sig == 0 else
                        f"the largest of them outlined in Fig. G4; the other "
                        f"{len(s2) - n_sig:,d} cannot be told from zero")
    return out


# --------------------------------------------------------------------- Is the sample large enough?
def convergence_numbers(*, check) -> dict[str, Any]:
    """"Is the sample large enough?": the rule's verdict at the larger N and how close the
    smaller N came (``check``: :func:`~jawlab.book.global_tables.convergence_check`)."""
    out: dict[str, Any] = {"conv_holds": "holds" if check["holds"] else "does not hold"}
    margin = check["limit"] - check["worst_conf_small"]
    out["conv_margin_small"] = ("above" if margin < 0 else
                                "just within" if margin < JUST_WITHIN_SHARE * check["limit"]
                                else "within")
    for key in ("n_small", "n_large", "worst_conf", "worst_conf_small", "all_outputs_max_conf",
                "max_ST_change", "shrink_ratio", "limit"):
        out[f"conv_{key}"] = check[key]
    out["conv_worst_output"] = in_sentence(check["worst_output"])
    out["conv_all_worst"] = in_sentence(check["all_outputs_worst"])
    return out


# --------------------------------------------------------------- One at a time against all at once
def oat_vs_global_numbers(*, agreement, ovg, envelope) -> dict[str, Any]:
    """"One at a time against all at once": how well the two methods' rankings agree and
    how the global spread compares with the one-at-a-time range.

    ``ovg``: :func:`~jawlab.book.global_tables.oat_vs_global`, ``agreement`` its
    :func:`~jawlab.book.global_tables.ranking_agreement`; ``envelope``:
    :func:`~jawlab.book.global_tables.envelope_comparison`.
    """
    out: dict[str, Any] = {}
    pub = agreement.dropna(subset=["rho_published"])
    out["rho_min"] = agreement.rho_oat.min()
    out["rho_max"] = agreement.rho_oat.max()
    out["rho_median"] = agreement.rho_oat.median()
    out["rho_pub_median"] = pub.rho_published.median()
    out["rho_pub_max"] = pub.rho_published.max()
    out["same_top"] = int(agreement.same_top.sum())
    nofood = gt.ranking_agreement(ovg, exclude=("food_stiffness",)).dropna(
        subset=["rho_published"])
    out["rho_pub_nofood_median"] = nofood.rho_published.median()
    for loc, d in HEADLINE:
        out[f"rho_{d}"] = _row(agreement, loc, d).rho_oat
    out["wider_p5_95"] = int((envelope.p5_95_over_oat > 1).sum())
    out["range_ratio_min"] = envelope.range_over_oat.min()
    out["range_ratio_max"] = envelope.range_over_oat.max()
    out["range_ratio_median"] = envelope.range_over_oat.median()
    out["rho_pub_compare"] = ("lower" if out["rho_pub_median"] < out["rho_median"] else
                              "not lower")
    out["nofood_verb"] = ("raises" if out["rho_pub_nofood_median"] > out["rho_pub_median"]
                          else "does not raise")
    same = out["rho_median"] >= RHO_SIMILAR
    wider = out["range_ratio_min"] > 1
    out["ranking_size_sentence"] = (
        ("The ranking is broadly the same" if same else "The ranking differs")
        + ("; the size of the uncertainty is not." if wider and same else
           ", and so does the size of the uncertainty." if wider else
           "; so, largely, is the size of the uncertainty." if same else
           "; the size of the uncertainty less so."))
    out["spread_verdict"] = (
        "When every input is uncertain at once, the predictions are less certain than even "
        "the whole one-at-a-time design suggests, which is what the paper's Discussion "
        "anticipated." if wider else
        ("For most outputs, " if out["range_ratio_median"] > 1 else "For some outputs, ")
        + "the predictions are less certain when every input is uncertain at once than the "
        "whole one-at-a-time design suggests, but not for all: the paper's Discussion "
        "expected it for all.")
    return out


# -------------------------------------------------------- Which of the paper's conclusions survive
def spread_numbers(*, spread) -> dict[str, Any]:
    """The conclusions on robustness: each force's spread over the sample (CV, %;
    percentiles, N) and whether the paper's ranking of the tooth forces holds."""
    out: dict[str, Any] = {}
    for d in TABLE4_DIRECTIONS:
        row = _row(spread, "tooth", d)
        out[f"cv_{d}"] = 100 * row.cv
        out[f"p5_{d}"] = row.p5_N
        out[f"p95_{d}"] = row.p95_N
        out[f"best_{d}"] = row.best_N
    joints = spread[spread.location != "tooth"]
    out["cv_tmj_max"] = 100 * joints.cv.max()
    out["cv_tmj_min"] = 100 * joints.cv.min()
    out["cv_tmj_max_output"] = in_sentence(joints.sort_values("cv").iloc[-1].output)
    out["cv_ranking_verdict"] = ("This holds" if robustness_ranking_holds(
        _tooth_cv_percent(spread)) else "This does not hold")
    out["retraction_low_clause"] = (
        ", so its lower end is close to no retractive force at all"
        if out["p5_retraction"] < NEAR_ZERO_SHARE * out["best_retraction"] else
        ", so even its lower end is well clear of no retractive force")
    return out


def dominance_numbers(*, sobol) -> dict[str, Any]:
    """The conclusion "the temporalis and masseter origins and the laxity of the joint
    dominate": the tooth forces whose input of largest ST belongs to one of
    :data:`DOMINANT_GROUPS`, and the STs the page quotes for it."""
    ind = sobol.indices
    mso = ind.set_index(["location", "direction", "parameter"])
    out: dict[str, Any] = {
        "retr_temporalis_z": mso.loc[("tooth", "retraction", "temporalis_origin_z"), "ST"],
        "protr_masseter_z": mso.loc[("tooth", "protrusion", "masseter_origin_z"), "ST"],
        "protr_masseter_z_S1": mso.loc[("tooth", "protrusion", "masseter_origin_z"), "S1"],
    }
    leaders = ind[ind.location == "tooth"].loc[
        lambda t: t.groupby("direction").ST.idxmax()]
    n_led = int(sum(input_group(p) in DOMINANT_GROUPS for p in leaders.parameter))
    out["dominate_count"] = n_led
    out["dominate_verdict"] = ("This holds too" if n_led == len(leaders) else
                               f"This holds for {n_led} of the {len(leaders)} tooth forces")
    return out


def stiffness_numbers(*, sobol, comparison) -> dict[str, Any]:
    """The conclusions on the two stiffnesses: how much food stiffness matters globally
    and one at a time (``comparison``: the Table 4 comparison), whether only their ratio
    matters, and whether the paper's "food stiffness is harmless" survives."""
    ind = sobol.indices
    mso = ind.set_index(["location", "direction", "parameter"])
    out: dict[str, Any] = {}
    for name in ("tmj_stiffness", "food_stiffness"):
        out[f"retr_{name}"] = mso.loc[("tooth", "retraction", name), "ST"]
        out[f"top3_{name}"] = gt.outputs_in_top(ind, name, TOP_K)
    by_output = ind.loc[ind.groupby(["location", "direction"]).ST.idxmax()]
    out["first_food_stiffness"] = int((by_output.parameter == "food_stiffness").sum())
    stiff = ind[ind.parameter.isin(["tmj_stiffness", "food_stiffness"])]
    pivot = stiff.pivot_table(index=["location", "direction"], columns="parameter", values="ST")
    gap = (pivot.tmj_stiffness - pivot.food_stiffness).abs()
    out["stiff_st_gap_tooth"] = gap.loc["tooth"].max()
    joint_gap = gap.drop(index="tooth", level=0)
    out["stiff_st_gap_joint"] = joint_gap.max()
    out["stiff_st_gap_joint_output"] = in_sentence(output_label(*joint_gap.idxmax()))
    out["stiff_joint_tmj"] = pivot.tmj_stiffness.loc[joint_gap.idxmax()]
    out["stiff_joint_food"] = pivot.food_stiffness.loc[joint_gap.idxmax()]
    out["food_oat_max"] = row_max_percent(comparison, "food_stiffness", "tooth")
    food_top3 = out["top3_food_stiffness"]
    out["food_heading"] = ("What changes: food stiffness matters." if food_top3 else
                           "Food stiffness: still of little weight.")
    out["ratio_expect_clause"] = (
        "That is what one expects if only their ratio matters" if
        out["stiff_st_gap_tooth"] <= ST_GAP_SMALL else
        "That is more than one expects if only their ratio mattered")
    joint_apart = out["stiff_st_gap_joint"] > out["stiff_st_gap_tooth"]
    out["joint_company"] = ("At the joints the two part company" if joint_apart else
                            "At the joints they stay as close")
    tooth_st = ind[ind.location == "tooth"].pivot_table(index="direction", columns="parameter",
                                                        values="ST")
    food_tooth, tmj_tooth = (float(tooth_st[p].max()) for p in ("food_stiffness",
                                                                 "tmj_stiffness"))
    harmless = food_top3 == 0 and out["food_oat_max"] <= FLAG_PERCENT
    out["harmless_verdict"] = ("survives" if harmless else "does not survive")
    out["ratio_matters_phrase"] = as_much_phrase(food_tooth, tmj_tooth)
    return out


# ------------------------------------------------------------- If muscle strength is uncertain too
def strength_numbers(*, strength, strength_table, spec) -> dict[str, Any]:
    """"If muscle strength is uncertain too": the Sobol' run with each muscle's strength
    among the inputs (``strength``) against the paper's inputs (``spec``), through
    ``strength_table`` (:func:`~jawlab.book.global_tables.strength_effect`)."""
    st = strength_table
    out: dict[str, Any] = {}
    out["n_inputs_all"] = strength.spec["num_vars"]
    out["n_strength"] = strength.spec["num_vars"] - spec["num_vars"]
    out["strength_rows"] = len(strength.X)
    bounds = {tuple(b) for n, b in zip(strength.spec["names"], strength.spec["bounds"],
                                       strict=True) if n.endswith("_force_scale")}
    (lo, hi), = bounds if len(bounds) == 1 else [(float("nan"), float("nan"))]
    out["strength_lo_pct"] = 100 * (1 - lo)
    out["strength_hi_pct"] = 100 * (hi - 1)
    # A force proportional to a factor uniform on [lo, hi] has this coefficient of variation.
    out["strength_cv_bound"] = 100 * (hi - lo) / (np.sqrt(12) * (hi + lo) / 2)
    out["strength_first"] = int(st.strength_rank.eq(1).sum())
    out["strength_top3"] = int((st.strength_rank <= TOP_K).sum())
    out["first_changes"] = int(st.first_changes.sum())
    top = st.loc[st.strength_ST.idxmax()]
    out["strength_max_ST"] = top.strength_ST
    out["strength_max_input"] = in_sentence(top.strength_input)
    place = "tooth" if top.location == "tooth" else LOCATION_SHORT[top.location]
    out["strength_max_output"] = f"{DIRECTION_ADJECTIVES[top.direction]} force at the {place}"
    for loc, d in HEADLINE:
        row = _row(st, loc, d)
        out[f"strength_{d}_first"] = in_sentence(row.first_all)
        out[f"strength_{d}_sum"] = row.strength_sum_ST
        out[f"strength_{d}_cv_paper"] = 100 * row.cv_paper
        out[f"strength_{d}_cv_all"] = 100 * row.cv_all
    tooth_rows = st[st.location == "tooth"]
    out["strength_cv_rise_max"] = 100 * float((tooth_rows.cv_all - tooth_rows.cv_paper).max())
    rise = tooth_rows.loc[(tooth_rows.cv_all - tooth_rows.cv_paper).idxmax()]
    out["strength_cv_rise_output"] = f"{DIRECTION_ADJECTIVES[rise.direction]} tooth"
    # Verdicts.
    by_output = st.set_index(["location", "direction"])
    bound = out["strength_cv_bound"]
    for d in ("occlusion", "retraction"):
        out[f"strength_vs_{d}"] = size_phrase(bound, 100 * by_output.cv_paper[("tooth", d)])
    labels = {input_label(n) for n in strength_inputs()}
    occl_strength, retr_strength = (_row(st, "tooth", d).first_all in labels
                                    for d in ("occlusion", "retraction"))
    out["strength_conclusion"] = (
        "its most reliable prediction, the occlusal force, is only as reliable as the muscle "
        "forces put into the model, while its least reliable ones owe their spread to the "
        "geometry and the joints whether or not strength is known"
        if occl_strength and not retr_strength else
        "with muscle strength uncertain, a strength factor "
        + ("leads the occlusal force" if occl_strength else "does not lead the occlusal force")
        + (" and the retractive force too" if retr_strength else
           ", and the retractive force is still led by the geometry and the joints"))
    return out
