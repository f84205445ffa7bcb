"""The two registries: solvers (jawlab.solvers.registry) and uncertain inputs
(jawlab.model.inputs) drive the commands, the designs and the book's tables."""

from __future__ import annotations

import io

import numpy as np
import pandas as pd
import pytest

from jawlab.book import global_tables as gt
from jawlab.book import oat_tables as ot
from jawlab.cli import build_parser, main
from jawlab.errors import ParameterError
from jawlab.experiments import global_sensitivity as gsa
from jawlab.experiments import oat, oat_design
from jawlab.model.inputs import (
    KINDS,
    all_factors,
    input_groups,
    paper_groups,
    read_ranges,
    select_factors,
    select_groups,
)
from jawlab.model.params import default_params
from jawlab.paper import published
from jawlab.paper.compare import compare_table4, table4_comparison
from jawlab.solvers import SOLVERS, settings_table, solve_teeth


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


# ------------------------------------------------------------------ solvers
def _choices(parser, *path):
    for name in path:
        sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
        parser = sub.choices[name]
    return next(a for a in parser._actions if a.dest == "solver").choices


@pytest.mark.parametrize("path", [("peaks",), ("sweep",), ("contributions",),
                                  ("sensitivity", "oat"), ("sensitivity", "sobol"),
                                  ("sensitivity", "morris")])
def test_every_command_offers_the_registered_solvers(path):
    assert tuple(_choices(build_parser(), *path)) == tuple(SOLVERS)


def test_the_settings_table_lists_every_solver():
    table = settings_table()
    assert list(dict.fromkeys(table.solver)) == list(SOLVERS)
    assert (table.meaning != "").all()  # every setting says what it is


def test_kernel_through_the_cli_matches_mujoco_static(capsys):
    tables = {}
    for solver in ("static", "kernel"):
        code, out, err = run(capsys, "peaks", "--teeth", "M1,I1", "--format", "csv",
                             "--solver", solver)
        assert code == 0, err
        tables[solver] = pd.read_csv(io.StringIO(out))
    a, b = tables["static"], tables["kernel"]
    assert (a[["tooth", "location", "direction"]] == b[["tooth", "location", "direction"]]).all().all()
    assert np.abs(a.force_N - b.force_N).max() <= 0.01
    assert (a.pattern == b.pattern).all()


def test_kernel_oat_through_the_cli_matches_mujoco_static(tmp_path, capsys):
    out = {}
    for solver in ("static", "kernel"):
        code, _, err = run(capsys, "sensitivity", "oat", "--parameters",
                           "tmj_position,masseter_force_scale", "--solver", solver,
                           "--quiet", "--cache", str(tmp_path / "cache"),
                           "--out", str(tmp_path / solver))
        assert code == 0, err
        out[solver] = pd.read_csv(tmp_path / solver / "table4.csv")
    assert list(out["kernel"].parameter.unique()) == ["tmj_position", "masseter_force_scale"]
    for col in ("min_N", "max_N", "best_N"):
        assert np.abs(out["static"][col] - out["kernel"][col]).max() <= 0.01


def test_kernel_equilibria_carry_pose_and_forces(params):
    static, kernel = (solve_teeth(params, ["P4"], solver=s)[0] for s in ("static", "kernel"))
    assert kernel.solver == "kernel" and kernel.tooth == "P4"
    np.testing.assert_allclose(kernel.qpos, static.qpos, atol=1e-8)
    np.testing.assert_allclose(kernel.rotation, static.rotation, atol=1e-8)
    np.testing.assert_allclose(kernel.food, static.food, atol=1e-3)


def test_notebook_solver_parameter_is_checked_against_the_registry(capsys):
    code, _, err = run(capsys, "notebook", "peaks", "-p", "solver", "quantum", "-o", "unused")
    assert code == 2 and "kernel" in err and err.count("\n") == 1


