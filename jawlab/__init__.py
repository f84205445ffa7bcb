"""jawlab: the executable edition of Sellers & Crompton (2004), a biomechanical
model of human bite forces and its sensitivity analysis.

The package is in layers whose imports run one way:

* :mod:`jawlab.model` - parameters, patterns, directions, uncertain inputs, the MJCF
  jaw and its compiled MuJoCo model; imports nothing else of jawlab;
* :mod:`jawlab.solvers` - static, dynamic and kernel solvers in one registry; imports
  ``model``;
* :mod:`jawlab.experiments` - every computation a page or command needs, with its
  executors and results store; imports ``model`` and ``solvers``;
* :mod:`jawlab.paper` - published values and the rules comparing ours with them;
  imports ``model``;
* :mod:`jawlab.book` - tables, figures, glue and the book's build; imports ``model``
  and ``paper``, never MuJoCo, numba or dask;
* :mod:`jawlab.cli` - the command line, over all of them.

:mod:`jawlab.errors` holds the error classes every layer raises.

The reader's door is this package's own namespace (:mod:`jawlab.api`, loaded on first
use, so that ``import jawlab.model`` stays light)::

    import jawlab
    jaw = jawlab.Jaw(overrides={"tmj.stiffness": 5e4})
    peaks = jaw.peaks(teeth="M1")              # the table of `jawlab peaks --format csv`
    table4 = jawlab.oat(jaw, tooth="M1").table4
"""

import os

# jawlab never renders through dm_control (figures are drawn with matplotlib from
# the compiled model).  Without this, importing dm_control.mjcf probes GLFW and
# warns on every headless machine.
os.environ.setdefault("MUJOCO_GL", "disable")

__version__ = "0.2.0"
#: The day this version was released (CITATION.cff says the same; a test checks).
__release_date__ = "2026-12-12"

#: The face: the model, the analyses and the errors a script meets.
__all__ = ["Jaw", "oat", "sobol", "morris", "recruit", "max_forces", "InputError",
           "NotSolvableError", "JawlabError", "__version__"]
_API = {"Jaw", "oat", "sobol", "morris", "recruit", "max_forces"}
_ERRORS = {"InputError", "NotSolvableError", "JawlabError"}


def __getattr__(name: str):
    # Loaded on first use: the layers below import this package for its version only.
    if name in _API:
        from jawlab import api

        return getattr(api, name)
    if name in _ERRORS:
        from jawlab import errors

        return getattr(errors, name)
    raise AttributeError(f"module 'jawlab' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | _API | _ERRORS)
