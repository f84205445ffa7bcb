"""Where results are written: whole files, whole sets, one run per folder.

An output folder is checked before any work starts.  A command's files are a *set*
(:class:`OutputSet`): each is written under a hidden staging folder inside the output
folder (same file system), and only when all are written are they renamed into place,
one after another with Ctrl-C and SIGTERM held off, so a reader sees the previous set
or the new one, never a half-written file or a mixture.  A run that fails or is
interrupted leaves the folder as it was (and removes a folder it created).  The files
of the last set are listed in ``.jawlab-outputs.json``; a rerun that writes fewer
files says which ones are left from the earlier run.

A folder is held by one run at a time: the run takes an exclusive lock
(``fcntl.flock`` on ``.jawlab-lock``, which holds its PID) before any work, and a
second run into the same folder refuses in one line naming the first one's PID.  The
lock dies with its process, however it ends.

A leaf module: the command line and the book's rerun command use it.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import shutil
import signal
import sys
import tempfile
import threading
from collections.abc import Callable, Iterator
from pathlib import Path

from jawlab.errors import ExecutionError, UsageError

LOCK_NAME = ".jawlab-lock"
MANIFEST_NAME = ".jawlab-outputs.json"
STAGING_PREFIX = ".jawlab-staging-"


def _note(message: str) -> None:
    print(f"jawlab: note: {message}", file=sys.stderr, flush=True)


#: File-system errors that the path the user gave explains (bad input, exit 2); the others
#: (a full disk, an I/O error) are failures (exit 1).
USER_PATH_ERRNOS = frozenset({errno.ENAMETOOLONG, errno.ENOENT, errno.ENOTDIR, errno.EISDIR,
                              errno.ELOOP, errno.EACCES, errno.EPERM, errno.EROFS})


def write_error(exc: OSError, target: Path | str, option: str | None = None,
                what: str = "") -> Exception:
    """The one-line error for ``exc`` raised writing ``target``: bad input naming the
    option (a name too long, no such folder, no permission) or a failure (a full disk)."""
    reason = exc.strerror or str(exc)
    if exc.errno == errno.ENAMETOOLONG:
        return UsageError(f"{option + ' ' if option else ''}{target}: name too long "
                          f"({reason}); give a shorter path")
    if exc.errno in USER_PATH_ERRNOS and option:
        return UsageError(f"{option} {target}: cannot write there ({reason})")
    hint = {errno.ENOSPC: "; free some space or write elsewhere",
            errno.EDQUOT: "; free some space or write elsewhere"}
    return ExecutionError(f"cannot write {target} ({reason}){what}"
                          f"{hint.get(exc.errno, '')}")


def atomic_write(path: Path, write: Callable[[Path], None]) -> None:
    """``write(tmp)`` to a temporary name beside ``path``, then rename it into place: the
    file is whole or absent (the temporary name is removed on any failure)."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name[:200]}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_file(text: str | bytes, output: str, option: str = "-o") -> None:
    """Write one output file (``-o FILE``) whole or not at all; OSErrors as one line."""
    path = Path(output)
    data = text.encode("utf-8") if isinstance(text, str) else text
    try:
        path.parent.mkdir(parents=True, exist_ok=True)

        def put(tmp: Path) -> None:
            with open(tmp, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())

        atomic_write(path, put)
    except OSError as exc:
        raise write_error(exc, output, option) from None


def _nearest_existing(path: Path) -> Path:
    """``path`` itself if it exists, else its nearest existing parent (where a folder or
    a file would be created)."""
    while not path.exists():
        path = path.parent
    return path


def check_out_file(text: str, option: str = "-o") -> Path:
    """An output file (``-o FILE``), checked before any work: not a folder, and in a
    folder this process can write (it may not exist yet: it is created with the file)."""
    path = Path(text)
    if path.is_dir():
        raise UsageError(f"{option} {text}: is a folder, not a file")
    parent = _nearest_existing(path.parent)
    try:
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError:
        raise UsageError(f"{option} {text}: cannot write there ({parent} is not a "
                         "writable folder)") from None
    return path


def check_out_dir(text: str, option: str = "--out") -> Path:
    """An output folder, checked before any work (it may not exist yet, but it must be
    creatable: no file in its place, its nearest existing parent a writable folder); it
    is created only when the results are written (:func:`make_out_dir`)."""
    path = Path(text)
    try:
        if path.exists() and not path.is_dir():
            raise UsageError(f"{option} {text}: is a file, not a folder")
        parent = _nearest_existing(path)
        for part in path.parts:
            if len(os.fsencode(part)) > os.pathconf(parent, "PC_NAME_MAX"):
                raise OSError(errno.ENAMETOOLONG, os.strerror(errno.ENAMETOOLONG), text)
    except OSError as exc:
        if exc.errno == errno.ENAMETOOLONG:
            raise UsageError(f"{option} {text}: name too long ({exc.strerror}); give a "
                             "shorter path") from None
        raise UsageError(f"{option} {text}: cannot use it ({exc.strerror})") from None
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise UsageError(f"{option} {text}: cannot create a folder there ({parent} is not a "
                         "writable folder)")
    return path


