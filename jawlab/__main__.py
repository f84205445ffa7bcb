"""The ``jawlab`` console script (and ``python -m jawlab``): Ctrl-C and SIGTERM are
handled first (:mod:`jawlab.interrupts`), then the command line is imported and run.

The command line's module imports numpy, pandas, MuJoCo and numba, seconds of work in
which Python's default handling would print a traceback for a Ctrl-C.  The process also
ends here (:func:`jawlab.interrupts.finish`), not in Python's shutdown, which resets the
signals to their defaults before its last tenth of a second.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import NoReturn

from jawlab import interrupts


def main(argv: Sequence[str] | None = None) -> NoReturn:
    interrupts.install("jawlab", owned=True)
    interrupts.starting()  # a signal now exits at once with one line: nothing to clean up
    from jawlab.cli import main as cli_main

    code = cli_main(argv, handle_signals=False)
    if code == interrupts.EXIT_INTERRUPTED:  # (a signal since: finish says it too)
        interrupts.exit_now()  # no interpreter shutdown: nothing left of this run needs it
    # Not back to Python's shutdown, which resets the signals to their defaults before it
    # tears the modules down: a Ctrl-C there killed the command by the signal, silently.
    interrupts.finish(code)


if __name__ == "__main__":
    sys.exit(main())
