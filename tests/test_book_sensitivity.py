"""The tables and summaries of the two sensitivity chapters (jawlab.book.oat_tables, global_tables, teeth_tables),
on a reduced one-at-a-time run, a tiny Sobol' run and small hand-made index tables."""

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from jawlab.book import global_tables as gt  # noqa: E402
from jawlab.book import oat_tables as ot  # noqa: E402
from jawlab.book import prose  # noqa: E402
from jawlab.book import sensitivity_inputs as si  # noqa: E402
from jawlab.book import sensitivity_plots as splots  # noqa: E402
from jawlab.book import teeth_tables as tt  # noqa: E402
from jawlab.experiments import OATResult, oat  # noqa: E402
from jawlab.experiments import global_sensitivity as gsa  # noqa: E402
from jawlab.experiments.designs import oat_design  # noqa: E402
from jawlab.experiments.execute import LocalExecutor  # noqa: E402
from jawlab.model import inputs, names  # noqa: E402
from jawlab.paper import compare, published  # noqa: E402

DASH = ot.NO_BREAK_DASH


@pytest.fixture(scope="module")
def tmj_oat(params, tmp_path_factory):
    """The one-at-a-time design reduced to TMJ stiffness (6 parameter sets), at M1."""
    return oat(params, tooth="M1", parameters=("tmj_stiffness",),
               executor=LocalExecutor(1, quiet=True),
               store_root=tmp_path_factory.mktemp("oat"))


@pytest.fixture(scope="module")
def comparison(tmj_oat):
    return compare.table4_comparison(tmj_oat.table4(), published.table4())


# ------------------------------------------------------------------ Table 3 and the design
def test_design_size_counts_the_papers_design(params):
    design = oat_design(params)
    table = OATResult(design=design, tooth="M1", solver="static", results=None).design_table()
    size = ot.design_size(table, params)
    assert size["landmarks"] == 9 and size["stiffnesses"] == 2
    assert size["points_per_landmark"] == 27 and size["levels_per_stiffness"] == 5
    assert size["varied_sets"] == 9 * 27 + 2 * 5
    assert size["sets"] == size["varied_sets"] + 1
    assert size["centre_repeats"] == 9 + 2  # each grid's centre, each middle level
    assert size["varied_equilibria"] == 253 * 256 > 64_000  # "over 64 000 simulations"


def test_table3_and_the_ratios_the_stiffness_rows_visit(params):
    t3 = ot.table3().set_index("landmark")
    assert t3.loc["Temporalis origin"].tolist() == [1.0, 2.0, 2.0]
    assert t3.loc["Masseter insertion"].tolist() == [1.0, 1.0, 2.0]
    ratios = ot.stiffness_ratios(params)
    np.testing.assert_allclose(ratios["food_row"], [2.5, 5, 10, 20, 40])
    np.testing.assert_allclose(ratios["tmj_row"], ratios["food_row"])
    softer = ot.stiffness_ratios(params.replace(**{"tmj.stiffness": 5e4}))
    np.testing.assert_allclose(softer["food_row"], [5, 10, 20, 40, 80])
    np.testing.assert_allclose(softer["tmj_row"], [2.5, 5, 10, 20, 40])  # levels are fixed


# ------------------------------------------------------------------ Table 4
def test_comparison_has_every_cell_of_the_reduced_design(comparison):
    # best estimate + TMJ stiffness, three locations x five directions
    assert len(comparison) == 2 * 15
    assert set(comparison.parameter) == {"best_estimate", "tmj_stiffness"}
    pub = comparison[comparison.published]
    assert len(pub) == 2 * 10 and set(pub.location) == {"tooth", "tmj_left"}
    right = comparison[comparison.location == "tmj_right"]
    assert not right.published.any() and right.published_min_N.isna().all()
    assert right.flags_agree.isna().all()
    np.testing.assert_allclose(pub.diff_min_N, pub.min_N - pub.published_min_N)
    np.testing.assert_allclose(pub.worst_abs_diff_N,
                               np.maximum(pub.diff_min_N.abs(), pub.diff_max_N.abs()))
    # the paper's column order within each row
    first = comparison[(comparison.parameter == "tmj_stiffness")
                       & (comparison.location == "tooth")]
    assert first.direction.tolist() == list(gt.TABLE4_DIRECTIONS)


