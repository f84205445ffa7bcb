"""Bounded before it starts: a parameter file too large or nested too deep, too many
workers, an analysis too large for this machine or the cap: exit 2, one line, at once."""

from __future__ import annotations

import time

import pytest

from jawlab.cli import main


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


def _big(tmp_path):
    path = tmp_path / "big.toml"
    path.write_text("# padding\n" * 200_000 + "gravity = 9.81\n")  # 2 MB of valid TOML
    return str(path)


def _deep(tmp_path):
    path = tmp_path / "deep.toml"
    path.write_text("gravity = " + "[" * 50_000 + "]" * 50_000 + "\n")
    return str(path)


def _deep_tables(tmp_path):
    path = tmp_path / "tables.toml"
    path.write_text("[muscles.masseter.origin.a.b.c]\nx = 1\n")
    return str(path)


@pytest.mark.parametrize(("make", "word"), [
    (_big, "1 MiB"), (lambda tmp_path: "/dev/zero", "1 MiB"), (_deep, "deep"),
    (_deep_tables, "muscles.masseter.origin")], ids=["2MB", "dev-zero", "deep", "tables"])
def test_a_params_file_beyond_the_limits_is_refused(tmp_path, capsys, make, word):
    path = make(tmp_path)
    start = time.monotonic()
    code = main(["params", "--params", path])
    line = _one_line(capsys.readouterr().err)
    assert code == 2, line
    assert path in line and word in line, line
    assert time.monotonic() - start < 5


def test_a_deep_override_is_refused(capsys):
    code = main(["params", "--set", "gravity=" + "[" * 50_000 + "]" * 50_000])
    line = _one_line(capsys.readouterr().err)
    assert code == 2 and "gravity" in line and "internal error" not in line, line


def test_workers_beyond_the_cap_are_refused(tmp_path, capsys):
    code = main(["sweep", "--workers", "100000", "-o", str(tmp_path / "o")])
    line = _one_line(capsys.readouterr().err)
    assert code == 2 and "--workers 100000" in line and "at most" in line, line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(("argv", "word"), [
    (["sensitivity", "sobol", "--n", "134217728"], "GiB"),
    (["sensitivity", "morris", "--r", "10000000"], "equilibria"),
    (["sensitivity", "morris", "--r", "200000"], "--allow-large"),
    (["sensitivity", "sobol", "--n", "auto", "--n-max", "134217728"], "--n-max"),
], ids=["sobol-58GiB", "morris-r1e7", "morris-cap", "rule-n-max"])
def test_an_analysis_too_large_is_refused_before_it_starts(tmp_path, capsys, argv, word):
    start = time.monotonic()
    code = main([*argv, "--cache", str(tmp_path / "c"), "--out", str(tmp_path / "o")])
    line = _one_line(capsys.readouterr().err)
    assert code == 2, line
    assert word in line and "internal error" not in line, line
    assert time.monotonic() - start < 10
    assert not (tmp_path / "o").exists() and not (tmp_path / "c").exists()
