"""The compiled kernel checked against the MuJoCo solvers over the global analysis's inputs.

The global sensitivity analysis (:mod:`jawlab.experiments.global_sensitivity`) evaluates
tens of millions of equilibria with the compiled kernel alone.  This module checks that
kernel where it is used: parameter sets drawn from the same input space (the SALib
problem of :func:`~jawlab.experiments.global_sensitivity.factors_for`, applied with
:func:`~jawlab.experiments.global_sensitivity.apply_row`), each solved at every tooth for
all 256 patterns by the kernel and by MuJoCo (static, and dynamic on the first sets),
through the experiments' case runner and results store.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from jawlab.experiments import global_sensitivity as gsa
from jawlab.experiments.cases import CaseResults, solve_cases
from jawlab.experiments.execute import Executor, LocalExecutor
from jawlab.model.directions import LOCATIONS
from jawlab.model.inputs import is_power_of_two
from jawlab.model.params import JawParams
from jawlab.model.patterns import pattern_name

#: The kernel's stated agreement with MuJoCo static: every force component within this (N).
KERNEL_TOLERANCE_N = 0.01
#: The force locations compared, and the field of :class:`CaseResults` holding each.
#: Columns of :func:`kernel_agreement`'s table, in order.
COLUMNS = ("reference", "set", "tooth", "pattern", "pattern_name", "max_abs_diff_N",
           "tooth_abs_diff_N", "tmj_left_abs_diff_N", "tmj_right_abs_diff_N", "worst_location",
           "largest_force_N")


def agreement_sample(n_sets: int, seed: int, inputs: str | Sequence = "all") -> np.ndarray:
    """``n_sets`` rows (a power of two) of a scrambled Sobol' sequence over the global
    analysis's inputs (``inputs`` as :func:`~jawlab.experiments.global_sensitivity.factors_for`
    takes them), in the problem's sampled units (log10 N/m for a stiffness).  The first
    ``k`` rows of ``n_sets`` are the ``k``-row sample of the same seed."""
    from scipy.stats import qmc

    if not is_power_of_two(n_sets, least=1):
        raise ValueError(f"the number of parameter sets must be a power of two, got {n_sets}")
    spec = gsa.problem(gsa.factors_for(inputs))
    bounds = np.asarray(spec["bounds"], dtype=float)
    unit = qmc.Sobol(spec["num_vars"], scramble=True, seed=seed).random_base2(
        int(np.log2(n_sets)))
    return qmc.scale(unit, bounds[:, 0], bounds[:, 1])


def kernel_agreement(params: JawParams, n_sets: int, seed: int, *,
                     solvers: Sequence[str] = ("static", "dynamic"),
                     sets: Mapping[str, int] | None = None,
                     inputs: str | Sequence = "all", teeth: Sequence[str] | None = None,
                     executor: Executor | None = None, store_root=None) -> pd.DataFrame:
    """The kernel against each of ``solvers`` over ``n_sets`` parameter sets of
    :func:`agreement_sample` (around ``params``), at each of ``teeth`` (default: all)
    for all 256 patterns.

    ``sets``: how many of the sets (the first ones) a solver is run on, where fewer than
    all (the dynamic solver is several times slower than static).  ``executor``: where
    the MuJoCo solvers run (default: this process, every core); every solve is kept in
    the results store.

    One row per (reference solver, set, tooth, pattern) - the columns of :data:`COLUMNS`,
    sets numbered from 1 in the sample's order:
    the largest absolute difference between the kernel's and the reference's force
    components (N) over all nine, the largest at each location, the location where it
    is largest, and the largest force magnitude the reference finds in that case (N).
    """
    sets = dict(sets or {})
    for name in sets:
        if name not in solvers:
            raise ValueError(f"sets given for {name!r}, which is not among the solvers")
        if not 1 <= sets[name] <= n_sets:
            raise ValueError(f"{name}: sets must lie in 1..{n_sets}, got {sets[name]}")
    if "kernel" in solvers:
        raise ValueError("the kernel is what is compared; name the reference solvers")
    factors = gsa.factors_for(inputs)
    X = agreement_sample(n_sets, seed, factors)
    teeth = list(params.teeth if teeth is None else teeth)
    cases = [(gsa.apply_row(params, row, factors), t) for row in X for t in teeth]
    executor = executor or LocalExecutor(1)
    kernel = solve_cases(cases, solver="kernel", store_root=store_root,
                         kind="kernel-agreement", desc="kernel agreement")
    frames = [_differences(kernel, solve_cases(
        cases[:sets.get(name, n_sets) * len(teeth)], solver=name, executor=executor,
        store_root=store_root, kind="kernel-agreement", desc=f"kernel agreement: {name}"),
        name, len(teeth)) for name in solvers]
    return pd.concat(frames, ignore_index=True)[list(COLUMNS)]


def _differences(kernel: CaseResults, ref: CaseResults, name: str, n_teeth: int
                 ) -> pd.DataFrame:
    n = len(ref.cases)
    per = {loc: np.abs(kernel.force(loc)[:n] - ref.force(loc)).max(axis=-1)
           for loc in LOCATIONS}  # (cases, 256) each
    stacked = np.stack(list(per.values()))  # (3, cases, 256)
    magnitude = np.stack([np.linalg.norm(ref.force(loc), axis=-1) for loc in LOCATIONS])
    n_patterns = stacked.shape[2]
    patterns = np.tile(np.arange(n_patterns), n)
    return pd.DataFrame({
        "reference": name,
        "set": np.repeat(np.arange(n) // n_teeth + 1, n_patterns),
        "tooth": np.repeat([t for _, t in ref.cases], n_patterns),
        "pattern": patterns,
        "pattern_name": [pattern_name(p) for p in patterns],
        "max_abs_diff_N": stacked.max(axis=0).ravel(),
        **{f"{loc}_abs_diff_N": v.ravel() for loc, v in per.items()},
        "worst_location": np.asarray(list(LOCATIONS))[stacked.argmax(axis=0).ravel()],
        "largest_force_N": magnitude.max(axis=0).ravel(),
    })


def agreement_summary(agreement: pd.DataFrame, teeth: Sequence[str] | None = None
                      ) -> pd.DataFrame:
    """Per reference solver and tooth: parameter sets, cases, and the median, 95th
    percentile and maximum of the per-case largest difference (N)."""
    g = agreement.groupby(["reference", "tooth"], sort=False)["max_abs_diff_N"]
    out = pd.DataFrame({
        "sets": agreement.groupby(["reference", "tooth"], sort=False)["set"].nunique(),
        "cases": g.size(), "median_N": g.median(), "p95_N": g.quantile(0.95),
        "max_N": g.max()}).reset_index()
    if teeth is not None:
        order = {t: i for i, t in enumerate(teeth)}
        refs = {r: i for i, r in enumerate(agreement.reference.unique())}
        out = out.sort_values(["reference", "tooth"], key=lambda s: s.map(
            refs if s.name == "reference" else order), ignore_index=True)
    return out


def worst_per_set(agreement: pd.DataFrame) -> pd.DataFrame:
    """Per reference solver, parameter set and tooth: the row of the pattern with the
    largest difference (a short table of :func:`kernel_agreement`'s, for download)."""
    idx = agreement.groupby(["reference", "set", "tooth"], sort=False)["max_abs_diff_N"].idxmax()
    return agreement.loc[idx.to_numpy()].reset_index(drop=True)


def sample_table(n_sets: int, seed: int, inputs: str | Sequence = "all") -> pd.DataFrame:
    """The parameter sets of :func:`agreement_sample` as a table: ``set`` (numbered from
    1, as in :func:`kernel_agreement`) and one column per input, in the problem's sampled units (log10 N/m for a stiffness)."""
    factors = gsa.factors_for(inputs)
    X = agreement_sample(n_sets, seed, factors)
    table = pd.DataFrame(X, columns=[f.name for f in factors])
    table.insert(0, "set", np.arange(1, n_sets + 1))
    return table
