"""Faults injected into the results store: it holds only results.

A worker that returns something other than a finished array of the expected shape
(an exception object, NaN, the wrong shape or dtype) stores nothing; a chunk that is
pickled, copied from another run, moved to another index, or edited with its checksum
recomputed is detected on reading, deleted and recomputed with one note; the cached
indices are bound to the outputs they were computed from.
"""

from __future__ import annotations

import hashlib
import json
import shutil

import numpy as np
import pytest

from jawlab.errors import ExecutionError
from jawlab.experiments import global_sensitivity as gsa
from jawlab.experiments import solve_cases
from jawlab.experiments.execute import LocalExecutor

FIELDS = ("food", "tmj_left", "tmj_right", "qpos")
INPUTS = "tmj_stiffness,food_stiffness"


class InProcess(LocalExecutor):
    """Runs tasks here; ``spoil(chunk, result)`` may replace what a task returned."""

    def __init__(self, spoil=None):
        super().__init__(1, quiet=True)
        self.ran = 0
        self.spoil = spoil

    def run(self, fn, tasks, on_result, desc=""):
        for i, task in enumerate(tasks):
            result = fn(task)
            self.ran += 1
            on_result(i, self.spoil(i, result) if self.spoil else result)


def _cases(params, scale=1.0):
    return [(params.replace(**{"tmj.stiffness": k * scale}), "P4") for k in (3e4, 1.2e5, 4.8e5)]


@pytest.fixture(scope="module")
def clean(tmp_path_factory, params):
    root = tmp_path_factory.mktemp("clean")
    result = solve_cases(_cases(params), executor=InProcess(), store_root=root, chunk_cases=1)
    return root, result


def _same(result, clean_result):
    for field in FIELDS:
        assert getattr(result, field).tobytes() == getattr(clean_result, field).tobytes(), field


def _copy(clean, tmp_path):
    root = tmp_path / "store"
    shutil.copytree(clean[0], root)
    (run,) = root.iterdir()
    return root, run


def _recompute_checksum(chunk):
    """What a user (or a script) editing a chunk would do: the record's size and SHA-256
    of the new bytes."""
    record_path = chunk.with_name(chunk.name + ".sha256")
    record = json.loads(record_path.read_text())
    data = chunk.read_bytes()
    record.update(size=len(data), sha256=hashlib.sha256(data).hexdigest())
    record_path.write_text(json.dumps(record))


def _edit_values(chunk):
    import io

    with np.load(chunk) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays["food"] = arrays["food"] * 1.5
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    chunk.write_bytes(buf.getvalue())
    _recompute_checksum(chunk)


def _pickle_it(chunk):
    import io

    buf = io.BytesIO()
    np.savez(buf, food=np.array([RuntimeError("cancelled")], dtype=object))
    chunk.write_bytes(buf.getvalue())
    _recompute_checksum(chunk)


def _swap_with_chunk_0(chunk):
    other = chunk.with_name("chunk-00000.npz")
    for suffix in ("", ".sha256"):
        shutil.copyfile(other.with_name(other.name + suffix), chunk.with_name(chunk.name + suffix))


@pytest.mark.parametrize("forge", [_edit_values, _pickle_it, _swap_with_chunk_0],
                         ids=["edited", "pickled", "other-index"])
def test_a_forged_chunk_is_detected_deleted_and_recomputed(clean, params, tmp_path, capsys,
                                                             forge):
    root, run = _copy(clean, tmp_path)
    forge(run / "chunk-00001.npz")
    capsys.readouterr()
    executor = InProcess()
    again = solve_cases(_cases(params), executor=executor, store_root=root, chunk_cases=1)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("jawlab: note: results store chunk 1 of ")
    assert "recomputing it" in err[0]
    assert executor.ran == 1
    _same(again, clean[1])
    healed = InProcess()
    solve_cases(_cases(params), executor=healed, store_root=root, chunk_cases=1)
    assert healed.ran == 0 and capsys.readouterr().err == ""


def test_a_chunk_copied_from_another_run_is_detected(clean, params, tmp_path, capsys):
    root, run = _copy(clean, tmp_path)
    other = solve_cases(_cases(params, 2.0), executor=InProcess(), store_root=root,
                        chunk_cases=1)
    for suffix in ("", ".sha256"):
        shutil.copyfile(other.stats.path / f"chunk-00002.npz{suffix}",
                        run / f"chunk-00002.npz{suffix}")
    capsys.readouterr()
    executor = InProcess()
    again = solve_cases(_cases(params), executor=executor, store_root=root, chunk_cases=1)
    assert executor.ran == 1
    assert "chunk 2" in capsys.readouterr().err
    _same(again, clean[1])


