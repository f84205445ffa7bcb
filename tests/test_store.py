"""The results store checks every chunk and recomputes a damaged one; bad roots are bad input."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from jawlab.cli import main
from jawlab.errors import UsageError
from jawlab.experiments import solve_cases
from jawlab.experiments.execute import LocalExecutor
from jawlab.experiments.store import RunStore

FIELDS = ("food", "tmj_left", "tmj_right", "qpos")


class InProcess(LocalExecutor):
    """Runs tasks here and records how many it was given."""

    def __init__(self):
        super().__init__(1, quiet=True)
        self.ran = 0

    def run(self, fn, tasks, on_result, desc=""):
        for i, task in enumerate(tasks):
            on_result(i, fn(task))
            self.ran += 1


def _cases(params):
    return [(params.replace(**{"tmj.stiffness": k}), "P4") for k in (3e4, 1.2e5, 4.8e5)]


@pytest.fixture(scope="module")
def clean(tmp_path_factory, params):
    """A store of three one-case chunks from a clean run, and that run's results."""
    root = tmp_path_factory.mktemp("clean")
    result = solve_cases(_cases(params), executor=InProcess(), store_root=root, chunk_cases=1)
    assert result.stats.computed == 3
    return root, result


def _truncate(path):
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _flip_a_byte(path):
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x01
    path.write_bytes(bytes(data))


def _delete_checksum(path):
    path.with_name(path.name + ".sha256").unlink()


def _garble_checksum(path):
    path.with_name(path.name + ".sha256").write_text("{not json")


@pytest.mark.parametrize(("damage", "problem"), [
    (_truncate, "truncated"), (_flip_a_byte, "checksum mismatch"),
    (_delete_checksum, "no checksum"), (_garble_checksum, "unreadable checksum")])
def test_a_damaged_chunk_is_recomputed(clean, params, tmp_path, capsys, damage, problem):
    root = tmp_path / "store"
    shutil.copytree(clean[0], root)
    (run,) = root.iterdir()
    chunk = run / "chunk-00001.npz"
    original = chunk.read_bytes()
    damage(chunk)
    capsys.readouterr()

    executor = InProcess()
    again = solve_cases(_cases(params), executor=executor, store_root=root, chunk_cases=1)
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"jawlab: note: results store chunk 1 of {run} was damaged ({problem}); "
                   "recomputing it"]
    assert executor.ran == 1 and again.stats.computed == 1 and again.stats.reused == 2
    for field in FIELDS:
        assert getattr(again, field).tobytes() == getattr(clean[1], field).tobytes(), field
    assert chunk.read_bytes() == original  # rewritten byte for byte

    healed = InProcess()
    solve_cases(_cases(params), executor=healed, store_root=root, chunk_cases=1)
    assert healed.ran == 0 and capsys.readouterr().err == ""


def test_several_damaged_chunks_are_one_note(clean, params, tmp_path, capsys):
    root = tmp_path / "store"
    shutil.copytree(clean[0], root)
    (run,) = root.iterdir()
    _truncate(run / "chunk-00000.npz")
    _delete_checksum(run / "chunk-00002.npz")
    capsys.readouterr()
    executor = InProcess()
    again = solve_cases(_cases(params), executor=executor, store_root=root, chunk_cases=1)
    assert capsys.readouterr().err.strip().splitlines() == [
        f"jawlab: note: results store chunks 0, 2 of {run} were damaged (1 no checksum, "
        "1 truncated); recomputing them"]
    assert executor.ran == 2
    assert again.food.tobytes() == clean[1].food.tobytes()


def test_chunks_and_checksums_are_reproducible(tmp_path):
    """Two runs writing the same chunk leave the same bytes, in whichever order."""
    arrays = {"a": np.arange(12.0).reshape(3, 4), "b": np.array([1.0, 2, 3])}
    one = RunStore(tmp_path / "one", "t", {"x": 1})
    two = RunStore(tmp_path / "two", "t", {"x": 1})
    one.save(0, arrays)
    two.save(0, arrays)
    assert one.chunk_path(0).read_bytes() == two.chunk_path(0).read_bytes()
    record = json.loads(one.chunk_path(0).with_suffix(".npz.sha256").read_text())
    assert record["size"] == one.chunk_path(0).stat().st_size
    assert one.completed() == {0}
    loaded = one.load(0)
    assert set(loaded) == {"a", "b"} and (loaded["a"] == arrays["a"]).all()


def test_a_damaged_stored_file_reads_as_missing(tmp_path, capsys):
    store = RunStore(tmp_path, "t", {"x": 1})
    store.write_file("indices.csv", b"a,b\n1,2\n")
    assert store.read_file("indices.csv") == b"a,b\n1,2\n"
    assert store.read_file("other.csv") is None and capsys.readouterr().err == ""
    _flip_a_byte(store.path / "indices.csv")
    assert store.read_file("indices.csv") is None
    assert "indices.csv" in capsys.readouterr().err


def _not_a_folder(tmp_path):
    path = tmp_path / "a-file"
    path.write_text("not a folder")
    return str(path)


@pytest.mark.parametrize("root", [_not_a_folder, lambda tmp_path: "/proc/x"],
                         ids=["file", "proc"])
def test_an_unusable_store_root_is_bad_input(root, tmp_path, capsys):
    root = root(tmp_path)
    with pytest.raises(UsageError, match=f"--cache {root}: cannot keep the results store"):
        RunStore(root, "t", {"x": 1})
    code = main(["sensitivity", "oat", "--parameters", "tmj_stiffness", "--workers", "1",
                 "--cache", root, "--out", str(tmp_path / "out"), "--quiet"])
    assert code == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith(f"jawlab: error: --cache {root}: ")
