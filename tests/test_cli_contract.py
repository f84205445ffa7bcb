"""The command line's contract, for every command: bad input exits 2 with one line naming
the input; an interrupted run exits 130 with one line; never a traceback; output folders
only when something is written; every option says what it does and its default."""

from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from jawlab.cli import build_parser, main

CLI = "import sys; from jawlab.cli import main; sys.exit(main())"


@pytest.fixture
def binary_file(tmp_path) -> Path:
    path = tmp_path / "binary.toml"
    path.write_bytes(bytes(range(256)) * 4)
    return path


def _bad_inputs(tmp: Path, binary: Path) -> list[tuple[list[str], str]]:
    """(argv, a word the one line must contain)."""
    a_file = tmp / "a-file"
    a_file.write_text("x")
    out = str(tmp / "out")
    return [
        (["frobnicate"], "invalid choice"),
        (["peaks", "--teeth", "X9"], "X9"),
        (["peaks", "--teeth", ","], "--teeth"),
        (["peaks", "--solver", "quantum"], "quantum"),
        (["peaks", "--format", "xml"], "xml"),
        (["peaks", "--threads", "0"], "--threads"),
        (["peaks", "--threads", "-1"], "--threads"),
        (["peaks", "--threads", "two"], "two"),
        (["peaks", "--set", "tmj.stiffness"], "tmj.stiffness"),
        (["peaks", "--set", "tmj.stiffness=-5"], "tmj.stiffness"),
        (["peaks", "--set", "tmj.stiffness=abc"], "tmj.stiffness"),
        (["peaks", "--set", "tmj.stifness=5e4"], "tmj.stifness"),
        (["peaks", "--set", "muscles.masseter.origin=[1,2]"], "muscles.masseter.origin"),
        (["peaks", "--set", "muscles.masseter.max_force=nan"], "max_force"),
        (["peaks", "--set", "gravity=true"], "gravity"),
        (["peaks", "--params", str(tmp / "missing.toml")], "missing.toml"),
        (["peaks", "--params", str(binary)], "binary.toml"),
        (["peaks", "--params", str(tmp)], str(tmp.name)),
        (["peaks", "--teeth", "M1", "-o", "/proc/x/y.csv"], "/proc/x"),
        (["export-mjcf", "--tooth", "Q1"], "Q1"),
        (["params", "-o", "/proc/x/p.toml"], "/proc/x"),
        (["sweep", "-o", str(a_file)], "a-file"),
        (["sweep", "-o", "/proc/x"], "/proc/x"),
        (["sweep", "--workers", "0", "-o", out], "--workers"),
        (["sweep", "--workers", "-3", "-o", out], "--workers"),
        (["contributions", "--tooth", "Z2", "-o", out], "Z2"),
        (["sensitivity", "oat", "--parameters", "", "--out", out], "--parameters"),
        (["sensitivity", "oat", "--parameters", "jaw", "--out", out], "jaw"),
        (["sensitivity", "oat", "--parameters", "tmj_stiffness,,", "--tooth", "M9",
          "--out", out], "M9"),
        (["sensitivity", "oat", "--ranges", str(binary), "--out", out], "binary.toml"),
        (["sensitivity", "oat", "--ranges", str(tmp / "none.toml"), "--out", out], "none.toml"),
        (["sensitivity", "oat", "--out", str(a_file)], "a-file"),
        (["sensitivity", "oat"], "--out"),
        (["sensitivity", "sobol", "--n", "1000", "--out", out], "power of two"),
        (["sensitivity", "sobol", "--n", "0", "--out", out], "power of two"),
        (["sensitivity", "sobol", "--inputs", "", "--out", out], "--inputs"),
        (["sensitivity", "sobol", "--inputs", "tmj_stiffness", "--out", out], "two inputs"),
        (["sensitivity", "sobol", "--inputs", "nose_x,tmj_stiffness", "--out", out], "nose_x"),
        (["sensitivity", "sobol", "--n", "many", "--out", out], "--n many"),
        (["sensitivity", "sobol", "--tooth", "all", "--n", "1000", "--out", out], "--n 1000"),
        (["sensitivity", "sobol", "--tooth", "M1,Q7", "--out", out], "Q7"),
        (["sensitivity", "sobol", "--tooth", "M1,M1", "--out", out], "M1 given more than once"),
        (["sensitivity", "sobol", "--tooth", ",", "--out", out], "--tooth"),
        (["sensitivity", "sobol", "--n", "auto", "--n-max", "100", "--out", out], "--n-max"),
        (["sensitivity", "sobol", "--n", "auto", "--n-start", "3", "--out", out], "--n-start"),
        (["sensitivity", "sobol", "--n", "auto", "--n-start", "512", "--n-max", "256",
          "--out", out], "--n-start 512"),
        (["sensitivity", "sobol", "--tooth", "all", "--n", "auto", "--second-order",
          "--out", out], "--second-order"),
        (["sensitivity", "sobol", "--n", "auto", "--convergence", "--out", out],
         "--convergence"),
        (["sensitivity", "sobol", "--tooth", "all", "--n", "auto", "--out", str(a_file)],
         "a-file"),
        (["sensitivity", "morris", "--r", "1", "--out", out], "--r"),
        (["sensitivity", "morris", "--seed", "x", "--out", out], "x"),
        (["sensitivity", "morris", "--tooth", "M0", "--out", out], "M0"),
        (["stiffness", "--tooth", "K1", "-o", out], "K1"),
        (["notebook", "nosuch", "-o", out], "nosuch"),
        (["notebook", "peaks", "-p", "nosuch", "1", "-o", out], "nosuch"),
        (["notebook", "peaks", "-p", "tooth", "M7", "-o", out], "M7"),
        (["notebook", "peaks", "-p", "workers", "0", "-o", out], "workers"),
        (["notebook", "peaks", "-p", "solver", "quantum", "-o", out], "quantum"),
        (["notebook", "peaks", "-o", "/proc/x"], "/proc/x"),
        (["notebook", "peaks", "-o", str(a_file)], "a-file"),
        (["notebook", "peaks", "--params", str(binary), "-o", out], "binary.toml"),
    ]


