"""The numbers each chapter's prose cites, one function per chapter.

A notebook computes its results through :mod:`jawlab.experiments`, shapes its tables and
figures, then glues every number the page's text names from one mapping::

    for name, value in chapters.global_numbers(...).items():
        glue_value(name, value)

Nothing here solves the model: these functions pick, count and word what the results
and tables already hold, so that a page's prose and its tables cannot disagree.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from jawlab.book import sensitivity_tables as sr
from jawlab.book.pages import sci_text  # noqa: F401  (used by some chapters' phrases)
from jawlab.model.patterns import REST


def global_numbers(*, agreement, check, comparison, envelope, indices, inputs, morris, morris_r,
                   oat_result, ovg, params, s2, seconds, significant, sobol, sobol_n,
                   sobol_s2_n, spec, spread, summary, tooth, tooth_outputs, reused_half,
                   strength, strength_table, extra_rows: int = 0) -> dict[str, Any]:
    """Every number and phrase the global chapter's prose cites, by glue name.

    The arguments are the chapter's results (:mod:`jawlab.experiments.global_sensitivity`)
    and the tables shaped from them (:mod:`jawlab.book.sensitivity_tables`); ``strength``
    is the Sobol' run with muscle strength among the inputs and ``strength_table`` its
    :func:`~jawlab.book.sensitivity_tables.strength_effect`; ``extra_rows``: parameter
    sets solved by the page's other runs (the analysis at every tooth), counted in the
    page's totals as their time is in ``seconds``.
    """
    out: dict[str, Any] = {}
    out["tooth"] = tooth
    out["n_inputs"] = spec["num_vars"]
    out["n_landmark_inputs"] = sum(inputs.unit == "cm")
    out["morris_r"] = morris_r
    out["morris_rows"] = len(morris.X)
    out["sobol_n"] = sobol_n
    out["sobol_rows"] = len(sobol.X)
    out["s2_n"] = sobol_s2_n
    out["s2_rows"] = (sr.design_rows(spec["num_vars"], morris_r=0, sobol_n=(),
                                          second_order_n=(sobol_s2_n,)))
    # The N/2 convergence run is the first part of the N-point sequence: solved once.
    sobol_sizes = (sobol_n,) if reused_half else (sobol_n // 2, sobol_n)
    rows_all = sr.design_rows(spec["num_vars"], morris_r=morris_r, sobol_n=sobol_sizes,
                              second_order_n=(sobol_s2_n,)) + len(strength.X) + extra_rows
    out["oat_equilibria"] = sr.design_size(oat_result.design_table(), params)["equilibria"]
    out["rows_all"] = rows_all
    out["equilibria_all"] = rows_all * 256
    out["seconds_all"] = sum(seconds.values())
    out["seconds_sobol"] = seconds["sobol"]

    # Morris
    negligible = sr.negligible_inputs(morris.indices, tooth_outputs)
    out["n_negligible"] = len(negligible)
    out["sigma_ratio"] = sr.sigma_over_mu_star(morris.indices, tooth_outputs).median()
    out["negligible"] = ", ".join(sr.in_sentence(sr.input_label(p)) for p in negligible) or "none"
    for d in sr.TABLE4_DIRECTIONS:
        t = sr.top_inputs(morris.indices, "tooth", d, k=1, by="mu_star").iloc[0]
        out[f"morris_top_{d}"] = sr.in_sentence(t.input)
        out[f"morris_top_{d}_mu"] = t.mu_star

    # Sobol: the headline outputs
    for loc, d in sr.HEADLINE:
        row = summary[(summary.location == loc) & (summary.direction == d)].iloc[0]
        for i in (1, 2, 3):
            out[f"{d}_top{i}"] = sr.in_sentence(row[f"top{i}"])
            out[f"{d}_top{i}_ST"] = row[f"top{i}_ST"]
        out[f"{d}_interactions"] = row.interactions
        out[f"{d}_max_conf"] = row.max_ST_conf
    for loc, d in [("tooth", x) for x in sr.TABLE4_DIRECTIONS]:
        row = spread[(spread.location == loc) & (spread.direction == d)].iloc[0]
        out[f"cv_{d}"] = 100 * row.cv
        out[f"p5_{d}"] = row.p5_N
        out[f"p95_{d}"] = row.p95_N
        out[f"best_{d}"] = row.best_N
    out["cv_tmj_max"] = 100 * spread[spread.location != "tooth"].cv.max()
    out["cv_tmj_min"] = 100 * spread[spread.location != "tooth"].cv.min()
    out["cv_tmj_max_output"] = (sr.in_sentence(
        spread[spread.location != "tooth"].sort_values("cv").iloc[-1].output))
    mso = sobol.indices.set_index(["location", "direction", "parameter"])
    out["retr_temporalis_z"] = mso.loc[("tooth", "retraction", "temporalis_origin_z"), "ST"]
    out["protr_masseter_z"] = mso.loc[("tooth", "protrusion", "masseter_origin_z"), "ST"]
    out["protr_masseter_z_S1"] = mso.loc[("tooth", "protrusion", "masseter_origin_z"), "S1"]
    for name in ("tmj_stiffness", "food_stiffness"):
        out[f"retr_{name}"] = mso.loc[("tooth", "retraction", name), "ST"]
        out[f"top3_{name}"] = sr.outputs_in_top(sobol.indices, name, 3)
    out["n_outputs"] = sobol.Y.shape[1]
    by_output = sobol.indices.loc[sobol.indices.groupby(["location", "direction"]).ST.idxmax()]
    out["first_food_stiffness"] = int((by_output.parameter == "food_stiffness").sum())
    out["n_groups"] = len({sr.input_group(p) for p in spec["names"]})
    out["st_annotate"] = sr.ST_INFLUENTIAL
    out["n_influential"] = int((sobol.indices.groupby("parameter").ST.max()
                                >= sr.ST_INFLUENTIAL).sum())
    stiff = sobol.indices[sobol.indices.parameter.isin(["tmj_stiffness", "food_stiffness"])]
    pivot = stiff.pivot_table(index=["location", "direction"], columns="parameter", values="ST")
    gap = (pivot.tmj_stiffness - pivot.food_stiffness).abs()
    out["stiff_st_gap_tooth"] = gap.loc["tooth"].max()
    joint_gap = gap.drop(index="tooth", level=0)
    out["stiff_st_gap_joint"] = joint_gap.max()
    out["stiff_st_gap_joint_output"] = sr.in_sentence(sr.output_label(*joint_gap.idxmax()))
    out["stiff_joint_tmj"] = pivot.tmj_stiffness.loc[joint_gap.idxmax()]
    out["stiff_joint_food"] = pivot.food_stiffness.loc[joint_gap.idxmax()]

    # Interactions
    out["interactions_min"] = summary.interactions.min()
    out["interactions_max"] = summary.interactions.max()
    out["interactions_max_output"] = (sr.in_sentence(
        summary.sort_values("interactions").iloc[-1].output))
    inter = indices.sort_values("interaction", ascending=False).iloc[0]
    out["inter_top"] = inter.interaction
    out["inter_top_S1"] = inter.S1
    out["inter_top_ST"] = inter.ST
    out["inter_top_input"] = sr.in_sentence(inter.input)
    out["inter_top_output"] = sr.in_sentence(inter.output)
    out["s2_pairs"] = len(s2)
    out["s2_significant"] = len(significant)
    s2_top = s2.sort_values("S2", ascending=False).iloc[0]
    out["s2_top"] = s2_top.S2
    out["s2_top_conf"] = s2_top.S2_conf
    out["s2_top_pair"] = (f"{sr.in_sentence(sr.input_label(s2_top.parameter_1))} with "
         f"{sr.in_sentence(sr.input_label(s2_top.parameter_2))}")
    out["s2_top_output"] = sr.in_sentence(sr.output_label(s2_top.location, s2_top.direction))
    out["s2_conf_median"] = s2.S2_conf.median()
    n_sig = len(significant)
    out["s2_significant_text"] = (
        f"{'none has' if n_sig == 0 else f'{n_sig:,d} ' + sr.agrees(n_sig, 'has', 'have')}")
    out["s2_clause"] = ("so no single pair stands out: the interaction variance is spread "
                        "over many pairs, none resolved from zero" if n_sig == 0 else
                        f"the largest of them outlined in Fig. G4; the other "
                        f"{len(s2) - n_sig:,d} cannot be told from zero")


    # Convergence
    out["conv_holds"] = "holds" if check["holds"] else "does not hold"
    margin = check["limit"] - check["worst_conf_small"]
    out["conv_margin_small"] = ("above" if margin < 0 else
         ("just within" if margin < 0.1 * check["limit"] else "within"))
    for key in ("n_small", "n_large", "worst_conf", "worst_conf_small", "all_outputs_max_conf",
                "max_ST_change", "shrink_ratio", "limit"):
        out[f"conv_{key}"] = check[key]
    out["conv_worst_output"] = sr.in_sentence(check["worst_output"])
    out["conv_all_worst"] = sr.in_sentence(check["all_outputs_worst"])

    # One at a time against global
    pub = agreement.dropna(subset=["rho_published"])
    out["rho_min"] = agreement.rho_oat.min()
    out["rho_max"] = agreement.rho_oat.max()
    out["rho_median"] = agreement.rho_oat.median()
    out["rho_pub_median"] = pub.rho_published.median()
    out["rho_pub_max"] = pub.rho_published.max()
    out["same_top"] = int(agreement.same_top.sum())
    nofood = sr.ranking_agreement(ovg, exclude=("food_stiffness",)).dropna(subset=["rho_published"])
    out["rho_pub_nofood_median"] = nofood.rho_published.median()
    for loc, d in sr.HEADLINE:
        row = agreement[(agreement.location == loc) & (agreement.direction == d)].iloc[0]
        out[f"rho_{d}"] = row.rho_oat
    out["wider_p5_95"] = int((envelope.p5_95_over_oat > 1).sum())
    out["range_ratio_min"] = envelope.range_over_oat.min()
    out["range_ratio_max"] = envelope.range_over_oat.max()
    out["range_ratio_median"] = envelope.range_over_oat.median()
    out["food_oat_max"] = sr.row_max_percent(comparison, "food_stiffness", "tooth")

    # Muscle strength uncertain too
    st = strength_table
    out["n_inputs_all"] = strength.spec["num_vars"]
    out["n_strength"] = strength.spec["num_vars"] - spec["num_vars"]
    out["strength_rows"] = len(strength.X)
    bounds = {tuple(b) for n, b in zip(strength.spec["names"], strength.spec["bounds"], strict=True)
              if n.endswith("_force_scale")}
    (lo, hi), = bounds if len(bounds) == 1 else [(float("nan"), float("nan"))]
    out["strength_lo_pct"] = 100 * (1 - lo)
    out["strength_hi_pct"] = 100 * (hi - 1)
    # A force proportional to a factor uniform on [lo, hi] has this coefficient of variation.
    out["strength_cv_bound"] = 100 * (hi - lo) / (np.sqrt(12) * (hi + lo) / 2)
    out["strength_first"] = int(st.strength_rank.eq(1).sum())
    out["strength_top3"] = int((st.strength_rank <= 3).sum())
    out["first_changes"] = int(st.first_changes.sum())
    top = st.loc[st.strength_ST.idxmax()]
    out["strength_max_ST"] = top.strength_ST
    out["strength_max_input"] = sr.in_sentence(top.strength_input)
    place = "tooth" if top.location == "tooth" else sr.LOCATION_NAMES[top.location]
    out["strength_max_output"] = f"{sr.DIRECTION_NAMES[top.direction]} force at the {place}"
    for loc, d in sr.HEADLINE:
        row = st[(st.location == loc) & (st.direction == d)].iloc[0]
        out[f"strength_{d}_first"] = sr.in_sentence(row.first_all)
        out[f"strength_{d}_sum"] = row.strength_sum_ST
        out[f"strength_{d}_cv_paper"] = 100 * row.cv_paper
        out[f"strength_{d}_cv_all"] = 100 * row.cv_all
    tooth_rows = st[st.location == "tooth"]
    out["strength_cv_rise_max"] = 100 * float((tooth_rows.cv_all - tooth_rows.cv_paper).max())
    rise = tooth_rows.loc[(tooth_rows.cv_all - tooth_rows.cv_paper).idxmax()]
    out["strength_cv_rise_output"] = f"{sr.DIRECTION_NAMES[rise.direction]} tooth"
    out.update(_global_verdicts(out, sobol=sobol, strength_table=st, spec=spec))
    return out


#: Morris sigma at least this share of mu* (median over the inputs that matter) means an
#: input's effect changes across the input space.
SIGMA_SUBSTANTIAL = 0.5
#: The share of a tooth force's variance left to interactions (1 - sum S1) below which
#: the page calls the joint effects "a modest part of the whole".
INTERACTIONS_MODEST = 0.25
#: Spearman's rho at least this large: two rankings are "broadly the same".
RHO_SIMILAR = 0.7
#: Two stiffnesses' ST closer than this are what the ratio argument expects.
ST_GAP_SMALL = 0.05
#: A 5th percentile below this share of the best estimate is "close to none at all".
NEAR_ZERO_SHARE = 0.25


def _size_phrase(a: float, b: float) -> str:
    """``a`` beside ``b`` in words: within a factor of two "comparable to", else "small
    beside" / "large beside"."""
    if b <= 0 or a <= 0:
        return "comparable to" if a == b else ("small beside" if a < b else "large beside")
    ratio = a / b
    return "comparable to" if 0.5 <= ratio <= 2 else ("small beside" if ratio < 0.5
                                                        else "large beside")


