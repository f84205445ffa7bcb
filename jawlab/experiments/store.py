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
unchecked.  The record also *binds* the file to its place: a second digest covers the
run's key, the file's name, the chunk's index, every array's shape and dtype (and,
for a table computed from results, the hash of those results) together with the bytes,
so a chunk copied from another run or another index, or edited and given a new
size and SHA-256, fails its check.  This guards against accidents and naive edits, not
against someone who reads this module and forges the record on purpose.

A store holds only results.  A chunk is a set of named float64 arrays of the shape the
caller declared (:class:`Field`: rows of that chunk, then a fixed shape), every value
finite and within the field's physical bound; :meth:`RunStore.save` refuses anything
else (an exception object a worker returned, NaN, the wrong shape or dtype) with
:class:`ExecutionError`, storing nothing.  Arrays are written and read with
``allow_pickle=False``.  Chunks are written byte-for-byte reproducibly (fixed zip
timestamps), so two runs storing the same chunk at once leave the same bytes whatever
the order.  A chunk that later fails its check (truncated, altered, moved, unreadable,
not results, checksum missing) is deleted and recomputed, with one note on stderr:
never a dead end.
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
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from jawlab import __version__, interrupts
from jawlab.errors import ExecutionError, UsageError

DEFAULT_ROOT = ".jawlab-cache"
CHECK_SUFFIX = ".sha256"
#: Bumped when what a stored file or its record holds changes: older stores are not read.
STORE_FORMAT = 2
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)


@dataclass(frozen=True)
class Field:
    """One array of every chunk: its shape after the rows axis, and the largest absolute
    value a result can have (its physical bound, in the array's units)."""

    shape: tuple[int, ...]
    bound: float


def spring_force_bound(stiffness: float) -> float:
    """N: the physical bound of a force in a result, the stiffest spring (N/m) stretched
    by the validity domain's ``MAX_REACH`` (it admits at most ``MAX_DISPLACEMENT``, a
    sixth of that, so no equilibrium any solver returns comes near it)."""
    from jawlab.solvers.domain import MAX_REACH

    return float(stiffness) * MAX_REACH


def pose_bound(centre_of_mass: float) -> float:
    """The physical bound of a pose's components (m, and a unit quaternion's): the largest
    centre-of-mass coordinate (m) plus twice ``MAX_REACH`` (a jaw moved within the domain
    moves its centre of mass by less)."""
    from jawlab.solvers.domain import MAX_REACH

    return max(1.0, float(centre_of_mass) + 2 * MAX_REACH)


def default_root() -> Path:
    """``$JAWLAB_CACHE`` if set, else ``.jawlab-cache`` in the working directory."""
    return Path(os.environ.get("JAWLAB_CACHE", DEFAULT_ROOT))


def run_key(identity: dict[str, Any]) -> str:
    """Hash of a run's identity (plus the jawlab version): its folder name."""
    text = json.dumps({**identity, "jawlab": __version__, "store": STORE_FORMAT}, sort_keys=True,
                      separators=(",", ":"))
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


def _npz_bytes(arrays: Mapping[str, np.ndarray]) -> bytes:
    """What :func:`numpy.savez` writes (with pickles refused), re-packed with fixed
    timestamps so that the same arrays always give the same bytes."""
    raw, out = io.BytesIO(), io.BytesIO()
    # In memory and quick; an interrupt in the middle would leave a member open, and the
    # ZipFile's close would then raise ValueError in place of the interrupt.
    with interrupts.deferred():
        np.savez(raw, allow_pickle=False, **arrays)
        with zipfile.ZipFile(raw) as src, \
                zipfile.ZipFile(out, "w", zipfile.ZIP_STORED, allowZip64=True) as dst:
            for info in src.infolist():
                with src.open(info) as r, \
                        dst.open(zipfile.ZipInfo(info.filename, date_time=_ZIP_TIME), "w",
                                 force_zip64=True) as w:
                    shutil.copyfileobj(r, w)
    return out.getvalue()


def _npz_arrays(data: bytes) -> dict[str, np.ndarray]:
    """The arrays of ``.npz`` bytes; ValueError (or a zip/OS error) if they are not one, or
    hold a pickle."""
    with np.load(io.BytesIO(data), allow_pickle=False) as npz:
        return {k: npz[k] for k in npz.files}


