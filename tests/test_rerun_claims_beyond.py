"""The sensitivity, global and recruitment pages, rerun under contrasting parameters
(``tests/rerun_pages.py``), say what their own tables say: every glued verdict and count is
checked against the CSV the page offers beside it.  Slow: each contrast executes the pages
(at reduced sizes where the page has a size knob).
"""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest
from rerun_pages import CONTRASTS, JOINT_CONTRASTS, overrides, rerun_page

from jawlab.model.names import in_sentence, parameter_label
from jawlab.paper.compare import FLAG_PERCENT, TOLERANCES_N

pytestmark = pytest.mark.slow
TOL = TOLERANCES_N[1]


def _bool(col: pd.Series) -> pd.Series:
    return col.map(lambda v: str(v).strip().lower() in ("true", "1", "1.0"))


def _count_phrase_agrees(text: str) -> None:
    """A glued "N thing(s) verb" phrase agrees in number: no "1 cells pass"."""
    assert not re.search(r"(?<![\d.,])1 \w+ (pass|have|stay|matter|gain|pull)\b", text), text
    assert not re.search(r"\b(?:[02-9]|\d\d+) \w+ (passes|has|stays|matters|gains|pulls)\b",
                         text), text
    assert "other no " not in text and "other 0 " not in text, text


# ------------------------------------------------------------------ sensitivity
#: The parameter contrasts, and the joint models' that rerun the one-at-a-time page.
SENSITIVITY_CONTRASTS = sorted(CONTRASTS) + sorted(
    c for c, (_, pages) in JOINT_CONTRASTS.items() if "sensitivity" in pages)


@pytest.fixture(scope="module", params=SENSITIVITY_CONTRASTS)
def sensitivity(request):
    page = rerun_page("sensitivity", request.param)
    c = page.tables["sensitivity-table4-comparison.csv"]
    for col in ("published", "flag", "published_flag"):
        c[col] = _bool(c[col])
    return page, c


def test_fig_s1_names_the_rows_within_the_tolerance(sensitivity):
    page, c = sensitivity
    g = page.glue
    pub = c[c.published]
    row_max = pub.groupby("parameter").worst_abs_diff_N.max()
    within = {p for p, v in row_max.items() if v <= TOL}
    beyond = {p for p, v in row_max.items() if v > TOL}
    assert set(filter(None, g["fig_diff_within_keys"].split(";"))) == within
    assert set(filter(None, g["fig_diff_beyond_keys"].split(";"))) == beyond
    verdict = g["fig_diff_verdict"]
    if not beyond:
        assert verdict.startswith("Every row stays within")
    elif not within:
        assert verdict.startswith("No row stays within")
    else:
        named = {p for p in row_max.index if in_sentence(parameter_label(p)) in verdict}
        assert named >= (beyond if verdict.startswith("Every row but") else within), verdict
        assert f"up to {row_max[list(beyond)].max():.1f} N" in verdict
    assert "a few newtons" not in page.markdown


def test_agreement_and_food_row_verdicts_follow_the_cells(sensitivity):
    page, c = sensitivity
    g = page.glue
    pub = c[c.published]
    food = pub[pub.parameter == "food_stiffness"]
    assert g["food_reproduces"] == ("reproduces" if (food.worst_abs_diff_N <= TOL).all()
                                    else "does not reproduce")
    varied = pub[~pub.parameter.isin(["best_estimate", "food_stiffness"])]
    best = pub[pub.parameter == "best_estimate"]
    small = varied.worst_abs_diff_N.max() <= TOL and best.worst_abs_diff_N.max() <= TOL
    assert ("of the size one expects" in g["agreement_clause"]) == small
    # the food row beside the TMJ row, cell by cell
    ours = c.set_index(["parameter", "location", "direction"]).percent
    gap = {loc: (ours["food_stiffness"].xs(loc) - ours["tmj_stiffness"].xs(loc)).abs().max()
           for loc in ("tooth", "tmj_left")}
    assert g["food_vs_tmj_tooth"] == pytest.approx(gap["tooth"])
    # the cell the food row's largest percentage at the tooth is of, quoted with it (it
    # quoted the row's largest difference from the paper, another cell under a one-sided
    # joint)
    food_tooth = c[(c.parameter == "food_stiffness") & (c.location == "tooth")]
    top = food_tooth.loc[food_tooth.percent.idxmax()]
    assert g["food_tooth_max"] == pytest.approx(top.percent)
    assert (g["food_top_min_N"], g["food_top_max_N"]) == pytest.approx((top.min_N, top.max_N))
    assert ("differ more" in g["joint_clause"]) == (gap["tmj_left"] > gap["tooth"])