def _exception(i, result):
    return RuntimeError("FutureCancelledError") if i == 1 else result


def _nan(i, result):
    if i == 1:
        result = dict(result)
        result["food"] = np.full_like(result["food"], np.nan)
    return result


def _wrong_shape(i, result):
    return {k: v[:, :10] for k, v in result.items()} if i == 1 else result


def _float32(i, result):
    return {k: v.astype(np.float32) for k, v in result.items()} if i == 1 else result


def _huge(i, result):
    if i == 1:
        result = dict(result)
        result["tmj_left"] = result["tmj_left"] * 1e30
    return result


@pytest.mark.parametrize("spoil", [_exception, _nan, _wrong_shape, _float32, _huge],
                         ids=["exception", "nan", "shape", "float32", "out-of-range"])
def test_a_worker_returning_no_result_stores_nothing(clean, params, tmp_path, spoil):
    root = tmp_path / "store"
    with pytest.raises(ExecutionError, match="chunk 1") as info:
        solve_cases(_cases(params), executor=InProcess(spoil), store_root=root, chunk_cases=1)
    assert "\n" not in str(info.value)
    (run,) = root.iterdir()
    assert not (run / "chunk-00001.npz").exists()
    assert (run / "chunk-00000.npz").exists()  # the finished chunk is kept
    executor = InProcess()
    again = solve_cases(_cases(params), executor=executor, store_root=root, chunk_cases=1)
    assert executor.ran == 2  # chunks 1 and 2; never a dead end
    _same(again, clean[1])


def test_no_chunk_is_ever_pickled(clean):
    for chunk in clean[0].rglob("chunk-*.npz"):
        with np.load(chunk, allow_pickle=False) as npz:
            assert all(npz[k].dtype == np.float64 for k in npz.files)


@pytest.fixture(scope="module")
def sobol_store(tmp_path_factory, params):
    root = tmp_path_factory.mktemp("sobol")
    result = gsa.run("sobol", params, n=8, seed=5, inputs=INPUTS, store_root=root)
    return root, result


def test_edited_indices_are_recomputed(sobol_store, params, tmp_path, capsys):
    root = tmp_path / "store"
    shutil.copytree(sobol_store[0], root)
    (indices,) = root.rglob("indices-*.csv")
    text = indices.read_text().splitlines()
    header, first = text[0], text[1].split(",")
    column = header.split(",").index("ST")
    first[column] = "0.999"
    indices.write_text("\n".join([header, ",".join(first), *text[2:]]) + "\n")
    _recompute_checksum(indices)
    capsys.readouterr()
    again = gsa.run("sobol", params, n=8, seed=5, inputs=INPUTS, store_root=root)
    assert "indices" in capsys.readouterr().err
    assert again.indices.equals(sobol_store[1].indices)


def test_indices_are_bound_to_the_outputs_of_their_chunks(sobol_store, params, tmp_path,
                                                          capsys):
    """Indices kept beside chunks that were replaced (here: by chunks of the same shape from
    another seed) are not reused for the new outputs."""
    root = tmp_path / "store"
    shutil.copytree(sobol_store[0], root)
    (indices,) = root.rglob("indices-*.csv")
    run = indices.parent
    other = gsa.run("sobol", params, n=8, seed=6, inputs=INPUTS, store_root=tmp_path / "b")
    (other_run,) = [p.parent for p in (tmp_path / "b").rglob("chunk-00000.npz")]
    # Forge chunk 0 of the first run from the second's values, checksum recomputed.
    import io
    with np.load(other_run / "chunk-00000.npz") as npz:
        arrays = {k: npz[k] for k in npz.files}
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    (run / "chunk-00000.npz").write_bytes(buf.getvalue())
    _recompute_checksum(run / "chunk-00000.npz")
    capsys.readouterr()
    again = gsa.run("sobol", params, n=8, seed=5, inputs=INPUTS, store_root=root)
    assert "chunk 0" in capsys.readouterr().err
    assert again.Y.tobytes() == sobol_store[1].Y.tobytes()
    assert again.indices.equals(sobol_store[1].indices)
    assert not other.Y.tobytes() == sobol_store[1].Y.tobytes()