# ------------------------------------------------------------------ uncertain inputs
def test_the_paper_inputs_are_29_and_all_adds_four_strengths():
    paper, everything = select_factors("paper"), select_factors("all")
    assert len(paper) == 29 and len(everything) == 33
    extra = everything[29:]
    assert [f.name for f in extra] == [f"{m}_force_scale" for m in
                                       ("temporalis", "masseter", "medial_pterygoid",
                                        "lateral_pterygoid")]
    assert all(f.kind == "muscle_strength" and not f.paper for f in extra)
    assert all(f.bounds == (0.7, 1.3) and f.how == "scale" for f in extra)
    assert {k.name for k in KINDS} == {f.kind for f in everything}


def test_selection_by_name_and_group_and_bad_names():
    chosen = select_factors("masseter_origin,tmj_stiffness")
    assert [f.name for f in chosen] == ["masseter_origin_x", "masseter_origin_y",
                                        "masseter_origin_z", "tmj_stiffness"]
    with pytest.raises(ParameterError, match="unknown input 'masseter_origin_w'"):
        select_factors("masseter_origin_w,tmj_stiffness")
    with pytest.raises(ParameterError, match="at least two"):
        select_factors("tmj_stiffness")
    with pytest.raises(ParameterError, match="--parameters: unknown 'jaw'"):
        select_groups("jaw")
    assert [g.name for g in select_groups("all")][-4:] == [
        "temporalis_force_scale", "masseter_force_scale", "medial_pterygoid_force_scale",
        "lateral_pterygoid_force_scale"]


def test_a_strength_factor_scales_both_sides_force(params):
    factors = select_factors("all")
    # Every input at its best estimate (sampled units: log10 for a stiffness) ...
    row = np.array([np.log10(f.best_estimate(params)) if f.log10 else f.best_estimate(params)
                    for f in factors])
    # ... but the masseters 25 % stronger.
    row[[f.name for f in factors].index("masseter_force_scale")] = 1.25
    moved = gsa.apply_row(params, row, factors)
    assert moved.max_force("masseter") == pytest.approx(1.25 * params.max_force("masseter"))
    assert moved.max_force("temporalis") == params.max_force("temporalis")
    # The fast path (packed vectors for the kernel) applies the same declaration.
    from jawlab.solvers.kernel import LAYOUT, pack_params

    packed = gsa.pack_samples(params, "M1", row[None, :], factors)[0]
    np.testing.assert_allclose(packed, pack_params(moved, "M1"), rtol=1e-15, atol=1e-15)
    assert packed[LAYOUT["muscles.masseter.max_force"]] == pytest.approx(
        1.25 * params.max_force("masseter"))


def test_packed_samples_equal_the_checked_path_for_every_input(params):
    factors = select_factors("all")
    X = gsa.sample("sobol", gsa.problem(factors), n=8, seed=4)[:20]
    from jawlab.solvers.kernel import pack_params

    packed = gsa.pack_samples(params, "P3", X, factors)
    for row, vec in zip(X, packed, strict=True):
        np.testing.assert_allclose(vec, pack_params(gsa.apply_row(params, row, factors), "P3"),
                                   rtol=1e-12, atol=1e-12)


def test_oat_design_rows_beyond_the_paper(params):
    design = oat_design(params, select_groups("all"))
    strength = [s for s in design if s.parameter == "masseter_force_scale"]
    assert [s.label for s in strength] == ["× 0.7", "× 0.85", "× 1", "× 1.15", "× 1.3"]
    assert strength[0].apply(params).max_force("masseter") == pytest.approx(
        0.7 * params.max_force("masseter"))
    assert len(design) == len(oat_design(params)) + 4 * 5


def test_strength_rows_never_enter_the_comparison_with_the_paper(tmp_path):
    params = default_params()
    result = oat(params, solver="kernel", parameters="tmj_stiffness,masseter_force_scale",
                 store_root=tmp_path)
    ours = result.table4()
    assert "masseter_force_scale" in set(ours.parameter)
    cmp = compare_table4(ours, published.table4())
    assert set(cmp.parameter) == {"tmj_stiffness"}
    full = table4_comparison(ours, published.table4())
    assert not full[full.parameter == "masseter_force_scale"].published.any()


