"""The scorecard page rerun under contrasting parameters (tests/rerun_pages.py): every count,
mark and verdict word its prose glues agrees with the page's own tables (tables/scorecard*.csv),
so that no sentence of the page outlives the parameters it was computed with."""

from __future__ import annotations

import re

import pandas as pd
import pytest
from rerun_pages import CONTRASTS, Page, rerun_page

from jawlab.model.names import in_sentence, parameter_label
from jawlab.paper import scorecard as rr

pytestmark = pytest.mark.slow

FIG_KEYS = {"Fig. 2": "fig2", "Fig. 3": "fig3", "Fig. 4": "fig4", "Figs 3–4": "figs34",
            "Fig. 5": "fig5", "Fig. 6": "fig6"}


def _split(text: str) -> list[str]:
    return [] if text == "none" else text.split(", ")


def _items(items: list[str]) -> str:
    """The page's phrase for a list of the paper's items (the page names them as the
    paper's: ``the paper's Tables 1 and 2``)."""
    from jawlab.book.chapters.scorecard import paper_items_text

    return paper_items_text(items)


def check_scorecard_page(page: Page) -> None:
    """The page's glued claims against its tables; raises AssertionError on the first
    disagreement.  (A function, so that it can be tried on any executed scorecard.)"""
    glue = page.glue
    # pandas reads "n/a" as missing by default (the harness reads the CSVs so): put it back.
    card = page.tables["scorecard.csv"].fillna({c: rr.NOT_APPLICABLE for c in (
        "numbers_mark", "statement_mark")})
    tests = page.tables["scorecard-all-tests.csv"]
    where = f"{page.contrast}: "

    # Every glue role in the prose names something the page glued.
    for name in set(re.findall(r"\{glue:text\}`([A-Za-z0-9_]+)", page.markdown)):
        assert name in glue, where + f"{name} is cited but not glued"

    # The counts of marks, overall and on each basis, and of tests.
    assert glue["n_items"] == len(card) == len(rr.ITEMS), where
    for column, prefix in (("mark", "n_"), ("numbers_mark", "n_numbers_"),
                           ("statement_mark", "n_statement_")):
        counts = card[column].value_counts()
        for mark in (*rr.MARKS, *((rr.NOT_APPLICABLE,) if column != "mark" else ())):
            key = prefix + mark.replace(" ", "_").replace("/", "_")
            assert glue[key] == counts.get(mark, 0), where + key
    assert glue["n_tests"] == len(tests) == card["checks"].sum(), where
    assert glue["n_tests_hold"] == int(tests["holds"].sum()) == card["hold"].sum(), where
    for basis in rr.BASES:
        assert glue[f"n_tests_{basis}"] == int((tests["basis"] == basis).sum()) == card[
            f"{basis}_checks"].sum(), where + basis
        na = card.loc[card[f"{basis}_mark"] == rr.NOT_APPLICABLE, "item"].tolist()
        assert glue[f"{basis}_na_items"] == _items(na), where + basis

    # Each item's marks follow from its tests (the rules of jawlab.paper.scorecard).
    by_item = card.set_index("item")
    for item, sub in tests.groupby("item"):
        row = by_item.loc[item]
        assert row["checks"] == len(sub) and row["hold"] == int(sub["holds"].sum()), where + item
        for basis in rr.BASES:
            on = sub.loc[sub["basis"] == basis, "holds"].astype(bool).tolist()
            assert row[f"{basis}_mark"] == rr.basis_mark(on), where + f"{item} {basis}"
        assert row["mark"] == rr.mark(sub["holds"].astype(bool).tolist()), where + item
    for item, key in FIG_KEYS.items():
        row = by_item.loc[item]
        assert glue[f"{key}_mark"] == row["mark"], where + item
        assert glue[f"{key}_numbers_mark"] == row["numbers_mark"], where + item
        assert glue[f"{key}_statement_mark"] == row["statement_mark"], where + item
        assert glue[f"{key}_n"] == row["checks"] and glue[f"{key}_hold"] == row["hold"], where
    split = by_item[(by_item.numbers_mark == rr.MARKS[0])
                    & ~by_item.statement_mark.isin([rr.MARKS[0], rr.NOT_APPLICABLE])]
    assert glue["numbers_not_statements"] == _items(split.index.tolist()), where
    split = by_item[(by_item.statement_mark == rr.MARKS[0])
                    & ~by_item.numbers_mark.isin([rr.MARKS[0], rr.NOT_APPLICABLE])]
    assert glue["statements_not_numbers"] == _items(split.index.tolist()), where

    # The at-a-glance table (the intro's) is the scorecard's marks.
    glance = page.tables["scorecard-glance.csv"].fillna(rr.NOT_APPLICABLE)
    pd.testing.assert_frame_equal(
        glance, card[["item", "shows", "numbers_mark", "statement_mark", "mark"]])

    # The contralateral-joint statement on its two readings: the verdict words are the tests'.
    shorts = tests.set_index("short")
    for reading, (_, _, short) in rr.CONTRALATERAL_READINGS.items():
        key = "contra_" + reading.split()[0]
        holds = bool(shorts.at[short, "holds"])
        assert glue[f"{key}_verdict"] == ("holds" if holds else "does not hold"), where + key
        larger, cases = glue[f"{key}_larger"], glue[f"{key}_cases"]
        assert shorts.at[short, "evidence"].startswith(f"{larger} of {cases} "), where + key
        assert holds == (larger >= rr.ALMOST_ALL * cases), where + key

    # Table 4: the rows that fail, and the food-stiffness row's counts.
    t4 = page.tables["scorecard-table4.csv"]
    failed = t4[t4.within_tolerance < t4.cells].parameter
    assert _split(glue["t4_failed"]) == [in_sentence(parameter_label(p)) for p in failed], where
    food = t4.set_index("parameter").loc["food_stiffness"]
    assert glue["food_within"] == food.within_tolerance and glue["food_cells"] == food.cells
    assert glue["food_vs_tmj"] == rr.compared_words(glue["food_percent"], glue["tmj_percent"])

    # The lists of failed statements in the prose are the tables' failed tests.
    for key, items in (("peaks_failed", ("Fig. 2", "Fig. 3", "Fig. 4", "Figs 3–4")),
                       ("contrib_failed", ("Fig. 5", "Fig. 6"))):
        named = tests["short"].fillna(tests["claim"])
        claims = named[~tests["holds"].astype(bool) & tests["item"].isin(items)]
        assert glue[key] == ("; ".join(claims) if len(claims) else "none"), where + key


@pytest.mark.parametrize("contrast", sorted(CONTRASTS))
def test_the_scorecard_tells_the_truth_under(contrast):
    check_scorecard_page(rerun_page("scorecard", contrast))
