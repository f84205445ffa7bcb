"""The joint chapter's pieces: the comparison rules (which claims survive a change of
joint, the model beside the living jaw), the measured bite forces shipped with the
package, and the comparison's runs against the analyses they repeat."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from jawlab.paper import joints as rules
from jawlab.paper import published
from jawlab.paper.scorecard import Check

ROOT = Path(__file__).resolve().parents[1]


def _check(short: str, holds: bool, evidence: str = "") -> Check:
    return Check("Fig. 2", f"claim {short}", "rule", holds, evidence, short=short)


def test_a_claim_survives_only_if_it_holds_under_every_joint():
    checks = {"spring": [_check("a", True), _check("b", True), _check("c", False)],
              "unilateral": [_check("a", True), _check("b", False), _check("c", False)]}
    table = rules.survival(checks)
    assert list(table.verdict) == [rules.SURVIVES, rules.DEPENDS, rules.FAILS]
    assert list(table.holds_unilateral) == [True, False, False]


def test_checks_that_differ_between_joints_are_refused():
    with pytest.raises(ValueError, match="not those of"):
        rules.survival({"spring": [_check("a", True)], "unilateral": [_check("b", True)]})
    with pytest.raises(ValueError, match="at least one"):
        rules.survival({})


def _peaks(values: dict[tuple[str, str], float]) -> pd.DataFrame:
    return pd.DataFrame([{"model": m, "tooth": t, "location": "tooth", "direction": "occlusion",
                          "force_N": v} for (m, t), v in values.items()])


def test_the_model_beside_the_living_jaw_divides_at_the_measured_tooth():
    measured = pd.DataFrame({"key": ["a", "a", "b"], "source": ["A", "A", "B"],
                             "tooth": ["I1", "M1", "M1"], "sex": ["men", "men", "women"],
                             "mean_N": [200.0, 400.0, 500.0]})
    peaks = _peaks({("spring", "I1"): 800.0, ("spring", "M1"): 1000.0,
                    ("unilateral", "I1"): 600.0, ("unilateral", "M1"): 1000.0})
    living = rules.bite_force_beside_living(peaks, ["spring", "unilateral"], measured)
    np.testing.assert_allclose(living.ratio_spring, [4.0, 2.5, 2.0])
    np.testing.assert_allclose(living.model_unilateral_N, [600.0, 1000.0, 1000.0])
    ratios = rules.incisor_over_molar(peaks, ["spring", "unilateral"], measured)
    got = dict(zip(ratios.source, ratios.ratio, strict=True))
    assert got["spring"] == pytest.approx(0.8) and got["unilateral"] == pytest.approx(0.6)
    assert got["a"] == pytest.approx(0.5)  # measured both in the same subjects
    assert "b" not in got  # a molar alone gives no ratio
    assert ratios.iloc[-1].source == published.INCISOR_SHARE_OF_MOLAR["key"]


def test_every_measured_bite_force_is_a_cited_reference_read_in_a_stored_copy():
    """The shipped table (jawlab/data/invivo_bite_forces.csv): positive means at teeth of the
    model, each from an entry of the book's bibliography whose note says what was checked,
    each saying where it was read."""
    from jawlab.model.params import default_params

    table = published.in_vivo_bite_forces()
    assert len(table) and (table.mean_N > 0).all()
    assert set(table.tooth) <= set(default_params().teeth)
    assert set(table.sex) <= {"men", "women", "all"}
    assert table.read_in.str.len().gt(0).all()
    bib = (ROOT / "references.bib").read_text("utf-8")
    keys = {*table.key, published.INCISOR_SHARE_OF_MOLAR["key"]}
    for key in keys:
        entry = re.search(r"@\w+\{" + key + r",(.*?)\n\}", bib, re.S)
        assert entry, f"{key} is not in references.bib"
        assert "note" in entry.group(1), f"{key}: its bibliography entry says nothing of checking"


def test_outputs_in_words_are_grouped_by_where_they_act():
    from jawlab.book.chapters.joints import outputs_phrase

    assert outputs_phrase([]) == "none"
    text = outputs_phrase([("tmj_left", "retraction"), ("tooth", "right"),
                           ("tmj_left", "occlusion")])
    assert text == "the tooth's right force; the left TMJ's occlusal and retractive forces"


def test_the_comparison_runs_the_sweep_it_repeats(monkeypatch):
    """compare_joints' peaks are the tooth sweep's under each joint model (the spring's
    with zero counts), with the poses behind them; the one-at-a-time design, Sobol' and the
    recruitment are stubbed (they are the other chapters' own analyses)."""
    from jawlab.experiments import joints
    from jawlab.experiments.sweep import sweep
    from jawlab.model.params import default_params

    class Global:
        indices = pd.DataFrame({"parameter": ["p"], "location": ["tooth"],
                                "direction": ["left"], "S1": [0.1], "S1_conf": [0.0],
                                "ST": [0.2], "ST_conf": [0.0]})
        Y = np.zeros((4, 1))
        counts = None

    class Design:
        def table4(self):
            return pd.DataFrame({"parameter": ["p"]})

    monkeypatch.setattr(joints, "oat", lambda *a, **k: Design())
    monkeypatch.setattr(joints.gsa, "run", lambda *a, **k: Global())
    monkeypatch.setattr(joints, "occlusal_recruitment",
                        lambda jaw, **k: pd.DataFrame({"tmj": [jaw.tmj_model]}))
    params = default_params().replace(**{"teeth": {"M1": default_params().get("teeth.M1")}})
    out = joints.compare_joints(params, sobol_n=4, global_executor=object())
    assert out.models == ("spring", "unilateral")
    for model in out.models:
        got = out.peaks[out.peaks.model == model].drop(columns="model").reset_index(drop=True)
        want = sweep(joints.with_joint(params, model), solver="kernel")
        for column in ("patterns_without_equilibrium", "patterns_with_several"):
            if column not in want:
                assert (got[column] == 0).all()
                want[column] = 0
        pd.testing.assert_frame_equal(got[list(want.columns)], want)
        assert {"rotation_deg", "free", "seated_N", "patterns_pulling"} <= set(got.columns)
    assert list(out.recruitment.tmj) == ["spring", "unilateral"]
    assert out.sobol_rows.rows_without_equilibrium.tolist() == [0, 0]
    with pytest.raises(ValueError, match="joint model must be one of"):
        joints.with_joint(params, "hinge")


def test_the_chapters_written_for_it_alone_take_a_joint_model_as_a_rerun_input():
    """`jawlab notebook joints --set tmj.model=...` is accepted (the chapter sets the model
    itself, model by model), and so are `jawlab notebook model`, `peaks`, `sensitivity`
    and `contributions` (they say what a one-sided joint is and leaves out); any other
    notebook, or all, refuses it before a kernel starts."""
    from jawlab.book import notebook_params as nbparams
    from jawlab.errors import ParameterError

    solvers = ("static", "dynamic", "kernel")
    taking = ("contributions", "joints", "model", "peaks", "sensitivity")
    assert nbparams.JOINT_MODEL_NOTEBOOKS == taking
    for name in (*taking, "validation"):
        declared = nbparams.notebook_parameters(ROOT / "notebooks" / f"{name}.ipynb")
        values = nbparams.collect_parameters(declared, [], sets=['tmj.model="unilateral"'])
        if name in taking:
            nbparams.check_values(values, declared, solvers, name)
        else:
            with pytest.raises(ParameterError, match="not yet supported"):
                nbparams.check_values(values, declared, solvers, name)
        with pytest.raises(ParameterError, match="not yet supported"):
            nbparams.check_values(values, declared, solvers, None)


def test_the_pose_behind_each_peak_and_the_seated_peak():
    """pose_table on three made-up equilibria: the free condyle is the one giving exactly no
    force, the peak's pose is that of the pattern giving it, the seated peak leaves out the
    equilibria with a condyle free, and a pattern without equilibrium counts for nothing."""
    from jawlab.experiments.joints import pose_table
    from jawlab.solvers.result import Equilibria

    n = 3
    food = np.array([[0.0, 900.0, 0.0], [0.0, 500.0, 0.0], [np.nan] * 3])
    left = np.array([[0.0, 0.0, 0.0], [1.0, 50.0, 0.0], [np.nan] * 3])  # case 0: left free
    right = np.array([[2.0, 80.0, 0.0], [0.0, -0.0, 0.0], [np.nan] * 3])  # case 1: right free
    rotation = np.array([[0.3, 0.0, 0.0], [0.0, 0.01, 0.0], [np.nan] * 3])
    eq = Equilibria(tooth="M1", solver="kernel", activation=np.zeros((n, 8)), food=food,
                    tmj_left=left, tmj_right=right, qpos=np.zeros((n, 7)),
                    translation=np.zeros((n, 3)), rotation=rotation,
                    equilibrium=np.array([0, 0, 1]))
    table, summary = pose_table(eq)
    occl = table[(table.location == "tooth") & (table.direction == "occlusion")].iloc[0]
    assert occl.free == "left" and occl.rotation_deg == pytest.approx(np.degrees(0.3))
    assert np.isnan(occl.seated_N)  # both cases have a condyle free
    assert summary["equilibria_with_a_free_condyle"] == 2
    assert summary["patterns_pulling"] == 0
    assert np.isnan(summary["largest_rotation_engaged_deg"])
    assert summary["largest_rotation_free_deg"] == pytest.approx(np.degrees(0.3))


def test_a_top_input_is_clear_only_when_the_intervals_part():
    from jawlab.experiments.joints import st_ranking

    rows = []
    for model, (a, b), (ca, cb) in (("spring", (0.5, 0.3), (0.05, 0.05)),
                                    ("unilateral", (0.32, 0.3), (0.05, 0.05))):
        for name, st, conf in (("p", a, ca), ("q", b, cb), ("r", 0.0, 0.0)):
            rows.append({"model": model, "parameter": name, "location": "tooth",
                         "direction": "left", "ST": st, "ST_conf": conf})
    out = st_ranking(pd.DataFrame(rows), ["spring", "unilateral"], k=2).iloc[0]
    assert out.top_spring == ("p", "q") and out.clear_spring
    assert not out.clear_unilateral  # 0.32 - 0.05 < 0.30 + 0.05
    assert out.rho_unilateral == pytest.approx(1.0)


def test_the_peaks_page_refuses_a_tooth_where_no_equilibrium_seats_both_condyles():
    """With every equilibrium at the tooth leaving a condyle free (tmj.normal=[0,0,-1] at
    M1: 78 of 78), the displacement section has nothing to count: one sentence why and what
    to try, where it failed on an empty maximum ('Encountered all NA values')."""
    from jawlab.book.chapters import peaks as chapter

    with pytest.raises(ValueError, match=r"no equilibrium with the food at M1 keeps both "
                                         r"condyles.*78 of 78.*-p tooth.*tmj.normal"):
        chapter.free_numbers(equilibria=78, free_patterns=78, free_travel_mm=40.0,
                             free_rotation_deg=30.0, tooth="M1")
    words = chapter.free_numbers(equilibria=78, free_patterns=77, free_travel_mm=40.0,
                                 free_rotation_deg=30.0, tooth="M1")
    assert "77 of the 78 patterns with an equilibrium" in words["disp_free_note"]
