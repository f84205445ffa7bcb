"""Where results are written: an output folder is checked before any work starts and
created only when something is written, so a rejected or failed run leaves no empty
folder behind.  A leaf module: the command line and the book's rerun command use it."""

from __future__ import annotations

import os
from pathlib import Path

from jawlab.errors import UsageError


def check_out_dir(text: str, option: str = "--out") -> Path:
    """An output folder, checked before any work (it may not exist yet, but it must be
    creatable: no file in its place, its nearest existing parent a writable folder); it
    is created only when the results are written (:func:`make_out_dir`)."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise UsageError(f"{option} {text}: is a file, not a folder")
    parent = path
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise UsageError(f"{option} {text}: cannot create a folder there ({parent} is not a "
                         "writable folder)")
    return path


def make_out_dir(path: Path, option: str = "--out") -> Path:
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"{option} {path}: cannot create output folder ({exc.strerror})") from None
    return path
