"""Checks every solver applies, one copy each: the activations it is given and the
equilibria it may return."""

from __future__ import annotations

import numpy as np

from jawlab.model.patterns import ACTUATORS

#: rad; a solution rotated further is another root of the equations (a mandible turned
#: over), not the jaw's equilibrium, and is refused by every solver.  Over the paper's
#: ranges the largest rotation is about 0.3 rad.
MAX_ROTATION = 1.0
#: m; largest displacement of a condyle or the bite point from its rest position
#: (:mod:`jawlab.solvers.domain` checks it at every equilibrium; a unilateral joint's
#: contact set whose free condyle moves further has no equilibrium in the domain).
MAX_DISPLACEMENT = 0.05


def check_activation(activation, nu: int = len(ACTUATORS)) -> np.ndarray:
    """``activation`` as a C-contiguous float64 array (n, nu) with every value finite and
    in [0, 1]; ``ValueError`` naming what is wrong otherwise."""
    activation = np.ascontiguousarray(activation, dtype=np.float64)
    if activation.ndim != 2 or activation.shape[1] != nu:
        raise ValueError(f"activation must have shape (n, {nu}), got {activation.shape}")
    if not np.all(np.isfinite(activation)):
        raise ValueError("activations must be finite")
    if activation.size and (activation.min() < 0.0 or activation.max() > 1.0):
        raise ValueError("activations must lie in [0, 1]")
    return activation
