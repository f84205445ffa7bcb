"""One path for errors: a file-system OSError anywhere is one line (exit 1, or 2 when a
path the user gave explains it), never "internal error"; JAWLAB_DEBUG=1 shows the
traceback."""

from __future__ import annotations

import errno
import os

import pytest

import jawlab.cli as cli
from jawlab.cli import main


def _raising(exc):
    def command(args):
        raise exc
    return command


@pytest.mark.parametrize(("code", "exc", "words"), [
    (1, OSError(errno.EIO, os.strerror(errno.EIO), "/data/store/chunk-00001.npz"),
     ["jawlab: failed: ", "chunk-00001.npz", os.strerror(errno.EIO)]),
    (1, OSError(errno.EMFILE, os.strerror(errno.EMFILE)), ["ulimit -n"]),
    (1, OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), "/elsewhere/x.tmp"),
     ["free some space"]),
    (1, ConnectionResetError(errno.ECONNRESET, os.strerror(errno.ECONNRESET)),
     [os.strerror(errno.ECONNRESET)]),
], ids=["eio", "emfile", "enospc", "connection"])
def test_an_oserror_is_one_line_and_exit_1(monkeypatch, capsys, code, exc, words):
    monkeypatch.setattr(cli, "cmd_params", _raising(exc))
    assert main(["params"]) == code
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "internal error" not in line
    for word in words:
        assert word in line, line


def test_an_oserror_on_a_path_the_user_gave_is_bad_input(monkeypatch, tmp_path, capsys):
    target = tmp_path / "p.toml"
    monkeypatch.setattr(cli, "cmd_params", _raising(
        PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(target))))
    assert main(["params", "-o", str(target)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith(f"jawlab: error: --output {target}: ")


def test_debug_shows_the_traceback(monkeypatch):
    monkeypatch.setattr(cli, "cmd_params", _raising(OSError(errno.EIO, "I/O error", "/x")))
    monkeypatch.setenv("JAWLAB_DEBUG", "1")
    with pytest.raises(OSError, match="I/O error"):
        main(["params"])


def test_an_unwritable_cache_file_mid_run_is_one_line(tmp_path, capsys):
    """A read-only results store folder (chunks cannot be written): one line, exit 1 or 2."""
    cache = tmp_path / "cache"
    argv = ["sensitivity", "oat", "--parameters", "tmj_stiffness", "--workers", "1",
            "--quiet", "--cache", str(cache), "--out", str(tmp_path / "out")]
    assert main(argv) == 0
    (run,) = cache.iterdir()
    for p in run.iterdir():
        p.unlink()
    run.chmod(0o500)
    try:
        code = main(argv)
    finally:
        run.chmod(0o700)
    err = capsys.readouterr().err
    if os.geteuid() == 0:  # root writes anyway
        assert code == 0
        return
    (line,) = err.strip().splitlines()
    assert code in (1, 2) and "internal error" not in line
