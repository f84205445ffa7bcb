"""Results store: every chunk of a run written atomically under a content-keyed folder.

A run's folder is named by a hash of everything that determines its numbers
(parameters, design, solver, tooth, jawlab version), so a rerun with the same
inputs finds the chunks already computed and a run with other inputs can never
read them.  Each chunk is written to a temporary name and renamed into place,
so a killed run leaves either a whole chunk or none: never a half-written file
that is later read as good.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from jawlab import __version__

DEFAULT_ROOT = ".jawlab-cache"


def default_root() -> Path:
    """``$JAWLAB_CACHE`` if set, else ``.jawlab-cache`` in the working directory."""
    return Path(os.environ.get("JAWLAB_CACHE", DEFAULT_ROOT))


def run_key(identity: dict[str, Any]) -> str:
    """Hash of a run's identity (plus the jawlab version): its folder name."""
    text = json.dumps({**identity, "jawlab": __version__}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def _atomic_write(path: Path, write) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


class RunStore:
    """The folder of one run: a manifest and numbered chunks of arrays."""

    def __init__(self, root: Path | str, kind: str, identity: dict[str, Any]):
        self.identity = identity
        self.key = run_key({"kind": kind, **identity})
        self.path = Path(root) / f"{kind}-{self.key}"
        manifest = self.path / "manifest.json"
        if not manifest.exists():
            text = json.dumps({"kind": kind, "jawlab": __version__, **identity}, indent=1,
                              sort_keys=True)
            _atomic_write(manifest, lambda fh: fh.write(text.encode()))

    def chunk_path(self, index: int) -> Path:
        return self.path / f"chunk-{index:05d}.npz"

    def has(self, index: int) -> bool:
        return self.chunk_path(index).exists()

    def save(self, index: int, arrays: dict[str, np.ndarray]) -> None:
        _atomic_write(self.chunk_path(index), lambda fh: np.savez(fh, **arrays))

    def load(self, index: int) -> dict[str, np.ndarray]:
        with np.load(self.chunk_path(index)) as npz:
            return {k: npz[k] for k in npz.files}

    def completed(self) -> set[int]:
        """Indices of chunks on disk (temporary files are ignored)."""
        return {int(p.stem.split("-")[1]) for p in self.path.glob("chunk-*.npz")}
