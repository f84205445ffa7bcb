"""The Python face (``import jawlab``): each table equals the CSV the matching command
writes for the same arguments, bad input raises the command line's one line as a
``ValueError``, and the docstrings' examples run."""

from __future__ import annotations

import doctest
import io

import numpy as np
import pandas as pd
import pytest

import jawlab
from jawlab.cli import main

LAX = {"tmj.stiffness": 5e4}


def _cli_csv(capsys, *argv) -> pd.DataFrame:
    assert main(list(argv)) == 0
    return pd.read_csv(io.StringIO(capsys.readouterr().out))


def _same(api: pd.DataFrame, cli: pd.DataFrame, atol: float = 1e-6) -> None:
    """Equal to what the CSV can show: the same columns and text, numbers to the CSV's
    printed precision (``%.6f`` or ``%.6g``)."""
    assert list(api.columns) == list(cli.columns)
    assert len(api) == len(cli)
    for column in cli.columns:
        a, c = api[column].to_numpy(), cli[column].to_numpy()
        if pd.api.types.is_numeric_dtype(cli[column]) and not pd.api.types.is_bool_dtype(
                cli[column]):
            np.testing.assert_allclose(a.astype(float), c.astype(float), rtol=1e-5, atol=atol,
                                       err_msg=column, equal_nan=True)
        else:
            assert [str(v) for v in a] == [str(v) for v in c], column


def _read(path) -> pd.DataFrame:
    return pd.read_csv(path)


def test_the_face_is_small_and_lazy():
    import subprocess
    import sys

    assert {"Jaw", "oat", "sobol", "morris", "recruit", "max_forces", "InputError",
            "NotSolvableError"} <= set(dir(jawlab))
    code = "import sys, jawlab; jawlab.Jaw; print('mujoco' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "False"  # the face loads the solvers only when a jaw is solved


def test_the_docstring_examples_run():
    import jawlab.api

    failed, attempted = doctest.testmod(jawlab.api, optionflags=doctest.ELLIPSIS)
    assert attempted >= 4 and failed == 0


def test_bad_input_raises_the_command_lines_line(capsys):
    with pytest.raises(jawlab.InputError) as caught:
        jawlab.Jaw(overrides={"tmj.stiffnes": 1e5})
    assert isinstance(caught.value, ValueError)
    assert main(["peaks", "--teeth", "M1", "--set", "tmj.stiffnes=100000.0"]) == 2
    assert capsys.readouterr().err.strip() == f"jawlab: error: {caught.value}"
    with pytest.raises(jawlab.InputError, match="Q9"):
        jawlab.Jaw().peaks(teeth="Q9")


def test_overrides_as_a_mapping_or_as_set_strings_are_the_same_jaw(tmp_path):
    a = jawlab.Jaw(overrides=LAX)
    b = jawlab.Jaw(overrides=["tmj.stiffness=5e4"])
    assert a == b and a != jawlab.Jaw()
    assert a.with_overrides({"tmj.stiffness": 1e5}) == jawlab.Jaw()
    params = tmp_path / "jaw.toml"
    params.write_text("[tmj]\nstiffness = 50000.0\n", "utf-8")
    assert jawlab.Jaw(params) == a
    table = a.params
    assert table.set_index("key").loc["tmj.stiffness", "paper"] == 1e5
    assert a.changed() == {"tmj.stiffness": 5e4}


def test_to_mjcf_is_the_exported_file(capsys):
    assert main(["export-mjcf", "--tooth", "P3", "--set", "tmj.stiffness=5e4"]) == 0
    assert jawlab.Jaw(overrides=LAX).to_mjcf("P3") == capsys.readouterr().out


def test_peaks_equal_the_cli_csv(capsys):
    api = jawlab.Jaw(overrides=LAX).peaks(teeth="M1,I1")
    _same(api, _cli_csv(capsys, "peaks", "--teeth", "M1,I1", "--format", "csv",
                        "--set", "tmj.stiffness=5e4"))


def test_equilibria_equal_the_cli_csv(capsys):
    api = jawlab.Jaw(overrides=LAX).equilibria("P4")
    _same(api, _cli_csv(capsys, "equilibria", "--tooth", "P4", "--format", "csv",
                        "--set", "tmj.stiffness=5e4"))


def test_oat_tables_equal_the_cli_csvs(tmp_path):
    groups = "tmj_stiffness,masseter_origin"
    api = jawlab.oat(jawlab.Jaw(overrides=LAX), tooth="M1", parameters=groups,
                     solver="kernel", store_root=tmp_path / "store")
    out = tmp_path / "oat"
    assert main(["sensitivity", "oat", "--tooth", "M1", "--parameters", groups, "--solver",
                 "kernel", "--set", "tmj.stiffness=5e4", "--out", str(out), "--quiet",
                 "--cache", str(tmp_path / "store")]) == 0
    _same(api.table4, _read(out / "table4.csv"))
    _same(api.peaks, _read(out / "peaks.csv"))
    _same(api.design, _read(out / "design.csv"))


@pytest.mark.parametrize(("method", "size"), [("sobol", ("--n", "8")), ("morris", ("--r", "4"))])
def test_global_indices_equal_the_cli_csv(tmp_path, method, size):
    jaw = jawlab.Jaw(overrides=LAX)
    n = int(size[1])
    api = (jawlab.sobol(jaw, n=n, store_root=tmp_path / "store") if method == "sobol"
           else jawlab.morris(jaw, r=n, store_root=tmp_path / "store"))
    out = tmp_path / method
    assert main(["sensitivity", method, *size, "--set", "tmj.stiffness=5e4", "--out", str(out),
                 "--quiet", "--cache", str(tmp_path / "store")]) == 0
    _same(api.indices, _read(out / f"{method}.csv"), atol=1e-6)
    samples = np.load(out / "samples.npz")
    np.testing.assert_array_equal(api.X, samples["X"])
    np.testing.assert_array_equal(api.Y, samples["Y"])


def test_sobol_refuses_a_size_that_is_not_a_power_of_two():
    with pytest.raises(jawlab.InputError, match="power of two"):
        jawlab.sobol(jawlab.Jaw(), n=1000)


def test_recruit_and_max_forces_equal_the_cli_csvs(tmp_path):
    jaw = jawlab.Jaw()
    api = jawlab.recruit(jaw, "M1", [0.0, 300.0, 0.0], criterion="sumsq")
    out = tmp_path / "recruit"
    assert main(["optimize", "recruit", "--tooth", "M1", "--force", "0,300,0", "--out",
                 str(out), "--quiet"]) == 0
    _same(api, _read(out / "recruit.csv"))
    api = jawlab.max_forces(jaw, "M1")
    out = tmp_path / "maxforce"
    assert main(["optimize", "maxforce", "--tooth", "M1", "--out", str(out), "--quiet"]) == 0
    _same(api, _read(out / "maxforce.csv"))


def test_an_unreachable_force_is_not_solvable():
    with pytest.raises(jawlab.NotSolvableError):
        jawlab.recruit(jawlab.Jaw(), "M1", [0.0, 1e5, 0.0])
