"""A rerun tells the truth on the reproduction pages (issue 17, item 3): under contrasting
parameters, every glued claim of the model, peaks, contributions, validation and
discussion pages agrees with the page's own tables, every verdict word with the numbers it
summarises, and the words that say whose parameters a number has say it.

The reruns (``rerun_pages.rerun_page``) execute each notebook under each contrast of
``rerun_pages.CONTRASTS``; they are slow, so every test that needs one is marked ``slow``.
The first tests need no rerun: they read the committed pages for the stale phrases this
issue removed.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
PAGES = ("model", "peaks", "contributions", "validation", "discussion")


def _markdown(page: str) -> str:
    nb = json.loads((NOTEBOOKS / f"{page}.ipynb").read_text("utf-8"))
    return "\n".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "markdown")


def _code(page: str) -> str:
    nb = json.loads((NOTEBOOKS / f"{page}.ipynb").read_text("utf-8"))
    return "\n".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code")


# ---------------------------------------------------------------- without a rerun
#: Verdicts and scopes that were typed into the pages and held only for the paper's
#: parameters; each is now glued (chapters.*_numbers).
STALE = {
    "model": ["the food spring is stiffer", "The forces of the paper's Table 1 are what the",
              "(the paper gives them in\nits Methods)"],
    "peaks": ["Occlusal force dominates at every tooth", "It rises from",
              "and the paper's stiffnesses", "stiffer than a joint's", "almost as the inverse",
              "hardly at all", "the other at the paper's value", "point mostly upward",
              "At the paper's best estimate"],
    "contributions": ["very\nnearly additive", "correspondingly small", "too short to see"],
    "validation": ["far below anything", "Like the paper's model, jawlab's value lies above",
                   "find the same equilibria", "at the paper's parameters",
                   "the forces themselves reach"],
    "discussion": ["that this edition\ndoes not reproduce", "bear that ordering out", "the difference is the food-stiffness row",
                   "about as much as the TMJ stiffness", "larger when the springs are softer",
                   "The joint forces feel it more", "nearly the same\npeaks",
                   "This edition reproduces the paper's TMJ-stiffness row",
                   "lies below the range", "(food) and\n{glue:text}`tmj_tooth:.0f` N (joints)"],
}


@pytest.mark.parametrize("page", PAGES)
def test_no_typed_verdict_is_left_on_the_page(page):
    text = _markdown(page)
    left = [phrase for phrase in STALE[page] if phrase in text]
    assert not left, left


@pytest.mark.parametrize("page", PAGES)
def test_every_glue_the_page_names_is_glued_by_its_code(page):
    names = set(re.findall(r"\{glue(?::text|:md|:figure)?\}`([A-Za-z0-9_]+)", _markdown(page)))
    names |= set(re.findall(r"```\{glue:figure\} ([A-Za-z0-9_]+)", _markdown(page)))
    source = _code(page) + "".join(p.read_text("utf-8") for p in
                                   sorted((ROOT / "jawlab" / "book" / "chapters").glob("*.py")))
    literal = set(re.findall(r'"([A-Za-z0-9_]+)"', source))
    # names made by f-strings: f"sel_{direction}", f"kv_{ref}_max"
    patterns = [re.compile("^" + re.sub(r"\\\{[^}]*\\\}", r"\\w*", re.escape(f)) + "$")
                for f in re.findall(r'f"([A-Za-z0-9_{}]+)"', source) if "{" in f]
    missing = [n for n in sorted(names)
               if n not in literal and not any(p.match(n) for p in patterns)]
    assert not missing, missing


def test_the_model_page_prints_nothing_but_its_glue():
    code = _code("model")
    assert re.search(r"^\w+ = write_model_files\(", code, flags=re.M), \
        "write_model_files' list of paths must not be the cell's shown value"


def test_the_intro_scopes_the_first_molar_to_the_papers_parameters():
    intro = (ROOT / "book" / "intro.md").read_text("utf-8")
    m = re.search(r"With the paper's parameters, jawlab's peak\s+occlusal force at the first "
                  r"molar is\s+\{glue:text\}`/notebooks/peaks\.ipynb::(\w+)(?::s)?`", intro)
    assert m and m.group(1) == "m1_intro", "the paper's-parameters value, computed as such"
    assert "**Food stiffness matters.**" not in intro


def test_the_stiffness_demonstration_leaves_out_a_model_outside_the_domain_and_says_so(tmp_path):
    """A rerun with a lax joint (TMJ stiffness 25,000 N/m) scaled by a quarter leaves the
    validity domain: the discussion page must still run, and name what it left out."""
    from jawlab import experiments
    from jawlab.errors import NotSolvableError
    from jawlab.model.params import default_params

    lax = default_params().replace(**{"tmj.stiffness": default_params().tmj_stiffness / 4})
    kwargs = dict(factors=(0.25, 1.0), store_root=tmp_path)
    with pytest.raises(NotSolvableError):
        experiments.stiffness_demo(lax, "M1", **kwargs)
    demo = experiments.stiffness_demo(lax, "M1", skip_unsolvable=True, **kwargs)
    left_out = demo.attrs["unsolvable"]
    assert {(c, f) for c, f, _ in left_out} == {("tmj", 0.25), ("both", 0.25)}
    assert all("validity domain" in why for _, _, why in left_out)
    kept = set(zip(demo.case, demo.factor, strict=True))
    assert kept == {("tmj", 1.0), ("food", 0.25), ("food", 1.0), ("both", 1.0)}


# ---------------------------------------------------------------- the reruns
try:
    import rerun_pages  # the harness: tests/rerun_pages.py
except ImportError:  # not there yet: the tests below skip
    rerun_pages = None
CONTRASTS = sorted(rerun_pages.CONTRASTS) if rerun_pages else ["tmj_25k", "food_x0.1",
                                                                "masseter_x1.5"]


def _with_joint_contrasts(page: str) -> list[str]:
    """The parameter contrasts, and the joint-model contrasts that rerun ``page``."""
    joint = rerun_pages.JOINT_CONTRASTS if rerun_pages else {}
    return CONTRASTS + sorted(c for c, (_, pages) in joint.items() if page in pages)


#: The pages that take a joint model, also under the joint-model contrasts.
PEAK_CONTRASTS = _with_joint_contrasts("peaks")
CONTRIBUTION_CONTRASTS = _with_joint_contrasts("contributions")
MODEL_CONTRASTS = _with_joint_contrasts("model")
slow = pytest.mark.slow


def _page(name: str, contrast: str):
    if rerun_pages is None:
        pytest.skip("the rerun harness tests/rerun_pages.py is not there")
    return rerun_pages.rerun_page(name, contrast)


def _overrides(contrast: str) -> dict[str, object]:
    import tomllib

    return {k: tomllib.loads(f"v = {v}")["v"]
            for k, v in (o.split("=", 1) for o in rerun_pages.overrides(contrast))}


def _close(a, b, rel=1e-9, abs_=1e-9) -> bool:
    return bool(np.isclose(float(a), float(b), rtol=rel, atol=abs_))


def _peak(table: pd.DataFrame, tooth: str, location: str, direction: str) -> float:
    row = table[(table.tooth == tooth) & (table.location == location)
                & (table.direction == direction)]
    assert len(row) == 1, (tooth, location, direction)
    value = row.iloc[0]
    return float(value["peak_N"] if "peak_N" in row else value["force_N"])


# --- model
@slow
@pytest.mark.parametrize("contrast", MODEL_CONTRASTS)
def test_model_page_words_follow_its_tables(contrast):
    from jawlab.book import tables as report
    from jawlab.model.params import default_params, load_params

    page = _page("model", contrast)
    g, t = page.glue, page.tables
    mech = t["model-mechanics.csv"].set_index("parameter").value.astype(float)
    k_tmj, k_food = mech["TMJ spring stiffness (each side)"], mech["Food spring stiffness"]
    assert _close(g["tmj_stiffness"], k_tmj) and _close(g["food_stiffness"], k_food)
    word = "as stiff" if np.isclose(k_food, k_tmj) else "stiffer" if k_food > k_tmj else "softer"
    assert g["food_vs_tmj"] == word
    paper = report.mechanics_table(default_params()).value.astype(float)  # same rows, in order
    changed = ~np.isclose(mech.to_numpy(), paper.to_numpy())
    assert int(changed.sum()) == g["n_mechanics_differ"]
    assert g["mechanics_clause"].startswith("the paper's" if not changed.any() else "this build's")
    muscles = t["model-table1-muscles.csv"]
    assert _close(g["total_force"], 2 * muscles.max_force_N.sum())
    differ = muscles[~np.isclose(muscles.max_force_N, muscles.published_max_force_N)]
    assert g["n_forces_differ"] == len(differ)
    if len(differ):
        assert g["forces_clause"].startswith("This build's forces differ")
        for name in differ.muscle:
            assert name.lower() in g["forces_clause"]
    else:
        assert g["forces_clause"].startswith("The forces of the paper's Table 1")
    # what the paper's own Table 1 implies does not move with this build's forces
    implied = (muscles.published_max_force_N / muscles.published_pcsa_cm2).mean()
    assert _close(g["strength_ratio_paper"], g["quoted_cm2"] / implied, rel=1e-9)
    assert _close(g["strength_min"], muscles.force_per_area_N_per_cm2.min())
    # the joint's form: said where the springs are described, and carried by the files
    params = load_params(None, list(rerun_pages.overrides(contrast)))
    exported = (page.notebook.parent / "model" / f"jaw-{g['tooth']}.xml").read_text("utf-8")
    if params.tmj_model == "spring":
        assert (g["joint_qualifier"], g["mjcf_note"]) == ("", "")
        assert "jawlab_tmj_model" not in exported
    else:
        normal = ", ".join(f"{v:g}" for v in params.tmj_normal).replace("-", "\u2212")
        assert f"one-sided (tmj.model {params.tmj_model})" in g["joint_qualifier"]
        assert f"normal, ({normal}) in the paper's axes" in g["joint_qualifier"]
        assert "jawlab_tmj_model" in g["mjcf_note"] and 'name="jawlab_tmj_model"' in exported


# --- peaks
@slow
@pytest.mark.parametrize("contrast", PEAK_CONTRASTS)
def test_peaks_page_numbers_are_its_tables(contrast):
    page = _page("peaks", contrast)
    g, t = page.glue, page.tables
    every = t["peaks-all.csv"]
    tooth = g["tooth"]
    assert _close(g["m1_occlusion"], _peak(every, "M1", "tooth", "occlusion"))
    for d in ("occlusion", "protrusion", "retraction", "left", "right"):
        assert _close(g[f"sel_{d}"], _peak(every, tooth, "tooth", d))
    tidy = t["peaks-tooth.csv"]
    from jawlab.model.params import load_params

    # a one-sided joint's download also says which condyle each peak leaves free
    one_sided = load_params(None, list(rerun_pages.overrides(contrast))).tmj_model != "spring"
    assert list(tidy.columns) == ["tooth", "location", "direction", "peak_N",
                                  *(["free"] if one_sided else [])]
    wide = tidy.pivot(index="tooth", columns="direction", values="peak_N")
    teeth = list(dict.fromkeys(tidy.tooth))
    wide = wide.reindex(teeth)
    assert _close(g["occl_front"], wide.occlusion.iloc[0])
    assert _close(g["occl_back"], wide.occlusion.iloc[-1])
    assert g["n_protrusion"] == int((wide.protrusion > wide.retraction).sum())
    assert g["n_right"] == int((wide.right > wide.left).sum())


@slow
@pytest.mark.parametrize("contrast", PEAK_CONTRASTS)
def test_peaks_page_verdicts_follow_its_numbers(contrast):
    from jawlab.paper.scorecard import ALMOST_ALL, HALF_BAND

    page = _page("peaks", contrast)
    g, t = page.glue, page.tables
    wide = t["peaks-tooth.csv"].pivot(index="tooth", columns="direction", values="peak_N")
    wide = wide.reindex(list(dict.fromkeys(t["peaks-tooth.csv"].tooth)))
    shear = wide[["protrusion", "retraction", "left", "right"]].max(axis=1)
    dominant = int((wide.occlusion > shear).sum())
    assert (g["occl_dominance"] == "Occlusal force dominates at every tooth") == (
        dominant == len(wide))
    steps = np.diff(wide.occlusion.to_numpy())
    rising = wide.occlusion.iloc[-1] > wide.occlusion.iloc[0]
    assert g["occl_trend"].startswith("rises" if rising else "falls")
    assert g["occl_trend"].endswith("steadily") == bool((steps > 0).all() or (steps < 0).all())
    left, right = t["peaks-tmj-left.csv"], t["peaks-tmj-right.csv"]
    both = left.merge(right, on=["tooth", "direction"], suffixes=("_l", "_r"))
    n_bal = int((both.peak_N_r > both.peak_N_l).sum())
    assert (g["n_balancing"], g["n_tmj"]) == (n_bal, len(both))
    assert ("does not hold" in g["balancing_verdict"]) == (n_bal < ALMOST_ALL * len(both))
    m1 = both[(both.tooth == "M1") & (both.direction == "occlusion")].iloc[0]
    ratio = m1.peak_N_l / m1.peak_N_r
    assert _close(g["wb_ratio_m1"], ratio)
    assert g["wb_verdict"].startswith("within" if HALF_BAND[0] <= ratio <= HALF_BAND[1]
                                      else "outside")
    assert f"{ratio:.2f} times" in g["wb_sentence"] and g["wb_verdict"] in g["wb_sentence"]


@slow
@pytest.mark.parametrize("contrast", PEAK_CONTRASTS)
def test_peaks_page_says_whose_parameters_and_computes_the_papers(contrast):
    from jawlab.model.params import default_params
    from jawlab.solvers import solve_teeth
    from jawlab.solvers.peaks import peak_table

    page = _page("peaks", contrast)
    g = page.glue
    set_ = _overrides(contrast)
    stiff = {"tmj.stiffness", "food.stiffness"} & set(set_)
    assert g["disp_scope"] == ("this build's" if stiff else "the paper's")
    assert g["params_scope"] == "this build's"
    if "tmj.stiffness" in set_:
        assert _close(g["disp_k_tmj"], set_["tmj.stiffness"])
    if "food.stiffness" in set_:
        assert _close(g["disp_k_food"], set_["food.stiffness"])
    k_food, k_tmj = g["disp_k_food"], g["disp_k_tmj"]
    word = "as stiff" if np.isclose(k_food, k_tmj) else "stiffer" if k_food > k_tmj else "softer"
    assert g["disp_food_vs_joint"].startswith(word)
    # the intro's value: the paper's parameters, computed, beside this build's
    paper_m1 = peak_table(solve_teeth(default_params(), ["M1"]))
    paper_m1 = float(paper_m1[(paper_m1.location == "tooth")
                              & (paper_m1.direction == "occlusion")].force_N.iloc[0])
    assert _close(g["m1_occlusion_paper"], paper_m1, rel=1e-6)
    assert f"{paper_m1:.1f} N" in g["m1_intro"]
    assert f"{g['m1_occlusion']:.1f} N" in g["m1_intro"]
    # every name the intro takes from this page is glued by it
    intro = (ROOT / "book" / "intro.md").read_text("utf-8")
    for name in re.findall(r"/notebooks/peaks\.ipynb::(\w+)", intro):
        assert name in g, name


@slow
@pytest.mark.parametrize("contrast", PEAK_CONTRASTS)
def test_peaks_page_displacement_words_follow_its_tables(contrast):
    page = _page("peaks", contrast)
    g, t = page.glue, page.tables
    by_tooth = t["peaks-displacement-by-tooth.csv"]
    at = by_tooth[(by_tooth.tooth == g["disp_tooth"]) & (by_tooth.statistic == "peak")].iloc[0]
    assert _close(g["disp_cond_peak"], max(at.condyle_left_mm, at.condyle_right_mm))
    assert _close(g["disp_up_peak"], at.condyle_up_mm)
    assert g["disp_mostly"] == ("mostly upward" if at.condyle_up_mm >= at.condyle_forward_mm
                                else "more forward than upward")
    assert (g["disp_food_cond_words"] == "and the condyles hardly at all") == (
        g["disp_cond_food_range"] < 0.1 * g["disp_cond_peak"])
    assert (g["disp_slope_words"] == "almost as the inverse of") == (
        abs(g["disp_slope"] - 1) <= 0.15)


@slow
@pytest.mark.parametrize("contrast", PEAK_CONTRASTS)
def test_peaks_page_says_what_its_joint_model_leaves_out(contrast):
    """Under the paper's spring the page says nothing of its joint (every pattern has one
    equilibrium, every condyle carries its stretch's force).  Under the one-sided joint it
    counts the patterns without an equilibrium and with several as its table does, and its
    displacement figures count only the equilibria with both condyles seated: the force
    it calls the stretch of the largest displacement is that condyle's own force and the
    rotation the largest of those equilibria', solved here again (it printed 3,513 N for a
    condyle that, free of its fossa, carried none, and the turn of a jaw pivoting on one
    condyle)."""
    from jawlab.experiments.displacement import point_displacements
    from jawlab.model.params import load_params
    from jawlab.solvers import solve_teeth

    page = _page("peaks", contrast)
    g, every = page.glue, page.tables["peaks-all.csv"]
    params = load_params(None, list(rerun_pages.overrides(contrast)))
    at = page.tables["peaks-at-tooth.csv"]
    if params.tmj_model == "spring":
        assert (g["joint_note"], g["disp_free_note"], g["p2_free_note"]) == ("", "", "")
        assert g["disp_over"] == g["disp_legend"] == "the 256 patterns"
        assert "free" not in at
        return
    counts = every.groupby("tooth", sort=False)[
        ["patterns_without_equilibrium", "patterns_with_several"]].first().sum()
    assert g["n_without_equilibrium"] == int(counts.patterns_without_equilibrium) > 0
    assert g["n_with_several"] == int(counts.patterns_with_several)
    assert f"{g['n_without_equilibrium']:,} have no static equilibrium" in g["joint_note"]
    (eq,) = solve_teeth(params, [g["disp_tooth"]], solver=g["solver"])  # the page's
    d = point_displacements(params, g["disp_tooth"], eq.qpos)
    # the equilibria with both condyles seated: both give a force
    seated = (np.any(eq.tmj_left != 0.0, axis=1) & np.any(eq.tmj_right != 0.0, axis=1)
              & np.isfinite(eq.qpos).all(axis=1))
    best = (0.0, 0.0)
    for side, force in (("condyle_left", eq.tmj_left), ("condyle_right", eq.tmj_right)):
        length = np.where(seated, np.linalg.norm(d[side], axis=1), -1.0)
        k = int(np.argmax(length))
        if length[k] > best[0]:
            best = (float(length[k]), float(np.linalg.norm(force[k])))
    assert _close(g["disp_cond_peak"], 1e3 * best[0], rel=1e-6)
    assert _close(g["disp_cond_force"], best[1], rel=1e-6)  # the force it is the stretch of
    assert _close(g["disp_rot_peak"], np.degrees(np.linalg.norm(eq.rotation[seated], axis=1)
                                                 .max()), rel=1e-6)
    has = int(np.isfinite(eq.qpos).all(axis=1).sum())
    free = has - int(seated.sum())
    assert (g["disp_equilibria"], g["disp_free_patterns"]) == (has, free) and free > 0
    assert f"{free} of the {has} patterns with an equilibrium" in g["disp_free_note"]
    assert g["disp_over"] == "the patterns whose equilibrium seats both condyles"
    assert g["disp_legend"] == "the seated equilibria"  # Fig. P1's legend
    # Table P2 marks the peaks whose equilibrium leaves a condyle free (each peak's pattern
    # solved here again: the condyle whose force is exactly zero), and its caption says so.
    from jawlab.book.tables import peaks_at
    from jawlab.model.patterns import pattern_name

    (here,) = solve_teeth(params, [g["tooth"]], solver=g["solver"])
    index = {pattern_name(k): k for k in range(256)}
    words = {(False, False): "none", (True, False): "left", (False, True): "right",
             (True, True): "both"}
    expected = [words[(not here.tmj_left[index[p]].any(), not here.tmj_right[index[p]].any())]
                for p in peaks_at(every, g["tooth"]).pattern]  # Table P2's rows, in order
    assert list(at.free) == expected
    assert "none" in expected and set(expected) != {"none"}
    assert "A superscript L, R or L + R" in g["p2_free_note"]
    # Tables P1, P3 and P4 (their downloads) mark the same way at every tooth, the figures
    # ring those peaks, and the note counts them and each tooth's free equilibria.
    everywhere = solve_teeth(params, list(params.teeth), solver=g["solver"])
    marked = 0
    for eq in everywhere:
        sub = every[every.tooth == eq.tooth]
        for loc, csv in (("tooth", "peaks-tooth.csv"), ("tmj_left", "peaks-tmj-left.csv"),
                         ("tmj_right", "peaks-tmj-right.csv")):
            table = page.tables[csv]
            shown = table[(table.tooth == eq.tooth)].set_index("direction").free
            for r in sub[sub.location == loc].itertuples():
                k = index[r.pattern]
                want = words[(not eq.tmj_left[k].any(), not eq.tmj_right[k].any())]
                assert shown[r.direction] == want, (eq.tooth, loc, r.direction)
                marked += want != "none"
        n_free = int((eq.has_equilibrium & (~eq.tmj_left.any(axis=1)
                                            | ~eq.tmj_right.any(axis=1))).sum())
        assert f"{n_free} at {eq.tooth}" in g["joint_note"]
    assert g["n_peaks_free"] == marked > 0
    assert f"Of the 120 peaks, {marked} come from an equilibrium" in g["joint_note"]


# --- contributions
@slow
@pytest.mark.parametrize("contrast", CONTRIBUTION_CONTRASTS)
def test_contributions_page_words_follow_its_tables(contrast):
    page = _page("contributions", contrast)
    g, t = page.glue, page.tables
    models = t["contributions-per-model.csv"]
    assert _close(g["r2_min"], models.r_squared.min())
    assert g["n_all_retained"] == int((models.n_retained == g["n_muscles"]).sum())
    r2 = models.r_squared.min()
    assert ("very nearly additive" in g["additive_sentence"]) == (r2 >= 0.99)
    assert ("only roughly" in g["additive_sentence"]) == (r2 < 0.95)
    per = t["contributions-per-muscle.csv"]
    assert _close(g["se_max"], per.contribution_se_N.max())
    tooth = per[per.location == "tooth"].contribution_N.abs().max()
    small = per.contribution_se_N.max() < 0.01 * tooth
    assert (g["whisker_words"] == "are too short to see at this scale") == small
    statements = t["contributions-statements.csv"]
    n_hold = int((statements.answer == "yes").sum())
    assert (g["n_hold"], g["n_checks"]) == (n_hold, len(statements))
    assert g["hold_verb"] == ("holds" if n_hold == 1 else "hold")
    tidy = t["contributions-all-directions.csv"]
    assert list(tidy.columns) == ["location", "muscle", "direction", "contribution_N"]
    cell = tidy[(tidy.location == "tmj_left") & (tidy.muscle == "masseter_left")
                & (tidy.direction == "occlusion")].contribution_N
    assert _close(g["tmj_masseter_left"], cell.iloc[0])


@slow
@pytest.mark.parametrize("contrast", CONTRIBUTION_CONTRASTS)
def test_contributions_page_says_what_its_joint_model_leaves_out(contrast):
    """Under a one-sided joint the page counts the patterns its regressions leave out as the
    page's tooth solved again gives them, and its models are over the others; under the
    spring, all 256 and nothing said."""
    from jawlab.model.params import load_params
    from jawlab.solvers import solve_teeth
    from jawlab.solvers.result import EQ_SEVERAL

    page = _page("contributions", contrast)
    g, models = page.glue, page.tables["contributions-per-model.csv"]
    params = load_params(None, list(rerun_pages.overrides(contrast)))
    if params.tmj_model == "spring":
        assert (g["joint_note"], g["regressed"], g["c2_note"]) == ("", 256, "")
        assert "patterns" not in models
        return
    assert "the intercept is the fit's value" in g["c2_note"]  # Table C2's caption
    (eq,) = solve_teeth(params, [g["tooth"]], solver="kernel")
    none = int((~eq.has_equilibrium).sum())
    several = int((eq.equilibrium == EQ_SEVERAL).sum())
    assert none > 0 and g["regressed"] == 256 - none == int(models.patterns.iloc[0])
    assert (models.patterns_with_several == several).all()
    note = g["joint_note"]
    assert f"Of the 256 patterns, {none:,} have no static equilibrium" in note
    assert f"which are over the other {256 - none}" in note
    assert f"{several:,} have more than one" in note
    assert g["regressed_words"] == f"the {256 - none} patterns with an equilibrium"


# --- validation
@slow
@pytest.mark.parametrize("contrast", CONTRASTS)
def test_validation_page_words_follow_its_tables(contrast):
    page = _page("validation", contrast)
    g, t = page.glue, page.tables
    summary = t["validation-solver-summary.csv"]
    assert _close(g["largest_force"], summary.largest_force_N.max())  # 1459 N is in Table V1
    assert g["largest_force_tooth"] == summary.loc[summary.largest_force_N.idxmax(), "tooth"]
    worst = summary.max_N.max()
    assert g["diff_visibility"] == ("far below anything a figure or table could show"
                                    if worst < 0.005 else "below what the tables show (0.1 N)"
                                    if worst < 0.05 else "large enough to show in the tables")
    assert g["params_at"] == "with this build's parameters"
    m1 = t["validation-m1-occlusal.csv"].set_index("kind")
    ours = float(m1.force_N["this edition"].iloc[0] if isinstance(m1.force_N["this edition"],
                                                                   pd.Series)
                 else m1.force_N["this edition"])
    assert _close(g["m1_static"], ours)
    experiment = float(m1.force_N["experiment"])
    assert g["m1_exp_side"] == ("above" if ours > experiment else "below"
                                if ours < experiment else "within the range of")
    others = t["validation-m1-occlusal.csv"].query("kind == 'other model'").force_N
    assert g["m1_others_side"] == ("above" if ours > others.max() else "below"
                                   if ours < others.min() else "within the range of")
    kernel = t["validation-kernel-summary.csv"]
    assert _close(g["kv_largest_force"],
                  kernel[kernel.reference == "static"].largest_force_N.max())  # in Table V4
    same = g["kv_static_above"] == 0
    assert ("find the same equilibria" in g["kv_same_sentence"]) == same


# --- discussion
@slow
@pytest.mark.parametrize("contrast", CONTRASTS)
def test_discussion_page_says_and_shows_one_measure(contrast):
    page = _page("discussion", contrast)
    g, t = page.glue, page.tables
    effects = t["discussion-stiffness-effects.csv"]
    for case in ("food", "tmj"):
        rows = effects[effects.case == case]
        assert _close(g[f"{case}_tooth_change"], rows.tooth.max()), case  # Table D2's maxima
        assert _close(g[f"{case}_tmj_change"], rows[["tmj_left", "tmj_right"]].max().max())
    stiff = t["discussion-stiffness-rows.csv"]
    for name, key in (("food_stiffness", "food"), ("tmj_stiffness", "tmj")):
        r = stiff[stiff.parameter == name]
        assert _close(g[f"{key}_pct_tooth"], r[r.location == "tooth"].percent.max())
        assert _close(g[f"{key}_pct_joint"], r[r.location != "tooth"].percent.max())


@slow
@pytest.mark.parametrize("contrast", CONTRASTS)
def test_discussion_page_verdicts_follow_its_numbers(contrast):
    from jawlab.paper.scorecard import SMITH_RATIO

    page = _page("discussion", contrast)
    g, t = page.glue, page.tables
    ordered = g["ours_vert"] < g["ours_lat"] < g["ours_ap"]
    assert g["order_verdict"] == ("bear that ordering out" if ordered
                                  else "do not bear that ordering out")
    a, b = g["food_pct_tooth"], g["tmj_pct_tooth"]
    assert g["food_vs_tmj_words"] == ("about as much as" if 2 / 3 <= a / b <= 3 / 2
                                      else "more than" if a > b else "less than")
    assert g["influence_words"].startswith(g["food_vs_tmj_words"].split()[0])
    assert g["mirror_words"].startswith("as ours does") == (g["food_vs_tmj_words"]
                                                            == "about as much as")
    if not np.isnan(float(g["both_tmj_low"])) and not np.isnan(float(g["both_tooth_low"])):
        assert g["joints_feel"].startswith("The joint forces" if g["both_tmj_low"]
                                           > g["both_tooth_low"] else "The bite forces")
        assert g["joints_feel"] in g["both_sentence"]
    else:  # a scaled model left the validity domain: the page says so, and which
        assert g["n_left_out"] > 0 and "left out" in g["demo_coverage"]
        assert "validity domain" in g["both_sentence"]
    effects = t["discussion-stiffness-effects.csv"]
    assert len(effects) == 3 * (len(set(effects.factor))) - g["n_left_out"]
    wb = g["wb_m1"]
    assert g["smith_words"] == ("lies below" if wb < SMITH_RATIO[0] else "lies above"
                                if wb > SMITH_RATIO[1] else "lies within")
    assert g["hylander_words"].endswith("agrees") == (wb < 1)
    for key, miss, alone in (("", g["ratio_tooth"], min(g["food_tooth_change"],
                                                         g["tmj_tooth_change"])),
                             ("_joint", g["ratio_tmj"], min(g["food_tmj_change"],
                                                            g["tmj_tmj_change"]))):
        share = miss / alone
        assert g[f"ratio_words{key}"] == ("nearly the same peaks" if share <= 0.2 else
                                          "similar peaks" if share <= 0.5 else "different peaks")
    assert "with this build's" in g["tmj_row_sentence"]  # the paper's row, and this build's
    assert g["food_flags_ours"] <= g["flags_ours"]
    claims = t["discussion-claims.csv"]
    assert (g["n_claims_hold"], g["n_claims"]) == (int((claims.answer == "yes").sum()),
                                                   len(claims))
    robust = t["discussion-robustness.csv"]
    assert g["flags_ours"] == int(robust.ours_flagged.sum())
