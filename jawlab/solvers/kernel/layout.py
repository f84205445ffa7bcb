"""The kernel's inputs: the packed parameter vector and the per-set geometry it expands to.

Packed parameter layout (SI units, left-side landmarks, world frame, unloaded pose)
-----------------------------------------------------------------------------------
``pack_params`` returns a float64 vector of length :data:`N_PACKED`; :data:`LAYOUT`
maps each field to its slice, named after the parameter file's dotted keys (but
in metres, not centimetres):

=================================  ==================  =====
field                              index               unit
=================================  ==================  =====
``mandible.centre_of_mass``        0:3                 m
``mandible.mass``                  3                   kg
``gravity``                        4                   m/s^2
``tmj.stiffness``                  5                   N/m
``food.stiffness``                 6                   N/m
``tmj.position`` (left condyle)    7:10                m
``tooth`` (left bite point)        10:13               m
``muscles.<name>.max_force``       13 + 7i             N
``muscles.<name>.origin``          14 + 7i:17 + 7i     m
``muscles.<name>.insertion``       17 + 7i:20 + 7i     m
``tmj.normal`` (left fossa)        41:44               unit vector
``tmj.model``                      44                  0 spring, 1 unilateral
=================================  ==================  =====

with ``i`` the muscle's index in :data:`jawlab.model.params.MUSCLE_NAMES`.  Right-side
landmarks are mirror images (x -> -x) and activations are in
:data:`jawlab.model.patterns.ACTUATORS` order.
"""

from __future__ import annotations

import numpy as np

from jawlab.model.params import MUSCLE_NAMES, JawParams
from jawlab.model.patterns import ACTUATORS
from jawlab.solvers.kernel._jit import njit

# ---------------------------------------------------------------- packed layout
_COM, _MASS, _GRAVITY, _K_TMJ, _K_FOOD, _TMJ, _BITE, _MUSCLES = 0, 3, 4, 5, 6, 7, 10, 13
_MUSCLE_STRIDE = 7  # max_force, origin (3), insertion (3)
N_MUSCLES = len(MUSCLE_NAMES)
N_ACTUATORS = len(ACTUATORS)
assert N_ACTUATORS == 8  # the fast path unrolls over the eight actuators
_NORMAL = _MUSCLES + _MUSCLE_STRIDE * N_MUSCLES
_MODEL = _NORMAL + 3
N_PACKED = _MODEL + 1
#: ``tmj.model`` as the packed vector's number.
TMJ_MODEL_CODES = {"spring": 0.0, "unilateral": 1.0}


def _layout() -> dict[str, slice]:
    out = {
        "mandible.centre_of_mass": slice(_COM, _COM + 3),
        "mandible.mass": slice(_MASS, _MASS + 1),
        "gravity": slice(_GRAVITY, _GRAVITY + 1),
        "tmj.stiffness": slice(_K_TMJ, _K_TMJ + 1),
        "food.stiffness": slice(_K_FOOD, _K_FOOD + 1),
        "tmj.position": slice(_TMJ, _TMJ + 3),
        "tooth": slice(_BITE, _BITE + 3),
    }
    for i, name in enumerate(MUSCLE_NAMES):
        base = _MUSCLES + _MUSCLE_STRIDE * i
        out[f"muscles.{name}.max_force"] = slice(base, base + 1)
        out[f"muscles.{name}.origin"] = slice(base + 1, base + 4)
        out[f"muscles.{name}.insertion"] = slice(base + 4, base + 7)
    out["tmj.normal"] = slice(_NORMAL, _NORMAL + 3)
    out["tmj.model"] = slice(_MODEL, _MODEL + 1)
    return out


#: Field name -> slice of the packed vector (see the module docstring for units).
LAYOUT: dict[str, slice] = _layout()


# ------------------------------------------------- expanded geometry (kernel-internal)
# Per parameter set the kernel expands the packed vector into both sides' landmarks:
# lever arms at the unloaded pose of the 11 mandible points (8 insertions in actuator
# order, left condyle, right condyle, bite point), the 8 muscle origins, 8 forces.
_N_POINTS = N_ACTUATORS + 3
_G_R0 = 0  # (11, 3) p0 - c0, m
_G_ORIGIN = _G_R0 + 3 * _N_POINTS  # (8, 3) world origins, m
_G_FORCE = _G_ORIGIN + 3 * N_ACTUATORS  # (8,) max force, N
_G_COM = _G_FORCE + N_ACTUATORS  # (3,) c0, m
_G_K = _G_COM + 3  # (3,) stiffness of left TMJ, right TMJ, food, N/m
_G_WEIGHT = _G_K + 3  # m g, N
# The joint model: the fossa normals of the left and right joint (unit, condyle into
# skull), 1.0 for the unilateral model (0.0 the paper's spring), and the contact set the
# current solve holds: 1.0 where that spring (left TMJ, right TMJ, food) is engaged.
_G_NORMAL = _G_WEIGHT + 1  # (2, 3)
_G_UNILATERAL = _G_NORMAL + 6
_G_ON = _G_UNILATERAL + 1  # (3,)
_N_GEOM = _G_ON + 3
_CONDYLE_LEFT, _CONDYLE_RIGHT, _BITE_POINT = N_ACTUATORS, N_ACTUATORS + 1, N_ACTUATORS + 2


