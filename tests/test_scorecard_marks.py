"""The scorecard's two marks per item (numbers and statement) and the compressive reading of
the contralateral-joint statement, on synthetic inputs: each mark must be able to fail on
its own, and the compressive reading must read +y of the condyle-on-skull force."""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
import pytest

from jawlab.model.patterns import ACTUATORS
from jawlab.paper import scorecard as rr
from jawlab.paper.readings import COMPRESSIVE, balancing_larger_cases
from jawlab.solvers.peaks import peak_table
from jawlab.solvers.result import Equilibria


def _check(item: str, holds: bool, basis: str, name: str = "") -> rr.Check:
    return rr.Check(item, f"claim {name}", "rule", holds, "evidence", short=name or item,
                    basis=basis)


def _card(extra: dict[str, list[rr.Check]]) -> pd.DataFrame:
    """A scorecard of one passing statement check per item, except the items in ``extra``."""
    checks = []
    for item in rr.ITEMS:
        checks += extra.get(item, [_check(item, True, "statement")])
    return rr.scorecard(checks).set_index("item")


def test_numbers_match_but_the_statement_fails():
    card = _card({"Fig. 2": [_check("Fig. 2", True, "numbers", "M1"),
                             _check("Fig. 2", True, "numbers", "M1 other"),
                             _check("Fig. 2", False, "statement", "every tooth")]})
    row = card.loc["Fig. 2"]
    assert (row.numbers_mark, row.statement_mark, row["mark"]) == (
        "reproduced", "not reproduced", "partly")
    assert (row.numbers_checks, row.numbers_hold, row.statement_checks, row.statement_hold) == (
        2, 2, 1, 0)
    assert row.not_holding == "every tooth"


def test_statement_borne_out_but_the_numbers_fail():
    card = _card({"Fig. 3": [_check("Fig. 3", False, "numbers", "M1"),
                             _check("Fig. 3", True, "statement", "a"),
                             _check("Fig. 3", True, "statement", "b")]})
    row = card.loc["Fig. 3"]
    assert (row.numbers_mark, row.statement_mark, row["mark"]) == (
        "not reproduced", "reproduced", "partly")


def test_no_printed_numbers_is_not_applicable_not_a_pass():
    card = _card({"Fig. 5": [_check("Fig. 5", False, "statement")],
                  "Table 1": [_check("Table 1", True, "numbers")]})
    assert card.at["Fig. 5", "numbers_mark"] == rr.NOT_APPLICABLE
    assert card.at["Fig. 5", "mark"] == "not reproduced"  # n/a does not lift it
    assert card.at["Table 1", "statement_mark"] == rr.NOT_APPLICABLE
    assert card.at["Table 1", "mark"] == "reproduced"
    counts = rr.mark_counts(card.reset_index(), "numbers_mark")
    assert counts["n_a"] == len(rr.ITEMS) - 1 and counts["reproduced"] == 1
    assert sum(counts.values()) == len(rr.ITEMS)
    assert "n_a" not in rr.mark_counts(card.reset_index())
    # The overall columns are the ones a rerun's side-by-side table reads ("...mark").
    assert [c for c in card.columns if c.endswith("mark")] == [
        "numbers_mark", "statement_mark", "mark"]


def test_overall_mark_is_the_mark_of_all_tests_together():
    for numbers, statements in itertools.product(
            [(), (True,), (False,), (True, False)], repeat=2):
        if not numbers and not statements:
            continue
        got = rr.overall_mark(rr.basis_mark(numbers), rr.basis_mark(statements))
        assert got == rr.mark([*numbers, *statements]), (numbers, statements)
    with pytest.raises(ValueError):
        rr.overall_mark(rr.NOT_APPLICABLE, rr.NOT_APPLICABLE)
    with pytest.raises(ValueError):
        rr.overall_mark("fine", rr.NOT_APPLICABLE)


def test_a_check_names_its_basis():
    with pytest.raises(ValueError):
        rr.Check("Fig. 2", "c", "r", True, "e", basis="vibes")
    frame = rr.checks_frame([_check("Fig. 2", True, "numbers")], with_basis=True)
    assert frame["basis"].tolist() == ["numbers"]
    assert "basis" not in rr.checks_frame([_check("Fig. 2", True, "numbers")])