def test_every_bad_input_is_one_line_and_exit_2(tmp_path, binary_file, capsys):
    failures = []
    cases = _bad_inputs(tmp_path, binary_file)
    for argv, word in cases:
        code = main(argv)
        out, err = capsys.readouterr()
        lines = err.splitlines()
        if code != 2 or len(lines) != 1 or word not in lines[0] or "Traceback" in err:
            failures.append((argv, code, err))
    assert not failures, failures
    assert len(cases) >= 45
    assert not (tmp_path / "out").exists()  # rejected runs leave no output folder


def test_every_option_says_what_it_does_and_its_default():
    missing = []

    def walk(parser: argparse.ArgumentParser, path: str) -> None:
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    walk(sub, f"{path} {name}")
                continue
            if isinstance(action, (argparse._HelpAction, argparse._VersionAction)):
                continue
            if action.help == argparse.SUPPRESS:  # an old spelling, kept and not shown
                continue
            text = action.help or ""
            flag = isinstance(action, (argparse._StoreTrueAction, argparse._StoreFalseAction))
            positional = not action.option_strings
            needs_default = not (flag or action.required or positional
                                 or isinstance(action, argparse._AppendAction))
            if not text or (needs_default and "default" not in text):
                missing.append(f"{path} {'/'.join(action.option_strings) or action.dest}")

    walk(build_parser(), "jawlab")
    assert not missing, missing


def test_the_morris_workers_help_is_right():
    parser = build_parser()
    sens = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    morris = next(a for a in sens.choices["sensitivity"]._actions
                  if isinstance(a, argparse._SubParsersAction)).choices["morris"]
    help_text = next(a for a in morris._actions if a.dest == "workers").help
    assert "kernel runs in this process" in help_text


def test_an_unexpected_error_is_one_line_not_a_traceback(monkeypatch, capsys):
    import jawlab.cli as cli

    def boom(args):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(cli, "cmd_params", boom)
    code = main(["params"])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1 and "internal error: ZeroDivisionError" in err


def test_a_closed_pipe_is_not_an_error():
    proc = subprocess.run(f"{sys.executable} -c '{CLI}' params | head -c 10", shell=True,
                          capture_output=True, text=True, timeout=120)
    assert proc.stderr == "" and proc.returncode == 0


@pytest.mark.slow
def test_sigterm_and_ctrl_c_exit_130_with_one_line(tmp_path):
    for sig in (signal.SIGINT, signal.SIGTERM):
        proc = subprocess.Popen(
            [sys.executable, "-c", CLI, "sensitivity", "oat", "--solver", "dynamic", "--quiet",
             "--cache", str(tmp_path / f"c{sig}"), "--out", str(tmp_path / f"o{sig}")],
            stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True, start_new_session=True)
        time.sleep(6)  # imports done, solving
        os.kill(proc.pid, sig)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 130, err
        assert err.splitlines() == ["jawlab: interrupted"]
        assert not (tmp_path / f"o{sig}").exists()


@pytest.mark.slow  # a full notebook rerun and its jupyter-book build
def test_the_rerun_log_names_folders_that_exist(tmp_path):
    out = tmp_path / "rerun"
    proc = subprocess.run([sys.executable, "-c", CLI, "notebook", "model", "-o", str(out)],
                          capture_output=True, text=True, timeout=600,
                          cwd=Path(__file__).resolve().parents[1])
    assert proc.returncode == 0, proc.stderr
    log = (out / "jupyter-book.log").read_text()
    staged = [w for w in log.split() if "/.pages/" in w]
    assert staged, "the log names the staged sources"
    for word in staged[:20]:
        word = re.sub(r"\x1b\[[0-9;]*m", "", word)  # colour codes
        path = Path(re.sub(r":\d+$", "", word.strip("'\":,()[]")))
        assert path.exists() or path.parent.exists(), word
