"""The paper's force locations and directions, in its axes (x left, y up, z anterior).

A "peak" in a direction is the largest component of a force in that direction over a
set of activation patterns; these names and their axes are shared by every solver,
experiment and page.
"""

from __future__ import annotations

import numpy as np

#: direction -> (axis, sign): the paper's five directions.
DIRECTIONS: dict[str, tuple[int, float]] = {
    "left": (0, 1.0),
    "occlusion": (1, 1.0),
    "protrusion": (2, 1.0),
    "right": (0, -1.0),
    "retraction": (2, -1.0),
}
#: Where forces are read: the tooth on the food, each condyle on the skull.
LOCATIONS = ("tooth", "tmj_left", "tmj_right")


#: The three tooth forces the sensitivity chapters turn on (the paper's most and least
#: reliable): their Sobol' intervals set the sample size, their second-order indices are shown.
HEADLINE = (("tooth", "retraction"), ("tooth", "protrusion"), ("tooth", "occlusion"))
#: The chapters' sample-size rule: the base sample size N is large enough when the 95 %
#: bootstrap half-width of every input's total Sobol' index ST is at most this for every
#: :data:`HEADLINE` output (defined once: the book reports it, the experiments apply it).
ST_CONF_LIMIT = 0.05


def free_components(free: str) -> str:
    """The components of a target force left free (``"xz"``, or ``"x,z"``): some of x, y
    and z, each once, not all three (a target with none fixed prescribes nothing).
    :class:`ValueError` otherwise; the one check behind ``--free`` and
    :func:`jawlab.recruit`'s ``free``.

    >>> free_components("x,z"), free_components("")
    ('xz', '')
    """
    axes = free.replace(",", "")
    if set(axes) - set("xyz") or len(set(axes)) != len(axes) or len(axes) == 3:
        raise ValueError(f"free components must be a proper subset of xyz, got {free!r}")
    return axes


def directional(force: np.ndarray, direction: str) -> np.ndarray:
    """The component of ``force`` (..., 3) in one of the five directions."""
    axis, sign = DIRECTIONS[direction]
    return sign * force[..., axis]