def _global_verdicts(out: dict[str, Any], *, sobol, strength_table, spec) -> dict[str, Any]:
    """The global chapter's verdict words, from the numbers already in ``out``."""
    v: dict[str, Any] = {}
    ind = sobol.indices
    v["sigma_clause"] = (
        "an input's effect changes from one part of the input space to another, through "
        "nonlinearity or through interaction with other inputs"
        if out["sigma_ratio"] >= SIGMA_SUBSTANTIAL else
        "the inputs' effects change little from one part of the input space to another")
    # The protrusive force: one input or several, and is it the masseter's origin?
    protr = ind[(ind.location == "tooth") & (ind.direction == "protrusion")].sort_values(
        "ST", ascending=False)
    first, second = protr.iloc[0], protr.iloc[1]
    v["protrusion_governed"] = ("governed by a single input," if second.ST < 0.5 * first.ST
                                else "led by")
    masseter = sr.input_group(first.parameter) == "masseter_origin"
    v["protrusion_masseter_clause"] = (
        "which is the paper's finding that the masseter's origin decides whether the muscle "
        "pushes the tooth forward or back" if masseter else
        "where the paper found that the masseter's origin decides whether the muscle pushes "
        "the tooth forward or back")
    tooth_cv = {d: out[f"cv_{d}"] for d in sr.TABLE4_DIRECTIONS}
    smallest = min(tooth_cv, key=tooth_cv.get) == "occlusion"
    v["occlusion_cv_clause"] = (
        f"but its spread is the smallest of the five tooth forces' to begin with (CV "
        f"{out['cv_occlusion']:.0f} %, Table G2)" if smallest else
        f"and its spread is not the smallest of the tooth forces' (CV {out['cv_occlusion']:.0f} "
        "%, Table G2)")
    tooth_inter = max(out[f"{d}_interactions"] for _, d in sr.HEADLINE)
    v["interactions_clause"] = (
        "the paper was right that inputs act together, but at the tooth the joint effects "
        "are a modest part of the whole" if tooth_inter < INTERACTIONS_MODEST else
        "the paper was right that inputs act together, and at the tooth the joint effects "
        "are a large part of the whole")
    # One at a time against all at once.
    v["rho_pub_compare"] = ("lower" if out["rho_pub_median"] < out["rho_median"] else
                            "not lower")
    v["nofood_verb"] = ("raises" if out["rho_pub_nofood_median"] > out["rho_pub_median"] else
                        "does not raise")
    same = out["rho_median"] >= RHO_SIMILAR
    wider = out["range_ratio_min"] > 1
    v["ranking_size_sentence"] = (
        ("The ranking is broadly the same" if same else "The ranking differs")
        + ("; the size of the uncertainty is not." if wider and same else
           ", and so does the size of the uncertainty." if wider else
           "; so, largely, is the size of the uncertainty." if same else
           "; the size of the uncertainty less so."))
    v["spread_verdict"] = (
        "When every input is uncertain at once, the predictions are less certain than even "
        "the whole one-at-a-time design suggests, which is what the paper's Discussion "
        "anticipated." if wider else
        ("For most outputs, " if out["range_ratio_median"] > 1 else "For some outputs, ")
        + "the predictions are less certain when every input is uncertain at once than the "
        "whole one-at-a-time design suggests, but not for all: the paper's Discussion "
        "expected it for all.")
    # The paper's conclusions.
    v["cv_ranking_verdict"] = ("This holds" if _robustness_ranking_holds(tooth_cv)
                               else "This does not hold")
    v["retraction_low_clause"] = (
        ", so its lower end is close to no retractive force at all"
        if out["p5_retraction"] < NEAR_ZERO_SHARE * out["best_retraction"] else
        ", so even its lower end is well clear of no retractive force")
    # "The temporalis and masseter origins and the laxity of the joint dominate": the input
    # of largest ST of each tooth force belongs to one of them (or to food stiffness, the
    # joint's laxity's twin in this model).
    named = {"temporalis_origin", "masseter_origin", "tmj_stiffness", "food_stiffness"}
    leaders = ind[ind.location == "tooth"].loc[
        lambda t: t.groupby("direction").ST.idxmax()]
    n_led = int(sum(sr.input_group(p) in named for p in leaders.parameter))
    v["dominate_count"] = n_led
    v["dominate_verdict"] = ("This holds too" if n_led == len(leaders) else
                             f"This holds for {n_led} of the {len(leaders)} tooth forces")
    food_top3 = out["top3_food_stiffness"]
    v["food_heading"] = ("What changes: food stiffness matters." if food_top3 else
                         "Food stiffness: still of little weight.")
    v["ratio_expect_clause"] = (
        "That is what one expects if only their ratio matters" if
        out["stiff_st_gap_tooth"] <= ST_GAP_SMALL else
        "That is more than one expects if only their ratio mattered")
    joint_apart = out["stiff_st_gap_joint"] > out["stiff_st_gap_tooth"]
    v["joint_company"] = ("At the joints the two part company" if joint_apart else
                          "At the joints they stay as close")
    tooth_st = ind[ind.location == "tooth"].pivot_table(index="direction", columns="parameter",
                                                          values="ST")
    food_tooth, tmj_tooth = (float(tooth_st[p].max()) for p in ("food_stiffness",
                                                                 "tmj_stiffness"))
    harmless = food_top3 == 0 and out["food_oat_max"] <= sr.FLAG_PERCENT
    v["harmless_verdict"] = ("survives" if harmless else "does not survive")
    v["ratio_matters_phrase"] = _as_much_phrase(food_tooth, tmj_tooth)
    # Muscle strength.
    st = strength_table.set_index(["location", "direction"])
    bound = out["strength_cv_bound"]
    v["strength_vs_occlusion"] = _size_phrase(bound, 100 * st.cv_paper[("tooth", "occlusion")])
    v["strength_vs_retraction"] = _size_phrase(bound,
                                               100 * st.cv_paper[("tooth", "retraction")])
    strength_names = {f.name for f in sr.all_factors(sr.input_groups())
                      if f.kind == "muscle_strength"}
    top_all = {d: strength_table[(strength_table.location == "tooth")
                                 & (strength_table.direction == d)].iloc[0].first_all
               for d in ("occlusion", "retraction")}
    labels = {sr.input_label(n) for n in strength_names}
    occl_strength, retr_strength = (top_all[d] in labels for d in ("occlusion", "retraction"))
    v["strength_conclusion"] = (
        "its most reliable prediction, the occlusal force, is only as reliable as the muscle "
        "forces put into the model, while its least reliable ones owe their spread to the "
        "geometry and the joints whether or not strength is known"
        if occl_strength and not retr_strength else
        "with muscle strength uncertain, a strength factor "
        + ("leads the occlusal force" if occl_strength else "does not lead the occlusal force")
        + (" and the retractive force too" if retr_strength else
           ", and the retractive force is still led by the geometry and the joints"))
    return v