def test_flags_and_the_reproduced_tmj_row(comparison):
    retr = compare.cell(comparison, "tmj_stiffness", "tooth", "retraction")
    assert retr.flag and retr.published_flag and retr.flags_agree  # 17 to 154 N, 139 %
    assert retr.percent == pytest.approx((retr.max_N - retr.min_N) / retr.best_N * 100)
    assert abs(retr.diff_min_N) < 5 and abs(retr.diff_max_N) < 5
    occl = compare.cell(comparison, "tmj_stiffness", "tooth", "occlusion")
    assert not occl.flag and not occl.published_flag
    agreement = ot.flag_agreement(comparison)
    assert agreement == {**agreement, "paper": 1, "ours": 1, "common": 1, "extra": 0,
                         "missing": 0, "extra_text": "none"}
    assert agreement["paper_text"] == "TMJ stiffness (tooth, retractive)"


def test_summary_counts_cells_within_the_tolerances(comparison):
    s = compare.table4_summary(comparison)
    assert s["cells_published"] == 20 and s["cells_varied"] == 10 and s["cells_with_best"] == 20
    pub = comparison[comparison.published & (comparison.parameter == "tmj_stiffness")]
    assert s["within_lo_varied"] == int((pub.worst_abs_diff_N <= 2).sum())
    assert s["within_hi_varied"] == 10
    worst = pub.loc[pub.worst_abs_diff_N.idxmax()]
    assert (s["worst_location"], s["worst_direction"]) == (worst.location, worst.direction)
    assert abs(s["worst_diff_N"]) == pytest.approx(worst.worst_abs_diff_N)
    assert "excluded_max_percent" not in s  # no food-stiffness row was run


def test_summary_of_a_hand_made_comparison():
    """Two perturbed cells and a food cell: the counts, the worst cell and the food row."""
    ours = pd.DataFrame({
        "parameter": ["masseter_origin", "masseter_origin", "food_stiffness"],
        "location": ["tooth"] * 3, "direction": ["left", "retraction", "retraction"],
        "min_N": [100.0, 10.0, 20.0], "max_N": [203.0, 101.0, 150.0],
        "best_N": [150.0, 100.0, 100.0],
    })
    ours["percent"] = (ours.max_N - ours.min_N) / ours.best_N * 100
    ours["flag"] = ours.percent > 90
    pub = pd.DataFrame({
        "parameter": ["best_estimate", "best_estimate", "masseter_origin", "masseter_origin",
                      "food_stiffness"],
        "location": ["tooth"] * 5,
        "direction": ["left", "retraction", "left", "retraction", "retraction"],
        "min_N": [150, 99, 101, 12, 99], "max_N": [150, 99, 200, 100, 99],
        "percent": [np.nan, np.nan, 66, 89, 0],
    })
    c = compare.table4_comparison(ours, pub)
    s = compare.table4_summary(c)
    assert s["cells_varied"] == 2 and s["within_lo_varied"] == 1 and s["within_hi_varied"] == 2
    assert (s["worst_direction"], s["worst_diff_N"]) == ("left", 3.0)
    assert s["flags_published"] == 0 and s["flags_ours"] == 2  # 91 % and 130 %
    assert s["flags_agree_varied"] == 1  # the retractive cell: 89 % published, 91 % ours
    assert s["excluded_max_percent"] == pytest.approx(130.0)
    assert s["excluded_max_published_percent"] == 0
    assert s["within_lo_with_best"] == 3  # both best-estimate cells agree to 1 N


