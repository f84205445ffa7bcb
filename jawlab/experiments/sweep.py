"""The tooth sweep: peaks at every tooth for the tooth and both TMJs (the paper's Figs 2-4)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from jawlab.experiments.cases import CaseResults, solve_cases
from jawlab.model.params import JawParams
from jawlab.solvers.peaks import peak_table
from jawlab.solvers.registry import DEFAULT_SOLVER

if TYPE_CHECKING:
    from jawlab.experiments.execute import Executor


def sweep(params: JawParams, *, solver: str = DEFAULT_SOLVER, executor: Executor | None = None,
          store_root=None,
          teeth: Sequence[str] | None = None) -> pd.DataFrame:
    """Peaks at every tooth for the tooth and both TMJs (Figs 2-4), one row per
    tooth x location x direction with the producing pattern."""
    teeth = list(params.teeth if teeth is None else teeth)
    res = solve_cases([(params, t) for t in teeth], solver=solver, executor=executor,
                      store_root=store_root, kind="sweep", chunk_cases=1, desc="tooth sweep")
    return peak_table(res.equilibria(i, solver) for i in range(len(teeth)))


def sweep_forces(params: JawParams, *, solver: str = DEFAULT_SOLVER,
                 executor: Executor | None = None,
                 store_root=None) -> CaseResults:
    """The raw forces of every tooth x pattern behind :func:`sweep` (the same cases, read
    from the same entry of the results store)."""
    teeth = list(params.teeth)
    return solve_cases([(params, t) for t in teeth], solver=solver, executor=executor,
                       store_root=store_root, kind="sweep", chunk_cases=1, desc="tooth sweep")


def total_tmj_load(results: CaseResults) -> pd.DataFrame:
    """Per tooth, over the 256 patterns: the largest sum of the two joints' occlusal
    (compressive) components in the same pattern, and the largest sum of the two joints'
    force magnitudes (N)."""
    rows = []
    for i, (_, tooth) in enumerate(results.cases):
        left, right = results.tmj_left[i], results.tmj_right[i]
        rows.append({"tooth": tooth, "occlusal_sum_N": float((left[:, 1] + right[:, 1]).max()),
                     "magnitude_sum_N": float((np.linalg.norm(left, axis=1)
                                               + np.linalg.norm(right, axis=1)).max())})
    return pd.DataFrame(rows)
