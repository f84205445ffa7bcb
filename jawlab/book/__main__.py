"""``python -m jawlab.book build``: what ``make book`` runs (see :mod:`jawlab.book.build`)."""

import sys

from jawlab.book.build import main

sys.exit(main())
