"""The same sweep on a real dask.distributed cluster (scheduler + 2 workers on 127.0.0.1)."""

import threading
import time

import pytest

from jawlab.experiments import oat
from jawlab.experiments.execute import DaskExecutor, ExecutionError, LocalExecutor, make_executor

pytestmark = pytest.mark.cluster
REDUCED = ("lateral_pterygoid_origin", "medial_pterygoid_insertion", "tmj_position",
           "tmj_stiffness", "food_stiffness")


@pytest.fixture(scope="module")
def local_reference(tmp_path_factory, params):
    return oat(params, executor=LocalExecutor(2, quiet=True), parameters=REDUCED,
               store_root=tmp_path_factory.mktemp("local"), chunk_cases=1)


def _same(a, b):
    for field in ("food", "tmj_left", "tmj_right", "qpos"):
        assert getattr(a.results, field).tobytes() == getattr(b.results, field).tobytes(), field


def test_cluster_gives_identical_results(cluster, local_reference, params, tmp_path):
    address, _, _ = cluster
    remote = oat(params, executor=DaskExecutor(address, quiet=True), parameters=REDUCED,
                 store_root=tmp_path, chunk_cases=1)
    assert remote.results.stats.computed == len(remote.design)
    _same(remote, local_reference)


def test_sweep_survives_a_lost_worker(cluster, local_reference, params, tmp_path):
    address, workers, kill = cluster
    result, error = {}, []

    def run():
        try:
            result["oat"] = oat(params, executor=DaskExecutor(address, quiet=True),
                                parameters=REDUCED, store_root=tmp_path, chunk_cases=1)
        except BaseException as exc:  # surfaced in the main thread below
            error.append(exc)

    thread = threading.Thread(target=run)
    thread.start()
    total = len(local_reference.design)
    deadline = time.monotonic() + 60
    while len(list(tmp_path.rglob("chunk-*.npz"))) < 3:
        assert time.monotonic() < deadline and thread.is_alive(), "run ended before the kill"
        time.sleep(0.005)
    done_at_kill = len(list(tmp_path.rglob("chunk-*.npz")))
    kill(workers[0])
    thread.join(timeout=120)
    assert not error, error
    assert done_at_kill < total  # the worker really died mid-run
    _same(result["oat"], local_reference)


def test_unreachable_scheduler_is_a_clear_error(params, tmp_path, free_port):
    executor = DaskExecutor(f"tcp://127.0.0.1:{free_port}", quiet=True, timeout=2)
    with pytest.raises(ExecutionError, match="cannot reach the dask scheduler"):
        oat(params, executor=executor, parameters=("tmj_stiffness",), store_root=tmp_path)


def test_scheduler_from_environment(monkeypatch):
    monkeypatch.setenv("JAWLAB_SCHEDULER", "tcp://127.0.0.1:9")
    assert isinstance(make_executor(), DaskExecutor)
    monkeypatch.delenv("JAWLAB_SCHEDULER")
    assert isinstance(make_executor(), LocalExecutor)
    with pytest.raises(ValueError, match="not both"):
        make_executor(2, "tcp://127.0.0.1:9")
