"""The same sweep on a real dask.distributed cluster (scheduler + 2 workers on 127.0.0.1)."""

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from jawlab.cli import main
from jawlab.experiments import oat
from jawlab.experiments.execute import DaskExecutor, ExecutionError, LocalExecutor, make_executor

pytestmark = pytest.mark.cluster
DASK = str(Path(sys.executable).with_name("dask"))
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


def _noop(i: int, result) -> None:
    pass


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


def test_refused_connection_fails_at_once(params, tmp_path, free_port, capsys):
    address = f"tcp://127.0.0.1:{free_port}"  # nothing listens there
    executor = DaskExecutor(address, quiet=True)  # the default 20 s connect timeout
    start = time.monotonic()
    with pytest.raises(ExecutionError, match=f"scheduler at {address} refused the connection"):
        executor.run(abs, [1], _noop)
    assert time.monotonic() - start < 5
    code = main(["sensitivity", "oat", "--parameters", "tmj_stiffness", "--scheduler", address,
                 "--cache", str(tmp_path / "cache"), "--out", str(tmp_path / "out"), "--quiet"])
    assert code == 1
    assert "refused the connection" in _one_line(capsys.readouterr().err)


def test_unknown_scheme_is_bad_input(tmp_path, capsys):
    with pytest.raises(ValueError, match="unknown scheme 'foo'"):
        make_executor(scheduler="foo://127.0.0.1:1")
    start = time.monotonic()
    code = main(["sensitivity", "oat", "--parameters", "tmj_stiffness", "--scheduler",
                 "foo://127.0.0.1:1", "--cache", str(tmp_path / "cache"),
                 "--out", str(tmp_path / "out"), "--quiet"])
    assert code == 2
    assert "unknown scheme 'foo'" in _one_line(capsys.readouterr().err)
    assert time.monotonic() - start < 5  # rejected before connecting


@pytest.fixture
def lone_scheduler(free_port):
    """A dask scheduler with no workers, as its own process on 127.0.0.1."""
    from distributed import Client

    address = f"tcp://127.0.0.1:{free_port}"
    proc = subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", str(free_port),
                             "--no-dashboard"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                with Client(address, timeout=5):
                    break
            except (OSError, TimeoutError):
                assert time.monotonic() < deadline, "scheduler never started"
                time.sleep(0.5)
        yield address
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)


def test_no_workers_fails_after_the_wait(lone_scheduler, tmp_path, capsys):
    executor = DaskExecutor(lone_scheduler, quiet=True, worker_wait=2)
    outcome: list[BaseException] = []

    def run():
        try:
            executor.run(abs, [1, 2], _noop)
        except BaseException as exc:  # examined below
            outcome.append(exc)

    start = time.monotonic()
    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(timeout=60)
    assert not thread.is_alive(), "still waiting for workers after 60 s"
    assert time.monotonic() - start >= 2  # it did wait
    assert len(outcome) == 1 and isinstance(outcome[0], ExecutionError), outcome
    assert "has no workers (waited 2 s; 2 chunks unfinished)" in str(outcome[0])
    code = main(["sensitivity", "oat", "--parameters", "tmj_stiffness", "--scheduler",
                 lone_scheduler, "--worker-wait", "2", "--cache", str(tmp_path / "cache"),
                 "--out", str(tmp_path / "out"), "--quiet"])
    assert code == 1
    assert "has no workers" in _one_line(capsys.readouterr().err)


def test_worker_wait_from_environment(monkeypatch):
    assert make_executor(scheduler="tcp://127.0.0.1:9").worker_wait == 60
    monkeypatch.setenv("JAWLAB_WORKER_WAIT", "7.5")
    assert make_executor(scheduler="tcp://127.0.0.1:9").worker_wait == 7.5
    assert make_executor(scheduler="tcp://127.0.0.1:9", worker_wait=3).worker_wait == 3
    monkeypatch.setenv("JAWLAB_WORKER_WAIT", "soon")
    with pytest.raises(ValueError, match="JAWLAB_WORKER_WAIT"):
        make_executor(scheduler="tcp://127.0.0.1:9")
    with pytest.raises(ValueError, match="--worker-wait"):
        make_executor(scheduler="tcp://127.0.0.1:9", worker_wait=0)


def test_scheduler_from_environment(monkeypatch):
    monkeypatch.setenv("JAWLAB_SCHEDULER", "tcp://127.0.0.1:9")
    assert isinstance(make_executor(), DaskExecutor)
    monkeypatch.delenv("JAWLAB_SCHEDULER")
    assert isinstance(make_executor(), LocalExecutor)
    with pytest.raises(ValueError, match="not both"):
        make_executor(2, "tcp://127.0.0.1:9")
