"""Faults of the validity domain and of the sizes of runs, injected (issue classes 5 and 6):
a design whose rows leave the domain, springs too stiff for one solver but not the other,
a ranges file too large or too deep, and one-at-a-time and optimiser runs too large to
start.  Each test fails on the code before the fix: the rows were analysed silently, the
kernel answered where static refused, the files were read whole, the runs started."""

from __future__ import annotations

import re
import time

import numpy as np
import pytest

from jawlab import cli
from jawlab.errors import NotSettledError
from jawlab.experiments import global_sensitivity as gsa
from jawlab.model.inputs import read_ranges
from jawlab.model.params import MAX_PARAMS_BYTES, default_params
from jawlab.model.patterns import activations
from jawlab.solvers import domain, kernel, registry

#: The issue's design: the lateral pterygoid origin moved +/- 3 cm on every axis.
PTERYGOID_3CM = """
[landmarks.lateral_pterygoid_origin]
half_range = [3.0, 3.0, 3.0]
"""


def run_cli(argv, capsys):
    status = cli.main(argv)
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    return status, lines


def _no_solving(monkeypatch):
    """Any solve of a global design, one-at-a-time design or optimiser fails the test."""
    def boom(*args, **kwargs):
        raise AssertionError("solved although the run should be refused before")

    monkeypatch.setattr(registry, "kernel_peaks", boom)
    monkeypatch.setattr(kernel, "peak_forces", boom)
    monkeypatch.setattr("jawlab.experiments.cases.solve_cases", boom)
    import sys

    monkeypatch.setattr(sys.modules["jawlab.experiments.oat"], "solve_cases", boom)
    monkeypatch.setattr("jawlab.experiments.max_forces_teeth", boom, raising=False)
    monkeypatch.setattr("jawlab.experiments.occlusal_recruitment", boom)


# ------------------------------------------------------------------ class 6: the domain
def test_a_design_leaving_the_domain_is_refused_before_solving(tmp_path, capsys, monkeypatch):
    """+/- 3 cm on the lateral pterygoid origin: some Sobol' rows make the muscle shorter
    than MIN_SEPARATION.  Refused in one line, exit 1, naming how many rows and the
    inputs whose ranges take them out, and nothing is solved."""
    ranges = tmp_path / "ranges.toml"
    ranges.write_text(PTERYGOID_3CM)
    _no_solving(monkeypatch)
    status, lines = run_cli(["sensitivity", "sobol", "--n", "256", "--ranges", str(ranges),
                             "--cache", str(tmp_path / "cache"), "--out",
                             str(tmp_path / "out"), "--quiet"], capsys)
    assert status == 1, lines
    assert len(lines) == 1, lines
    line = lines[0]
    assert re.search(r"\b\d+ of 7,936 sample rows leave the validity domain before solving",
                     line), line
    assert "MIN_SEPARATION" in line and "lateral_pterygoid_origin" in line, line
    assert "--ranges" in line  # what to try
    assert not (tmp_path / "out").exists()


def test_the_refused_rows_are_the_rows_every_solver_refuses(tmp_path):
    """The fast path's parameter checks are the registry's: each refused row is refused
    by `jawlab peaks` (the kernel solver through the registry), and the rows kept pass."""
    factors = gsa.factors_for("paper", read_ranges(_write(tmp_path, PTERYGOID_3CM)))
    base = default_params()
    X = gsa.sample("sobol", gsa.problem(factors), n=256, seed=20040101)
    code = registry.packed_outside(gsa.pack_samples(base, "M1", X, factors), "M1")
    bad = np.flatnonzero(code)
    assert len(bad) > 0
    for i in [*bad, *np.flatnonzero(code == 0)[:5]]:
        params = gsa.apply_row(base, X[i], factors)
        try:
            domain.check_parameters(params, "M1", "kernel")
            refused = None
        except NotSettledError as exc:
            refused = exc.limit
        assert refused == (registry.limit_of_code(code[i]) if code[i] else None), i


#: The temporalis origin moved up to 40 cm forwards: beyond MAX_REACH (a Morris grid hits
#: it; its levels never bring the lateral pterygoid's ends together).
TEMPORALIS_40CM = """
[landmarks.temporalis_origin]
half_range = [1.0, 2.0, 40.0]
"""


@pytest.mark.parametrize("method,n,text,limit", [
    ("sobol", 256, PTERYGOID_3CM, "MIN_SEPARATION"), ("morris", 20, TEMPORALIS_40CM, "MAX_REACH")])