def test_display_table_reads_like_the_paper(comparison):
    tooth = ot.table4_display(comparison, "tooth")
    assert list(tooth.columns) == ["input", "direction", "paper_N", "paper_percent",
                                   "jawlab_N", "jawlab_percent", "difference_N"]
    assert len(tooth) == 2 * 5
    row = tooth.iloc[5 + gt.TABLE4_DIRECTIONS.index("retraction")]
    assert row.paper_N == f"17{DASH}154" and row.paper_percent == "139\u00a0***"
    assert row.jawlab_percent.endswith("***")
    assert tooth.input.tolist()[:6] == ["Best estimate", "", "", "", "", "TMJ stiffness"]
    right = ot.table4_display(comparison, "tmj_right")
    assert list(right.columns) == ["input", "direction", "jawlab_N", "jawlab_percent"]


def test_difference_matrix_and_figures(comparison):
    m = ot.difference_matrix(comparison)
    assert list(m.index) == ["best_estimate", "tmj_stiffness"] and m.shape == (2, 10)
    assert m.columns[0] == ("tooth", "left") and m.columns[-1] == ("tmj_left", "retraction")
    for fig in (splots.table4_difference_heatmap(m), splots.table4_percent_scatter(comparison)):
        assert fig.axes and fig.axes[0].get_xlabel()
        matplotlib.pyplot.close(fig)


# ------------------------------------------------------------------ global: labels, indices
def test_input_names():
    assert si.input_group("masseter_origin_z") == "masseter_origin"
    assert si.input_group("tmj_stiffness") == "tmj_stiffness"
    assert si.input_label("tmj_position_x") == "TMJ position x"
    assert names.in_sentence("TMJ stiffness") == "TMJ stiffness"
    assert names.in_sentence("Masseter origin z") == "masseter origin z"
    with pytest.raises(KeyError):
        si.input_group("masseter_x")
    groups = {si.input_group(n) for n in gsa.problem()["names"]}
    assert len(groups) == 11


def _indices(st: dict[str, float], s1: dict[str, float] | None = None,
             output=("tooth", "retraction")) -> pd.DataFrame:
    names = gsa.problem()["names"]
    s1 = s1 or {}
    return pd.DataFrame({
        "parameter": names, "location": output[0], "direction": output[1],
        "S1": [s1.get(n, 0.0) for n in names], "S1_conf": 0.01,
        "ST": [st.get(n, 0.0) for n in names], "ST_conf": [0.02] * len(names)})


def test_grouped_index_is_the_largest_component():
    t = _indices({"masseter_origin_x": 0.1, "masseter_origin_z": 0.4, "tmj_stiffness": 0.2})
    g = gt.group_indices(t).set_index("group")
    assert g.loc["masseter_origin", "max_ST"] == 0.4
    assert g.loc["masseter_origin", "component"] == "masseter_origin_z"
    assert g.loc["tmj_stiffness", "max_ST"] == 0.2 and len(g) == 11


def test_ranking_agreement_is_spearmans_rho():
    groups = list(dict.fromkeys(si.input_group(n) for n in gsa.problem()["names"]))
    st = {f"{g}_x" if g not in ("tmj_stiffness", "food_stiffness") else g: 0.01 * (i + 1)
          for i, g in enumerate(groups)}
    t = _indices(st)
    oat_same = pd.DataFrame({"parameter": groups, "location": "tooth", "direction": "retraction",
                             "percent": [10.0 * (i + 1) for i in range(11)],
                             "published_percent": [10.0 * (11 - i) for i in range(11)]})
    table = gt.oat_vs_global(oat_same, t)
    row = gt.ranking_agreement(table).iloc[0]
    assert row.rho_oat == pytest.approx(1.0) and row.rho_published == pytest.approx(-1.0)
    assert row.top_oat == row.top_global == "Food stiffness" and row.same_top
    assert table.rank_global.min() == 1 and table.rank_oat.max() == 11
    # leaving the top input out leaves the remaining ten, still perfectly ordered
    rest = gt.ranking_agreement(table, exclude=("food_stiffness",)).iloc[0]
    assert rest.top_global == "TMJ stiffness" and rest.rho_oat == pytest.approx(1.0)