def test_the_ranking_and_the_stars_follow_the_cells(sensitivity):
    page, c = sensitivity
    g = page.glue
    tooth = c[(c.location == "tooth") & ~c.parameter.isin(["best_estimate", "food_stiffness"])]
    top = tooth.groupby("direction").percent.max()
    holds = (top["occlusion"] < min(top["left"], top["right"])
             and max(top["left"], top["right"]) < min(top["protrusion"], top["retraction"]))
    assert g["ranking_verdict"] == ("holds" if holds else "does not hold")
    assert (c.flag == (c.percent > FLAG_PERCENT))[c.percent.notna()].all()
    # jawlab's *** cells the paper lacks: food stiffness only after the "and, in the
    # food-stiffness row" clause, and counted right there
    pub = c[c.published & (c.parameter != "best_estimate")]
    extra = pub[pub.flag & ~pub.published_flag]
    head, _, tail = g["flags_extra_split"].partition("; and, in the food-stiffness row")
    assert "food stiffness" not in head
    n_food = int((extra.parameter == "food_stiffness").sum())
    assert (f"{n_food} cell" in tail) if n_food else not tail
    right = c[(c.location == "tmj_right") & (c.parameter != "best_estimate")]
    n = int(right.flag.sum())
    assert g["right_flags"] == n
    assert g["right_flags_text"] == ({0: "no cells pass", 1: "1 cell passes"}.get(n)
                                     or f"{n} cells pass")


def test_the_page_says_what_its_joint_model_leaves_out(sensitivity):
    """Under a one-sided joint the page counts the design's cases without an equilibrium
    (and with several) as its own design solved again gives them, and its Table 4 is over
    the others; under the spring it says nothing of it."""
    from jawlab.experiments import oat
    from jawlab.experiments.oat import table4_from_peaks
    from jawlab.model.params import load_params
    from jawlab.solvers.peaks import COUNT_COLUMNS

    page, c = sensitivity
    g = page.glue
    params = load_params(None, list(overrides(page.contrast)))
    if params.tmj_model == "spring":
        assert (g["joint_note"], g["oat_without_equilibrium"]) == ("", 0)
        return
    rows = oat(params, tooth=g["tooth"], solver=g["solver"]).peak_rows()
    per_set = rows.groupby("set")[list(COUNT_COLUMNS)].first()
    none, several = (int(per_set[col].sum()) for col in COUNT_COLUMNS)
    assert g["oat_without_equilibrium"] == none > 0
    assert g["oat_with_several"] == several
    note = g["joint_note"]
    assert f"Of the {256 * len(per_set):,} cases" in note
    assert f"{none:,} have no static equilibrium" in note
    low, high = per_set[COUNT_COLUMNS[0]].min(), per_set[COUNT_COLUMNS[0]].max()
    assert f"between {low} and {high} of its 256 patterns" in note
    assert ("no equilibrium at all" in note) == bool((per_set[COUNT_COLUMNS[0]] == 256).any())
    ours = table4_from_peaks(rows).set_index(["parameter", "location", "direction"])
    shown = c.set_index(["parameter", "location", "direction"])
    common = shown.index.intersection(ours.index)  # the page's rows but the best estimate
    assert len(common) == len(ours)
    for col in ("min_N", "max_N"):
        np.testing.assert_allclose(shown[col].loc[common], ours[col].loc[common], rtol=0,
                                   atol=1e-6)


# ------------------------------------------------------------------ global
@pytest.fixture(scope="module", params=sorted(CONTRASTS))
def global_page(request):
    return rerun_page("global", request.param)


def _sobol(page) -> pd.DataFrame:
    return page.tables["global-sobol.csv"]


def test_the_leaders_of_st_are_the_tables(global_page):
    g = global_page.glue
    ind = _sobol(global_page)
    for d in ("retraction", "protrusion", "occlusion"):
        sub = ind[(ind.location == "tooth") & (ind.direction == d)].sort_values(
            "ST", ascending=False)
        assert g[f"{d}_top1"] == in_sentence(sub.input.iloc[0]), d
        assert g[f"{d}_top1_ST"] == pytest.approx(sub.ST.iloc[0])
    protr = ind[(ind.location == "tooth") & (ind.direction == "protrusion")].sort_values(
        "ST", ascending=False)
    single = protr.ST.iloc[1] < 0.5 * protr.ST.iloc[0]
    assert g["protrusion_governed"].startswith("governed by a single") == single
    masseter = protr.parameter.iloc[0].startswith("masseter_origin")
    assert g["protrusion_masseter_clause"].startswith("which is the paper's finding") == masseter
    leaders = ind[ind.location == "tooth"].loc[lambda t: t.groupby("direction").ST.idxmax()]
    n_food_top3 = 0
    for _, grp in ind.groupby(["location", "direction"]):
        n_food_top3 += "food_stiffness" in set(grp.nlargest(3, "ST").parameter)
    assert g["top3_food_stiffness"] == n_food_top3
    assert g["food_heading"].startswith("What changes") == (n_food_top3 > 0)
    named = ("temporalis_origin", "masseter_origin", "tmj_stiffness", "food_stiffness")
    n_led = sum(p.startswith(named) for p in leaders.parameter)
    assert g["dominate_count"] == n_led