def sensitivity_numbers(*, comparison, elapsed, params, size, solver, summary, tooth
                        ) -> dict[str, Any]:
    """Every number and phrase the one-at-a-time chapter's prose cites, by glue name:
    ``comparison`` is :func:`~jawlab.paper.compare.table4_comparison`, ``summary`` its
    :func:`~jawlab.paper.compare.table4_summary`, ``size`` the design's
    :func:`~jawlab.book.sensitivity_tables.design_size`."""
    out: dict[str, Any] = {}
    out["tooth"] = tooth
    out["solver"] = solver
    out["elapsed_s"] = elapsed
    for key in ("sets", "varied_sets", "inputs", "landmarks", "stiffnesses", "points_per_landmark",
                "levels_per_stiffness", "centre_repeats", "patterns", "equilibria",
                "varied_equilibria"):
        out[f"size_{key}"] = size[key]
    stiff = sr.oat_levels("tmj_stiffness")
    out["level_step"] = stiff[1] / stiff[0]
    out["level_span"] = stiff[-1] / stiff[0]

    for key, value in summary.items():
        out[f"s_{key}"] = value
    where = sr.output_label(summary["worst_location"], summary["worst_direction"])
    out["s_worst_cell"] = f"{sr.parameter_label(summary['worst_parameter'])}, {sr.in_sentence(where)}"
    out["s_excluded_dir"] = sr.DIRECTION_NAMES[summary["excluded_direction"]]
    out["s_excluded_loc"] = sr.in_sentence(sr.LOCATION_NAMES[summary["excluded_location"]])
    worst = sr.cell(comparison, summary["worst_parameter"], summary["worst_location"],
                    summary["worst_direction"])
    out["worst_pub_min"] = worst.published_min_N
    out["worst_pub_max"] = worst.published_max_N
    out["worst_min"] = worst.min_N
    out["worst_max"] = worst.max_N

    # The food-stiffness row against the TMJ-stiffness row (same cells, ours).
    food = comparison[comparison.parameter == "food_stiffness"].set_index(["location", "direction"])
    tmj = comparison[comparison.parameter == "tmj_stiffness"].set_index(["location", "direction"])
    out["food_tooth_max"] = sr.row_max_percent(comparison, "food_stiffness", "tooth")
    out["tmj_tooth_max"] = sr.row_max_percent(comparison, "tmj_stiffness", "tooth")
    out["food_tmj_max"] = sr.row_max_percent(comparison, "food_stiffness", "tmj_left")
    out["food_vs_tmj_tooth"] = (food.percent - tmj.percent).loc["tooth"].abs().max()
    out["food_vs_tmj_tooth_N"] = (max((food.min_N - tmj.min_N).loc["tooth"].abs().max(),
                                           (food.max_N - tmj.max_N).loc["tooth"].abs().max()))
    out["food_vs_tmj_joint"] = (food.percent - tmj.percent).loc["tmj_left"].abs().max()
    tmj_retr = sr.cell(comparison, "tmj_stiffness", "tooth", "retraction")
    out["tmj_retr_min"] = tmj_retr.min_N
    out["tmj_retr_max"] = tmj_retr.max_N
    out["food_pub_tooth_max"] = (sr.row_max_percent(comparison, "food_stiffness", "tooth",
                                                         source="published"))
    out["food_pub_max"] = sr.row_max_percent(comparison, "food_stiffness", source="published")
    # Does jawlab reproduce the paper's flat food row? By the page's own test of a cell:
    # every published cell of the row within the larger tolerance.
    tol = sr.TOLERANCES_N[1]
    food_pub = comparison[comparison.published & (comparison.parameter == "food_stiffness")]
    out["food_reproduces"] = ("reproduces" if (food_pub.worst_abs_diff_N <= tol).all()
                              else "does not reproduce")
    n_off = int((food_pub.worst_abs_diff_N > tol).sum())
    out["food_reproduces_sentence"] = (
        f"jawlab reproduces that row: each of its {len(food_pub)} cells is within {tol:.0f} N "
        "of the paper's." if not n_off else
        f"jawlab does not reproduce that row: {n_off} of its {len(food_pub)} cells differ "
        f"from the paper's by more than {tol:.0f} N.")
    out["food_vs_tmj_phrase"] = _as_much_phrase(out["food_tooth_max"], out["tmj_tooth_max"])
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

    ratios = sr.stiffness_ratios(params)
    out["ratio_lo"] = ratios["food_row"][0]
    out["ratio_hi"] = ratios["food_row"][-1]
    same = np.allclose(ratios["food_row"], ratios["tmj_row"], rtol=1e-9)
    out["ratios_same"] = ("the same values in the opposite order, so to first order the "
                          "two rows should coincide" if same else
                          f"other values ({sr.and_list([f'{r:g}' for r in ratios['tmj_row']])}), "
                          "so even to first order the two rows need not coincide")
    for key, value in sr.flag_agreement(comparison).items():
        out[f"flags_{key}"] = value
    # jawlab's *** cells the paper lacks, the food-stiffness row apart (the page sets it
    # aside) and its own cells counted separately.
    ours = sr.flagged_cells(comparison, "ours")
    paper_keys = sr.cell_keys(sr.flagged_cells(comparison, "published"))
    extra = ours[[k not in paper_keys for k in sr.cell_keys_list(ours)]]
    food_extra = extra[extra.parameter == "food_stiffness"]
    out["flags_extra_other_text"] = sr.cells_text(extra[extra.parameter != "food_stiffness"])
    out["flags_extra_food"] = len(food_extra)
    out["flags_extra_split"] = out["flags_extra_other_text"] + (
        "" if not len(food_extra) else
        "; and, in the food-stiffness row the paper leaves unmarked, "
        f"{sr.counted(len(food_extra), 'cell')} ("
        + "; ".join(sr.in_sentence(sr.output_label(r.location, r.direction))
                    for r in food_extra.itertuples()) + ")")

    # Fig. S1: which rows stay within the larger tolerance in every published cell.
    diff = sr.difference_matrix(comparison)
    row_max = diff.max(axis=1)
    within = [p for p in diff.index if row_max[p] <= tol]
    beyond = [p for p in diff.index if row_max[p] > tol]
    out["fig_diff_within_keys"] = ";".join(within)
    out["fig_diff_beyond_keys"] = ";".join(beyond)
    out["fig_diff_verdict"] = _rows_within_text(within, beyond, row_max, tol)

    # The right TMJ (jawlab only) and the robustness ranking at the tooth.
    right = comparison[(comparison.location == "tmj_right")
                       & (comparison.parameter != "best_estimate")]
    top_right = right.loc[right.percent.idxmax()]
    out["right_max_pct"] = top_right.percent
    out["right_max_cell"] = (f"{sr.in_sentence(sr.parameter_label(top_right.parameter))}, "
                             f"{sr.DIRECTION_NAMES[top_right.direction]}")
    out["right_flags"] = int(right.flag.astype(bool).sum())
    out["right_flags_text"] = (f"{sr.counted(out['right_flags'], 'cell')} "
                               f"{sr.agrees(out['right_flags'], 'passes', 'pass')}")
    out["right_flagged"] = sr.cells_text(sr.flagged_cells(comparison, locations=("tmj_right",)))
    at_tooth = comparison[(comparison.location == "tooth")
                          & ~comparison.parameter.isin(["best_estimate", "food_stiffness"])]
    for direction in sr.TABLE4_DIRECTIONS:
        sub = at_tooth[at_tooth.direction == direction]
        out[f"tooth_max_{direction}"] = sub.percent.max()
        out[f"tooth_pub_max_{direction}"] = sub.published_percent.max()
    # The paper's ranking (occlusal force least sensitive, lateral more, antero-posterior
    # most), tested on the largest percentages at the tooth, food stiffness apart.
    out["ranking_verdict"] = ("holds" if _robustness_ranking_holds(
        {d: out[f"tooth_max_{d}"] for d in sr.TABLE4_DIRECTIONS}) else "does not hold")
    out["ranking_verdict_paper"] = ("holds" if _robustness_ranking_holds(
        {d: out[f"tooth_pub_max_{d}"] for d in sr.TABLE4_DIRECTIONS}) else "does not hold")
    # Are the differences from the paper what two implementations of one model give?
    small = (summary["worst_abs_diff_N"] <= tol and summary["best_worst_abs_diff_N"] <= tol)
    out["agreement_clause"] = (
        "the rest are of the size one expects from two implementations of the same model "
        "solved to a tolerance" if small else
        f"the rest, up to {summary['worst_abs_diff_N']:.1f} N outside the food-stiffness row "
        f"and {summary['best_worst_abs_diff_N']:.1f} N at the best estimate, are more than "
        f"{tol:.0f} N: they are differences between this run's model and the paper's")
    return out


