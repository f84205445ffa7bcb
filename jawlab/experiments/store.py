"""Results store: every chunk of a run written atomically under a content-keyed folder.

A run's folder is named by a hash of everything that determines its numbers
(parameters, design, solver, tooth, jawlab version), so a rerun with the same
inputs finds the chunks already computed and a run with other inputs can never
read them.  Each chunk is written to a temporary name and renamed into place,
so a killed run leaves either a whole chunk or none: never a half-written file
that is later read as good.

Each stored file ``NAME`` has a checksum beside it, ``NAME.sha256`` (its size and
SHA-256, as JSON), written the same way and *before* the file itself: whenever a
file is in place its checksum is too, so a concurrent run never sees a good chunk as
unchecked.  Chunks are written byte-for-byte reproducibly (fixed zip timestamps), so
two runs storing the same chunk at once leave the same bytes whatever the order.  A
chunk that later fails its check (truncated, altered, unreadable, checksum missing)
is not read: it is recomputed, with one note on stderr.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from jawlab import __version__
from jawlab.errors import ExecutionError, UsageError

DEFAULT_ROOT = ".jawlab-cache"
CHECK_SUFFIX = ".sha256"
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)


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


def _npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """What :func:`numpy.savez` writes, re-packed with fixed timestamps so that the same
    arrays always give the same bytes."""
    raw, out = io.BytesIO(), io.BytesIO()
    np.savez(raw, **arrays)
    with zipfile.ZipFile(raw) as src, \
            zipfile.ZipFile(out, "w", zipfile.ZIP_STORED, allowZip64=True) as dst:
        for info in src.infolist():
            with src.open(info) as r, \
                    dst.open(zipfile.ZipInfo(info.filename, date_time=_ZIP_TIME), "w",
                             force_zip64=True) as w:
                shutil.copyfileobj(r, w)
    return out.getvalue()


def _ranges(indices: list[int]) -> str:
    """[0, 3, 5, 6, 7, 8, 9] as "0, 3, 5-9"."""
    spans: list[list[int]] = []
    for i in sorted(indices):
        if spans and i == spans[-1][1] + 1:
            spans[-1][1] = i
        else:
            spans.append([i, i])
    text = [f"{a}" if a == b else f"{a}-{b}" for a, b in spans]
    return ", ".join(text[:12]) + (", ..." if len(text) > 12 else "")


def note(message: str) -> None:
    print(f"jawlab: note: {message}", file=sys.stderr, flush=True)


class RunStore:
    """The folder of one run: a manifest and numbered chunks of arrays, each checked."""

    def __init__(self, root: Path | str, kind: str, identity: dict[str, Any]):
        self.identity = identity
        self._held: dict[int, bytes] = {}  # chunks checked or written by this run, for load()
        self.key = run_key({"kind": kind, **identity})
        self.path = Path(root) / f"{kind}-{self.key}"
        manifest = self.path / "manifest.json"
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            if not os.access(self.path, os.W_OK | os.X_OK):
                raise PermissionError(13, "Permission denied")
            if not manifest.exists():
                text = json.dumps({"kind": kind, "jawlab": __version__, **identity}, indent=1,
                                  sort_keys=True)
                _atomic_write(manifest, lambda fh: fh.write(text.encode()))
        except OSError as exc:
            raise UsageError(
                f"--cache {root}: cannot keep the results store there "
                f"({exc.strerror or exc}); give a writable folder (or set $JAWLAB_CACHE)"
            ) from None

    # ------------------------------------------------------------ checked files
    def write_file(self, name: str, data: bytes) -> None:
        """Store ``data`` as ``name`` in the run's folder: its checksum, then the file."""
        record = {"file": name, "size": len(data), "sha256": hashlib.sha256(data).hexdigest()}
        try:
            _atomic_write(self.path / (name + CHECK_SUFFIX),
                          lambda fh: fh.write(json.dumps(record).encode()))
            _atomic_write(self.path / name, lambda fh: fh.write(data))
        except OSError as exc:
            raise ExecutionError(f"cannot write {self.path / name} in the results store "
                                 f"({exc.strerror or exc}); check --cache") from None

    def _read_checked(self, name: str) -> tuple[bytes | None, str | None]:
        """(the file's bytes, None) if it passes its check; (None, what is wrong) if it is
        present but fails; (None, None) if there is no such file."""
        path = self.path / name
        try:
            size = path.stat().st_size
        except FileNotFoundError:
            return None, None
        except OSError:
            return None, "unreadable"
        try:
            record = json.loads((self.path / (name + CHECK_SUFFIX)).read_text())
            want_size, want_sha = int(record["size"]), str(record["sha256"])
        except FileNotFoundError:
            return None, "no checksum"
        except (OSError, ValueError, KeyError, TypeError):
            return None, "unreadable checksum"
        if size != want_size:
            return None, "truncated" if size < want_size else "wrong size"
        try:
            data = path.read_bytes()
        except OSError:
            return None, "unreadable"
        if hashlib.sha256(data).hexdigest() != want_sha:
            return None, "checksum mismatch"
        return data, None

    def read_file(self, name: str) -> bytes | None:
        """The checked bytes of ``name``; None if it is missing or fails its check (then
        with a note: the caller recomputes it)."""
        data, problem = self._read_checked(name)
        if problem:
            note(f"results store file {name} of {self.path} was damaged ({problem}); "
                 "recomputing it")
        return data

    # ------------------------------------------------------------ chunks
    def chunk_path(self, index: int) -> Path:
        return self.path / f"chunk-{index:05d}.npz"

    def has(self, index: int) -> bool:
        return self._read_checked(self.chunk_path(index).name)[0] is not None

    def save(self, index: int, arrays: dict[str, np.ndarray]) -> None:
        data = _npz_bytes(arrays)
        self.write_file(self.chunk_path(index).name, data)
        self._held[index] = data

    def load(self, index: int) -> dict[str, np.ndarray]:
        """A chunk's arrays: the bytes :meth:`completed` checked or :meth:`save` wrote in
        this run (so a concurrent run rewriting the file cannot interfere), else checked
        from disk."""
        data = self._held.pop(index, None)
        problem = None
        if data is None:
            data, problem = self._read_checked(self.chunk_path(index).name)
        try:
            if data is None:
                raise ValueError(problem or "missing")
            with np.load(io.BytesIO(data), allow_pickle=False) as npz:
                return {k: npz[k] for k in npz.files}
        except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:
            raise ExecutionError(
                f"results store chunk {index} of {self.path} cannot be read ({exc}); "
                "run again to recompute it") from None

    def completed(self) -> set[int]:
        """Indices of the chunks on disk that pass their check (temporary files are
        ignored).  Any that fail are left out, so the caller recomputes them, and named
        in one note on stderr."""
        good: set[int] = set()
        bad: dict[int, str] = {}
        for p in self.path.glob("chunk-*.npz"):
            try:
                index = int(p.stem.split("-")[1])
            except ValueError:
                continue
            data, problem = self._read_checked(p.name)
            if data is not None:
                good.add(index)
                self._held[index] = data
            elif problem:
                bad[index] = problem
        if len(bad) == 1:
            (index, problem), = bad.items()
            note(f"results store chunk {index} of {self.path} was damaged ({problem}); "
                 "recomputing it")
        elif bad:
            kinds = ", ".join(f"{sum(v == k for v in bad.values())} {k}"
                              for k in sorted(set(bad.values())))
            note(f"results store chunks {_ranges(list(bad))} of {self.path} were damaged "
                 f"({kinds}); recomputing them")
        return good