def test_output_summary_interactions_and_ranks():
    t = pd.concat([
        _indices({"temporalis_origin_z": 0.5, "tmj_stiffness": 0.3, "food_stiffness": 0.31},
                 {"temporalis_origin_z": 0.3, "tmj_stiffness": 0.25, "food_stiffness": 0.25}),
        _indices({"masseter_origin_z": 0.9}, {"masseter_origin_z": 0.85},
                 output=("tooth", "protrusion")),
    ], ignore_index=True)
    s = gt.output_summary(t).set_index("direction")
    assert s.loc["retraction", "interactions"] == pytest.approx(0.2)
    assert s.loc["retraction", "max_interaction_input"] == "Temporalis origin z"
    assert s.loc["retraction", "top_inputs"] == (
        "Temporalis origin z, Food stiffness, TMJ stiffness")
    assert s.index.tolist() == ["protrusion", "retraction"]  # the paper's column order
    assert gt.rank_of(t, "tooth", "retraction", "tmj_stiffness") == 3
    assert gt.outputs_in_top(t, "food_stiffness", k=2) == 1
    assert gt.headline_inputs(t, k=1, outputs=[("tooth", "retraction"),
                                               ("tooth", "protrusion")]) == [
        "temporalis_origin_z", "masseter_origin_z"]


def test_convergence_rule():
    rows = []
    for n, conf in ((1024, 0.06), (2048, 0.045)):
        for loc, d in gsa.OUTPUTS:
            head = (loc, d) in gt.HEADLINE
            rows.append((n, loc, d, 0.05, conf if head else 0.03, head,
                         0.01 if d == "retraction" else 0.0))
    conv = pd.DataFrame(rows, columns=["n", "location", "direction", "max_S1_conf",
                                       "max_ST_conf", "headline", "max_ST_change_to_2N"])
    table = gt.convergence_table(conv)
    assert len(table) == 15 and table.headline.sum() == 3
    check = gt.convergence_check(table)
    assert check["holds"] and not check["holds_small"]
    assert (check["n_small"], check["n_large"]) == (1024, 2048)
    assert check["max_ST_change"] == pytest.approx(0.01)
    assert not gt.convergence_check(table, limit=0.04)["holds"]


def test_envelope_and_spread():
    Y = np.array([[90.0, 10.0], [110.0, 30.0], [100.0, 20.0]])
    outputs = [("tooth", "occlusion"), ("tooth", "retraction")]
    best = pd.DataFrame({"location": ["tooth"] * 2, "direction": ["occlusion", "retraction"],
                         "force_N": [100.0, 20.0]})
    spread = gt.output_spread(Y, best, outputs).set_index("direction")
    assert spread.loc["occlusion", "cv"] == pytest.approx(10.0 / 100.0)
    assert spread.loc["retraction", "min_N"] == 10.0
    env = pd.DataFrame({"location": ["tooth"] * 2, "direction": ["occlusion", "retraction"],
                        "min_N": [95.0, 15.0], "max_N": [105.0, 25.0]})
    e = gt.envelope_comparison(spread.reset_index(), env).set_index("direction")
    assert e.loc["occlusion", "range_over_oat"] == pytest.approx(2.0)


