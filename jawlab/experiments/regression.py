"""Muscle contributions by stepwise multiple regression (statsmodels OLS).

Over the 256 activation patterns, a force component is regressed on the eight
muscle forces (each ``max_force`` or 0).  Because the mandible moves, muscle
actions are not independent, so - as the paper did - a muscle's contribution is
its regression coefficient times its force: its average effect on that force
component when it is switched on.

Stepwise rule: start from the intercept alone; at each step add the candidate
with the smallest p-value if it is below ``p_enter`` (0.05), then drop the
retained term with the largest p-value if it is above ``p_remove`` (0.10);
stop when neither changes the model.  ``p_remove > p_enter`` prevents cycling.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd


@dataclass(frozen=True)
class StepwiseResult:
    names: tuple[str, ...]
    retained: tuple[str, ...]
    fit: object  # statsmodels RegressionResults of the final model
    steps: tuple[str, ...]  # "+name" / "-name" in order, for the record


def _fit(y: np.ndarray, X: np.ndarray, cols: Sequence[int]):
    # Imported here: statsmodels takes about 1.7 s to import, and every process that
    # imports jawlab.experiments (each CLI command, each notebook's kernel) would pay it.
    import statsmodels.api as sm

    design = sm.add_constant(X[:, list(cols)], has_constant="add") if cols else np.ones((len(y), 1))
    return sm.OLS(y, design).fit()


def stepwise(y: np.ndarray, X: np.ndarray, names: Sequence[str], *, p_enter: float = 0.05,
             p_remove: float = 0.10, max_steps: int = 100) -> StepwiseResult:
    """Forward-backward stepwise OLS of ``y`` (n,) on the columns of ``X`` (n, k)."""
    if p_remove < p_enter:
        raise ValueError("p_remove must be at least p_enter, or the procedure can cycle")
    y = np.asarray(y, dtype=float)
    X = np.asarray(X, dtype=float)
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(X))):
        raise ValueError("stepwise regression needs finite data")
    chosen: list[int] = []
    steps: list[str] = []
    for _ in range(max_steps):
        changed = False
        candidates = [j for j in range(X.shape[1]) if j not in chosen and np.ptp(X[:, j]) > 0]
        if candidates:
            pvals = {j: _fit(y, X, [*chosen, j]).pvalues[-1] for j in candidates}
            best = min(candidates, key=lambda j: (pvals[j], j))
            if pvals[best] < p_enter:
                chosen.append(best)
                steps.append(f"+{names[best]}")
                changed = True
        if chosen:
            pvals = _fit(y, X, chosen).pvalues[1:]
            worst = int(np.argmax(pvals))
            if pvals[worst] > p_remove:
                steps.append(f"-{names[chosen[worst]]}")
                del chosen[worst]
                changed = True
        if not changed:
            break
    else:
        raise RuntimeError("stepwise regression did not settle")
    chosen.sort()
    return StepwiseResult(tuple(names), tuple(names[j] for j in chosen), _fit(y, X, chosen),
                          tuple(steps))


def contribution_table(result: StepwiseResult, forces: Sequence[float]) -> pd.DataFrame:
    """Per muscle: retained, coefficient, contribution (N) = coefficient x muscle force,
    standard errors and p-value (zero contribution and NaN statistics if not retained)."""
    fit = result.fit
    rows = []
    for name, force in zip(result.names, forces, strict=True):
        if name in result.retained:
            k = 1 + result.retained.index(name)
            coef, se, p = float(fit.params[k]), float(fit.bse[k]), float(fit.pvalues[k])
            rows.append((name, True, coef, coef * force, se, se * force, p))
        else:
            rows.append((name, False, 0.0, 0.0, np.nan, np.nan, np.nan))
    return pd.DataFrame(rows, columns=["muscle", "retained", "coefficient", "contribution_N",
                                       "coefficient_se", "contribution_se_N", "p_value"])
