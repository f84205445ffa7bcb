"""Regression tests: today's verdicts on the paper's statements, pinned in one place.

Each test here states what jawlab currently concludes about a claim of the paper (holds or
not, an item's marks: overall, on numbers and on statements).  They can fail for two reasons: a bug, or a real change in the
results (new physics, new rules); in the second case update the pinned verdict together with
the book's prose and say so in the closing note.  The rules themselves (that they turn when
the numbers do) are tested in tests/test_book.py.
"""

from __future__ import annotations

import pytest

from jawlab import experiments
from jawlab.experiments import stiffness as stiff
from jawlab.experiments.execute import LocalExecutor
from jawlab.model.drawing import jaw_drawing
from jawlab.model.inputs import paper_groups
from jawlab.model.params import default_params
from jawlab.paper import published
from jawlab.paper import scorecard as rr

# Verdicts on numbers MuJoCo computes; the interpreter's version changes neither.
pytestmark = pytest.mark.once


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    store = tmp_path_factory.mktemp("store")
    ex = LocalExecutor(quiet=True)
    params = default_params()
    peaks = experiments.sweep(params, executor=ex, store_root=store)
    loads = experiments.total_tmj_load(experiments.sweep_forces(params, executor=ex,
                                                                store_root=store))
    table, _ = experiments.contributions(params, executor=ex, store_root=store)
    oat = experiments.oat(params, executor=ex, store_root=store).table4()
    demo = experiments.stiffness_demo(params, factors=(0.25, 1.0, 4.0), executor=ex,
                                      store_root=store)
    return params, peaks, loads, table, oat, demo


def _by_short(checks):
    return {c.short or c.claim: c.holds for c in checks}


def test_todays_verdicts_on_figs_2_to_4(results):
    params, peaks, *_ = results
    teeth = rr.teeth_front_to_back(params)
    got = _by_short(rr.fig2_checks(peaks, teeth) + rr.fig34_checks(peaks, teeth))
    assert got == {
        "occlusal ≈ 3 × shearing": True, "forces rise posteriorly": True,
        "distal teeth: right > left": True,
        # Retraction exceeds protrusion at I1, I2 and C1.
        "protrusion > retraction at every tooth": False,
        # 24 of 40 cases: the retractive and rightward peaks are larger on the working side.
        "contralateral joint higher (all directions)": False,
        # The compressive (occlusal, +y) component: larger on the balancing side at all 8 teeth.
        "contralateral joint higher (compression)": True,
        "left joint varies little (occlusal)": False,
        "left joint varies little (protrusive)": True,
        "left joint varies little (retractive)": False,
        "left joint varies little (to the left)": False,
        "left joint varies little (to the right)": True,
        "right joint varies little (occlusal)": True,
        "right joint varies little (protrusive)": True,
        "right joint varies little (retractive)": True,
        "right joint varies little (to the left)": False,
        "right joint varies little (to the right)": True,
    }


def test_todays_scorecard(results):
    params, peaks, _, table, oat, _ = results
    printed = published.table4()
    checks = rr.paper_checks(params, peaks=peaks, drawing=jaw_drawing(params, "M1"),
                             groups=paper_groups(), table4=oat, printed=printed,
                             contributions=table)
    card = rr.scorecard(checks).set_index("item")
    assert card["mark"].to_dict() == {
        "Table 1": "reproduced", "Table 2": "reproduced", "Table 3": "reproduced",
        "Table 4": "partly",  # the food-stiffness row
        "Fig. 1": "reproduced", "Fig. 2": "partly", "Fig. 3": "partly", "Fig. 4": "partly",
        # Partly since the compressive reading was added beside the all-directions one
        # (it was "not reproduced" on the all-directions reading alone).
        "Figs 3–4": "partly", "Fig. 5": "reproduced", "Fig. 6": "partly",
    }
    # The two marks (numbers against the printed values; statements over their range), pinned
    # here since they were introduced: the printed M1 values of Figs 2 and 3 are matched, the
    # statements about those figures only partly borne out.
    na = rr.NOT_APPLICABLE
    assert card["numbers_mark"].to_dict() == {
        "Table 1": "reproduced", "Table 2": "reproduced", "Table 3": "reproduced",
        "Table 4": "partly", "Fig. 1": na, "Fig. 2": "reproduced", "Fig. 3": "reproduced",
        "Fig. 4": na, "Figs 3–4": na, "Fig. 5": na, "Fig. 6": na,
    }
    assert card["statement_mark"].to_dict() == {
        "Table 1": na, "Table 2": na, "Table 3": na, "Table 4": na,
        "Fig. 1": "reproduced", "Fig. 2": "partly", "Fig. 3": "partly", "Fig. 4": "partly",
        "Figs 3–4": "partly", "Fig. 5": "reproduced", "Fig. 6": "partly",
    }
    assert card["checks"].sum() == len(checks)


def test_todays_verdicts_on_the_discussion(results):
    _, peaks, loads, _, oat, demo = results
    got = _by_short(rr.discussion_checks(peaks, loads, oat, published.table4(),
                                         stiff.stiffness_ranges(demo)))
    assert got == {
        "M1 occlusal force": True, "working side about half": True,
        "total joint load highest at incisors (compression)": True,
        "total joint load highest at incisors (magnitude)": False,  # highest at M3
        "retraction sensitive to TMJ stiffness": True,
        "food stiffness harmless": False, "reliability order": True,
    }


# ------------------------------------------------------------------ beyond the paper
def test_todays_verdicts_on_graded_activation_and_recruitment():
    """The recruitment chapter's conclusions (notebooks/recruitment.ipynb), by the kernel:
    the on/off maxima are the maxima to within 1 %; a straight bite is out of reach at M3,
    where every muscle pushes the tooth forward, but not at M1; every free-shear bite is
    found; at M1 the straight least-squares bite's working/balancing ratio is the paper's
    "about half", the min/max one's is not."""
    from jawlab.experiments import optimize

    params = default_params()
    maxforce = optimize.max_forces_teeth(params, solver="kernel")
    assert (maxforce.gap_N < 0.01 * maxforce.vertex_N.abs()).all()
    levels = optimize.occlusal_recruitment(params, ["M1", "M3"], fractions=[0.5],
                                           solver="kernel", maxforce=maxforce)
    reached = levels.set_index(["tooth", "bite", "criterion"]).reached
    assert not reached[("M3", "straight", "sumsq")] and reached[("M1", "straight", "sumsq")]
    assert levels[levels.bite == "free_shear"].reached.all()
    pulls = optimize.muscle_pulls(params, ["M3"], solver="kernel")
    assert (pulls[pulls.actuator != optimize.REST].food_z_N > 0).all()
    ratio = levels.set_index(["tooth", "bite", "criterion"]).working_over_balancing
    lo, hi = rr.HALF_BAND
    assert lo <= ratio[("M1", "straight", "sumsq")] <= hi
    assert not lo <= ratio[("M1", "straight", "minmax")] <= hi
