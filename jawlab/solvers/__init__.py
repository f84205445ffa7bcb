"""The solvers: static Newton and ramp-and-settle dynamics on MuJoCo, the compiled
kernel, one registry (:data:`SOLVERS`) naming them, the result type and the checks they
share, and an independent numpy force and moment balance.

Imports only :mod:`jawlab.model`.
"""

from jawlab.solvers.checks import MAX_ROTATION, check_activation
from jawlab.solvers.peaks import PEAK_COLUMNS, peak_table
from jawlab.solvers.registry import (
    DEFAULT_SOLVER,
    SOLVERS,
    Solver,
    get_solver,
    settings_table,
    solve_cases_now,
    solve_many,
    solve_teeth,
)
from jawlab.solvers.result import Equilibria, NotSettledError

__all__ = [
    "DEFAULT_SOLVER", "MAX_ROTATION", "PEAK_COLUMNS", "SOLVERS", "Equilibria",
    "NotSettledError", "Solver", "check_activation", "get_solver", "peak_table",
    "settings_table", "solve_cases_now", "solve_many", "solve_teeth",
]
