"""Faults injected into dask: it never hangs and never poisons the store."""

from __future__ import annotations

import http.server
import os
import socket
import sys
import threading
import time
from pathlib import Path

import pytest

from jawlab.cli import main

OAT = ["sensitivity", "oat", "--parameters", "tmj_stiffness", "--quiet"]
DASK = str(Path(sys.executable).with_name("dask"))


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


@pytest.mark.parametrize("garbage", ["garbage", "not an address", "tcp://", "::::"])
def test_a_garbage_scheduler_variable_is_bad_input(monkeypatch, tmp_path, capsys, garbage):
    monkeypatch.setenv("JAWLAB_SCHEDULER", garbage)
    start = time.monotonic()
    code = main([*OAT, "--cache", str(tmp_path / "c"), "--out", str(tmp_path / "o")])
    line = _one_line(capsys.readouterr().err)
    assert code == 2, line
    assert "$JAWLAB_SCHEDULER" in line and "--scheduler" not in line.split(":")[2]
    assert time.monotonic() - start < 10
    assert not (tmp_path / "o").exists()


def test_workers_on_the_command_line_win_over_the_variable(monkeypatch, tmp_path, capsys,
                                                          free_port):
    monkeypatch.setenv("JAWLAB_SCHEDULER", f"tcp://127.0.0.1:{free_port}")
    code = main([*OAT, "--workers", "1", "--cache", str(tmp_path / "c"),
                 "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 0, err
    assert "--scheduler" not in err


@pytest.fixture
def silent_socket():
    """Accepts connections and never says a word."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    held = []
    stop = threading.Event()

    def serve():
        server.settimeout(0.2)
        while not stop.is_set():
            try:
                held.append(server.accept()[0])
            except OSError:
                pass

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    stop.set()
    thread.join()
    for conn in held:
        conn.close()
    server.close()


@pytest.fixture
def http_server():
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.SimpleHTTPRequestHandler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"tcp://127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()


@pytest.mark.parametrize("endpoint", ["silent_socket", "http_server"])
def test_an_endpoint_that_is_no_scheduler_fails_in_bounded_time(request, tmp_path, capsys,
                                                                 monkeypatch, endpoint):
    address = request.getfixturevalue(endpoint)
    monkeypatch.setenv("JAWLAB_CONNECT_TIMEOUT", "3")
    start = time.monotonic()
    code = main([*OAT, "--scheduler", address, "--cache", str(tmp_path / "c"),
                 "--out", str(tmp_path / "o")])
    took = time.monotonic() - start
    line = _one_line(capsys.readouterr().err)
    assert code == 1, line
    assert address in line and "internal error" not in line
    assert took < 3 + 5, took


def test_the_connect_timeout_option_is_checked(tmp_path, capsys):
    code = main([*OAT, "--scheduler", "tcp://127.0.0.1:1", "--connect-timeout", "0",
                 "--cache", str(tmp_path / "c"), "--out", str(tmp_path / "o")])
    assert code == 2 and "--connect-timeout" in _one_line(capsys.readouterr().err)


@pytest.mark.parametrize("via", ["api", "cli"])
def test_a_scheduler_killed_mid_run_fails_fast_and_keeps_the_finished_chunks(
        cluster, tmp_path, capsys, params, via):
    """Kill the scheduler after a few chunks: one line (exit 1) within 15 s; the store
    holds only results; a local rerun resumes and matches a clean run byte for byte."""
    from jawlab.errors import ExecutionError
    from jawlab.experiments import oat
    from jawlab.experiments.execute import DaskExecutor

    address, _, _ = cluster  # conftest.py: scheduler and two workers, own processes
    parameters = ("lateral_pterygoid_origin", "medial_pterygoid_insertion", "tmj_position",
                  "tmj_stiffness", "food_stiffness")
    cache = tmp_path / "cache"
    outcome = []

    def run():
        try:
            if via == "cli":
                outcome.append(main(["sensitivity", "oat", "--parameters", ",".join(parameters),
                                     "--scheduler", address, "--cache", str(cache), "--quiet",
                                     "--out", str(tmp_path / "o")]))
            else:
                oat(params, executor=DaskExecutor(address, quiet=True), parameters=parameters,
                    store_root=cache, chunk_cases=1)
                outcome.append("finished")
        except ExecutionError as exc:
            outcome.append(exc)
        except BaseException as exc:  # noqa: BLE001 - reported below
            outcome.append(exc)

    scheduler = _scheduler_pid(address)
    thread = threading.Thread(target=run)
    thread.start()
    deadline = time.monotonic() + 120
    while len(list(cache.rglob("chunk-*.npz"))) < 1:
        assert time.monotonic() < deadline and thread.is_alive(), "run ended before the kill"
        time.sleep(0.005)
    os.kill(scheduler, 9)
    killed = time.monotonic()
    thread.join(timeout=60)
    took = time.monotonic() - killed
    assert not thread.is_alive()
    assert took < 15, took
    (result,) = outcome
    if via == "cli":
        line = _one_line(capsys.readouterr().err)
        assert result == 1 and "scheduler" in line, line
    else:
        assert isinstance(result, ExecutionError), result
        assert "\n" not in str(result) and address in str(result)
    kept = list(cache.rglob("chunk-*.npz"))
    assert kept
    import numpy as np
    for chunk in kept:  # only results: never a pickled exception
        with np.load(chunk, allow_pickle=False) as npz:
            assert all(npz[k].dtype == np.float64 for k in npz.files)
    chunking = {} if via == "cli" else {"chunk_cases": 1}
    again = oat(params, parameters=parameters, store_root=cache, **chunking)
    clean = oat(params, parameters=parameters, store_root=tmp_path / "clean", **chunking)
    assert again.results.stats.reused >= 1
    for field in ("food", "tmj_left", "tmj_right", "qpos"):
        assert (getattr(again.results, field).tobytes()
                == getattr(clean.results, field).tobytes()), field


def _scheduler_pid(address: str) -> int:
    """The pid of the ``dask scheduler`` process listening at ``address``."""
    port = address.rsplit(":", 1)[1]
    for entry in Path("/proc").iterdir():
        try:
            args = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        words = [a.decode(errors="replace") for a in args]
        if "scheduler" in words and port in words:
            return int(entry.name)
    raise AssertionError(f"no scheduler process for {address}")
