"""Faults injected into the outputs: every file whole or absent, a set written together,
one run at a time per output folder, a full disk or a name too long one line."""

from __future__ import annotations

import errno
import os
import subprocess
import sys
from pathlib import Path

import pytest

from jawlab.cli import main

CLI = "import sys; from jawlab.cli import main; sys.exit(main())"
OAT = ["sensitivity", "oat", "--parameters", "tmj_stiffness", "--workers", "1", "--quiet"]
OAT_FILES = {"design.csv", "peaks.csv", "raw.npz", "table4.csv"}


def _visible(folder: Path) -> set[str]:
    return {p.name for p in folder.iterdir() if not p.name.startswith(".")}


def _hidden(folder: Path) -> set[str]:
    return {p.name for p in folder.iterdir() if p.name.startswith(".")}


@pytest.fixture
def cache(tmp_path):
    return str(tmp_path / "cache")


def test_a_failure_part_way_through_a_set_writes_none_of_it(tmp_path, cache, monkeypatch,
                                                             capsys):
    """The disk fills while the third of the four files is written: nothing is left."""
    import pandas as pd

    real = pd.DataFrame.to_csv
    calls = []

    def to_csv(self, path=None, *args, **kwargs):
        calls.append(path)
        if len(calls) == 3:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        return real(self, path, *args, **kwargs)

    monkeypatch.setattr(pd.DataFrame, "to_csv", to_csv)
    out = tmp_path / "out"
    code = main([*OAT, "--cache", cache, "--out", str(out)])
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert code == 1, line
    assert line.startswith("jawlab: failed: ") and "No space left on device" in line
    assert not out.exists()  # the folder was created for this run only: gone again


def test_a_failed_rerun_leaves_the_previous_set_whole(tmp_path, cache, monkeypatch, capsys):
    import pandas as pd

    out = tmp_path / "out"
    assert main([*OAT, "--cache", cache, "--out", str(out)]) == 0
    before = {name: (out / name).read_bytes() for name in _visible(out)}
    assert set(before) == OAT_FILES

    real = pd.DataFrame.to_csv

    def to_csv(self, path=None, *args, **kwargs):
        if str(path).endswith("table4.csv"):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        return real(self, path, *args, **kwargs)

    monkeypatch.setattr(pd.DataFrame, "to_csv", to_csv)
    capsys.readouterr()
    assert main([*OAT, "--cache", cache, "--out", str(out), "--set", "tmj.stiffness=2e5"]) == 1
    assert {name: (out / name).read_bytes() for name in _visible(out)} == before
    assert not [h for h in _hidden(out) if "staging" in h]


@pytest.fixture
def tmpfs(tmp_path):
    """A 16 KiB file system, if this process may mount one (root in a container)."""
    mount = tmp_path / "small"
    mount.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=16k", "tmpfs", str(mount)],
                          capture_output=True)
    if done.returncode != 0:
        pytest.skip("cannot mount a tmpfs here (the injected ENOSPC tests cover it)")
    yield mount
    subprocess.run(["umount", "-l", str(mount)], check=False)


def test_a_full_disk_is_one_line_and_no_partial_file(tmpfs, cache, capsys):
    out = tmpfs / "out"
    code = main([*OAT, "--cache", cache, "--out", str(out)])
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert code == 1, line
    assert "No space left on device" in line and str(out) in line
    assert not out.exists() or not list(out.iterdir())


def test_a_full_disk_for_a_single_output_file(tmpfs, capsys):
    fd = os.open(tmpfs / "filler", os.O_WRONLY | os.O_CREAT)
    try:  # fill the disk to the last byte
        while os.write(fd, b"x" * 512):
            pass
    except OSError:
        pass
    finally:
        os.close(fd)
    target = tmpfs / "params.toml"
    code = main(["params", "-o", str(target)])
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert code == 1, line
    assert "No space left on device" in line
    assert not target.exists() and {p.name for p in tmpfs.iterdir()} == {"filler"}