# ------------------------------------------------------------------ global: a real tiny run
def test_tiny_sobol_run_feeds_the_tables(params, tmp_path):
    result = gsa.run("sobol", params, tooth="M1", n=16, seed=7,
                     executor=LocalExecutor(1, quiet=True), store_root=tmp_path)
    m = gt.index_matrix(result.indices)
    assert m.shape == (29, 15) and m.columns[0] == ("tooth", "left")
    table = gt.sobol_table(result.indices)
    np.testing.assert_allclose(table.interaction, table.ST - table.S1)
    assert set(table.output) >= {"Tooth, retractive", "Right TMJ, occlusal"}
    inputs = gt.global_inputs(params, gsa.factors_for())
    assert len(inputs) == 29
    tmj = inputs.set_index("input").loc["tmj_stiffness"]
    assert tmj.distribution == "log-uniform" and tmj.unit == "N/m"
    assert (tmj.lower, tmj.upper) == (pytest.approx(25e3), pytest.approx(4e5))
    temporalis = inputs.set_index("input").loc["temporalis_origin_y"]
    assert temporalis.upper - temporalis.lower == pytest.approx(4.0)  # +/- 2 cm
    assert gt.design_rows(29, morris_r=0, sobol_n=(16,)) == len(result.X)


def test_significant_pairs_are_two_sided_and_all_drawn_and_outlined():
    s2 = pd.DataFrame({
        "parameter_1": ["temporalis_origin_x", "temporalis_origin_x", "temporalis_origin_y", "masseter_origin_z"], "parameter_2": ["temporalis_origin_y", "masseter_origin_z", "masseter_origin_z", "tmj_stiffness"],
        "location": "tooth", "direction": "retraction",
        "S2": [0.05, -0.0047, 0.001, 0.02], "S2_conf": [0.01, 0.0034, 0.01, 0.05]})
    sig = gt.significant_pairs(s2)
    assert list(zip(sig.parameter_1, sig.parameter_2, strict=True)) == [("temporalis_origin_x", "temporalis_origin_y"), ("temporalis_origin_x", "masseter_origin_z")]
    indices = pd.DataFrame({"parameter": ["temporalis_origin_x", "temporalis_origin_y", "masseter_origin_z", "tmj_stiffness", "food_stiffness"], "location": "tooth",
                            "direction": "retraction", "ST": [0.01, 0.02, 0.03, 0.9, 0.8],
                            "S1": 0.0})
    drawn = gt.s2_inputs(indices, sig, k=2, outputs=(("tooth", "retraction"),))
    assert set(drawn) == {"temporalis_origin_x", "temporalis_origin_y", "masseter_origin_z", "tmj_stiffness", "food_stiffness"}  # both inputs of each significant pair
    fig = splots.s2_heatmaps({("tooth", "retraction"): gt.s2_matrix(s2, "tooth", "retraction",
                                                                   drawn)},
                             {("tooth", "retraction"): {("temporalis_origin_x", "temporalis_origin_y"), ("temporalis_origin_x", "masseter_origin_z")}})
    import matplotlib.patches as mpatches
    import matplotlib.pyplot as plt

    outlines = [p for p in fig.axes[0].patches if isinstance(p, mpatches.Rectangle)
                and not p.get_fill()]
    assert len(outlines) == 2
    plt.close(fig)


def test_fig_g4_writes_in_only_the_resolved_pairs():
    """Fig. G4 labels and colours the pairs whose interval excludes zero and no other: a
    large estimate whose interval spans zero (noise) gets no label."""
    names = ["temporalis_origin_x", "temporalis_origin_y", "masseter_origin_z"]
    s2 = pd.DataFrame({"parameter_1": ["temporalis_origin_x", "temporalis_origin_x",
                                       "temporalis_origin_y"],
                       "parameter_2": ["temporalis_origin_y", "masseter_origin_z",
                                       "masseter_origin_z"],
                       "location": "tooth", "direction": "retraction",
                       "S2": [0.05, -0.30, 0.004], "S2_conf": [0.01, 0.40, 0.001]})
    sig = {(r.parameter_1, r.parameter_2) for r in gt.significant_pairs(s2).itertuples()}
    assert sig == {("temporalis_origin_x", "temporalis_origin_y"),
                   ("temporalis_origin_y", "masseter_origin_z")}
    fig = splots.s2_heatmaps({("tooth", "retraction"): gt.s2_matrix(s2, "tooth", "retraction",
                                                                   names)},
                             {("tooth", "retraction"): sig})
    import matplotlib.pyplot as plt

    labels = sorted(t.get_text() for t in fig.axes[0].texts if t.get_text()
                    and not t.get_text().startswith("1:"))
    assert labels == [".05", "~0"]  # the −0.30 of pure noise is not written in
    plt.close(fig)


