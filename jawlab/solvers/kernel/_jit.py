"""How the kernel is compiled: numba's flags, and an on-disk cache that knows the kernel
is several files.

numba caches each ``cache=True`` function next to its source file and holds the cache
fresh while that one file is unchanged; the functions it calls from other files are
compiled into it, so by numba's own rule an edit to :mod:`~jawlab.solvers.kernel.forces`
would leave the batch loops of :mod:`~jawlab.solvers.kernel.batch` running the old
physics from the cache (numba's documented limit: changes in other files are not
seen).  The kernel's functions are therefore cached under a stamp of every source the
compiled code reads (this package and the modules whose constants it bakes in, below),
so an edit to any of them recompiles the kernel in the next process (once: the
new code is cached in turn).

Every module of the package takes :func:`njit` from here, so the stamp is in place
before the first function is compiled.
"""

from __future__ import annotations

import hashlib
import warnings
from pathlib import Path

import numba
from numba.core import caching

#: The maps over SIMD lanes (:mod:`jawlab.solvers.kernel.block`): numpy's error model, so
#: a division by zero is inf rather than a branch to raise (which would stop LLVM from
#: vectorising the loop).  No function of the kernel allows fused multiply-adds (numba's
#: ``fastmath={"contract"}``): which products LLVM fuses depends on how it has arranged
#: the loop around them, so a restructured loop, or the same loop compiled in this
#: process and loaded from numba's cache, rounded differently (by 1e-12 N, measured);
#: without them every result is IEEE arithmetic in the order the source writes it.
_VEC = {"cache": True, "error_model": "numpy", "_nrt": False}

_HERE = Path(__file__).resolve().parent
_JAWLAB = _HERE.parent.parent
#: Modules outside this package whose values the compiled code holds as constants (the
#: rotation limit; the number of actuators) ...
BAKED_IN = ("jawlab.solvers.checks", "jawlab.model.patterns")
#: ... and those the package uses from Python only (packing, checks, errors, and the
#: interrupt handling of ``python -m jawlab.solvers.kernel``), which need no stamp.
PYTHON_ONLY = ("jawlab.interrupts", "jawlab.model.directions", "jawlab.model.params",
               "jawlab.solvers.result")
#: Every source the stamp covers: the package's files and :data:`BAKED_IN`.
SOURCES = tuple(sorted(_HERE.glob("*.py"))) + tuple(
    _JAWLAB.joinpath(*name.split(".")[1:]).with_suffix(".py") for name in BAKED_IN)


def _sources_stamp(paths: tuple[Path, ...] = SOURCES) -> str:
    """SHA-256 over ``paths`` (file names and contents)."""
    digest = hashlib.sha256()
    for path in paths:
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


SOURCES_STAMP = _sources_stamp()


def _stamped(base: type) -> type:
    """``base`` (a numba cache locator) for this package's files only, with
    :data:`SOURCES_STAMP` added to its per-file source stamp."""

    class Locator(base):
        @classmethod
        def from_function(cls, py_func, py_file):
            if Path(py_file).resolve().parent != _HERE:
                return None
            return super().from_function(py_func, py_file)

        def get_source_stamp(self):
            return (super().get_source_stamp(), SOURCES_STAMP)

    Locator.__name__ = Locator.__qualname__ = f"KernelStamped{base.__name__}"
    return Locator


#: numba's file-backed locators, each stamped, tried before numba's own (which still
#: serve every other package).  They reach into numba's cache machinery (its locator
#: classes and list): should a numba release move it, the kernel still runs, warned
#: that its cache is back to numba's per-file rule (the test of the stamp fails).
try:
    LOCATORS = tuple(_stamped(base) for base in (caching.UserProvidedCacheLocator,
                                                  caching.InTreeCacheLocator,
                                                  caching.UserWideCacheLocator))
    _chain = caching.CacheImpl._locator_classes
    if not any(getattr(c, "__name__", "").startswith("KernelStamped") for c in _chain):
        _chain[:0] = LOCATORS
except AttributeError as err:  # pragma: no cover - a numba without these names
    LOCATORS = ()
    warnings.warn(f"jawlab kernel: numba's cache locators not found ({err}); an edit to one "
                  "kernel module may not recompile the others' cached code (clear "
                  "jawlab/solvers/kernel/__pycache__ after editing)", RuntimeWarning,
                  stacklevel=1)

njit = numba.njit