def pack_params(params: JawParams, tooth: str) -> np.ndarray:
    """Flat float64 vector of everything the kernel needs (SI), layout in :data:`LAYOUT`.

    Parameters
    ----------
    params : JawParams
        Validated parameters.
    tooth : str
        Bite point name; raises :class:`jawlab.model.params.ParameterError` if unknown.

    Returns
    -------
    numpy.ndarray
        Shape ``(N_PACKED,)``; lengths in m, forces in N, stiffness in N/m, mass in kg.
    """
    out = np.empty(N_PACKED)
    out[LAYOUT["mandible.centre_of_mass"]] = params.centre_of_mass
    out[_MASS] = params.mass
    out[_GRAVITY] = params.gravity
    out[_K_TMJ] = params.tmj_stiffness
    out[_K_FOOD] = params.food_stiffness
    out[LAYOUT["tmj.position"]] = params.tmj_left
    out[LAYOUT["tooth"]] = params.tooth(tooth)
    for name in MUSCLE_NAMES:
        out[LAYOUT[f"muscles.{name}.max_force"]] = params.max_force(name)
        out[LAYOUT[f"muscles.{name}.origin"]] = params.origin(name)
        out[LAYOUT[f"muscles.{name}.insertion"]] = params.insertion(name)
    out[LAYOUT["tmj.normal"]] = params.tmj_normal
    out[_MODEL] = TMJ_MODEL_CODES[params.tmj_model]
    return out


@njit(cache=True, _nrt=False)
def _expand(p, geom):
    """Fill ``geom`` (_N_GEOM,) from one packed vector ``p``: both sides' landmarks."""
    for k in range(N_ACTUATORS):
        base = _MUSCLES + _MUSCLE_STRIDE * (k // 2)
        sign = 1.0 if k % 2 == 0 else -1.0  # actuators alternate left, right
        geom[_G_FORCE + k] = p[base]
        for j in range(3):
            s = sign if j == 0 else 1.0
            geom[_G_ORIGIN + 3 * k + j] = s * p[base + 1 + j]
            geom[_G_R0 + 3 * k + j] = s * p[base + 4 + j] - p[_COM + j]
    for j in range(3):
        s = -1.0 if j == 0 else 1.0
        geom[_G_R0 + 3 * _CONDYLE_LEFT + j] = p[_TMJ + j] - p[_COM + j]
        geom[_G_R0 + 3 * _CONDYLE_RIGHT + j] = s * p[_TMJ + j] - p[_COM + j]
        geom[_G_R0 + 3 * _BITE_POINT + j] = p[_BITE + j] - p[_COM + j]
        geom[_G_COM + j] = p[_COM + j]
    geom[_G_K] = p[_K_TMJ]
    geom[_G_K + 1] = p[_K_TMJ]
    geom[_G_K + 2] = p[_K_FOOD]
    geom[_G_WEIGHT] = p[_MASS] * p[_GRAVITY]
    for j in range(3):
        s = -1.0 if j == 0 else 1.0
        geom[_G_NORMAL + j] = p[_NORMAL + j]
        geom[_G_NORMAL + 3 + j] = s * p[_NORMAL + j]
        geom[_G_ON + j] = 1.0
    geom[_G_UNILATERAL] = p[_MODEL]


@njit(cache=True, _nrt=False)
def _set_contact(geom, contact):
    """Hold contact set ``contact`` (:data:`CONTACT_SETS`) in ``geom``: each TMJ's spring
    engaged (1.0) or not (0.0) for the solves that follow."""
    geom[_G_ON] = 1.0 if contact == 0 or contact == 1 else 0.0
    geom[_G_ON + 1] = 1.0 if contact == 0 or contact == 2 else 0.0


#: The contact sets of the two joints, in the order the active-set solve tries them:
#: index -> (left engaged, right engaged).
CONTACT_SETS = ((True, True), (True, False), (False, True), (False, False))
