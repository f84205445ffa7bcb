"""The ``jawlab`` console script (and ``python -m jawlab``): Ctrl-C and SIGTERM are
handled first (:mod:`jawlab.interrupts`), then the command line is imported and run.

The command line's module imports numpy, pandas, MuJoCo and numba, seconds of work in
which Python's default handling would print a traceback for a Ctrl-C.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from jawlab import interrupts


def main(argv: Sequence[str] | None = None) -> int:
    interrupts.install("jawlab", owned=True)
    interrupts.starting()  # a signal now exits at once with one line: nothing to clean up
    from jawlab.cli import main as cli_main

    code = cli_main(argv, handle_signals=False)
    # The command is done, but the interpreter's shutdown is still to come (half a second
    # with the process pools' and numba's exit handlers): a signal in it exits at once with
    # the one line, not by the signal itself (-2) with none, as the interrupt raised in the
    # shutdown used to.
    interrupts.starting()
    if interrupts.interrupted() or code == interrupts.EXIT_INTERRUPTED:
        interrupts.exit_now()  # no interpreter shutdown: nothing left of this run needs it
    return code


if __name__ == "__main__":
    sys.exit(main())