def test_fig_g4_keeps_to_its_input_limit():
    p = [f.name for f in inputs.all_factors(inputs.paper_groups())][:12]
    indices = pd.DataFrame({"parameter": p, "location": "tooth",
                            "direction": "retraction", "ST": np.linspace(1, 0.1, 12),
                            "S1": 0.0})
    significant = pd.DataFrame({"parameter_1": [p[9], p[0]], "parameter_2": [p[11], p[5]],
                                "location": "tooth", "direction": "retraction",
                                "S2": [0.2, 0.1], "S2_conf": 0.01})
    drawn = gt.s2_inputs(indices, significant, k=4, outputs=(("tooth", "retraction"),),
                         limit=3)
    assert drawn == [p[0], p[9], p[11]]  # the largest pair first, then the largest ST
    assert len(gt.s2_inputs(indices, significant, k=4,
                            outputs=(("tooth", "retraction"),))) == 7


# ------------------------------------------------------------------ global: at every tooth
TEETH = ["I1", "I2", "C1", "P3", "P4", "M1", "M2", "M3"]


def _per_tooth(st_of, conf=0.01, inputs=("temporalis_origin_z", "masseter_origin_z",
                                         "tmj_stiffness", "food_stiffness",
                                         "temporalis_force_scale")):
    """A per-tooth index table: ``st_of(tooth, direction, input) -> ST``."""
    rows = [{"tooth": t, "parameter": p, "location": "tooth", "direction": d, "S1": 0.0,
             "S1_conf": conf, "ST": st_of(t, d, p), "ST_conf": conf}
            for t in TEETH for _, d in gt.HEADLINE for p in inputs]
    return pd.DataFrame(rows)


def _rule_like(indices, n=None, converged=None):
    n = n or dict.fromkeys(TEETH, 2048)
    converged = converged or dict.fromkeys(TEETH, True)
    teeth = pd.DataFrame({"tooth": TEETH, "n": [n[t] for t in TEETH],
                          "converged": [converged[t] for t in TEETH],
                          "worst_ST_conf": 0.04, "rows_solved": 10})
    return type("Rule", (), {"indices": indices, "teeth": teeth})()


def _st(tooth, d, p):
    """Temporalis origin z leads the retractive force at the molars only, clearly; the
    stiffnesses tie at the front; a strength factor leads the occlusal force."""
    back = tooth.startswith("M")
    table = {"retraction": {"temporalis_origin_z": 0.5 if back else 0.1,
                            "tmj_stiffness": 0.3, "food_stiffness": 0.3 - 0.001},
             "protrusion": {"masseter_origin_z": 0.6},
             "occlusion": {"temporalis_force_scale": 0.4, "tmj_stiffness": 0.2}}
    return table[d].get(p, 0.01)


