"""The joint model as an input: the same analyses under each TMJ model, side by side.

The paper's joints are zero-rest-length springs (``tmj.model = "spring"``); the one-sided
joint (``"unilateral"``) pushes like the spring and never pulls.  :func:`compare_joints`
runs, for each model, on the same parameters otherwise:

* the tooth sweep (the peaks at every tooth, with each tooth's count of patterns that
  have no equilibrium and of those with several);
* the one-at-a-time design at one tooth (Table 4);
* the muscles' contributions at that tooth (Figs 5-6; under the one-sided joint, the
  regressions are over the patterns that have an equilibrium);
* Sobol' first-order and total indices at that tooth (the paper's inputs);
* least-effort recruitment of occlusal bites at every tooth (the joints' loads, working
  over balancing side).

Every piece is the analysis the other chapters run, through the compiled kernel (the
only solver the global analyses have); the results store keeps each, so a rerun reads
them.  Only the joint model changes between the columns: ``params``' own ``tmj.model``
is replaced.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from jawlab.experiments import global_sensitivity as gsa
from jawlab.experiments.contributions import contributions
from jawlab.experiments.execute import Executor
from jawlab.experiments.oat import oat
from jawlab.experiments.optimize import occlusal_recruitment
from jawlab.experiments.sweep import sweep_forces
from jawlab.model.directions import DIRECTIONS, LOCATIONS, directional
from jawlab.model.params import TMJ_MODELS, JawParams
from jawlab.solvers.checks import MAX_DISPLACEMENT, MAX_ROTATION
from jawlab.solvers.peaks import peak_index, peak_table
from jawlab.solvers.result import Equilibria, free_condyles_mask

#: The default solver of the sweep, the design and the recruitment; the global analyses
#: take the joint models only through the compiled kernel.
SOLVER = "kernel"
#: Bite forces recruited, as fractions of the tooth's largest occlusal force.
RECRUITED_FRACTIONS = (0.25, 0.5, 0.75)


@dataclass(frozen=True)
class JointComparison:
    """The analyses of :func:`compare_joints`, each a long table with a ``model`` column.

    ``peaks``: :func:`~jawlab.experiments.sweep.sweep`'s columns (N), the counts of
    patterns without equilibrium and with several (0 for the spring, whose solver returns
    one a pattern), and :func:`pose_table`'s columns (the pose behind each peak, and per
    tooth the patterns that pull, the equilibria with a free condyle and the largest
    rotations);
    ``table4``: :meth:`~jawlab.experiments.oat.OATResult.table4`'s at ``tooth``;
    ``contributions``: :func:`~jawlab.experiments.contributions.contributions`' per-muscle
    table at ``tooth``;
    ``sobol``: :attr:`~jawlab.experiments.global_sensitivity.GlobalResult.indices`
    (S1, ST and their intervals) at ``tooth``; ``sobol_rows``: per model, the sample
    rows and, for a one-sided joint, how many rows had a pattern without equilibrium and
    with several; ``recruitment``: :func:`~jawlab.experiments.optimize.occlusal_recruitment`
    at every tooth (with ``working_over_balancing``)."""

    models: tuple[str, ...]
    tooth: str
    sobol_n: int
    seed: int
    solver: str
    peaks: pd.DataFrame
    table4: pd.DataFrame
    contributions: pd.DataFrame
    sobol: pd.DataFrame
    sobol_rows: pd.DataFrame
    recruitment: pd.DataFrame


def with_joint(params: JawParams, model: str) -> JawParams:
    """``params`` with ``tmj.model`` set to ``model`` (itself when it already is)."""
    if model not in TMJ_MODELS:
        raise ValueError(f"joint model must be one of {', '.join(TMJ_MODELS)}, got {model!r}")
    return params if params.tmj_model == model else params.replace(**{"tmj.model": model})


#: How far a free condyle's equilibrium may take the jaw and still count (the solvers'
#: validity domain, :mod:`jawlab.solvers.checks`): the mandible's rotation (degrees) and
#: the free condyle's travel from its fossa (cm).
FREE_LIMITS = {"rotation_deg": float(np.degrees(MAX_ROTATION)),
               "travel_cm": 100.0 * MAX_DISPLACEMENT}

#: Where a condyle is free (its joint gives no force at all): the words of ``free``.
FREE_WORDS = ("none", "left", "right", "both")


def free_condyles(eq: Equilibria) -> np.ndarray:
    """(n,) index into :data:`FREE_WORDS` per case: which condyles give no force (a
    one-sided joint's free condyle gives exactly none; the spring's never does)."""
    mask = free_condyles_mask(eq.tmj_left, eq.tmj_right)
    free = mask[:, 0].astype(np.int64) + 2 * mask[:, 1].astype(np.int64)
    return np.where(eq.has_equilibrium, free, 0)


def pose_table(eq: Equilibria) -> tuple[pd.DataFrame, dict]:
    """Per peak (location, direction): the mandible's rotation at the equilibrium giving it
    (degrees, ``rotation_deg``), which condyle was free (``free``), and the peak over the
    equilibria with both condyles seated (``seated_N``; NaN if there is none); and for
    the tooth:
    the patterns whose condyle pulls (a joint's vertical force on the skull below zero),
    the equilibria with a free condyle, and the largest rotation (degrees) with both
    condyles engaged and with one or both free (NaN where there is none)."""
    has = eq.has_equilibrium
    angle = np.degrees(np.linalg.norm(eq.rotation, axis=1))
    free = free_condyles(eq)
    rows = []
    for location in LOCATIONS:
        for direction in DIRECTIONS:
            component = directional(eq.force(location), direction)
            k, _ = peak_index(component, has)
            _, seated = peak_index(component, has & (free == 0))
            rows.append({"location": location, "direction": direction,
                         "rotation_deg": float(angle[k]) if k >= 0 else float("nan"),
                         "free": FREE_WORDS[free[k]] if k >= 0 else "", "seated_N": seated})
    engaged, loose = has & (free == 0), has & (free > 0)
    pulls = has & ((eq.tmj_left[:, 1] < 0) | (eq.tmj_right[:, 1] < 0))
    summary = {"patterns_pulling": int(pulls.sum()),
               "equilibria_with_a_free_condyle": int(loose.sum()),
               "largest_rotation_engaged_deg": float(angle[engaged].max()) if engaged.any()
               else float("nan"),
               "largest_rotation_free_deg": float(angle[loose].max()) if loose.any()
               else float("nan")}
    return pd.DataFrame(rows), summary


def _tagged(frame: pd.DataFrame, model: str) -> pd.DataFrame:
    return frame.assign(model=model)[["model", *frame.columns]]


def compare_joints(params: JawParams, *, models: Sequence[str] = TMJ_MODELS,
                   tooth: str = "M1", solver: str = SOLVER, sobol_n: int = 512,
                   seed: int = 20040101, executor: Executor | None = None,
                   global_executor: Executor | None = None) -> JointComparison:
    """Under each of ``models``: the tooth sweep and the one-at-a-time design at ``tooth``
    (both with ``solver``), Sobol' at ``tooth`` (base sample ``sobol_n``, a power of two,
    seeded by ``seed``; the kernel) and the occlusal recruitment at every tooth (reported
    by ``solver``).  ``executor`` runs the cases of the sweep, design and contributions,
    ``global_executor`` the Sobol' samples (default
    :func:`~jawlab.experiments.global_sensitivity.global_executor`: the kernel in this
    process on every core)."""
    models = tuple(dict.fromkeys(models))
    if not models:
        raise ValueError("compare_joints needs at least one joint model")
    tooth = params.bite_point(tooth)  # checked once, passed on
    if global_executor is None:
        global_executor = gsa.global_executor()
    peaks, table4, contribution, sobol, rows, recruited = [], [], [], [], [], []
    for model in models:
        jaw = with_joint(params, model)
        # The tooth sweep's cases (its entry of the results store), for its peaks and the
        # poses behind them.
        cases = sweep_forces(jaw, solver=solver, executor=executor)
        every = [cases.equilibria(i, solver) for i in range(len(cases.cases))]
        teeth_peaks = peak_table(every)
        for column in ("patterns_without_equilibrium", "patterns_with_several"):
            if column not in teeth_peaks:  # the spring's solver: one equilibrium a pattern
                teeth_peaks[column] = 0
        poses = []
        for eq in every:
            at, summary = pose_table(eq)
            poses.append(at.assign(tooth=eq.tooth, **summary))
        teeth_peaks = teeth_peaks.merge(pd.concat(poses), on=["tooth", "location", "direction"],
                                        how="left", validate="one_to_one")
        peaks.append(_tagged(teeth_peaks, model))
        table4.append(_tagged(oat(jaw, tooth=tooth, solver=solver, executor=executor).table4(),
                              model))
        contribution.append(_tagged(contributions(jaw, tooth=tooth, solver=solver,
                                                  executor=executor)[0], model))
        result = gsa.run("sobol", jaw, tooth=tooth, n=sobol_n, seed=seed,
                         executor=global_executor)
        sobol.append(_tagged(result.indices, model))
        counts = result.counts
        rows.append({"model": model, "rows": int(len(result.Y)),
                     "rows_without_equilibrium": 0 if counts is None
                     else int((counts[:, 0] > 0).sum()),
                     "rows_with_several": 0 if counts is None else int((counts[:, 1] > 0).sum())})
        recruited.append(_tagged(occlusal_recruitment(jaw, fractions=RECRUITED_FRACTIONS,
                                                      solver=solver), model))
    return JointComparison(models=models, tooth=tooth, sobol_n=sobol_n, seed=seed,
                           solver=solver, peaks=pd.concat(peaks, ignore_index=True),
                           table4=pd.concat(table4, ignore_index=True),
                           contributions=pd.concat(contribution, ignore_index=True),
                           sobol=pd.concat(sobol, ignore_index=True),
                           sobol_rows=pd.DataFrame(rows),
                           recruitment=pd.concat(recruited, ignore_index=True))


def st_ranking(sobol: pd.DataFrame, models: Sequence[str], k: int = 3) -> pd.DataFrame:
    """Per output (location, direction), the ``k`` inputs of largest total-order index
    under each joint model (``top_<model>``: their names, largest first, ``st_<model>``:
    their ST, ``conf_<model>``: their intervals' half-widths), ``clear_<model>``: whether
    the first stands clear of the second (their intervals do not overlap), and the
    Spearman rank correlation of every input's ST between the first model and each other
    (``rho_<model>``)."""
    models = list(models)
    rows = []
    for (location, direction), grp in sobol.groupby(["location", "direction"], sort=False):
        wide = grp.pivot_table(index="parameter", columns="model", values="ST")
        conf = grp.pivot_table(index="parameter", columns="model", values="ST_conf")
        row = {"location": location, "direction": direction}
        for m in models:
            top = wide[m].sort_values(ascending=False, kind="stable").head(max(k, 2))
            half = conf[m].reindex(top.index)
            row[f"top_{m}"] = tuple(top.index[:k])
            row[f"st_{m}"] = tuple(float(v) for v in top.to_numpy()[:k])
            row[f"conf_{m}"] = tuple(float(v) for v in half.to_numpy()[:k])
            row[f"clear_{m}"] = bool(top.iloc[0] - half.iloc[0] > top.iloc[1] + half.iloc[1])
        for m in models[1:]:
            row[f"rho_{m}"] = float(wide[models[0]].corr(wide[m], method="spearman"))
        rows.append(row)
    return pd.DataFrame(rows)
