"""``python -m jawlab.book build``: what ``make book`` runs (see :mod:`jawlab.book.build`)."""

import sys

from jawlab import interrupts

interrupts.install("jawlab.book", owned=True)  # before the build's imports: a signal
interrupts.starting()  # meanwhile exits at once, with one line

from jawlab.book.build import main  # noqa: E402  (after the signal handling)

interrupts.running()  # from here it unwinds the build, which ends its kernels
code = main()
if interrupts.interrupted():
    interrupts.exit_now()  # the tracker and any straggler ended, no interpreter shutdown
sys.exit(code)
