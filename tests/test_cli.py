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
        (["peaks", "--teeth", "M1,X9"], "--teeth X9: unknown tooth"),
        (["peaks", "--tooth", "X9"], "--tooth X9: unknown tooth (known: I1, I2,"),
        (["sensitivity", "sobol", "--tooth", "M1,X9", "--out", "unused"], "--tooth X9: unknown"),
        (["export-mjcf", "--tooth", ""], "--tooth: give a tooth, one of I1, I2,"),
        (["peaks", "--teeth", ","], "--teeth"),
        (["peaks", "--set", "tmj.stiffness=-1"], "tmj.stiffness"),
        (["peaks", "--set", "muscles.masseter.orign=[1,2,3]"], "muscles.masseter.orign"),
        (["peaks", "--set", "nonsense"], "expected dotted.key=VALUE"),
        (["peaks", "--params", "/no/such/file.toml"], "/no/such/file.toml"),
        (["export-mjcf", "--tooth", "Q7"], "--tooth Q7: unknown tooth"),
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
        "jawlab: error: --teeth Z: unknown tooth (known: I1, I2, C1, P3, P4, M1, M2, M3)"
    )


# ------------------------------------------------------------------ one spelling per option
def _parsed(argv):
    from jawlab.cli import build_parser

    args = vars(build_parser().parse_args(argv))
    args.pop("spelled", None)  # which spelling was given: only for the messages
    return args


OUT_DIR = "/tmp/jawlab-spelling-test"


@pytest.mark.parametrize("new, old", [
    # --tooth for one bite point or a list; --teeth is the old spelling of peaks
    (["peaks", "--tooth", "M1,P3"], ["peaks", "--teeth", "M1,P3"]),
    # -o/--out DIR for a folder; --output DIR is the old spelling where it was one
    *[([cmd, "--out", OUT_DIR], [cmd, old, OUT_DIR])
      for cmd in ("sweep", "contributions", "stiffness") for old in ("--output", "-o")],
    *[(["sensitivity", m, "--out", OUT_DIR], ["sensitivity", m, "-o", OUT_DIR])
      for m in ("oat", "morris", "sobol")],
    *[(["optimize", p, "--out", OUT_DIR, *extra], ["optimize", p, "-o", OUT_DIR, *extra])
      for p, extra in (("maxforce", []), ("recruit", ["--force", "0,100,0"]),
                       ("bites", []), ("oat", []))],
    # -o/--output FILE for a command's one file
    *[([cmd, "--output", "x.txt"], [cmd, "-o", "x.txt"])
      for cmd in ("params", "export-mjcf", "peaks", "equilibria")],
])
def test_every_command_takes_each_spelling_of_an_option_alike(new, old):
    assert _parsed(new) == _parsed(old)


@pytest.mark.parametrize("command, hidden, shown", [
    (["peaks"], "--teeth", "--tooth"),
    (["sweep"], "--output", "--out"),
    (["contributions"], "--output", "--out"),
    (["stiffness"], "--output", "--out"),
])
def test_old_spellings_are_accepted_but_not_shown(capsys, command, hidden, shown):
    code, out, _ = run(capsys, *command, "--help")
    assert code == 0 and shown in out and hidden not in out


def test_a_message_names_the_option_as_spelled(capsys):
    for flag in ("--teeth", "--tooth"):
        code, _, err = run(capsys, "peaks", flag, "M1,M1")
        assert code == 2 and err.startswith(f"jawlab: error: {flag} M1,M1: M1 given more")


def test_the_old_spelling_gives_the_same_table(capsys):
    new = run(capsys, "peaks", "--tooth", "P3", "--format", "csv")
    old = run(capsys, "peaks", "--teeth", "P3", "--format", "csv")
    assert new[0] == old[0] == 0 and new[1] == old[1] and "P3" in new[1]


# ------------------------------------------------------------------ validation at the door
def test_sobol_checks_the_tooth_once_on_the_way_to_the_kernel(tmp_path, capsys, monkeypatch):
    """`jawlab sensitivity sobol` looks a tooth name up once (at the door); below it the
    checked Tooth is passed on, and only the kernel's packed vector asks for the position."""
    import numpy as np

    from jawlab.model import params as P
    from jawlab.solvers import kernel

    rng = np.random.default_rng(0)
    monkeypatch.setattr(kernel, "peak_forces",  # no solve: the path is under test
                        lambda packed, _acts: rng.uniform(1, 100, (len(packed), 3, 5)))
    lookups, positions = [], []
    bite_point, tooth = P.JawParams.bite_point, P.JawParams.tooth

    def counted_bite_point(self, name):
        if not isinstance(name, P.Tooth):
            lookups.append(name)
        return bite_point(self, name)

    def counted_tooth(self, name):
        positions.append(name)
        return tooth(self, name)

    monkeypatch.setattr(P.JawParams, "bite_point", counted_bite_point)
    monkeypatch.setattr(P.JawParams, "tooth", counted_tooth)
    for teeth, n_teeth in (("P3", 1), ("M1,I1", 2)):
        lookups.clear(), positions.clear()
        code, _, err = run(capsys, "sensitivity", "sobol", "--n", "2", "--tooth", teeth,
                           "--cache", str(tmp_path / "cache"), "--quiet",
                           "--out", str(tmp_path / teeth))
        assert code == 0, err
        assert lookups == teeth.split(",")  # each name checked once, at the door
        # ... plus each tooth's position once, for the kernel's packed parameters
        assert sorted(positions) == sorted(teeth.split(",") * 2) and len(positions) == 2 * n_teeth
