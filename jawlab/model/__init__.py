"""The model: the paper's parameters (validated data, one dotted get/set), the muscle
activation patterns, the force directions, the MJCF jaw and its compiled MuJoCo form.

The bottom layer: imports nothing else of jawlab (but :mod:`jawlab.errors`).  The pure
parts (parameters, patterns, directions) are imported here; the MuJoCo parts
(:mod:`~jawlab.model.mjcf`, :mod:`~jawlab.model.compiled`, :mod:`~jawlab.model.drawing`)
load on first use, so that a module needing only the parameters never loads MuJoCo.
"""

from jawlab.model.directions import DIRECTIONS, LOCATIONS, directional
from jawlab.model.params import (
    CM,
    DEFAULT_TEETH,
    MUSCLE_NAMES,
    SIDES,
    JawParams,
    ParameterError,
    default_params,
    default_params_text,
    get_dotted,
    load_params,
    mirror,
    set_dotted,
    validate,
)
from jawlab.model.patterns import ACTUATORS, N_PATTERNS, activations, mirror_pattern, pattern_name

_LAZY = {"CompiledJaw": "compiled", "build_mjcf": "mjcf", "export_xml": "mjcf",
         "JawLayout": "mjcf", "jaw_drawing": "drawing", "JawDrawing": "drawing"}

__all__ = [
    "ACTUATORS", "CM", "DEFAULT_TEETH", "DIRECTIONS", "LOCATIONS", "MUSCLE_NAMES",
    "N_PATTERNS", "SIDES", "JawParams", "ParameterError", "activations", "default_params",
    "default_params_text", "directional", "get_dotted", "load_params", "mirror",
    "mirror_pattern", "pattern_name", "set_dotted", "validate", *_LAZY,
]


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"jawlab.model.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'jawlab.model' has no attribute {name!r}")
