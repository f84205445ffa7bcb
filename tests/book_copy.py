"""A copy of the book's sources (what ``jawlab.book.build`` stages from a checkout), for
tests that build or rerun it with stubs in a folder of their own."""

from __future__ import annotations

import shutil
from pathlib import Path

from jawlab.book import sources

ROOT = Path(__file__).resolve().parents[1]


def copy_of_the_book(root: Path) -> Path:
    """``root`` holding the book's files, folders and notebooks as the checkout has them."""
    root.mkdir(parents=True, exist_ok=True)
    for name in (*sources.BOOK_FILES, *sources.BOOK_DIRS, sources.NOTEBOOK_DIR):
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, root / name)
        else:
            shutil.copy2(ROOT / name, root / name)
    return root
