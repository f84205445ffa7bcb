"""The shipped uncertain inputs by name, for both sensitivity chapters' tables and prose.

One-at-a-time (:mod:`jawlab.book.oat_tables`) and global (:mod:`jawlab.book.global_tables`)
label, group and look up the same inputs of :mod:`jawlab.model.inputs`; they read them here,
once per process.
"""

from __future__ import annotations

import functools

from jawlab.model.inputs import Factor, Group, all_factors, input_groups, paper_groups
from jawlab.model.params import JawParams

#: The paper's Table 4 rows (the shipped ranges file), and their two kinds.
LANDMARKS = tuple(g.name for g in paper_groups() if g.kind == "landmark")
STIFFNESSES = tuple(g.name for g in paper_groups() if g.kind == "stiffness")


@functools.cache
def factors() -> dict[str, Factor]:
    """The shipped inputs by name (read once: labels are looked up per table row)."""
    return {f.name: f for f in all_factors(input_groups())}


@functools.cache
def groups() -> dict[str, Group]:
    """The shipped input groups (Table 4 rows and beyond) by name."""
    return {g.name: g for g in input_groups()}


def strength_inputs() -> set[str]:
    """The names of the muscle-strength inputs (a factor on each muscle's Table 1 force)."""
    return {f.name for f in factors().values() if f.kind == "muscle_strength"}


def oat_levels(name: str) -> tuple:
    """The one-at-a-time levels of the input group ``name`` (values or landmark offsets)."""
    return groups()[name].levels


def input_group(name: str) -> str:
    """The Table 4 row a global input belongs to: ``masseter_origin_z`` -> ``masseter_origin``."""
    try:
        return factors()[name].group
    except KeyError:
        raise KeyError(f"not a global-sensitivity input: {name!r}") from None


def input_label(name: str) -> str:
    """``masseter_origin_z`` -> ``Masseter origin z``; ``tmj_stiffness`` -> ``TMJ stiffness``."""
    return factors()[name].label


def stiffness_value(params: JawParams, name: str) -> float:
    """The best estimate (N/m) of the stiffness input group ``name`` in ``params``."""
    return float(params.get(groups()[name].key))