#: Two Table 4 rows "nearly coincide" where their percentages differ by less than this
#: share of the larger row's largest percentage.
COINCIDE_SHARE = 0.1


def _as_much_phrase(a: float, b: float) -> str:
    """How ``a`` compares with ``b`` in words: "as much as" within 5 %, "nearly as much
    as" down to 80 % of ``b``, else "more than" / "less than"."""
    if abs(a - b) <= 0.05 * abs(b):
        return "as much as"
    if 0.8 * b <= a < b:
        return "nearly as much as"
    return "more than" if a > b else "less than"


def _robustness_ranking_holds(top: dict[str, float]) -> bool:
    """The paper's reading of its Table 4: the occlusal force's largest percentage below
    both lateral ones, and both lateral ones below both antero-posterior ones."""
    lateral = (top["left"], top["right"])
    return (top["occlusion"] < min(lateral)
            and max(lateral) < min(top["protrusion"], top["retraction"]))


def _rows_within_text(within: list[str], beyond: list[str], row_max, tol: float) -> str:
    """Fig. S1's verdict: the rows whose every published cell is within ``tol`` N of the
    paper's, the others and how far they go."""
    names = {p: sr.in_sentence(sr.parameter_label(p)) for p in [*within, *beyond]}
    worst = max(beyond, key=lambda p: row_max[p]) if beyond else None
    if not beyond:
        return f"Every row stays within {tol:.0f} N of the paper's."
    reach = (f"up to {row_max[worst]:.1f} N" if len(beyond) == 1 else
             f"up to {row_max[worst]:.1f} N ({names[worst]})")
    if not within:
        return f"No row stays within {tol:.0f} N of the paper's; the differences reach {reach}."
    if len(beyond) <= len(within):
        verb = sr.agrees(len(beyond), "reaches", "reach")
        return (f"Every row but {sr.and_list([names[p] for p in beyond])} stays within "
                f"{tol:.0f} N of the paper's; {'that row' if len(beyond) == 1 else 'those rows'}"
                f" {verb} {reach}.")
    return (f"Only {sr.and_list([names[p] for p in within])} "
            f"{sr.agrees(len(within), 'stays', 'stay')} within {tol:.0f} N of the paper's in "
            f"every cell; the other rows reach {reach}.")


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
    import numpy as np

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

    out["vivo_opening_mm"] = TRAVERS2000_OPENING_MM
    out["vivo_subjects"] = TRAVERS2000_SUBJECTS
    out["disp_soft_over_vivo"] = out["disp_cond_soft"] / TRAVERS2000_OPENING_MM
    out["disp_up_pct"] = 100 * out["disp_up_peak"] / TRAVERS2000_OPENING_MM

    # Verdicts on the numbers above.
    slope = out["disp_slope"]
    out["disp_slope_words"] = ("almost as the inverse of" if abs(slope - 1) <= 0.15 else
                               "more slowly than the inverse of" if slope < 1 else
                               "faster than the inverse of")
    disp_span = np.log(out["disp_cond_soft"] / out["disp_cond_stiff"])
    force_span = abs(np.log(out["disp_force_stiff"] / out["disp_force_soft"]))
    out["disp_force_cmp"] = ("much less than" if force_span < 0.25 * abs(disp_span) else
                             "less than" if force_span < abs(disp_span) else "as much as")
    out["disp_food_cond_words"] = (
        "and the condyles hardly at all" if out["disp_cond_food_range"]
        < 0.1 * out["disp_cond_peak"] else "and the condyles too")
    out["disp_mostly"] = ("mostly upward" if out["disp_up_peak"] >= out["disp_forward_peak"]
                          else "more forward than upward")
    return out


