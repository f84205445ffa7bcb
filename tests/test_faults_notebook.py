"""`jawlab notebook` under faults (issue 18, classes 2 and 5, the notebook parts).

* Every notebook parameter has one declaration (type, range or choices, list item type:
  ``jawlab.book.notebook_params.PARAMETERS``), checked before any kernel starts, in the
  command line's words: exit 2, one line naming the parameter.  Before, ``-p oat_fraction
  2.5`` (refused by ``jawlab recruit oat``) ran for minutes, and ``-p fractions 0.9``
  appended the text '0.9' to the default list and failed in cell 3.
* Its outputs are one set (:class:`jawlab.outputs.OutputSet`): a second run into the same
  folder refuses in one line naming the first one's PID; an interrupted rerun into a
  folder holding an earlier run leaves that run as it was.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import nbformat
import pytest
from interrupt_probe import interrupt

from jawlab.book import notebook_params as nbparams
from jawlab.book.sources import notebook_names
from jawlab.cli import main
from jawlab.errors import BookError, UsageError

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = notebook_names(ROOT)
SCRIPT = Path(sys.executable).parent / "jawlab"
JAWLAB = [str(SCRIPT)] if SCRIPT.is_file() else [
    sys.executable, "-c", "import sys; from jawlab.__main__ import main; sys.exit(main())"]


def _declared(name: str):
    return nbparams.notebook_parameters(ROOT / "notebooks" / f"{name}.ipynb")


# ------------------------------------------------------------------ declarations
@pytest.mark.parametrize("name", NOTEBOOKS)
def test_every_parameter_of_every_notebook_is_declared_and_its_default_fits(name):
    for param in _declared(name).values():
        assert param.name in nbparams.PARAMETERS, (
            f"{name}: parameter {param.name} has no declaration in "
            "jawlab/book/notebook_params.py PARAMETERS")
        nbparams.check_value(param.name, param.default)  # the default is what it takes
        d = nbparams.PARAMETERS[param.name]
        assert param.default is None or isinstance(param.default, d.kind), param.name


def test_a_new_parameter_without_a_declaration_fails(tmp_path):
    """The check above can fail: a parameters cell with a name nobody declared."""
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(
        "tooth = 'M1'\nnew_knob = 3  # undeclared", metadata={"tags": ["parameters"]})])
    nbformat.write(nb, tmp_path / "x.ipynb")
    declared = nbparams.notebook_parameters(tmp_path / "x.ipynb")
    assert "new_knob" not in nbparams.PARAMETERS
    with pytest.raises(BookError, match="new_knob has no declaration"):
        nbparams.collect_parameters(declared, [("new_knob", "4")])


def test_no_declaration_is_left_without_a_notebook():
    used = {p for n in NOTEBOOKS for p in _declared(n)}
    assert set(nbparams.PARAMETERS) == used


@pytest.mark.parametrize("notebook, name, text", [
    ("recruitment", "oat_fraction", "2.5"),
    ("recruitment", "oat_fraction", "0"),
    ("recruitment", "oat_fraction", "nan"),
    ("recruitment", "fractions", "0.9,1.5"),
    ("recruitment", "fractions", "0.5,x"),
    ("recruitment", "fractions", ""),
    ("recruitment", "criterion", "least"),
    ("recruitment", "bite", "sideways"),
    ("global", "sobol_n", "1000"),
    ("global", "sobol_n", "134217728"),
    ("global", "sobol_s2_n", "2.5"),
    ("global", "morris_r", "10000000"),
    ("global", "morris_r", "1"),
    ("global", "seed", "-1"),
    ("global", "rule_n_max", "3"),
    ("validation", "kernel_sets", "48"),
    ("validation", "kernel_dynamic_sets", "0"),
    ("peaks", "workers", "0"),
    ("peaks", "workers", "two"),
])
def test_a_value_out_of_its_declaration_is_one_line_naming_it(notebook, name, text):
    with pytest.raises(UsageError, match=rf"^-p {name} "):
        values = nbparams.collect_parameters(_declared(notebook), [(name, text)])
        nbparams.check_values(values, _declared(notebook), ("static", "dynamic", "kernel"))


def test_bounds_between_parameters():
    with pytest.raises(UsageError, match="rule_n_start .* at most rule_n_max"):
        values = nbparams.collect_parameters(_declared("global"), [("rule_n_start", "16384"),
                                                                   ("rule_n_max", "8192")])
        nbparams.check_values(values, _declared("global"), ("static", "kernel"))
    with pytest.raises(UsageError, match="kernel_dynamic_sets .* at most kernel_sets"):
        values = nbparams.collect_parameters(_declared("validation"),
                                             [("kernel_dynamic_sets", "64")])
        nbparams.check_values(values, _declared("validation"), ("static", "kernel"))


def test_a_list_takes_comma_separated_items_and_replaces_the_default():
    declared = _declared("recruitment")
    assert nbparams.collect_parameters(declared, [("fractions", "0.9")]) == {"fractions": [0.9]}
    assert nbparams.collect_parameters(declared, [("fractions", "0.5, 0.25"),
                                                  ("fractions", "1")]) == {
        "fractions": [0.5, 0.25, 1.0]}
    values = nbparams.collect_parameters(
        declared, [("overrides", "tmj.stiffness=5e4,muscles.masseter.origin=[6,0.3,4.4]")],
        sets=["food.stiffness=2e6"])
    assert values["overrides"] == ["tmj.stiffness=5e4", "muscles.masseter.origin=[6,0.3,4.4]",
                                   "food.stiffness=2e6"]
    assert nbparams.collect_parameters(_declared("peaks"), [("workers", "None")]) == {
        "workers": None}


def test_the_command_refuses_before_any_kernel_starts(tmp_path, capsys):
    """`jawlab notebook recruitment -p oat_fraction 2.5`: exit 2 and one line at once
    (it ran for minutes), nothing written."""
    out = tmp_path / "out"
    t0 = time.monotonic()
    code = main(["notebook", "recruitment", "-p", "oat_fraction", "2.5", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "-p oat_fraction 2.5" in err, err
    assert time.monotonic() - t0 < 20 and not out.exists()


# ------------------------------------------------------------------ outputs as one set
@pytest.mark.slow
def test_a_second_run_into_the_same_folder_refuses_naming_the_first(tmp_path):
    out = tmp_path / "out"
    first = subprocess.Popen([*JAWLAB, "notebook", "model", "--no-html", "-o", str(out)],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while not (out / ".jawlab-lock").exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        second = subprocess.run([*JAWLAB, "notebook", "model", "--no-html", "-o", str(out)],
                                capture_output=True, text=True, timeout=120)
        assert second.returncode == 2, second.stderr
        assert second.stderr.count("\n") == 1 and f"PID {first.pid}" in second.stderr
    finally:
        os.killpg(first.pid, signal.SIGKILL)
        first.wait()


@pytest.mark.slow
def test_an_interrupted_rerun_leaves_the_earlier_run_whole(tmp_path):
    """A finished run, then a rerun with another tooth interrupted while its kernel runs:
    the folder holds the first run's files as they were (nothing of the second beside
    them), and no staging folder."""
    out = tmp_path / "out"
    done = subprocess.run([*JAWLAB, "notebook", "model", "--no-html", "-o", str(out)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*")
              if p.is_file() and "cache" not in p.relative_to(out).parts}
    ending = interrupt([*JAWLAB, "notebook", "model", "-p", "tooth", "P4", "--no-html", "-o",
                        str(out)], at="kernel", sig=signal.SIGTERM, wait=120)
    assert ending.returncode == 130 and ending.after == ["jawlab: interrupted"], ending.summary()
    after = {p.relative_to(out): p.read_bytes() for p in out.rglob("*")
             if p.is_file() and "cache" not in p.relative_to(out).parts}
    assert after == before
    assert not list(out.glob(".jawlab-staging-*"))
