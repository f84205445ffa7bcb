"""How the paper's figures read a peak table (:func:`jawlab.solvers.peaks.peak_table`):
one location per figure, a row per tooth, the working (left) and balancing (right)
joints side by side.  Shared by the computed checks and the pages."""

from __future__ import annotations

from collections.abc import Sequence

import pandas as pd

from jawlab.model.names import DIRECTION_ORDER

#: The joint's compressive component: the condyle pressing up on the skull (+y of the
#: condyle-on-skull force, the "occlusion" direction of a TMJ peak), the usual meaning of
#: a joint reaction force and what Hylander measured.
COMPRESSIVE = "occlusion"


def peak_pivot(peaks: pd.DataFrame, location: str, teeth: Sequence[str]) -> pd.DataFrame:
    """Peak forces (N) at one location: a row per tooth (in ``teeth`` order), a column per
    direction (occlusion, protrusion, retraction, left, right)."""
    sub = peaks[peaks["location"] == location]
    wide = sub.pivot(index="tooth", columns="direction", values="force_N")
    wide = wide.reindex(index=[t for t in teeth if t in wide.index], columns=list(DIRECTION_ORDER))
    wide.columns.name = None
    return wide.reset_index()


def peak_value(peaks: pd.DataFrame, tooth: str, location: str, direction: str) -> float:
    """One peak force (N) from a :func:`jawlab.solvers.peaks.peak_table`."""
    row = peaks[(peaks["tooth"] == tooth) & (peaks["location"] == location)
                & (peaks["direction"] == direction)]
    if len(row) != 1:
        raise KeyError(f"no peak for tooth={tooth} location={location} direction={direction}")
    return float(row["force_N"].iloc[0])


def tmj_sides(peaks: pd.DataFrame) -> pd.DataFrame:
    """Per tooth and direction: the left (working) and right (balancing) TMJ peaks, their
    ratio left/right, and whether the balancing side is the larger."""
    tmj = peaks[peaks["location"].isin(["tmj_left", "tmj_right"])]
    wide = tmj.pivot_table(index=["tooth", "direction"], columns="location", values="force_N")
    wide = wide.reset_index()
    wide.columns.name = None
    wide["working_over_balancing"] = wide["tmj_left"] / wide["tmj_right"]
    wide["balancing_larger"] = wide["tmj_right"] > wide["tmj_left"]
    return wide


def balancing_larger_cases(peaks: pd.DataFrame, directions: Sequence[str] | None = None
                           ) -> tuple[int, int]:
    """(cases where the right, balancing-side TMJ peak exceeds the left one, cases): one
    case per tooth and direction, over ``directions`` (all five if ``None``)."""
    sides = tmj_sides(peaks)
    if directions is not None:
        sides = sides[sides["direction"].isin(list(directions))]
    return int(sides["balancing_larger"].sum()), len(sides)