def kernel_validation_numbers(*, agreement, n_sets, seed, n_inputs, tolerance, seconds
                              ) -> dict[str, Any]:
    """Every number and phrase the validation page's section on the compiled kernel
    cites, by glue name (``kv_...``): ``agreement`` is
    :func:`jawlab.experiments.validation.kernel_agreement`'s table (one row per reference
    solver, parameter set, tooth and pattern), ``n_sets``/``seed`` its sample,
    ``n_inputs`` the inputs varied, ``tolerance`` the kernel's stated agreement (N) and
    ``seconds`` what the section took to compute."""
    from jawlab.book.pages import plain_number
    from jawlab.model.names import LOCATION_SHORT, in_sentence, side_label
    from jawlab.model.patterns import ACTUATORS

    out: dict[str, Any] = {}
    out["kv_sets"] = n_sets
    out["kv_seed"] = seed
    out["kv_inputs"] = n_inputs
    out["kv_teeth"] = agreement.tooth.nunique()
    out["kv_tolerance"] = plain_number(tolerance)
    out["kv_seconds"] = float(seconds)
    static = agreement[agreement.reference == "static"]  # "the largest force static finds"
    out["kv_largest_force"] = float((static if len(static) else agreement).largest_force_N.max())
    out["kv_equilibria"] = len(agreement)
    for ref, rows in agreement.groupby("reference", sort=False):
        worst = rows.loc[rows.max_abs_diff_N.idxmax()]
        out[f"kv_{ref}_sets"] = rows.set.nunique()
        out[f"kv_{ref}_cases"] = len(rows)
        out[f"kv_{ref}_max"] = sci_text(worst.max_abs_diff_N)
        out[f"kv_{ref}_median"] = sci_text(rows.max_abs_diff_N.median())
        out[f"kv_{ref}_p95"] = sci_text(rows.max_abs_diff_N.quantile(0.95))
        out[f"kv_{ref}_above"] = int((rows.max_abs_diff_N > tolerance).sum())
        out[f"kv_{ref}_margin"] = sci_text(tolerance / worst.max_abs_diff_N, 1)
        out[f"kv_{ref}_relative"] = sci_text(worst.max_abs_diff_N / rows.largest_force_N.max(), 1)
        out[f"kv_{ref}_tooth"] = worst.tooth
        out[f"kv_{ref}_set"] = int(worst.set)
        out[f"kv_{ref}_pattern"] = int(worst.pattern)
        active = [a for k, a in enumerate(ACTUATORS) if (int(worst.pattern) >> k) & 1]
        out[f"kv_{ref}_muscles"] = (", ".join(in_sentence(side_label(a)) for a in active)
                                    or "no muscle")
        out[f"kv_{ref}_location"] = in_sentence(LOCATION_SHORT[worst.worst_location])
        out[f"kv_{ref}_force"] = float(worst.largest_force_N)
        out[f"kv_{ref}_verdict"] = (
            "no case exceeds it" if out[f"kv_{ref}_above"] == 0 else
            f"{out[f'kv_{ref}_above']:,} of the {len(rows):,} cases exceed it")
        out[f"kv_{ref}_worst_N"] = float(worst.max_abs_diff_N)
    out["kv_same_sentence"] = (
        "Over these parameter sets the kernel and MuJoCo static find the same equilibria."
        if out.get("kv_static_above", 1) == 0 else
        "Over these parameter sets the kernel and MuJoCo static do not always agree within "
        "that tolerance.")
    closer = out.get("kv_static_worst_N", np.inf) * 10 < out.get("kv_dynamic_worst_N", 0.0)
    out["kv_closer_clause"] = ("Since the kernel and MuJoCo static agree so much more closely, "
                               "this is in effect" if closer else
                               "The kernel and MuJoCo static agree hardly more closely, so "
                               "this is at least partly")
    return out


# ---------------------------------------------------------------- the reproduction pages
# The words below are verdicts on the numbers beside them: each is chosen here from those
# numbers, so that a rerun with other parameters cannot keep the default build's words.

def paper_parameters(params) -> bool:
    """Whether ``params`` are the paper's (jawlab's defaults), to the last digit."""
    from jawlab.model.params import default_params

    return params.canonical_json() == default_params().canonical_json()


def scope_words(is_paper: bool) -> str:
    """Whose parameters a sentence speaks of: ``the paper's`` or ``this build's``."""
    return "the paper's" if is_paper else "this build's"


def stiffer_word(k: float, than: float) -> str:
    """``stiffer``, ``softer`` or ``as stiff`` (``k`` against ``than``, N/m)."""
    if np.isclose(k, than, rtol=1e-9):
        return "as stiff"
    return "stiffer" if k > than else "softer"


def _count_verb(n: int, singular: str, plural: str) -> str:
    return singular if n == 1 else plural


def model_numbers(*, params, muscles, landmarks, paper_landmarks,
                  mechanics, paper_mechanics, strength) -> dict[str, Any]:
    """The model page's phrases that compare this build's inputs with the paper's.

    ``params``: this build's parameters; ``muscles``, ``landmarks``, ``mechanics``: the
    page's Tables M1-M3 (:mod:`jawlab.book.tables`) and ``paper_*`` the same tables with
    the paper's parameters; ``strength``: :func:`jawlab.book.tables.intrinsic_strength_check`
    of this build.
    """


    out: dict[str, Any] = {}
    differ = muscles[~np.isclose(muscles.max_force_N, muscles.published_max_force_N)]
    out["n_forces_differ"] = len(differ)
    if differ.empty:
        out["forces_clause"] = ("The forces of the paper's Table 1 are what the model uses, here "
                                "and in the paper")
    else:
        out["forces_clause"] = (
            "This build's forces differ from the paper's Table 1 for the "
            + sr.and_list([m.lower() for m in differ.muscle])
            + " (Table M1); the paper's model used the forces of its Table 1")
    # What the paper's own Table 1 implies, whatever this build's forces are.
    implied_paper = float((muscles.published_max_force_N / muscles.published_pcsa_cm2).mean())
    out["strength_ratio_paper"] = strength["quoted_N_per_cm2"] / implied_paper
    out["food_vs_tmj"] = stiffer_word(params.food_stiffness, params.tmj_stiffness)
    xyz = ["x_cm", "y_cm", "z_cm"]
    moved = int((~np.isclose(landmarks[xyz].to_numpy(float),
                             paper_landmarks[xyz].to_numpy(float))).sum())
    out["n_landmark_coords_differ"] = moved
    out["landmarks_clause"] = ("the paper's Table 2" if not moved else
                               f"the paper's Table 2 with {moved} "
                               f"{_count_verb(moved, 'coordinate', 'coordinates')} changed "
                               "in this build")
    changed = mechanics[~np.isclose(mechanics.value.astype(float),
                                    paper_mechanics.value.astype(float))]
    out["n_mechanics_differ"] = len(changed)
    out["mechanics_clause"] = (
        "the paper's values, which it gives in its Methods" if changed.empty else
        f"this build's values: {len(changed)} of them differ from the paper's "
        f"({', '.join(p.lower() for p in changed.parameter)}), which it gives in its Methods")
    out["params_scope"] = scope_words(paper_parameters(params))
    return out