def test_table4_and_m1_checks_are_numbers_and_statements_are_statements():
    printed = pd.DataFrame({"parameter": "best_estimate", "location": "tooth",
                            "direction": ["occlusion"], "min_N": [100.0], "max_N": [100.0]})
    peaks = pd.DataFrame({"tooth": ["M1"], "location": ["tooth"], "direction": ["occlusion"],
                          "force_N": [100.2], "pattern": ["all"]})
    check = rr.m1_check(peaks, "tooth", printed, "Fig. 2")
    assert check.basis == "numbers" and check.holds
    assert not rr.m1_check(peaks.assign(force_N=102.0), "tooth", printed, "Fig. 2").holds


# ------------------------------------------------------------------ the compressive reading
def _equilibria(tooth: str, left: list[list[float]], right: list[list[float]]) -> Equilibria:
    """Hand-made forces of the two condyles on the skull (N, x left, y up, z anterior), one
    row per activation pattern."""
    n = len(left)
    activation = np.zeros((n, len(ACTUATORS)))
    for k in range(n):
        activation[k, k % len(ACTUATORS)] = 1.0
    zeros = np.zeros((n, 3))
    return Equilibria(tooth, "static", activation, food=np.ones((n, 3)),
                      tmj_left=np.array(left, float), tmj_right=np.array(right, float),
                      qpos=np.zeros((n, 7)), translation=zeros, rotation=zeros)


def _by_short(checks):
    return {c.short: c for c in checks}


def test_compressive_reading_holds_where_all_directions_fail():
    # At each tooth the balancing (right) condyle presses up harder (+y), but the working
    # (left) one carries the larger shear in every other direction.
    eqs = [_equilibria(t, left=[[40, 100, 30], [-40, 90, -30]],
                       right=[[10, 200, 5], [-10, 180, -5]]) for t in ("I1", "M1")]
    peaks = peak_table(eqs)
    assert balancing_larger_cases(peaks, (COMPRESSIVE,)) == (2, 2)
    assert balancing_larger_cases(peaks) == (2, 10)
    got = _by_short(rr.contralateral_checks(peaks))
    assert got["contralateral joint higher (compression)"].holds
    assert not got["contralateral joint higher (all directions)"].holds
    assert {c.item for c in got.values()} == {"Figs 3–4"}
    assert {c.basis for c in got.values()} == {"statement"}


def test_compressive_reading_reads_the_upward_component_only():
    # The right condyle's force is large but downward (the joint pulled apart, not pressed):
    # it is not compression, so the compressive reading fails while the others hold.
    eqs = [_equilibria(t, left=[[5, 50, 5], [-5, 40, -5]],
                       right=[[60, -300, 60], [-60, -250, -60]]) for t in ("I1", "M1")]
    peaks = peak_table(eqs)
    assert balancing_larger_cases(peaks, (COMPRESSIVE,)) == (0, 2)
    got = _by_short(rr.contralateral_checks(peaks))
    assert not got["contralateral joint higher (compression)"].holds
    assert "working side larger at I1, M1" in got["contralateral joint higher (compression)"
                                                    ].evidence
    assert not got["contralateral joint higher (all directions)"].holds  # 8 of 10 < 90 %


def test_almost_all_allows_no_exception_in_eight_teeth():
    teeth = ["I1", "I2", "C1", "P3", "P4", "M1", "M2", "M3"]
    eqs = [_equilibria(t, left=[[0, 100, 0]], right=[[0, 90 if t == "M3" else 150, 0]])
           for t in teeth]
    got = _by_short(rr.contralateral_checks(peak_table(eqs)))
    check = got["contralateral joint higher (compression)"]
    assert not check.holds and "7 of 8" in check.evidence  # 88 % < 90 %


# ------------------------------------------------------------------ the page's words
def test_compared_words():
    assert rr.compared_words(100.0, 80.0) == "about as much as"
    assert rr.compared_words(300.0, 80.0) == "more than"
    assert rr.compared_words(10.0, 80.0) == "less than"
    assert rr.compared_words(0.0, 0.0) == "as much as"
    assert rr.compared_words(5.0, 0.0) == "more than"
