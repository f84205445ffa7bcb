"""Does only the ratio of the two stiffnesses matter?  The TMJ stiffness, the food
stiffness or both scaled by the paper's factors, and what that does to the peaks
(the discussion's demonstration)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from jawlab.experiments.sweep import sweep
from jawlab.model.inputs import paper_groups
from jawlab.model.names import STIFFNESS_CASES
from jawlab.model.params import JawParams
from jawlab.solvers.peaks import COUNT_COLUMNS
from jawlab.solvers.registry import DEFAULT_SOLVER

if TYPE_CHECKING:
    from jawlab.experiments.execute import Executor


def stiffness_factors() -> tuple[float, ...]:
    """The paper's stiffness levels relative to their best estimate (the middle level):
    the same factors for the TMJ and the food (checked)."""
    levels = {g.name: g.levels for g in paper_groups() if g.kind == "stiffness"}
    out = {}
    for name, lv in levels.items():
        lv = np.asarray(lv, dtype=float)
        out[name] = tuple(float(v) for v in lv / lv[len(lv) // 2])
    first = next(iter(out.values()))
    if any(not np.allclose(v, first) for v in out.values()):
        raise ValueError("the TMJ and food stiffness levels are not the same factors")
    return first




def stiffness_demo(params: JawParams, tooth: str = "M1", *, factors: Sequence[float] | None = None,
                   solver: str = DEFAULT_SOLVER, executor: Executor | None = None, store_root=None,
                   skip_unsolvable: bool = False) -> pd.DataFrame:
    """Peak forces with the food at ``tooth`` when the TMJ stiffness, the food stiffness or
    both are multiplied by each factor (default :func:`stiffness_factors`).

    One row per case, factor, location and direction: ``tmj_stiffness``,
    ``food_stiffness`` (N/m), ``force_N`` and ``change_N`` from the unscaled model.
    Each model is one :func:`jawlab.experiments.sweep.sweep` (cached in the results store).

    Under a joint model other than the paper's spring (``tmj.model``), each model's peaks are
    over the patterns that have an equilibrium, and the rows carry
    :data:`~jawlab.solvers.peaks.COUNT_COLUMNS`: how many of the patterns have none (left
    out) and how many several, for that scaled model.

    ``skip_unsolvable``: leave out a scaled model that no solver can bring to equilibrium
    inside the validity domain (a joint made so lax that a condyle leaves its fossa, say)
    instead of raising; the frame's ``attrs["unsolvable"]`` lists ``(case, factor, why)``
    of each.  The unscaled model is never left out.
    """
    from jawlab.errors import NotSolvableError

    factors = tuple(stiffness_factors() if factors is None else factors)
    if 1.0 not in factors:
        factors = (*factors, 1.0)
    frames = []
    unsolvable: list[tuple[str, float, str]] = []
    for case in STIFFNESS_CASES:
        for f in factors:
            k_tmj = params.tmj_stiffness * (f if case in ("tmj", "both") else 1.0)
            k_food = params.food_stiffness * (f if case in ("food", "both") else 1.0)
            model = params.replace(**{"tmj.stiffness": k_tmj, "food.stiffness": k_food})
            try:
                peaks = sweep(model, solver=solver, executor=executor, store_root=store_root,
                              teeth=[tooth])
            except NotSolvableError as exc:
                if not skip_unsolvable or f == 1.0:
                    raise
                unsolvable.append((case, float(f), str(exc)))
                continue
            frames.append(peaks.drop(columns=["tooth", "pattern"]).assign(
                case=case, factor=float(f), tmj_stiffness=k_tmj, food_stiffness=k_food))
    out = pd.concat(frames, ignore_index=True)
    base = out[out.factor == 1.0].drop_duplicates(["location", "direction"]).set_index(
        ["location", "direction"])["force_N"]
    out["change_N"] = out.force_N - base.reindex(
        pd.MultiIndex.from_frame(out[["location", "direction"]])).to_numpy()
    counts = [c for c in COUNT_COLUMNS if c in out]  # the spring's solvers: none
    out = out[["case", "factor", "tmj_stiffness", "food_stiffness", "location", "direction",
               "force_N", "change_N", *counts]]
    out.attrs["unsolvable"] = unsolvable
    return out


def stiffness_effects(demo: pd.DataFrame) -> pd.DataFrame:
    """Per case and factor (other than 1): the largest |change| (N) over the five directions
    at the tooth and at each TMJ."""
    sub = demo[demo.factor != 1.0].assign(abs_change=lambda d: d.change_N.abs())
    out = sub.pivot_table(index=["case", "factor"], columns="location", values="abs_change",
                          aggfunc="max")
    out = out.reindex(columns=["tooth", "tmj_left", "tmj_right"]).reset_index()
    out.columns.name = None
    out["case"] = pd.Categorical(out.case, list(STIFFNESS_CASES))
    return out.sort_values(["case", "factor"]).assign(case=lambda d: d.case.astype(str)
                                                     ).reset_index(drop=True)


def stiffness_ranges(demo: pd.DataFrame) -> pd.DataFrame:
    """Per case, location and direction: the range (max − min, N) of the peak over the
    factors."""
    g = demo.groupby(["case", "location", "direction"], sort=False)["force_N"]
    return (g.max() - g.min()).rename("range_N").reset_index()


def largest_change(demo: pd.DataFrame, case: str, locations: str | Sequence[str],
                   factor: float | None = None) -> float:
    """The largest |change| (N) of any peak at ``locations`` for one case of
    :func:`stiffness_demo`, at one ``factor`` or over all of them."""
    locations = [locations] if isinstance(locations, str) else list(locations)
    sub = demo[(demo.case == case) & demo.location.isin(locations)]
    if factor is not None:
        sub = sub[np.isclose(sub.factor, factor)]
    if sub.empty:
        raise KeyError(f"no results for case={case} locations={locations} factor={factor}")
    return float(sub.change_N.abs().max())


def largest_range(demo: pd.DataFrame, case: str, locations: str | Sequence[str]) -> float:
    """The largest range (N) over the factors of any peak at ``locations`` for one case."""
    locations = [locations] if isinstance(locations, str) else list(locations)
    r = stiffness_ranges(demo)
    return float(r[(r.case == case) & r.location.isin(locations)].range_N.max())


def ratio_difference(demo: pd.DataFrame) -> dict[str, float]:
    """Largest |peak with TMJ × f − peak with food × 1/f| (N), per location: if only the
    ratio of the stiffnesses mattered, these would be equal."""
    tmj = demo[demo.case == "tmj"].set_index(["factor", "location", "direction"]).force_N
    food = demo[demo.case == "food"].set_index(["factor", "location", "direction"]).force_N
    out: dict[str, float] = {}
    for (f, loc, d), v in tmj.items():
        key = (1.0 / f, loc, d)
        if f != 1.0 and key in food.index:
            out[loc] = max(out.get(loc, 0.0), abs(float(v) - float(food[key])))
    return out