def test_every_solver_and_method_refuses_the_design_before_solving(tmp_path, monkeypatch,
                                                                   method, n, text, limit):
    """The check is the analysis's, not the kernel's: with --solver static too (Morris and
    Sobol'), the rows are refused before a single case is solved."""
    _no_solving(monkeypatch)
    with pytest.raises(NotSettledError, match="sample rows leave the validity domain before "
                       "solving") as info:
        gsa.run(method, default_params(), n=n, seed=20040101, solver="static",
                ranges=read_ranges(_write(tmp_path, text)), store_root=tmp_path / "store")
    assert limit in str(info.value)


def _write(tmp_path, text: str):
    path = tmp_path / "r.toml"
    path.write_text(text)
    return path


def test_rows_leaving_the_domain_at_their_equilibria_are_counted_and_refused():
    """Rows with joints too soft to hold the jaw pass the parameter checks and fail at
    their equilibria: refused after solving with the count (2 of 4) and the input
    (tmj_stiffness) whose range takes them out; before the fix their peaks (or the first
    failure) reached the analysis."""
    base = default_params()
    factors = gsa.factors_for()
    names = [f.name for f in factors]
    X = np.zeros((4, len(factors)))
    X[:, names.index("tmj_stiffness")] = np.log10(base.tmj_stiffness)
    X[:, names.index("food_stiffness")] = np.log10(base.food_stiffness)
    X[1, names.index("tmj_stiffness")] = 1.0  # 10 N/m
    X[3, names.index("tmj_stiffness")] = 3.7  # 5 kN/m: solved, but a condyle moves > 5 cm
    for i in (1, 3):  # the registry's kernel solver (`jawlab peaks`) refuses them too
        with pytest.raises(NotSettledError):
            registry.solve_cases_now([(gsa.apply_row(base, X[i], factors), "M1")],
                                     solver="kernel")
    with pytest.raises(NotSettledError) as info:
        gsa.evaluate(base, "M1", X, factors=factors, store_root=None, identity={"t": 1})
    text = str(info.value)
    assert "\n" not in text
    assert "2 of 4 sample rows leave the validity domain at their equilibria" in text, text
    assert "MAX_DISPLACEMENT 1" in text and "CONVERGENCE 1" in text, text
    assert "tmj_stiffness (2 of 2)" in text, text


@pytest.fixture(autouse=True)
def _own_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("JAWLAB_CACHE", str(tmp_path / "store"))


def test_the_fast_path_peaks_are_the_fused_kernel_peaks_to_the_bit():
    """Inside the domain the checked fast path gives the kernel's fused peaks exactly (the
    book's numbers do not move) and flags no row."""
    base = default_params()
    factors = gsa.factors_for()
    X = gsa.sample("sobol", gsa.problem(factors), n=8, seed=3)
    packed = gsa.pack_samples(base, "M1", X, factors)
    peaks, code = registry.kernel_peaks(packed, activations())
    assert not code.any()
    assert np.array_equal(peaks, kernel.peak_forces(packed, activations()))


@pytest.mark.parametrize("tooth", ["I1", "M1", "M3"])
def test_the_paper_ranges_stay_inside_the_domain(tooth):
    """Every row of the paper's Sobol' design (N = 256) passes the parameter checks."""
    base = default_params()
    factors = gsa.factors_for("all")
    X = gsa.sample("sobol", gsa.problem(factors), n=256, seed=20040101)
    assert not registry.packed_outside(gsa.pack_samples(base, tooth, X, factors), tooth).any()


@pytest.mark.parametrize("override", ["tmj.stiffness=1e15", "food.stiffness=1e14"])
@pytest.mark.parametrize("solver", ["static", "kernel"])
def test_extreme_stiffness_is_refused_alike(override, solver, capsys):
    """The issue's cases: before, the kernel answered where static refused."""
    status, lines = run_cli(["peaks", "--teeth", "M1", "--set", override, "--solver", solver],
                            capsys)
    assert status == 1 and len(lines) == 1, lines
    assert "(MAX_STIFFNESS in jawlab.solvers.domain)" in lines[0], lines


def test_every_limit_states_its_basis():
    """Each limit of the module's docstring says what it rests on."""
    doc = domain.__doc__
    for limit in ("MIN_SEPARATION", "MAX_REACH", "MAX_STIFFNESS", "FINITE", "MAX_ROTATION",
                  "MAX_DISPLACEMENT", "MAX_RESIDUAL_FORCE", "MIN_CONDITIONING"):
        entry = re.search(rf"^``{limit}``.*?(?=^\S)", doc, re.M | re.S)
        assert entry, limit
        assert "Basis:" in entry.group(0), limit


