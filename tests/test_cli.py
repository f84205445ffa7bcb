import io
import json
import subprocess
import sys
import tomllib

import mujoco
import pandas as pd
import pytest

from jawlab.cli import main
from jawlab.model.params import default_params_text


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_params_prints_the_default_toml(capsys):
    code, out, _ = run(capsys, "params")
    assert code == 0 and out == default_params_text()
    code, out, _ = run(capsys, "params", "--set", "tmj.stiffness=2e5")
    assert tomllib.loads(out)["tmj"]["stiffness"] == 2e5


def test_export_mjcf_round_trip(tmp_path, capsys):
    path = tmp_path / "jaw.xml"
    code, _, _ = run(capsys, "export-mjcf", "--tooth", "P3", "-o", str(path))
    assert code == 0
    m = mujoco.MjModel.from_xml_path(str(path))
    assert m.nu == 8 and m.nsensor == 3


def test_peaks_csv_columns_and_patterns(capsys):
    code, out, _ = run(capsys, "peaks", "--teeth", "M1,I1", "--format", "csv")
    assert code == 0
    table = pd.read_csv(io.StringIO(out))
    assert list(table.columns) == ["tooth", "location", "direction", "force_N", "pattern"]
    assert len(table) == 2 * 3 * 5
    assert set(table.location) == {"tooth", "tmj_left", "tmj_right"}
    occlusion = table.query("tooth == 'M1' and location == 'tooth' and direction == 'occlusion'")
    assert occlusion.pattern.item().startswith("temporalis_left+temporalis_right+masseter_left")


def test_peaks_json_and_table(capsys):
    code, out, _ = run(capsys, "peaks", "--teeth", "M1", "--format", "json", "--solver", "dynamic")
    assert code == 0 and len(json.loads(out)) == 15
    code, out, _ = run(capsys, "peaks", "--teeth", "M1")
    assert code == 0 and "occlusion" in out


def test_peaks_output_is_byte_identical_across_runs(tmp_path, capsys):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert run(capsys, "peaks", "--format", "csv", "-o", str(a))[0] == 0
    assert run(capsys, "peaks", "--format", "csv", "-o", str(b))[0] == 0
    assert a.read_bytes() == b.read_bytes()


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["peaks", "--teeth", "M1,X9"], "teeth.X9: unknown tooth"),
        (["peaks", "--teeth", ","], "--teeth"),
        (["peaks", "--set", "tmj.stiffness=-1"], "tmj.stiffness"),
        (["peaks", "--set", "muscles.masseter.orign=[1,2,3]"], "muscles.masseter.orign"),
        (["peaks", "--set", "nonsense"], "expected dotted.key=VALUE"),
        (["peaks", "--params", "/no/such/file.toml"], "/no/such/file.toml"),
        (["export-mjcf", "--tooth", "Q7"], "teeth.Q7"),
        (["peaks", "-o", "/proc/forbidden/x.csv"], "/proc/forbidden/x.csv"),
    ],
)
def test_bad_input_exits_2_with_one_line(capsys, argv, needle):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and needle in err and "Traceback" not in err


def test_malformed_params_file(tmp_path, capsys):
    f = tmp_path / "broken.toml"
    f.write_text("gravity = = 3")
    code, _, err = run(capsys, "peaks", "--params", str(f))
    assert code == 2 and "broken.toml: not valid TOML" in err


def test_console_script_and_argparse_errors_exit_2():
    proc = subprocess.run([sys.executable, "-m", "jawlab.cli", "peaks", "--solver", "magic"],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "invalid choice" in proc.stderr
    proc = subprocess.run([sys.executable, "-m", "jawlab.cli", "peaks", "--teeth", "Z"],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stderr.strip() == (
        "jawlab: error: teeth.Z: unknown tooth (known: I1, I2, C1, P3, P4, M1, M2, M3)"
    )