def peaks_numbers(*, peaks, wide, teeth, tooth, m1_paper_parameters, is_paper
                  ) -> dict[str, Any]:
    """The peaks page's numbers and verdicts on Figs 2-4 (and the intro's), by glue name.

    ``peaks``: :func:`jawlab.solvers.peaks.peak_table` of this build at every tooth;
    ``wide``: its :func:`~jawlab.paper.readings.peak_pivot` per location;
    ``m1_paper_parameters``: the peak occlusal force at M1 with the paper's parameters (N),
    computed (the same number as this build's when ``is_paper``).
    """
    from jawlab.book import tables as report
    from jawlab.paper.scorecard import ALMOST_ALL, HALF_BAND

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


def contributions_numbers(*, models, table, checks) -> dict[str, Any]:
    """The contributions page's verdicts: how additive the muscles' effects are, how small
    the standard errors, and the grammar of the statement count, by glue name."""
    out: dict[str, Any] = {}
    r2 = float(models.r_squared.min())
    out["additive_sentence"] = (
        "The muscles' effects are thus very nearly additive: what one muscle adds hardly "
        "depends on which others are on, even though the jaw moves." if r2 >= 0.99 else
        "The muscles' effects are thus nearly additive: what one muscle adds depends a "
        "little on which others are on." if r2 >= 0.95 else
        "The muscles' effects are only roughly additive: what one muscle adds depends on "
        "which others are on.")
    tooth_bars = table[(table.location == "tooth")]
    largest = float(tooth_bars.contribution_N.abs().max())
    se = float(table.contribution_se_N.max())
    small = se < 0.01 * largest
    out["se_words"] = "correspondingly small, at most" if small else "at most"
    out["whisker_words"] = ("are too short to see at this scale" if small else
                            "are drawn on each bar")
    out["se_share_pct"] = 100.0 * se / largest
    n_hold = int(checks["holds"].sum())
    out["hold_verb"] = _count_verb(n_hold, "holds", "hold")
    return out


def validation_numbers(*, largest_force, max_diff, is_paper, comparison, summary
                       ) -> dict[str, Any]:
    """The validation page's verdicts on the solver comparison and the first-molar force.

    ``largest_force``: the largest force magnitude over all cases (N); ``max_diff``: the
    largest solver difference (N); ``comparison``: :func:`jawlab.book.tables.m1_occlusal_comparison`.
    """
    from jawlab.book import tables as report

    out: dict[str, Any] = {}
    # The tables show forces to 0.1 N: a difference under half of that cannot show.
    out["diff_visibility"] = (
        "far below anything a figure or table could show" if max_diff < 0.005 else
        "below what the tables show (0.1 N)" if max_diff < 0.05 else
        "large enough to show in the tables")
    out["params_at"] = "at the paper's parameters" if is_paper else "with this build's parameters"
    m1 = report.summarise_m1(comparison)
    ours = m1["ratio_experiment"] * m1["experiment"]

    def side(value: float, lo: float, hi: float) -> str:
        return "above" if value > hi else "below" if value < lo else "within the range of"

    ours_exp, ours_oth = (side(ours, m1["experiment"], m1["experiment"]),
                          side(ours, m1["others_min"], m1["others_max"]))
    paper_exp, paper_oth = (side(m1["paper"], m1["experiment"], m1["experiment"]),
                            side(m1["paper"], m1["others_min"], m1["others_max"]))
    out["m1_like"] = ("Like" if (ours_exp, ours_oth) == (paper_exp, paper_oth) else "Unlike")
    out["m1_exp_side"] = ours_exp
    out["m1_others_side"] = ours_oth
    out["largest_force_tooth"] = str(summary.loc[summary.largest_force_N.idxmax(), "tooth"])
    return out


#: The food's stiffness "matters" (the intro's heading) when its one-at-a-time row moves a
#: peak at the tooth by at least this percentage of the best estimate.
FOOD_MATTERS_PCT = 5.0


def _largest_change(demo, case: str, locations, factor: float | None = None) -> float:
    """The largest |change| (N) of any peak at ``locations`` in one case of a stiffness
    demonstration (at one ``factor`` or over all); nan where that model was left out."""
    sub = demo[(demo.case == case) & demo.location.isin(list(locations))]
    if factor is not None:
        sub = sub[np.isclose(sub.factor, factor)]
    return float(sub.change_N.abs().max()) if len(sub) else float("nan")


def discussion_numbers(*, ours, printed, rows, demo, demo_paper, ratio, robust, peaks, is_paper
                       ) -> dict[str, Any]:
    """The discussion page's numbers and verdicts, by glue name.

    ``ours``/``printed``: our Table 4 and the paper's; ``rows``:
    :func:`jawlab.paper.scorecard.stiffness_rows`; ``demo``: :func:`~jawlab.experiments.
    stiffness.stiffness_demo` of this build and ``demo_paper`` the same with the paper's
    parameters (the same frame when ``is_paper``); ``ratio``: its
    :func:`~jawlab.experiments.stiffness.ratio_difference` (N per location); ``robust``:
    :func:`~jawlab.paper.scorecard.robustness`; ``peaks``: this build's sweep.
    """
    import pandas as pd

    from jawlab.book import tables as report
    from jawlab.book.pages import factor_text
    from jawlab.model.names import in_sentence, parameter_label
    from jawlab.paper import scorecard as rr
    from jawlab.paper.compare import FLAG_PERCENT, compare_table4

    out: dict[str, Any] = {}
    order = rr.reliability_order(ours)
    ordered = order["vertical"] < order["lateral"] < order["antero-posterior"]
    out["order_verdict"] = "bear that ordering out" if ordered else "do not bear that ordering out"
    t4 = ours[(ours.location == "tooth") & ours.direction.isin(["protrusion", "retraction"])
              & (ours.parameter != "best_estimate")]
    top = t4.groupby("parameter").percent.max().sort_values(ascending=False).head(3)
    out["ap_inputs"] = sr.and_list([in_sentence(parameter_label(p)) for p in top.index])
    m = compare_table4(ours, printed)
    food = m[m.parameter == "food_stiffness"]
    out["food_flags_ours"] = int((food.percent > FLAG_PERCENT).sum())
    out["food_flags_printed"] = int((food.published_percent > FLAG_PERCENT).sum())
    # Table D3 (the two stiffness rows): the paper's measure, range over the best estimate.
    for name, key in (("food_stiffness", "food"), ("tmj_stiffness", "tmj")):
        r = rows[rows.parameter == name]
        out[f"{key}_pct_tooth"] = float(r[r.location == "tooth"].percent.max())
        out[f"{key}_pct_joint"] = float(r[r.location != "tooth"].percent.max())
    a, b = out["food_pct_tooth"], out["tmj_pct_tooth"]
    out["food_vs_tmj_words"] = ("about as much as" if 2 / 3 <= a / b <= 3 / 2 else
                                "more than" if a > b else "less than")
    out["influence_words"] = {"about as much as": "about as influential as",
                              "more than": "more influential than",
                              "less than": "less influential than"}[out["food_vs_tmj_words"]]
    out["mirror_words"] = ("as ours does at the tooth" if out["food_vs_tmj_words"]
                           == "about as much as" else "which ours does not at the tooth")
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
    from jawlab.model.names import STIFFNESS_CASES

    out["n_left_out"] = len(left_out)
    out["demo_coverage"] = (
        "Every scaled model reaches equilibrium inside the model's validity domain." if not
        left_out else
        f"With this build's parameters, {len(left_out)} of the scaled models leave the model's "
        "validity domain (a condyle would move further than a joint spring can stand for) and "
        "are left out: " + sr.and_list([f"{STIFFNESS_CASES[c]} at {factor_text(f)}"
                                        for c, f, _ in left_out]) + ".")
    alone = min(out["food_tooth_change"], out["tmj_tooth_change"])
    # The ratio's miss beside either stiffness's own effect there, at the tooth and joints.
    alone_joint = min(out["food_tmj_change"], out["tmj_tmj_change"])
    miss_joint = max(ratio["tmj_left"], ratio["tmj_right"])
    for key, share in (("", ratio["tooth"] / alone), ("_joint", miss_joint / alone_joint)):
        out[f"ratio_share{key}_pct"] = 100 * share
        out[f"ratio_words{key}"] = ("nearly the same peaks" if share <= 0.2 else
                                    "similar peaks" if share <= 0.5 else "different peaks")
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
    # The working side's share at M1 against Smith's range, and Hylander's observation.
    wb = report.working_over_balancing(peaks, "M1", "occlusion")
    lo, hi = rr.SMITH_RATIO
    out["wb_m1"] = wb
    out["smith_words"] = ("lies below" if wb < lo else "lies above" if wb > hi else "lies within")
    out["hylander_words"] = ("the balancing side carrying more than the working side agrees"
                             if wb < 1 else
                             "the working side carrying at least as much as the balancing side "
                             "does not agree")
    # The paper found no effect at all: "matters" once the row moves a peak by FOOD_MATTERS_PCT.
    out["food_heading"] = ("Food stiffness matters" if out["food_pct_tooth"] >= FOOD_MATTERS_PCT
                           else "Food stiffness matters little")
    out["params_scope"] = scope_words(is_paper)
    return out


