"""Phrases of the scorecard page (``notebooks/scorecard.ipynb``)."""

from __future__ import annotations

from collections.abc import Sequence

from jawlab.book.prose import and_list


def paper_items_text(items: Sequence[str]) -> str:
    """The paper's items (``Table 1``, ``Fig. 2``) in a sentence, named as the paper's:
    ``the paper's Tables 1 and 2 and Fig. 2``; ``none`` for no item."""
    tables = [i.split(" ", 1)[1] for i in items if i.startswith("Table ")]
    others = [i for i in items if not i.startswith("Table ")]
    parts = []
    if tables:
        parts.append(("Table " if len(tables) == 1 else "Tables ") + and_list(tables))
    parts += others
    return "the paper's " + and_list(parts) if parts else "none"
