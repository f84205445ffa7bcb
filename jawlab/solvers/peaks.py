"""Peak forces: the largest component in each direction over the activation patterns."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import pandas as pd

from jawlab.model.directions import DIRECTIONS, LOCATIONS, directional
from jawlab.model.patterns import pattern_name
from jawlab.solvers.result import Equilibria

PEAK_COLUMNS = ["tooth", "location", "direction", "force_N", "pattern"]


def peak_table(equilibria: Iterable[Equilibria]) -> pd.DataFrame:
    """One row per tooth x location x direction: the peak force and the pattern giving it.

    Ties go to the lowest pattern index, so the table is deterministic.
    """
    rows = []
    for eq in equilibria:
        patterns = eq.patterns
        for location in LOCATIONS:
            force = eq.force(location)
            for direction in DIRECTIONS:
                component = directional(force, direction)
                k = int(np.argmax(component))
                rows.append((eq.tooth, location, direction, float(component[k]),
                             pattern_name(patterns[k])))
    return pd.DataFrame(rows, columns=PEAK_COLUMNS)