def test_a_ranges_file_overrides_one_entry(tmp_path):
    path = tmp_path / "ranges.toml"
    path.write_text("[muscle_strength.masseter_force_scale]\nbounds = [0.5, 1.5]\n"
                    "levels = [0.5, 1.0, 1.5]\n")
    ranges = read_ranges(path)
    (m,) = [f for f in all_factors(input_groups(ranges)) if f.name == "masseter_force_scale"]
    assert m.bounds == (0.5, 1.5) and m.key == "muscles.masseter.max_force"
    path.write_text("[muscles.masseter]\nbounds = [0, 1]\n")
    with pytest.raises(ParameterError, match="unknown section"):
        read_ranges(path)
    path.write_text("[muscle_strength.masseter_force_scale]\nbounds = [1.5, 0.5]\n")
    with pytest.raises(ParameterError, match="lower must be below upper"):
        input_groups(read_ranges(path))


def test_book_input_table_from_the_declarations(params):
    table = gt.global_inputs(params, select_factors("all"))
    assert len(table) == 33
    strength = table[table.input == "masseter_force_scale"].iloc[0]
    assert (strength.lower, strength.best_estimate, strength.upper) == (0.7, 1.0, 1.3)
    assert list(ot.table3().landmark) == [g.label for g in paper_groups()
                                          if g.kind == "landmark"]


@pytest.mark.slow
def test_inputs_all_through_the_cli(tmp_path, capsys):
    for method, size in (("morris", ("--r", "2")), ("sobol", ("--n", "4"))):
        code, _, err = run(capsys, "sensitivity", method, "--inputs", "all", *size, "--quiet",
                           "--cache", str(tmp_path / "cache"), "--out", str(tmp_path / method))
        assert code == 0, err
        table = pd.read_csv(tmp_path / method / f"{method}.csv")
        assert len(set(table.parameter)) == 33
        assert {"temporalis_force_scale", "masseter_force_scale",
                "medial_pterygoid_force_scale", "lateral_pterygoid_force_scale"} <= set(
                    table.parameter)
    code, _, err = run(capsys, "sensitivity", "sobol", "--inputs", "masseter", "--n", "4",
                       "--out", str(tmp_path / "bad"))
    assert code == 2 and "--inputs: unknown input 'masseter'" in err
    assert not (tmp_path / "bad").exists()


def test_convergence_reuses_the_first_half_of_the_sequence(params, tmp_path):
    from jawlab.experiments.execute import LocalExecutor

    class Counting(LocalExecutor):
        tasks = 0

        def run(self, fn, tasks, on_result, desc=""):
            self.tasks += len(tasks)
            super().run(fn, tasks, on_result, desc)

    ex = Counting(1, quiet=True)
    factors = select_factors("masseter_origin,tmj_stiffness")
    large = gsa.run("sobol", params, n=16, seed=2, inputs=factors, executor=ex,
                    store_root=tmp_path / "a")
    before = ex.tasks
    conv = gsa.convergence(params, n=8, seed=2, inputs=factors, executor=ex,
                           store_root=tmp_path / "a", large=large)
    assert ex.tasks == before and conv.attrs["reused_half"]  # nothing solved again
    fresh = gsa.run("sobol", params, n=8, seed=2, inputs=factors, store_root=tmp_path / "b")
    np.testing.assert_array_equal(fresh.Y, large.Y[: len(fresh.X)])
    assert set(conv.n) == {8, 16}


def test_stiffness_demonstration_and_convergence_commands(tmp_path, capsys):
    code, _, err = run(capsys, "stiffness", "--solver", "kernel", "--quiet",
                       "--cache", str(tmp_path / "c"), "-o", str(tmp_path / "s"))
    assert code == 0, err
    table = pd.read_csv(tmp_path / "s" / "stiffness.csv")
    assert set(table.case) == {"tmj", "food", "both"} and (table.factor == 1.0).any()
    code, _, err = run(capsys, "sensitivity", "sobol", "--inputs", "tmj_stiffness,food_stiffness",
                       "--n", "8", "--convergence", "--quiet", "--cache", str(tmp_path / "c"),
                       "--out", str(tmp_path / "g"))
    assert code == 0, err
    conv = pd.read_csv(tmp_path / "g" / "convergence.csv")
    assert set(conv.n) == {4, 8} and len(conv) == 2 * 15
