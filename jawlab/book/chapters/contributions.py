"""The verdict words of the contributions page (``notebooks/contributions.ipynb``: the
muscles' contributions of the paper's Figs 5-6).
"""

from __future__ import annotations

from typing import Any

from jawlab.book.chapters.joints import one_sided_note
from jawlab.book.pages import Prose
from jawlab.book.prose import agrees
from jawlab.model.patterns import N_PATTERNS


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
    out["hold_verb"] = agrees(n_hold, "holds", "hold")
    return out


def joint_numbers(*, models, model: str) -> dict[str, Any]:
    """What the contributions page says of its joint model, by glue name: ``joint_note``,
    nothing for the paper's spring (every pattern has an equilibrium: the balanced design
    of all on/off patterns) and, for a one-sided joint, how many of the patterns have no equilibrium and
    are left out of every regression (``regressed``: the patterns regressed over; from the
    ``patterns`` column ``models`` then has), and what that does to a contribution's
    meaning."""
    if model == "spring":
        return {"joint_note": Prose(""), "regressed": N_PATTERNS,
                "regressed_words": f"all {N_PATTERNS} patterns", "c2_note": Prose("")}
    regressed = int(models.patterns.iloc[0])
    if not (models.patterns == regressed).all():  # one solve per tooth: one set of patterns
        raise ValueError("the regressions of one tooth were fitted over different patterns")
    detail = (f"The design is then no longer the balanced one of all {N_PATTERNS} patterns, so "
              "a contribution is the regression's estimate of what switching the muscle on "
              "adds, no longer exactly the average change over the patterns.")
    note = one_sided_note(model, cases=f"the {N_PATTERNS} patterns", none=N_PATTERNS - regressed,
                          several=int(models.patterns_with_several.iloc[0]),
                          left_out=f"left out of every regression below, which are over the "
                                   f"other {regressed}", detail=detail)
    return {"joint_note": note, "regressed": regressed,
            "regressed_words": f"the {regressed} patterns with an equilibrium",
            "c2_note": Prose(" Under this rerun's one-sided joint the intercept is the fit's value "
                       "with every muscle off, not an equilibrium of gravity alone, which that "
                       "pattern need not have; the last two columns count the patterns "
                       "regressed over and those of them with several equilibria.")}