def test_teeth_tables_find_the_leaders_and_their_runs():
    ind = _per_tooth(_st)
    lead = tt.teeth_leaders(ind, TEETH).set_index(["tooth", "direction"])
    assert lead.loc[("M2", "retraction")].parameter == "temporalis_origin_z"
    assert lead.loc[("M2", "retraction")].clear
    assert lead.loc[("I1", "retraction")].parameter == "tmj_stiffness"
    assert not lead.loc[("I1", "retraction")].clear  # the two stiffnesses tie
    assert tt.teeth_inputs(ind) == ["temporalis_origin_z", "masseter_origin_z", "tmj_stiffness",
                                    "food_stiffness", "temporalis_force_scale"]
    m = tt.teeth_matrix(ind, ("tooth", "retraction"), TEETH, ["temporalis_origin_z"])
    assert list(m.columns) == TEETH and m.loc["temporalis_origin_z", "M3"] == 0.5
    assert prose.tooth_runs(TEETH, [t[0] == "M" for t in TEETH]) == [(False, TEETH[:5]),
                                                                  (True, TEETH[5:])]
    assert prose.teeth_phrase(TEETH[:5], TEETH) == "from I1 to P4"
    assert prose.teeth_phrase(["M3"], TEETH) == "at M3"
    assert prose.teeth_phrase(TEETH, TEETH) == "at every tooth"
    rule = _rule_like(ind)
    table = tt.teeth_table({"Paper's inputs": (rule.teeth, ind)})
    assert list(table.tooth) == TEETH and table.top_protrusion.eq("Masseter origin z").all()
    shown = tt.teeth_display(table)
    assert list(shown.inputs) == ["Paper's inputs"] + [""] * 7
    assert shown.top_occlusion.iloc[0] == "Temporalis strength (0.40)"
    fig = splots.teeth_heatmaps({o: tt.teeth_matrix(ind, o, TEETH, tt.teeth_inputs(ind))
                                 for o in gt.HEADLINE},
                                dict(zip(TEETH, [2048] * 7 + [512], strict=True)),
                                dict(zip(TEETH, [True] * 7 + [False], strict=True)))
    labels = [t.get_text() for t in fig.axes[0].get_xticklabels()]
    assert labels[0] == "I1\n2k" and labels[-1] == "M3*\n512"
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_teeth_numbers_word_what_changes_along_the_arcade():
    from jawlab.book.chapters import global_teeth

    ind = _per_tooth(_st)
    n = dict.fromkeys(TEETH, 2048) | {"M1": 1024, "M3": 4096}
    paper = _rule_like(ind, n=n)
    strength = _rule_like(ind, converged=dict.fromkeys(TEETH, True) | {"M3": False})
    out = global_teeth.teeth_numbers(paper=paper, with_strength=strength, reference="M1",
                                     sobol_n=2048, n_start=256, n_max=8192, seconds=12.5,
                                     shown_paper=5, shown_all=5)
    assert out["teeth_count"] == 8 and out["teeth_rows"] == 160
    assert out["teeth_paper_sizes"] == "1,024 at M1, 2,048 from I1 to P4 and at M2 and 4,096 at M3"
    assert out["teeth_all_converged"] == 7 and out["teeth_all_missed"] == "M3"
    assert out["teeth_paper_missed"] == "none"
    assert out["teeth_paper_retraction_leaders"] == ("TMJ stiffness from I1 to P4 and "
                                                     "temporalis origin z from M1 to M3")
    assert out["teeth_paper_retraction_changes"] == 5
    assert out["teeth_paper_retraction_clear_changes"] == 5  # 0.3 against 0.1: clear
    assert out["teeth_paper_protrusion_leaders"] == "masseter origin z at every tooth"
    assert out["teeth_all_occlusion_strength_first"] == 8
    assert out["teeth_paper_unclear"] == out["teeth_paper_unclear_stiffness"] == 5
    assert out["teeth_strength_verdict"] == "true at every tooth"
    assert out["teeth_all_strength_elsewhere"] == "none"
    assert "smaller than the N = 2,048" in out["teeth_reference_clause"]
    assert out["teeth_all_strength_max_ST"] == pytest.approx(0.4)


def test_a_range_that_rounds_to_zero_has_no_sign():
    """A one-sided joint's smallest peak can be −1e-13 N: Table S4 printed "-0–139"."""
    assert ot._range_text(-1e-13, 139.04, 0) == f"0{ot.NO_BREAK_DASH}139"
    assert ot._range_text(-0.4, -0.6, 0) == f"0{ot.NO_BREAK_DASH}-1"
    assert ot._fixed(-2.0, 0) == "-2" and ot._fixed(-0.04, 1) == "0.0"