def _spec(arrays: Mapping[str, np.ndarray]) -> dict[str, list]:
    """{name: [dtype, shape]} of a chunk's arrays, the part of its record that binds them."""
    return {k: [str(a.dtype), list(a.shape)] for k, a in sorted(arrays.items())}


def _binding(record: Mapping[str, Any], data: bytes) -> str:
    """Digest of a record's place (run key, file, chunk, arrays, inputs) with the bytes."""
    head = json.dumps({k: record.get(k) for k in ("run", "file", "chunk", "arrays", "inputs")},
                      sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(head.encode() + b"\0" + data).hexdigest()


def inputs_digest(*arrays: np.ndarray) -> str:
    """SHA-256 of the arrays a stored table was computed from (their dtype, shape, bytes)."""
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(json.dumps([str(a.dtype), list(a.shape)]).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def check_result(arrays: Any, fields: Mapping[str, Field] | None, rows: int | None
                 ) -> str | None:
    """What is wrong with ``arrays`` as a chunk of results (None: nothing).

    Results are a mapping of the declared names (``fields``) to float64 arrays of shape
    (``rows``, *field shape*), every value finite and within the field's bound.  With no
    ``fields``: float64 arrays with a rows axis, all of the same length."""
    if not isinstance(arrays, Mapping):
        return f"a {type(arrays).__name__}, not arrays"
    if fields is not None and set(arrays) != set(fields):
        return f"arrays {sorted(map(str, arrays))}, not {sorted(fields)}"
    lengths = set()
    for name, a in arrays.items():
        if type(a) is not np.ndarray:
            return f"{name} a {type(a).__name__}, not an array"
        if a.dtype != np.float64:
            return f"{name} of dtype {a.dtype}, not float64"
        if a.ndim < 1:
            return f"{name} a scalar, not rows"
        if fields is not None:
            want = ((a.shape[0] if rows is None else rows), *fields[name].shape)
            if a.shape != want:
                return f"{name} of shape {a.shape}, not {want}"
        lengths.add(a.shape[0])
        finite = np.isfinite(a)
        if not finite.all():
            return f"{name} with {int((~finite).sum())} non-finite values"
        if fields is not None and a.size and np.abs(a).max() > fields[name].bound:
            return (f"{name} up to {np.abs(a).max():.3g} in size, beyond its physical bound "
                    f"{fields[name].bound:.3g}")
    if len(lengths) > 1:
        return f"arrays of {len(lengths)} different lengths"
    return None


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
    """The folder of one run: a manifest and numbered chunks of arrays, each checked.

    ``fields``: the arrays every chunk holds (:class:`Field`), and ``rows``: how many rows
    each chunk has; with them every chunk saved or read is checked for exactly that.
    """

    def __init__(self, root: Path | str, kind: str, identity: dict[str, Any], *,
                 fields: Mapping[str, Field] | None = None, rows: Sequence[int] | None = None):
        self.identity = identity
        self.fields = None if fields is None else dict(fields)
        self.rows = None if rows is None else [int(r) for r in rows]
        # Chunks checked or written by this run, for load(): a concurrent run rewriting
        # the file cannot interfere.
        self._held: dict[int, dict[str, np.ndarray]] = {}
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
    def _record(self, name: str, data: bytes, chunk: int | None = None,
                arrays: dict | None = None, inputs: str | None = None) -> dict[str, Any]:
        record = {"file": name, "size": len(data), "sha256": hashlib.sha256(data).hexdigest(),
                  "run": self.key, "chunk": chunk, "arrays": arrays, "inputs": inputs}
        record["bound"] = _binding(record, data)
        return record

    def _write_checked(self, name: str, data: bytes, record: dict[str, Any]) -> None:
        try:
            _atomic_write(self.path / (name + CHECK_SUFFIX),
                          lambda fh: fh.write(json.dumps(record).encode()))
            _atomic_write(self.path / name, lambda fh: fh.write(data))
        except OSError as exc:
            raise ExecutionError(f"cannot write {self.path / name} in the results store "
                                 f"({exc.strerror or exc}); check --cache") from None

    def write_file(self, name: str, data: bytes, *, inputs: str | None = None) -> None:
        """Store ``data`` as ``name`` in the run's folder: its checksum, then the file.
        ``inputs``: :func:`inputs_digest` of what the file was computed from; it is read
        back only for the same inputs."""
        self._write_checked(name, data, self._record(name, data, inputs=inputs))

    def _read_checked(self, name: str, chunk: int | None = None, inputs: str | None = None
                      ) -> tuple[bytes | None, str | None]:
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
            bound = str(record["bound"])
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
        if record.get("run") != self.key:
            return None, "from another run"
        if record.get("file") != name or record.get("chunk") != chunk:
            return None, "from another chunk"
        if record.get("inputs") != inputs:
            return None, "computed from other results"
        if _binding(record, data) != bound:
            return None, "edited: its checksum does not bind it to this run"
        return data, None

    def _discard(self, name: str) -> None:
        """Delete a file that failed its check (and its record), so it is written anew."""
        for victim in (self.path / name, self.path / (name + CHECK_SUFFIX)):
            try:
                victim.unlink(missing_ok=True)
            except OSError:
                pass  # a read-only store: the file is recomputed each time, never read

    def read_file(self, name: str, *, inputs: str | None = None) -> bytes | None:
        """The checked bytes of ``name``; None if it is missing or fails its check (then
        deleted, with a note: the caller recomputes it).  ``inputs`` as for
        :meth:`write_file`."""
        data, problem = self._read_checked(name, inputs=inputs)
        if problem:
            self._discard(name)
            note(f"results store file {name} of {self.path} was damaged ({problem}); "
                 "recomputing it")
        return data

    # ------------------------------------------------------------ chunks
    def chunk_path(self, index: int) -> Path:
        return self.path / f"chunk-{index:05d}.npz"

    def _rows(self, index: int) -> int | None:
        return None if self.rows is None else self.rows[index]

    def _check_chunk(self, index: int) -> tuple[dict[str, np.ndarray] | None, str | None]:
        """(the chunk's arrays, None) if the file is a checked chunk of results; (None,
        what is wrong) if not; (None, None) if there is none."""
        if self.rows is not None and not 0 <= index < len(self.rows):
            return None, "beyond the run's chunks"
        name = self.chunk_path(index).name
        data, problem = self._read_checked(name, chunk=index)
        if data is None:
            return None, problem
        try:
            arrays = _npz_arrays(data)
        except (ValueError, OSError, EOFError, zipfile.BadZipFile):
            return None, "not arrays (or pickled)"
        wrong = check_result(arrays, self.fields, self._rows(index))
        if wrong:
            return None, f"not results: {wrong}"
        return arrays, None

    def has(self, index: int) -> bool:
        return self._check_chunk(index)[0] is not None

    def save(self, index: int, arrays: Mapping[str, np.ndarray]) -> None:
        """Store chunk ``index``, if it is results (:func:`check_result`); else
        :class:`ExecutionError` and nothing is stored."""
        wrong = check_result(arrays, self.fields, self._rows(index))
        if wrong:
            raise ExecutionError(
                f"chunk {index} of the run came back as no result ({wrong}); nothing was "
                "stored for it (the finished chunks are kept: run again to compute the rest)")
        arrays = {k: arrays[k] for k in (self.fields or arrays)}
        data = _npz_bytes(arrays)
        name = self.chunk_path(index).name
        self._write_checked(name, data, self._record(name, data, chunk=index,
                                                     arrays=_spec(arrays)))
        self._held[index] = arrays

    def load(self, index: int) -> dict[str, np.ndarray]:
        """A chunk's arrays: those :meth:`completed` checked or :meth:`save` stored in this
        run, else checked from disk."""
        arrays = self._held.pop(index, None)
        if arrays is not None:
            return arrays
        arrays, problem = self._check_chunk(index)
        if arrays is None:
            self._discard(self.chunk_path(index).name)
            raise ExecutionError(
                f"results store chunk {index} of {self.path} cannot be read "
                f"({problem or 'missing'}); it was deleted: run again to recompute it")
        return arrays

    def completed(self) -> set[int]:
        """Indices of the chunks on disk that pass their check (temporary files are
        ignored).  Any that fail are deleted and left out, so the caller recomputes them,
        and named in one note on stderr."""
        good: set[int] = set()
        bad: dict[int, str] = {}
        for p in self.path.glob("chunk-*.npz"):
            try:
                index = int(p.stem.split("-")[1])
            except ValueError:
                continue
            arrays, problem = self._check_chunk(index)
            if arrays is not None:
                good.add(index)
                self._held[index] = arrays
            elif problem:
                bad[index] = problem
                self._discard(p.name)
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