def _percent_list(fractions) -> str:
    """``[0.25, 0.5, 0.75]`` -> ``25, 50 and 75 %``."""
    return sr.and_list([f"{100 * f:.0f}" for f in fractions]) + " %"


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
    from jawlab.model.names import LOCATION_SHORT, in_sentence, parameter_label, side_label

    rest = pulls[pulls.actuator == REST].set_index("tooth")
    pulls = pulls[pulls.actuator != REST]

    out: dict[str, Any] = {"tooth": tooth, "n_teeth": len(teeth), "n_starts": n_starts,
                           "gap_shown": gap_shown, "levels_text": _percent_list(fractions)}
    # --- the vertex gaps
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
    out["gap_teeth"] = sr.and_list([t for t in teeth if t in set(gapped.tooth)])
    out["gap_none_teeth"] = len([t for t in teeth if t not in set(gapped.tooth)])
    # --- recruitment at every tooth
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
                           else f"{t} at {_percent_list(mine)}")
    out["unreached_straight"] = sr.and_list(phrases)
    reach = straight_missed.groupby("tooth", sort=False).reach_N.max()
    out["reach_phrase"] = (
        "the largest straight bite is " + sr.and_list([f"{v:.{1 if v < 10 else 0}f} N at {t}"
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
    out["back_tooth"] = sr.and_list([in_sentence(side_label(a)) for a in back.actuator])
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
    # --- working and balancing joints at the paper's tooth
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
    out["pulled_teeth"] = sr.and_list([t for t in teeth if t in set(pulled.tooth)])
    # --- the one-at-a-time design, recruited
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
                                                              out["oat_right_rho"]) >= 0.7
                          else "rank differently")
    rises = out["oat_left_rises"] + out["oat_right_rises"]
    out["oat_verdict"] = ("less secure than" if rises > out["n_oat_inputs"]
                          else "about as secure as")
    rises_N = out["oat_left_rises_N"] + out["oat_right_rises_N"]
    out["oat_verdict_N"] = ("larger" if rises_N > out["n_oat_inputs"] else "smaller")
    out.update({f"seconds_{k}": float(v) for k, v in seconds.items()})
    out["seconds_all"] = float(sum(seconds.values()))
    out.update(_recruitment_verdicts(out, pulls=pulls, rest=rest, teeth=teeth,
                                     comparison=comparison))
    return out


#: Under the min/max effort, the largest activation "equals" the bite's fraction of the
#: largest force when it is within this of it (activations are fractions of 1).
MINMAX_LINEAR = 0.01
#: A recruited load under this share of the peak is "much smaller".
MUCH_SMALLER = 0.5


def _recruitment_verdicts(out: dict[str, Any], *, pulls, rest, teeth, comparison
                          ) -> dict[str, Any]:
    """The recruitment chapter's verdict words and count phrases, from ``out``'s numbers."""
    from jawlab.model.names import in_sentence, parameter_label

    v: dict[str, Any] = {}
    n_gaps = out["n_gaps"]
    v["gaps_sentence"] = (
        f"No maximum of the {out['n_maxima']:,d} gains {out['gap_shown']:.3f} N or more: the "
        "searches found nothing above the best on/off pattern at any tooth." if not n_gaps
        else f"{n_gaps:,d} of the {out['n_maxima']:,d} maxima "
        f"{sr.agrees(n_gaps, 'gains', 'gain')} {out['gap_shown']:.3f} N or more, at "
        + (f"every tooth ({out['gap_teeth']})." if not out["gap_none_teeth"] else
           f"{out['gap_teeth']}; at the other "
           f"{sr.counted(out['gap_none_teeth'], 'tooth', 'teeth')} the searches found "
           "nothing above the best on/off pattern."))
    holds = out["gap_verdict"].startswith("holds")
    v["gap_reason"] = (
        f"(no maximum gains as much as {out['gain_limit_pct']:.0f} %): the jaw moves so little "
        "that the forces stay close to linear in the activations, and where they bend, they "
        "bend too little to move a maximum off a corner by much" if holds else
        f"(a maximum gains {out['gain_limit_pct']:.0f} % or more): the jaw moves enough on its "
        "springs for a maximum to lie inside the box, off the corners the paper searched")
    # Towards the back of the arcade, do the muscles pull the tooth back less?
    backward = -pulls[pulls.food_z_N < 0].groupby("tooth").food_z_N.sum()
    front, back = (float(backward.get(t, 0.0)) for t in (teeth[0], teeth[-1]))
    v["arcade_back_pull_clause"] = ("towards the back of the arcade less does" if back < front
                                    else "towards the back of the arcade no less does")
    if out["weakest_tooth"] != "none":
        n_fwd, n_all = out["n_forward_weakest"], out["n_actuators"]
        pull_back = ("the only pull back is the jaw's own weight resting on the food"
                     if n_fwd == n_all else
                     f"{sr.counted(n_all - n_fwd, 'muscle')} "
                     f"{sr.agrees(n_all - n_fwd, 'pulls', 'pull')} it back besides the jaw's "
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
    for key in ("n_in_half", "n_in_smith"):
        n = out[key]
        v[f"{key}_phrase"] = ("none stays" if not n else f"{n:d} {sr.agrees(n, 'stays', 'stay')}")
    n_pulled = out["n_pulled"]
    v["pulled_sentence"] = (
        "In no recruitment is the working-side joint's load negative." if not n_pulled else
        f"In {sr.counted(n_pulled, 'recruitment')} (at {out['pulled_teeth']}) the "
        "working-side joint's load is negative: its spring is in tension, the condyle pulled "
        "down and away from the skull.")
    for side in ("left", "right"):
        n = out[f"oat_{side}_rises"]
        v[f"oat_{side}_rises_text"] = f"{n:d} of the {out['n_oat_inputs']:d} inputs " + (
            sr.agrees(n, "matters", "matter"))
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


def teeth_numbers(*, paper, with_strength, reference, sobol_n, n_start, n_max, seconds,
                  shown_paper, shown_all) -> dict[str, Any]:
    """Every number and phrase of the global chapter's "At every tooth" section.

    ``paper``/``with_strength``: the rule's per-tooth results for the paper's inputs and
    for all inputs (objects with the ``teeth`` and ``indices`` tables of
    :func:`jawlab.experiments.global_sensitivity.sobol_by_rule_teeth`); ``reference``: the
    chapter's tooth and ``sobol_n`` its fixed N; ``n_start``/``n_max``: the rule's first
    and largest N; ``seconds``: what the section took; ``shown_*``: the inputs drawn in
    each heat map.
    """
    out: dict[str, Any] = {}
    teeth = list(paper.teeth.tooth)
    out["teeth_count"] = len(teeth)
    out["teeth_n_start"] = n_start
    out["teeth_n_max"] = n_max
    out["teeth_seconds"] = float(seconds)
    out["teeth_rows"] = int(paper.teeth.rows_solved.sum() + with_strength.teeth.rows_solved.sum())
    out["teeth_reference"] = reference
    out["teeth_shown_paper"] = shown_paper
    out["teeth_shown_all"] = shown_all
    strength = {f.name for f in sr.all_factors(sr.input_groups()) if f.kind == "muscle_strength"}
    for key, rule in (("paper", paper), ("all", with_strength)):
        per = rule.teeth.set_index("tooth")
        out[f"teeth_{key}_converged"] = int(per.converged.sum())
        missed = [t for t in teeth if not per.converged[t]]
        out[f"teeth_{key}_missed"] = sr.and_list(missed) if missed else "none"
        by_n = sr.tooth_runs(teeth, [int(per.n[t]) for t in teeth])
        sizes = sorted({n for n, _ in by_n})
        out[f"teeth_{key}_sizes"] = sr.and_list([
            f"{n:,d} " + sr.and_list([sr.teeth_phrase(g, teeth) for v, g in by_n if v == n])
            for n in sizes])
        out[f"teeth_{key}_n_reference"] = int(per.n[reference])
        out[f"teeth_{key}_worst_reference"] = float(per.worst_ST_conf[reference])
        out[f"teeth_{key}_worst_max"] = float(per.worst_ST_conf.max())
        lead = sr.teeth_leaders(rule.indices, teeth)
        out[f"teeth_{key}_pairs"] = len(lead)
        out[f"teeth_{key}_unclear"] = int((~lead.clear).sum())
        stiff = set(sr.STIFFNESSES)
        out[f"teeth_{key}_unclear_stiffness"] = int(
            (~lead.clear & lead.parameter.isin(stiff) & lead.second.isin(stiff)).sum())
        rho_all = sr.teeth_rank_agreement(rule.indices, reference)
        low = rho_all.loc[rho_all[rho_all.tooth != reference].rho.idxmin()]
        out[f"teeth_{key}_rho_min"] = float(low.rho)
        out[f"teeth_{key}_rho_min_output"] = sr.DIRECTION_NAMES[low.direction]
        out[f"teeth_{key}_rho_min_tooth"] = str(low.tooth)
        rho = sr.teeth_rank_agreement(rule.indices, reference)
        for loc, d in sr.HEADLINE:
            one = lead[(lead.location == loc) & (lead.direction == d)].set_index("tooth")
            runs = sr.tooth_runs(teeth, [one.input[t] for t in teeth])
            out[f"teeth_{key}_{d}_leaders"] = sr.and_list(
                [f"{sr.in_sentence(v)} {sr.teeth_phrase(g, teeth)}" for v, g in runs])
            out[f"teeth_{key}_{d}_n_leaders"] = len({v for v, _ in runs})
            ref_top = one.parameter[reference]
            out[f"teeth_{key}_{d}_reference_top"] = sr.in_sentence(one.input[reference])
            out[f"teeth_{key}_{d}_same_top"] = int((one.parameter == ref_top).sum())
            # Where another input leads: is the reference tooth's leader clearly behind it
            # there (by more than the larger 95 % half-width of the two)?
            at = rule.indices[(rule.indices.location == loc) & (rule.indices.direction == d)]
            at = at.set_index(["tooth", "parameter"])
            clear = [t for t in teeth if one.parameter[t] != ref_top
                     and (at.ST[(t, one.parameter[t])] - at.ST[(t, ref_top)]
                          > max(at.ST_conf[(t, one.parameter[t])], at.ST_conf[(t, ref_top)]))]
            out[f"teeth_{key}_{d}_clear_changes"] = len(clear)
            out[f"teeth_{key}_{d}_changes"] = int((one.parameter != ref_top).sum())
            out[f"teeth_{key}_{d}_top_min"] = float(one.ST.min())
            out[f"teeth_{key}_{d}_top_max"] = float(one.ST.max())
            out[f"teeth_{key}_{d}_strength_first"] = int(one.parameter.isin(strength).sum())
            r = rho[(rho.location == loc) & (rho.direction == d) & (rho.tooth != reference)]
            low = r.loc[r.rho.idxmin()]
            out[f"teeth_{key}_{d}_rho_min"] = float(low.rho)
            out[f"teeth_{key}_{d}_rho_min_tooth"] = str(low.tooth)
        heads = [(loc, d) for loc, d in sr.HEADLINE]
        rows = rule.indices[[(a, b) in heads for a, b in zip(rule.indices.location,
                                                              rule.indices.direction,
                                                              strict=True)]]
        out[f"teeth_{key}_strength_max_ST"] = (float(rows[rows.parameter.isin(strength)].ST.max())
                                             if key == "all" else float("nan"))
    n_ref = out["teeth_paper_n_reference"]
    out["teeth_reference_clause"] = (
        f"the N = {sobol_n:,d} of the sections above" if n_ref == sobol_n else
        f"{'smaller' if n_ref < sobol_n else 'larger'} than the N = {sobol_n:,d} of the "
        f"sections above, so the heat maps show the indices at N = {n_ref:,d} there")
    lead_strength = out["teeth_all_occlusion_strength_first"]
    other = out["teeth_all_retraction_strength_first"] + out["teeth_all_protrusion_strength_first"]
    out["teeth_all_strength_elsewhere"] = f"{other:d} of them" if other else "none"
    out["teeth_strength_verdict"] = (
        "true at every tooth" if lead_strength == len(teeth) and other == 0 else
        "true at no tooth" if lead_strength == 0 else "true only at some teeth")
    # Does the ranking at the reference tooth carry along the row?
    moves_little = out["teeth_paper_rho_min"] >= RHO_SIMILAR
    out["teeth_rank_verdict"] = ("The ranking as a whole moves little" if moves_little
                                 else "The ranking as a whole moves")
    changes = sum(out[f"teeth_paper_{d}_changes"] for _, d in sr.HEADLINE)
    out["teeth_conclusion"] = (
        f"So the analysis at {reference} names the inputs that matter at every tooth"
        + (", but not always their order." if changes or out["teeth_paper_unclear"]
           else ", and their order.")
        if moves_little else
        f"So the analysis at {reference} does not speak for every tooth: the inputs that "
        "matter change along the row.")
    return out


def paper_items_text(items: Sequence[str]) -> str:
    """The paper's items (``Table 1``, ``Fig. 2``) in a sentence, named as the paper's:
    ``the paper's Tables 1 and 2 and Fig. 2``; ``none`` for no item."""
    tables = [i.split(" ", 1)[1] for i in items if i.startswith("Table ")]
    others = [i for i in items if not i.startswith("Table ")]
    parts = []
    if tables:
        parts.append(("Table " if len(tables) == 1 else "Tables ") + sr.and_list(tables))
    parts += others
    return "the paper's " + sr.and_list(parts) if parts else "none"
