"""The verdict words of the contributions page (``notebooks/contributions.ipynb``: the
muscles' contributions of the paper's Figs 5-6).
"""

from __future__ import annotations

from typing import Any

from jawlab.book.prose import agrees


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
