"""The result of a solver: one equilibrium per (tooth, activation pattern)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from jawlab.errors import NotSettledError
from jawlab.model.patterns import ACTUATORS

__all__ = ["EQUILIBRIUM_WORDS", "Equilibria", "NotSettledError"]

#: The words of :attr:`Equilibria.equilibrium`'s codes (the kernel's
#: ``jawlab.solvers.kernel.batch.EQ_*``).
EQUILIBRIUM_WORDS = ("ok", "none", "several")
EQ_ONE, EQ_NONE, EQ_SEVERAL = 0, 1, 2  # the error is re-exported: solvers raise it


@dataclass(frozen=True, eq=False)
class Equilibria:
    """Equilibria of one jaw model (one bite point) over a set of activation vectors.

    Forces in newtons, in the paper's axes (x left, y up, z anterior):
    ``food``, the force the tooth exerts on the food; ``tmj_left`` and
    ``tmj_right``, the force each condyle exerts on the skull.
    """

    tooth: str
    solver: str
    activation: np.ndarray  # (n, 8) in actuator order, 0..1
    food: np.ndarray  # (n, 3) N
    tmj_left: np.ndarray  # (n, 3) N
    tmj_right: np.ndarray  # (n, 3) N
    qpos: np.ndarray  # (n, 7) free-joint pose: centre of mass (m) and orientation quaternion
    translation: np.ndarray  # (n, 3) m, displacement of the centre of mass
    rotation: np.ndarray  # (n, 3) rad, rotation vector of the mandible
    #: (n,) per case: 0 one equilibrium, 1 none (a unilateral joint's pattern with no
    #: static equilibrium: its forces and pose are NaN, never a number), 2 several contact
    #: sets each with one (the first's is given); see :data:`EQUILIBRIUM_WORDS`.  None
    #: where the joint model always has exactly one (the paper's spring).
    equilibrium: np.ndarray | None = None

    @property
    def has_equilibrium(self) -> np.ndarray:
        """(n,) bool: the cases that have an equilibrium (and so forces)."""
        if self.equilibrium is None:
            return np.ones(len(self), dtype=bool)
        return self.equilibrium != EQ_NONE

    def __len__(self) -> int:
        return self.food.shape[0]

    @property
    def patterns(self) -> np.ndarray:
        """Pattern index of each case (for on/off activations)."""
        bits = (self.activation > 0.5).astype(np.int64)
        return bits @ (1 << np.arange(len(ACTUATORS)))

    def force(self, location: str) -> np.ndarray:
        """Force (n, 3) at ``tooth``, ``tmj_left`` or ``tmj_right``."""
        try:
            return {"tooth": self.food, "tmj_left": self.tmj_left, "tmj_right": self.tmj_right}[
                location
            ]
        except KeyError:
            raise ValueError(f"unknown location {location!r}") from None


def free_condyles_mask(tmj_left: np.ndarray, tmj_right: np.ndarray) -> np.ndarray:
    """(n, 2), left and right: the condyles that give exactly no force (forces (n, 3) on
    the skull), which under the one-sided joint are the free ones: its law multiplies a
    free joint's spring by 0.0, and an engaged one (like the paper's spring) gives a force
    unless it sits exactly at rest.  False where there is no equilibrium (NaN forces)."""
    return np.stack([np.all(np.asarray(f) == 0.0, axis=1) for f in (tmj_left, tmj_right)],
                    axis=1)
