"""Graded activation: what the on/off patterns miss, and the least effort for a given bite.

The paper finds its peak forces over the 256 on/off muscle patterns, assuming that a
maximum over continuous activations in [0, 1]^8 lies at one of them (a vertex of the
box).  With constant-force muscles the forces would be linear in the activations, and
a linear function's maximum over a box *is* at a vertex; the model is not quite linear
(the mandible moves, turning the muscles' lines of action and lever arms), so the
graded maxima can lie above the vertices.  :func:`max_forces` measures by how much.
:func:`recruit` solves the inverse problem: the activations that put a given force on
the food with the least effort (AnyBody's min-max criterion, or the sum of squares).

One module a concern: :mod:`.search` (the case the optimisers search: forces by the
compiled kernel, exact gradients from the equilibrium sensitivity, and the solver that
reports the optima), :mod:`.maxima` (:func:`max_forces`), :mod:`.recruitment`
(:func:`recruit`, :func:`reach`) and :mod:`.batches` (the recruitment chapter's runs at
every tooth and over the one-at-a-time design).
"""

from jawlab.experiments.optimize.batches import (
    BITES,
    EVALS_PER_RUN,
    JOINT_LOADS,
    LEVELS,
    muscle_pulls,
    occlusal_recruitment,
    recruitment_oat,
    recruitment_oat_table,
    work_estimate,
)
from jawlab.experiments.optimize.maxima import max_forces, max_forces_teeth
from jawlab.experiments.optimize.recruitment import CRITERIA, TARGET_TOL, reach, recruit
from jawlab.experiments.optimize.search import (
    ACTIVATION_COLUMNS,
    BEST_VERTICES,
    N_STARTS,
    RANDOM_STARTS,
    SEED,
)
from jawlab.model.patterns import REST  # the chapter's name for the no-muscle row

__all__ = [
    "ACTIVATION_COLUMNS", "BEST_VERTICES", "BITES", "CRITERIA", "EVALS_PER_RUN", "JOINT_LOADS",
    "LEVELS",
    "N_STARTS", "RANDOM_STARTS", "REST", "SEED", "TARGET_TOL", "max_forces", "max_forces_teeth",
    "muscle_pulls", "occlusal_recruitment", "reach", "recruit", "recruitment_oat",
    "recruitment_oat_table", "work_estimate",
]
