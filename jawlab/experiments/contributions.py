"""Muscle contributions by stepwise regression (the paper's Figs 5-6)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from jawlab.errors import NotSettledError
from jawlab.experiments.cases import solve_cases
from jawlab.experiments.regression import contribution_table, stepwise
from jawlab.model.directions import DIRECTIONS, directional
from jawlab.model.params import JawParams
from jawlab.model.patterns import ACTUATORS, activations
from jawlab.solvers.registry import DEFAULT_SOLVER
from jawlab.solvers.result import EQ_SEVERAL

if TYPE_CHECKING:
    from jawlab.experiments.execute import Executor

#: The stepwise rule's p-values: enter below P_ENTER, leave above P_REMOVE.
P_ENTER = 0.05
P_REMOVE = 0.10


def contributions(params: JawParams, *, tooth: str = "M1", solver: str = DEFAULT_SOLVER,
                  executor: Executor | None = None, store_root=None,
                  locations: Sequence[str] = ("tooth", "tmj_left"),
                  p_enter: float = P_ENTER, p_remove: float = P_REMOVE
                  ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Stepwise-regression muscle contributions (Figs 5-6) in all five directions.

    Returns (per-muscle table, per-model table); see :mod:`jawlab.experiments.regression` for the rule.
    Under a joint model other than the spring, the regressions are over the patterns that
    have an equilibrium (no longer the balanced 2^8 design: the patterns left out are those
    whose spring equilibrium pulled a condyle), and the per-model table counts them
    (``patterns``) and those of them with several equilibria, the first used
    (``patterns_with_several``); the spring's tables are as they were.
    """
    tooth = params.bite_point(tooth)
    res = solve_cases([(params, tooth)], solver=solver, executor=executor,
                      store_root=store_root, kind="contributions", chunk_cases=1,
                      desc="muscle contributions")
    eq = res.equilibria(0, solver)
    forces = [params.max_force(a.rsplit("_", 1)[0]) for a in ACTUATORS]
    solved = eq.has_equilibrium
    X = (activations() * np.asarray(forces))[solved]
    if len(X) <= 2 * len(ACTUATORS):  # too few to fit eight slopes and judge them
        raise NotSettledError(
            f"muscle contributions at {eq.tooth} with tmj.model {params.tmj_model!r}: only "
            f"{len(X)} of {len(solved)} patterns have a static equilibrium, too few for the "
            "regressions; try tmj.model=\"spring\"")
    tables, models = [], []
    for location in locations:
        for direction in DIRECTIONS:
            y = directional(eq.force(location)[solved], direction)
            fit = stepwise(y, X, ACTUATORS, p_enter=p_enter, p_remove=p_remove)
            tables.append(contribution_table(fit, forces).assign(location=location,
                                                                 direction=direction))
            models.append((location, direction, float(fit.fit.rsquared),
                           float(fit.fit.rsquared_adj), float(np.sqrt(fit.fit.scale)),
                           len(fit.retained), float(fit.fit.params[0]), " ".join(fit.steps)))
    table = pd.concat(tables, ignore_index=True)
    table = table[["location", "direction", *[c for c in table.columns
                                              if c not in ("location", "direction")]]]
    model_table = pd.DataFrame(models, columns=["location", "direction", "r_squared",
                                                "r_squared_adj", "residual_se_N", "n_retained",
                                                "intercept_N", "steps"])
    if eq.equilibrium is not None:
        model_table["patterns"] = len(X)
        model_table["patterns_with_several"] = int((eq.equilibrium == EQ_SEVERAL).sum())
    return table, model_table