def test_spread_verdicts_follow_the_summary_and_spread_tables(global_page):
    g = global_page.glue
    spread = global_page.tables["global-spread.csv"]
    summary = global_page.tables["global-summary.csv"].set_index("output")
    cv = {d: summary.cv[f"Tooth, {lab}"] for d, lab in
          (("left", "left"), ("right", "right"), ("occlusion", "occlusal"),
           ("protrusion", "protrusive"), ("retraction", "retractive"))}
    assert g["occlusion_cv_clause"].startswith("but its spread is the smallest") == (
        min(cv, key=cv.get) == "occlusion")
    holds = (cv["occlusion"] < min(cv["left"], cv["right"])
             and max(cv["left"], cv["right"]) < min(cv["protrusion"], cv["retraction"]))
    assert g["cv_ranking_verdict"] == ("This holds" if holds else "This does not hold")
    wider = spread.range_over_oat.min() > 1
    assert g["spread_verdict"].startswith("When every input is uncertain at once") == wider
    agreement = global_page.tables["global-ranking-agreement.csv"]
    same = agreement.rho_oat.median() >= 0.7
    assert g["ranking_size_sentence"].startswith("The ranking is broadly the same") == same
    pub = agreement.rho_published.dropna().median()
    assert g["rho_pub_compare"] == ("lower" if pub < agreement.rho_oat.median() else "not lower")


def test_second_order_counts_follow_the_s2_table(global_page):
    g = global_page.glue
    s2 = global_page.tables["global-sobol-s2.csv"]
    sig = int(((s2.S2 - s2.S2_conf > 0) | (s2.S2 + s2.S2_conf < 0)).sum())
    assert g["s2_significant"] == sig
    assert g["s2_pairs"] == len(s2)
    _count_phrase_agrees(g["s2_significant_text"] + " an interval")
    assert g["s2_significant_text"] == ("none has" if sig == 0 else
                                       f"{sig:,d} {'has' if sig == 1 else 'have'}")


def test_teeth_verdicts_follow_their_numbers(global_page):
    g = global_page.glue
    moves_little = g["teeth_paper_rho_min"] >= 0.7
    assert g["teeth_rank_verdict"].endswith("moves little") == moves_little
    assert ("names the inputs that matter at every tooth" in g["teeth_conclusion"]) == moves_little
    teeth = global_page.tables["global-teeth.csv"]
    paper = teeth[teeth.inputs == teeth.inputs.iloc[0]]
    assert g["teeth_paper_converged"] == int(_bool(paper.converged).sum())


# ------------------------------------------------------------------ recruitment
@pytest.fixture(scope="module", params=sorted(CONTRASTS))
def recruitment(request):
    return rerun_page("recruitment", request.param)


def test_the_vertex_gaps_are_counted_from_the_maxima(recruitment):
    g = recruitment.glue
    maxima = recruitment.tables["recruitment-maxforce.csv"]
    n = int((maxima.gap_N >= g["gap_shown"]).sum())
    assert g["n_gaps"] == n
    _count_phrase_agrees(g["gaps_sentence"])
    holds = bool(((maxima.gap_N / maxima.vertex_N.abs()) < 0.01).all())
    assert g["gap_verdict"].startswith("holds") == holds
    assert g["gap_reason"].startswith("(no maximum gains") == holds


def test_the_joint_readings_follow_the_levels(recruitment):
    g = recruitment.glue
    levels = recruitment.tables["recruitment-levels.csv"]
    reached = levels[_bool(levels.reached)]
    n_pulled = int((reached.tmj_left_load_N < 0).sum())
    assert g["n_pulled"] == n_pulled
    assert g["pulled_sentence"].startswith("In no recruitment") == (n_pulled == 0)
    _count_phrase_agrees(g["pulled_sentence"])
    _count_phrase_agrees(g["weakest_sentence"])
    here = reached[reached.tooth == g["tooth"]]
    lo, hi = g["half_lo"] / 100, g["half_hi"] / 100
    inside = sum(grp.working_over_balancing.between(lo, hi).all()
                 for _, grp in here.groupby(["bite", "criterion"]))
    assert g["n_in_half"] == inside
    for key in ("n_in_half_phrase", "n_in_smith_phrase"):
        _count_phrase_agrees(g[key])


def test_the_recruited_one_at_a_time_verdicts_follow_its_table(recruitment):
    g = recruitment.glue
    oat = recruitment.tables["recruitment-oat.csv"]
    for side, loc in (("left", "tmj_left"), ("right", "tmj_right")):
        grp = oat[oat.location == loc]
        n = int((grp.percent_recruited > grp.percent_peak).sum())
        assert g[f"oat_{side}_rises"] == n
        assert g[f"oat_{side}_rises_text"].startswith(f"{n} of the")
        _count_phrase_agrees(g[f"oat_{side}_rises_text"])
    left = oat[oat.location == "tmj_left"]
    share = left.best_recruited_N.iloc[0] / left.best_peak_N.iloc[0]
    assert g["loads_compare"].startswith("But the percentages are of much smaller") == (
        abs(share) < 0.5)
    median = left.percent_recruited.median()
    both = all(left[left.parameter == p].percent_recruited.iloc[0] >= median
               for p in ("tmj_stiffness", "food_stiffness"))
    assert g["stiff_matter_clause"].startswith("Both stiffnesses matter") == both
    assert np.isfinite(g["stiff_matter_median"])
