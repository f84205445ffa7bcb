"""Words for the glued prose: lists, counts, verbs that agree with them, and comparisons.

Every chapter's numbers module (:mod:`jawlab.book.chapters`) and the sensitivity tables
build their sentences from these, so that "1 cell passes" and "3 cells pass" are worded
the same way on every page.  Nothing here reads a result: each takes plain values.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np


def and_list(items: Sequence[str]) -> str:
    """``[a, b, c]`` -> ``a, b and c``; ``[]`` -> ``none``."""
    items = list(items)
    if not items:
        return "none"
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def counted(n: int, noun: str, plural: str | None = None, *, zero: str = "no") -> str:
    """``(1, "cell")`` -> ``1 cell``, ``(3, "cell")`` -> ``3 cells``, ``(0, "cell")`` ->
    ``no cells`` (``zero``: the word for none; ``plural``: where it is not ``noun + "s"``)."""
    word = noun if n == 1 else (plural or noun + "s")
    return f"{zero if n == 0 else f'{n:,d}'} {word}"


def agrees(n: int, singular: str, plural: str) -> str:
    """The word that agrees with a count: ``(1, "passes", "pass")`` -> ``passes``."""
    return singular if n == 1 else plural


def percent_list(fractions: Sequence[float]) -> str:
    """``[0.25, 0.5, 0.75]`` -> ``25, 50 and 75 %``."""
    return and_list([f"{100 * f:.0f}" for f in fractions]) + " %"


def tooth_runs(teeth: Sequence[str], values: Sequence[Any]) -> list[tuple[Any, list[str]]]:
    """Consecutive teeth sharing a value: ``(value, [teeth])`` in arcade order."""
    runs: list[tuple[Any, list[str]]] = []
    for t, v in zip(teeth, values, strict=True):
        if runs and runs[-1][0] == v:
            runs[-1][1].append(t)
        else:
            runs.append((v, [t]))
    return runs


def teeth_phrase(group: Sequence[str], every: Sequence[str]) -> str:
    """``[I1, I2, C1]`` -> ``from I1 to C1``; ``[M3]`` -> ``at M3``; all -> ``at every tooth``."""
    group = list(group)
    if group == list(every):
        return "at every tooth"
    if len(group) == 1:
        return f"at {group[0]}"
    if len(group) == 2:
        return f"at {group[0]} and {group[1]}"
    return f"from {group[0]} to {group[-1]}"


def stiffer_word(k: float, than: float) -> str:
    """``stiffer``, ``softer`` or ``as stiff`` (``k`` against ``than``, N/m)."""
    if np.isclose(k, than, rtol=1e-9):
        return "as stiff"
    return "stiffer" if k > than else "softer"


#: Two sizes within this share of each other are "as much as" one another ...
AS_MUCH_SHARE = 0.05
#: ... and a smaller one down to this share of the larger is "nearly as much as" it.
NEARLY_AS_MUCH_SHARE = 0.8


def as_much_phrase(a: float, b: float) -> str:
    """How ``a`` compares with ``b`` in words: "as much as" within
    :data:`AS_MUCH_SHARE`, "nearly as much as" down to :data:`NEARLY_AS_MUCH_SHARE` of
    ``b``, else "more than" / "less than"."""
    if abs(a - b) <= AS_MUCH_SHARE * abs(b):
        return "as much as"
    if NEARLY_AS_MUCH_SHARE * b <= a < b:
        return "nearly as much as"
    return "more than" if a > b else "less than"


#: Two positive sizes within this factor of each other are "comparable".
COMPARABLE_FACTOR = 2.0


def size_phrase(a: float, b: float) -> str:
    """``a`` beside ``b`` in words: within a factor of :data:`COMPARABLE_FACTOR`
    "comparable to", else "small beside" / "large beside"."""
    if b <= 0 or a <= 0:
        return "comparable to" if a == b else ("small beside" if a < b else "large beside")
    ratio = a / b
    return ("comparable to" if 1 / COMPARABLE_FACTOR <= ratio <= COMPARABLE_FACTOR
            else ("small beside" if ratio < 1 / COMPARABLE_FACTOR else "large beside"))