@pytest.mark.parametrize("where", ["out", "file"])
def test_a_name_too_long_is_bad_input(tmp_path, cache, capsys, where):
    long = "x" * 300
    if where == "out":
        argv = [*OAT, "--cache", cache, "--out", str(tmp_path / long)]
    else:
        argv = ["params", "-o", str(tmp_path / f"{long}.toml")]
    code = main(argv)
    err = capsys.readouterr().err
    (line,) = err.strip().splitlines()
    assert code == 2, line
    assert "name too long" in line.lower() and "internal error" not in line
    assert list(tmp_path.iterdir()) == [] or not any(p.name.startswith("x") for p in
                                                     tmp_path.iterdir())


def test_a_second_run_into_the_same_out_refuses_naming_the_first(tmp_path, cache, capsys):
    """A run holding the folder (here: a process that took the lock and sleeps)."""
    out = tmp_path / "out"
    holder = subprocess.Popen(
        [sys.executable, "-c",
         "import sys, time; from pathlib import Path; from jawlab.outputs import OutputSet; "
         "s = OutputSet(Path(sys.argv[1]), '--out'); s.claim(); print('held', flush=True); "
         "time.sleep(60)", str(out)],
        stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        code = main([*OAT, "--cache", cache, "--out", str(out)])
        (line,) = capsys.readouterr().err.strip().splitlines()
        assert code == 2, line
        assert f"PID {holder.pid}" in line and str(out) in line
        assert _visible(out) == set()
    finally:
        holder.kill()
        holder.communicate()
    assert main([*OAT, "--cache", cache, "--out", str(out)]) == 0  # the lock died with it
    assert _visible(out) == OAT_FILES


def test_two_concurrent_runs_never_leave_an_unreadable_file(tmp_path, cache):
    """Both start at once: one writes, the other refuses in one line; samples.npz loads."""
    import numpy as np

    out = tmp_path / "out"
    argv = ["sensitivity", "sobol", "--n", "8", "--inputs", "tmj_stiffness,food_stiffness",
            "--quiet", "--cache", cache, "--out", str(out)]
    procs = [subprocess.Popen([sys.executable, "-c", CLI, *argv], stderr=subprocess.PIPE,
                              text=True) for _ in range(2)]
    results = []
    for p in procs:
        _, err = p.communicate(timeout=300)
        results.append((p.returncode, err))
    codes = sorted(code for code, _ in results)
    assert codes in ([0, 0], [0, 2]), results
    for code, err in results:
        if code == 2:
            assert len(err.strip().splitlines()) == 1 and "PID" in err
    with np.load(out / "samples.npz") as npz:
        assert npz["Y"].shape[0] == npz["X"].shape[0]


def test_a_rerun_with_fewer_files_says_which_are_left_from_before(tmp_path, cache, capsys):
    out = tmp_path / "out"
    base = ["sensitivity", "sobol", "--n", "8", "--inputs", "tmj_stiffness,food_stiffness",
            "--quiet", "--cache", cache, "--out", str(out)]
    assert main([*base, "--second-order"]) == 0
    assert "sobol_s2.csv" in _visible(out)
    capsys.readouterr()
    assert main(base) == 0
    err = capsys.readouterr().err
    assert "sobol_s2.csv" in err and "earlier run" in err, err


def test_an_interrupt_while_writing_leaves_the_old_set(tmp_path, cache, monkeypatch, capsys):
    import pandas as pd

    out = tmp_path / "out"
    assert main([*OAT, "--cache", cache, "--out", str(out)]) == 0
    before = {name: (out / name).read_bytes() for name in _visible(out)}
    real = pd.DataFrame.to_csv

    def to_csv(self, path=None, *args, **kwargs):
        if str(path).endswith("table4.csv"):
            raise KeyboardInterrupt
        return real(self, path, *args, **kwargs)

    monkeypatch.setattr(pd.DataFrame, "to_csv", to_csv)
    capsys.readouterr()
    assert main([*OAT, "--cache", cache, "--out", str(out), "--set",
                 "tmj.stiffness=2e5"]) == 130
    assert {name: (out / name).read_bytes() for name in _visible(out)} == before
