"""Every computation a page or a command needs: cases solved through executors (local
processes or dask) and a results store, the tooth sweep, muscle contributions, the
one-at-a-time design, the global analyses, the stiffness demonstration, how far the jaw
moves (the displacements at equilibrium), the compiled kernel's check against MuJoCo, and
the optimisations over graded activations (largest forces, muscle recruitment).

Imports :mod:`jawlab.model` and :mod:`jawlab.solvers`.
"""

from jawlab.experiments.cases import CaseResults, RunStats, solve_cases
from jawlab.experiments.contributions import P_ENTER, P_REMOVE, contributions
from jawlab.experiments.designs import OAT_PARAMETERS, ParameterSet, oat_design
from jawlab.experiments.displacement import (
    DisplacementSummary,
    displacement_summary,
    equilibria_table,
)
from jawlab.experiments.execute import (
    DaskExecutor,
    Executor,
    LocalExecutor,
    executor_for,
    make_executor,
)
from jawlab.experiments.oat import OATResult, oat, peaks_long, table4_from_peaks, table4_from_raw
from jawlab.experiments.optimize import (
    max_forces,
    max_forces_teeth,
    muscle_pulls,
    occlusal_recruitment,
    recruit,
    recruitment_oat,
    recruitment_oat_table,
)
from jawlab.experiments.stiffness import stiffness_demo
from jawlab.experiments.sweep import sweep, sweep_forces, total_tmj_load
from jawlab.experiments.validation import agreement_summary, kernel_agreement

__all__ = [
    "OAT_PARAMETERS", "P_ENTER", "P_REMOVE", "agreement_summary", "CaseResults",
    "contributions", "DaskExecutor", "displacement_summary", "DisplacementSummary",
    "equilibria_table", "Executor", "executor_for", "kernel_agreement", "LocalExecutor", "make_executor", "max_forces",
    "max_forces_teeth", "muscle_pulls", "oat", "oat_design", "OATResult", "occlusal_recruitment",
    "ParameterSet", "peaks_long", "recruit", "recruitment_oat", "recruitment_oat_table", "RunStats",
    "solve_cases", "stiffness_demo", "sweep", "sweep_forces", "table4_from_peaks",
    "table4_from_raw", "total_tmj_load",
]