def make_out_dir(path: Path, option: str = "--out") -> Path:
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        if exc.errno == errno.ENAMETOOLONG:
            raise UsageError(f"{option} {path}: name too long ({exc.strerror})") from None
        raise UsageError(f"{option} {path}: cannot create output folder ({exc.strerror})") from None
    return path


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """Ctrl-C and SIGTERM delivered after the block, not during it (main thread only)."""
    held = {signal.SIGINT, signal.SIGTERM}
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


class OutputSet:
    """The files one command writes into ``path``, as a set (see the module docstring).

    ``claim()`` checks the folder, creates it if need be and locks it; ``writing()`` is
    the block in which the files are written, each to :meth:`stage` (``name``'s place in
    the staging folder); when the block ends without an error they are renamed into
    place.  ``release()`` unlocks, and removes the folder if this run created it and
    wrote nothing.  ``out / name`` is a file's final path.
    """

    def __init__(self, path: Path | str, option: str = "--out"):
        self.path = Path(path)
        self.option = option
        self._fd: int | None = None
        self._created: list[Path] = []
        self._staging: Path | None = None

    def __truediv__(self, name: str) -> Path:
        return self.path / name

    def __str__(self) -> str:
        return str(self.path)

    def __fspath__(self) -> str:
        return str(self.path)

    # ------------------------------------------------------------ the lock
    def claim(self) -> OutputSet:
        check_out_dir(str(self.path), self.option)
        missing = []
        parent = self.path
        while not parent.exists():
            missing.append(parent)
            parent = parent.parent
        make_out_dir(self.path, self.option)
        self._created = missing  # deepest first
        try:
            self._lock()
        except BaseException:
            self._remove_created()
            raise
        return self

    def _lock(self) -> None:
        lock = self.path / LOCK_NAME
        while True:
            try:
                fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
            except OSError as exc:
                raise write_error(exc, lock, self.option) from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                try:
                    pid = os.pread(fd, 32, 0).decode(errors="replace").strip()
                except OSError:
                    pid = ""
                os.close(fd)
                who = f"another jawlab run (PID {pid})" if pid.isdigit() else "another jawlab run"
                raise UsageError(f"{self.option} {self.path}: {who} is writing there; wait for "
                                 f"it to finish or give another {self.option}") from None
            except OSError:
                os.close(fd)  # a file system without locks: go on unlocked
                return
            try:  # the last holder may have removed the file between our open and lock
                same = os.stat(lock).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._fd = fd
        for stale in self.path.glob(STAGING_PREFIX + "*"):  # of a killed run: we hold the lock
            shutil.rmtree(stale, ignore_errors=True)

    def release(self) -> None:
        self._drop_staging()
        if self._fd is not None:
            with contextlib.suppress(OSError):
                (self.path / LOCK_NAME).unlink()
            os.close(self._fd)
            self._fd = None
        self._remove_created()

    def _remove_created(self) -> None:
        for folder in self._created:  # deepest first; only if nothing was written
            try:
                folder.rmdir()
            except OSError:
                break
        self._created = []

    # ------------------------------------------------------------ the set
    def stage(self, name: str) -> Path:
        """Where to write ``name`` now (it moves to ``self / name`` at the end of
        :meth:`writing`)."""
        if self._staging is None:
            raise RuntimeError("OutputSet.stage outside writing()")
        return self._staging / name

    @property
    def staging(self) -> Path:
        """The staging folder itself (for a writer that names its own files)."""
        if self._staging is None:
            raise RuntimeError("OutputSet.staging outside writing()")
        return self._staging

    def _drop_staging(self) -> None:
        if self._staging is not None:
            shutil.rmtree(self._staging, ignore_errors=True)
            self._staging = None

    @contextlib.contextmanager
    def writing(self) -> Iterator[OutputSet]:
        if self._fd is None and not self.path.exists():
            make_out_dir(self.path, self.option)
        try:
            self._staging = Path(tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=self.path))
        except OSError as exc:
            raise write_error(exc, self.path, self.option) from None
        try:
            try:
                yield self
            except OSError as exc:
                name = Path(exc.filename).name if exc.filename else ""
                target = self.path / name if name else self.path
                raise write_error(exc, target, self.option,
                                  f"; nothing was written to {self.path}") from None
            self._commit()
        finally:
            self._drop_staging()

    def _commit(self) -> None:
        staged = sorted(p.name for p in self._staging.iterdir())
        previous = self._previous_files()
        manifest = json.dumps({"files": staged, "pid": os.getpid()}, indent=1)
        try:
            (self._staging / MANIFEST_NAME).write_text(manifest)
            for name in staged:  # flushed to disk before any is renamed into place
                with open(self._staging / name, "rb") as fh:
                    os.fsync(fh.fileno())
        except OSError as exc:
            raise write_error(exc, self.path, self.option,
                              f"; nothing was written to {self.path}") from None
        with _signals_held():
            for name in staged:
                os.replace(self._staging / name, self.path / name)
            os.replace(self._staging / MANIFEST_NAME, self.path / MANIFEST_NAME)
            self._created = []  # written: keep the folder
        left = [name for name in previous if name not in staged and (self.path / name).exists()]
        if left:
            _note(f"{self.path} also holds {', '.join(left)} from an earlier run (not "
                  "written by this one)")

    def _previous_files(self) -> list[str]:
        try:
            files = json.loads((self.path / MANIFEST_NAME).read_text())["files"]
            return [str(f) for f in files if isinstance(f, str) and "/" not in f]
        except (OSError, ValueError, KeyError, TypeError):
            return []
