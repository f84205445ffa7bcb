"""``python -m jawlab.solvers.kernel``: compile every entry point of the kernel into numba's
on-disk cache (:mod:`~jawlab.solvers.kernel._jit`), once, before anything uses it.

``make venv`` runs it.  Without it, the first processes that solve (the book's notebook
kernels, two at a time, and their worker processes; tests started beside them) each
compiled the same functions from source at once, tens of seconds of CPU each, before any
of them had written the cache.  Prints one line: how many functions it compiled, in how
many seconds, and where the cache is (or that there was nothing to compile).  Exit status 1,
with one line, if numba cannot compile the kernel here; 2 if given any argument; 130 on
Ctrl-C.
"""

from __future__ import annotations

import sys
import time

import numpy as np


def compile_kernels() -> None:
    """Solve a few cases through every compiled entry point (the solve of one parameter set
    and of several, the fused peaks, MuJoCo's tangent steps, the optimisers'
    sensitivities), which compiles each or loads it from the cache.  Plain Newton and the
    joint models share that compiled code (run-time branches), so need no call of their
    own."""
    from jawlab.model.params import default_params
    from jawlab.model.patterns import activations
    from jawlab.solvers.kernel import batch
    from jawlab.solvers.kernel.layout import pack_params
    from jawlab.solvers.kernel.sensitivity import ForceSensitivity

    one = pack_params(default_params(), "M1")[None]
    two = np.vstack([one, one])
    rows = activations()[-8:]
    batch.solve_equilibria(one, rows)  # one set: solved in this thread
    batch.solve_equilibria(two, rows)  # several: numba's parallel loop
    batch.peak_forces(two, rows)
    qpos = np.zeros((1, 7))
    qpos[0, 3] = 1.0
    batch.tangent_steps(one, np.zeros(1, dtype=np.int64), rows[:1], qpos, np.zeros((1, 6)))
    ForceSensitivity(one[0])(rows[-1])


def compiled_here() -> list[str]:
    """The kernel's functions this process compiled rather than loaded from the cache (an
    entry point, or a function it calls that was compiled with it)."""
    from numba.core.registry import CPUDispatcher

    return sorted(f"{name}.{attr}" for name, module in list(sys.modules.items())
                  if name.startswith("jawlab.solvers.kernel")
                  for attr, f in vars(module).items()
                  if isinstance(f, CPUDispatcher) and sum(f.stats.cache_misses.values()))


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv:
        print(f"jawlab kernel: takes no arguments, got {' '.join(argv)!r}", file=sys.stderr)
        return 2
    from jawlab.interrupts import install, starting

    install("jawlab kernel", owned=True)
    starting()  # Ctrl-C: exit 130 with one line (nothing is half-written)
    from jawlab.solvers.kernel import _jit

    start = time.perf_counter()
    try:
        compile_kernels()
    except Exception as err:  # one line, never a traceback: this runs inside `make venv`
        print(f"jawlab kernel: numba could not compile the kernel here ({type(err).__name__}: "
              f"{err}); every analysis that solves with it would fail alike (the traceback: "
              "python -c 'from jawlab.solvers.kernel.__main__ import compile_kernels; "
              "compile_kernels()')", file=sys.stderr)
        return 1
    seconds, compiled = time.perf_counter() - start, compiled_here()
    where = _jit._HERE / "__pycache__"
    if compiled:
        print(f"jawlab kernel: compiled {len(compiled)} functions into numba's cache in "
              f"{seconds:.0f} s ({where})")
    else:
        print(f"jawlab kernel: every entry point was already in numba's cache ({where})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
