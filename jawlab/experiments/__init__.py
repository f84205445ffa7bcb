"""Every computation a page or a command needs: cases solved through executors (local
processes or dask) and a results store, the tooth sweep, muscle contributions, the
one-at-a-time design, the global analyses, the stiffness demonstration, and the
optimisations over graded activations (largest forces, muscle recruitment).

Imports :mod:`jawlab.model` and :mod:`jawlab.solvers`.
"""

from jawlab.experiments.cases import CaseResults, RunStats, solve_cases
from jawlab.experiments.contributions import P_ENTER, P_REMOVE, contributions
from jawlab.experiments.designs import OAT_PARAMETERS, ParameterSet, oat_design
from jawlab.experiments.execute import DaskExecutor, LocalExecutor, make_executor
from jawlab.experiments.oat import OATResult, oat, peaks_long, table4_from_peaks, table4_from_raw
from jawlab.experiments.optimize import max_forces, recruit
from jawlab.experiments.stiffness import stiffness_demo
from jawlab.experiments.sweep import sweep, sweep_forces, total_tmj_load

__all__ = [
    "OAT_PARAMETERS", "P_ENTER", "P_REMOVE", "CaseResults", "DaskExecutor", "LocalExecutor",
    "OATResult", "ParameterSet", "RunStats", "contributions", "make_executor", "oat",
    "max_forces", "oat_design", "peaks_long", "recruit", "solve_cases", "stiffness_demo",
    "sweep", "sweep_forces", "table4_from_peaks", "table4_from_raw", "total_tmj_load",
]