# ---------------------------------------------------------- class 5: bounded before it starts
def test_a_ranges_file_over_1_mib_is_refused_unread(tmp_path, capsys):
    big = tmp_path / "big.toml"
    big.write_text("# padding\n" * (2 * MAX_PARAMS_BYTES // 10))
    t0 = time.perf_counter()
    status, lines = run_cli(["sensitivity", "oat", "--ranges", str(big), "--out",
                             str(tmp_path / "o")], capsys)
    assert status == 2 and len(lines) == 1, lines
    assert "--ranges" in lines[0] and "larger than 1 MiB" in lines[0], lines
    assert time.perf_counter() - t0 < 10


def test_a_device_as_ranges_file_does_not_hang(capsys, tmp_path):
    status, lines = run_cli(["sensitivity", "morris", "--r", "4", "--ranges", "/dev/zero",
                             "--out", str(tmp_path / "o")], capsys)
    assert status == 2 and "larger than 1 MiB" in lines[0], lines


def test_a_deep_ranges_file_is_refused_in_one_line(tmp_path, capsys):
    """Before: tomllib's RecursionError, an internal error."""
    deep = tmp_path / "deep.toml"
    deep.write_text("[landmarks.tmj_position]\nhalf_range = " + "[" * 20000 + "]" * 20000 + "\n")
    status, lines = run_cli(["sensitivity", "sobol", "--n", "64", "--ranges", str(deep),
                             "--out", str(tmp_path / "o")], capsys)
    assert status == 2 and len(lines) == 1, lines
    assert "--ranges" in lines[0] and "nested too deep" in lines[0], lines


def test_an_oversize_one_at_a_time_run_is_refused_before_it_starts(tmp_path, capsys,
                                                                    monkeypatch):
    """100,000 stiffness levels: 2.6e7 equilibria with the static solver, over the cap."""
    levels = ",".join(str(25000.0 + i) for i in range(100_000))
    ranges = _write(tmp_path, f"[stiffness.tmj_stiffness]\nlevels = [{levels}]\n")
    _no_solving(monkeypatch)
    status, lines = run_cli(["sensitivity", "oat", "--ranges", str(ranges), "--out",
                             str(tmp_path / "o")], capsys)
    assert status == 2 and len(lines) == 1, lines
    assert "equilibria" in lines[0] and "cap" in lines[0] and "--allow-large" in lines[0]
    assert f"{cli.MAX_EQUILIBRIA_ONE_BY_ONE:.3g}" in lines[0], lines


@pytest.mark.parametrize("solver", ["static", "dynamic"])
def test_a_global_analysis_one_by_one_has_the_one_by_one_cap(solver, tmp_path, capsys,
                                                             monkeypatch):
    """Sobol' N = 8192 is 6.5e7 equilibria: under the kernel's cap, over the cap of the
    solvers that take each sample row's parameter set through the case runner (the MuJoCo
    solvers), which are refused before anything is solved; N = 65536 would not fit in
    memory there (the case runner keeps every pattern's equilibrium) and is refused as such
    whatever --allow-large says."""
    _no_solving(monkeypatch)
    status, lines = run_cli(["sensitivity", "sobol", "--n", "8192", "--solver", solver,
                             "-o", str(tmp_path / "o"), "--cache", str(tmp_path / "c")], capsys)
    assert status == 2 and len(lines) == 1, lines
    assert lines[0].startswith("jawlab: error: --n 8192:"), lines
    assert f"cap of {cli.MAX_EQUILIBRIA_ONE_BY_ONE:.3g}" in lines[0] and "--allow-large" in lines[0]
    monkeypatch.setattr(cli, "_available_memory", lambda: 8 << 30)  # 8 GiB free
    status, lines = run_cli(["sensitivity", "sobol", "--n", "65536", "--solver", solver,
                             "--allow-large", "-o", str(tmp_path / "o"),
                             "--cache", str(tmp_path / "c")], capsys)
    assert status == 2 and len(lines) == 1, lines
    assert "of memory" in lines[0] and "8 GiB available" in lines[0], lines
    assert not (tmp_path / "o").exists()


def test_an_oversize_optimiser_run_is_refused_before_it_starts(tmp_path, capsys, monkeypatch):
    fractions = ",".join(f"{0.01 + i * 0.98 / 9999:.6f}" for i in range(10_000))
    _no_solving(monkeypatch)
    status, lines = run_cli(["optimize", "bites", "--tooth", "all", "--fractions", fractions,
                             "--out", str(tmp_path / "o")], capsys)
    assert status == 2 and len(lines) == 1, lines
    assert lines[0].startswith("jawlab: error: --fractions (10,000 given)"), lines
    assert "equilibria" in lines[0] and "--allow-large" in lines[0], lines


def test_the_one_at_a_time_estimate_counts_the_design():
    from jawlab.experiments.designs import oat_design_for
    from jawlab.experiments.oat import oat_size
    from jawlab.model.inputs import select_groups

    groups = select_groups("all")
    sets, equilibria, memory = oat_size(groups)
    assert sets == len(oat_design_for(default_params(), groups, None))
    assert equilibria == sets * 256 and memory > 0
