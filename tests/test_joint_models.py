"""The joint model as an input (``tmj.model``): the paper's spring unchanged, and the
unilateral joint (the spring only while the condyle presses into its fossa) solved by
active sets in the kernel, checked against an independent numpy active-set solve."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from jawlab.errors import ParameterError
from jawlab.experiments.execute import LocalExecutor
from jawlab.model.compiled import rotvec_to_quat
from jawlab.model.params import default_params, load_params
from jawlab.model.patterns import activations
from jawlab.solvers import balance, kernel
from jawlab.solvers.kernel.layout import CONTACT_SETS
from jawlab.solvers.peaks import COUNT_COLUMNS, PEAK_COLUMNS, peak_table
from jawlab.solvers.registry import solve_teeth
from jawlab.solvers.result import EQUILIBRIUM_WORDS

FORCES = ("food", "tmj_left", "tmj_right")


@pytest.fixture(scope="module")
def spring():
    return default_params()


@pytest.fixture(scope="module")
def unilateral():
    return default_params().replace(**{"tmj.model": "unilateral"})


def _kernel(params, tooth):
    return kernel.solve_equilibria(kernel.pack_params(params, tooth)[None], activations())


# ------------------------------------------------------------------ the parameter
def test_the_default_joint_is_the_papers_spring_with_the_normal_up(spring):
    assert spring.tmj_model == "spring"
    assert spring.tmj_normal.tolist() == [0.0, 1.0, 0.0]


def test_the_normal_is_normalised_and_a_bad_one_refused():
    params = load_params(overrides=['tmj.model="unilateral"', "tmj.normal=[0, 3, 4]"])
    assert np.allclose(params.tmj_normal, [0.0, 0.6, 0.8], rtol=0, atol=1e-15)
    for bad, word in (("[0, 0, 0]", "non-zero"), ("[0, nan, 0]", "finite"),
                      ("[0, 1]", "three numbers")):
        with pytest.raises(ParameterError, match=f"tmj.normal.*{word}"):
            load_params(overrides=[f"tmj.normal={bad}"])


def test_unknown_and_not_yet_available_joint_models_are_refused():
    with pytest.raises(ParameterError, match="tmj.model: 'eminence' is not yet available"):
        load_params(overrides=['tmj.model="eminence"'])
    with pytest.raises(ParameterError, match="tmj.model: expected one of spring, unilateral"):
        load_params(overrides=['tmj.model="hinge"'])


def test_the_joint_model_round_trips_through_the_parameter_file(unilateral, tmp_path):
    path = tmp_path / "p.toml"
    path.write_text(unilateral.to_toml(), "utf-8")
    again = load_params(path, replace=True)
    assert again.canonical_json() == unilateral.canonical_json()


# ------------------------------------------------------------- the spring unchanged
def test_the_spring_ignores_the_normal_to_the_bit(spring):
    """The paper's spring, with the joint model written out and another normal, gives the
    default's numbers to the bit in the kernel (every tooth) and MuJoCo static, and its
    tables keep their columns."""
    tilted = spring.replace(**{"tmj.model": "spring", "tmj.normal": [0.3, 0.9, 0.1]})
    for tooth in spring.teeth:
        ours, theirs = _kernel(spring, tooth), _kernel(tilted, tooth)
        for key in (*FORCES, "translation", "rotation", "equilibrium"):
            assert np.array_equal(ours[key], theirs[key]), (tooth, key)
        assert not ours["equilibrium"].any()
    a, b = solve_teeth(spring, ["M1"]), solve_teeth(tilted, ["M1"])
    for key in ("tmj_left", "tmj_right", "food", "qpos"):
        assert np.array_equal(getattr(a[0], key), getattr(b[0], key))
    assert a[0].equilibrium is None
    assert list(peak_table(a).columns) == PEAK_COLUMNS


def test_the_spring_pulls_where_the_issue_says(spring):
    """The property below is not empty: the paper's spring puts a joint in tension at
    every tooth."""
    for tooth in spring.teeth:
        out = _kernel(spring, tooth)
        tension = (out["tmj_left"][0, :, 1] < 0) | (out["tmj_right"][0, :, 1] < 0)
        assert tension.sum() > 0, tooth


# --------------------------------------------------------------- the unilateral joint
def test_no_unilateral_equilibrium_pulls_at_any_tooth(unilateral):
    for tooth in unilateral.teeth:
        out = _kernel(unilateral, tooth)
        has = out["equilibrium"][0] != 1
        assert has.any() and (~has).any(), tooth
        for side in ("tmj_left", "tmj_right"):
            y = out[side][0, :, 1]
            assert np.all(y[has] >= 0.0), (tooth, side, y[has].min())
            assert np.all(np.isnan(out[side][0][~has])), (tooth, side)
        assert np.all(np.isnan(out["food"][0][~has]))


def test_no_tension_along_a_tilted_normal(unilateral):
    n = np.array([0.0, 0.8, 0.6])
    params = unilateral.replace(**{"tmj.normal": n.tolist()})
    out = _kernel(params, "M1")
    has = out["equilibrium"][0] != 1
    assert has.any()
    assert np.all(out["tmj_left"][0][has] @ n >= 0.0)
    assert np.all(out["tmj_right"][0][has] @ (n * [-1, 1, 1]) >= 0.0)


def test_the_contact_sets_are_one_list():
    assert tuple(CONTACT_SETS) == tuple(balance.CONTACT_SETS)


@pytest.mark.parametrize("tooth", ["I1", "P4", "M1", "M3"])
def test_the_kernel_agrees_with_the_numpy_active_sets(unilateral, tooth):
    """Each pattern's verdict (one equilibrium, none, several) is the independent numpy
    solve's, and the forces agree to 1e-6 N; the kernel's equilibria balance on the
    numpy balance with the unilateral law applied at their poses."""
    out = _kernel(unilateral, tooth)
    ref = balance.active_set_equilibria(unilateral, tooth, activations())
    code = np.where(ref["count"] == 0, 1, np.where(ref["count"] == 1, 0, 2))
    assert np.array_equal(out["equilibrium"][0], code)
    has = ref["count"] > 0
    for key in FORCES:
        assert np.nanmax(np.abs(out[key][0][has] - ref[key][has])) < 1e-6, key
    qpos = np.concatenate([unilateral.centre_of_mass + out["translation"][0][has],
                           rotvec_to_quat(out["rotation"][0][has])], axis=1)
    force, moment = balance.net_wrench(unilateral, tooth, qpos, activations()[has])
    assert np.abs(force).max() < 1e-6 and np.abs(moment).max() < 1e-7


def test_no_equilibrium_is_found_alike_by_both_kernel_paths(unilateral):
    packed = kernel.pack_params(unilateral, "M1")[None]
    fast = kernel.solve_equilibria(packed, activations())
    plain = kernel._solve_reference(packed, activations())
    assert np.array_equal(fast["equilibrium"], plain["equilibrium"])
    assert (fast["equilibrium"] == 1).any()


def test_the_idle_jaw_has_no_equilibrium(unilateral):
    """With no muscle on, the unilateral joints cannot hold the jaw's weight: it opens."""
    for tooth in unilateral.teeth:
        assert _kernel(unilateral, tooth)["equilibrium"][0, 0] == 1


# ------------------------------------------------------------------ reporting
def test_peaks_leave_out_patterns_without_equilibrium_and_count_them(unilateral):
    (eq,) = solve_teeth(unilateral, ["M1"], solver="kernel")
    table = peak_table([eq])
    assert list(table.columns) == PEAK_COLUMNS + COUNT_COLUMNS
    none = int((eq.equilibrium == 1).sum())
    assert none > 0
    assert set(table["patterns_without_equilibrium"]) == {none}
    assert set(table["patterns_with_several"]) == {int((eq.equilibrium == 2).sum())}
    assert np.isfinite(table["force_N"]).all()
    has = eq.equilibrium != 1
    row = table[(table.location == "tmj_left") & (table.direction == "occlusion")].iloc[0]
    assert row.force_N == np.nanmax(eq.tmj_left[has, 1])
    # the fused peaks of the global analyses: the same maxima, the same counts
    packed = kernel.pack_params(unilateral, "M1")[None]
    peaks, ext, failures = kernel.peak_forces_checked(packed, activations())
    assert failures[0] == 0 and ext[0, 3] == none and ext[0, 4] == (eq.equilibrium == 2).sum()
    assert peaks[0, 1, 1] == row.force_N


def test_the_equilibria_table_says_which_patterns_have_none(unilateral, spring):
    from jawlab.experiments.displacement import equilibria_table

    table = equilibria_table(unilateral, "M1", "kernel")
    assert set(table["equilibrium"]) <= set(EQUILIBRIUM_WORDS)
    none = table["equilibrium"] == "none"
    assert none.any()
    assert table.loc[none, "tmj_left_y_N"].isna().all()
    assert (table.loc[~none, ["tmj_left_y_N", "tmj_right_y_N"]] >= 0).all().all()
    assert "equilibrium" not in equilibria_table(spring, "M1", "kernel").columns


def test_mujoco_static_agrees_with_the_kernel_at_every_tooth(unilateral):
    """MuJoCo static's active sets (Newton on MuJoCo's residual, the free joints'
    tendons slack) find the same verdict for every pattern at every tooth as the kernel,
    and the same forces to 0.01 N, as the spring's cross-check requires."""
    static = solve_teeth(unilateral, solver="static", threads=1)
    ours = solve_teeth(unilateral, solver="kernel", threads=1)
    for s, k in zip(static, ours, strict=True):
        assert np.array_equal(s.equilibrium, k.equilibrium), s.tooth
        has = k.equilibrium != 1
        for key in FORCES:
            assert np.abs(getattr(s, key)[has] - getattr(k, key)[has]).max() <= 0.01
            assert np.isnan(getattr(s, key)[~has]).all()
        assert (s.tmj_left[has, 1] >= 0).all() and (s.tmj_right[has, 1] >= 0).all()


# ------------------------------------------------------------------ the command line
@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["peaks", "--tooth", "M1", "--set", 'tmj.model="eminence"'],
         "tmj.model: 'eminence' is not yet available"),
        (["peaks", "--tooth", "M1", "--set", "tmj.normal=[0, 0, 0]"], "tmj.normal"),
    ],
)
def test_bad_joint_input_exits_2_with_one_line(capsys, argv, needle):
    from jawlab.cli import main

    code = main(argv)
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and needle in err and "Traceback" not in err


def test_the_cli_reports_patterns_without_equilibrium(capsys):
    import io

    import pandas as pd

    from jawlab.cli import main

    assert main(["peaks", "--tooth", "I1,M1", "--format", "csv",
                 "--set", 'tmj.model="unilateral"']) == 0
    peaks = pd.read_csv(io.StringIO(capsys.readouterr().out))
    assert list(peaks.columns) == PEAK_COLUMNS + COUNT_COLUMNS
    assert (peaks.groupby("tooth")["patterns_without_equilibrium"].nunique() == 1).all()
    assert (peaks["patterns_without_equilibrium"] > 0).all()
    assert main(["equilibria", "--tooth", "M1", "--format", "csv",
                 "--set", 'tmj.model="unilateral"']) == 0
    table = pd.read_csv(io.StringIO(capsys.readouterr().out), keep_default_na=False)
    assert set(table["equilibrium"]) == {"ok", "none", "several"}


def test_the_exported_model_names_its_joint_model(unilateral, spring):
    from jawlab.model.mjcf import export_xml

    assert 'name="jawlab_tmj_model"' in export_xml(unilateral, "M1")
    assert "jawlab_tmj_model" not in export_xml(spring, "M1")


@pytest.mark.once  # MuJoCo's integration, the same C library on every Python
@pytest.mark.parametrize("tooth", ["I1", "M1"])
def test_mujoco_dynamic_settles_only_where_the_kernel_finds_an_equilibrium(unilateral, tooth):
    """Ramp-and-settle per contact set finds the stable equilibria only: never one where
    the kernel finds none, never several where the kernel finds fewer, and where both
    give one the forces agree to 0.05 N, as the spring's cross-check requires."""
    (dyn,) = solve_teeth(unilateral, [tooth], solver="dynamic", threads=2)
    (ours,) = solve_teeth(unilateral, [tooth], solver="kernel", threads=1)
    assert np.all(dyn.equilibrium[ours.equilibrium == 1] == 1)
    assert np.all(ours.equilibrium[dyn.equilibrium == 2] == 2)
    both = (dyn.equilibrium != 1) & (ours.equilibrium != 1)
    assert both.sum() > len(both) // 2
    for key in FORCES:
        assert np.abs(getattr(dyn, key)[both] - getattr(ours, key)[both]).max() <= 0.05
    assert (dyn.tmj_left[both, 1] >= 0).all() and (dyn.tmj_right[both, 1] >= 0).all()


@pytest.mark.parametrize("argv", [["notebook", "validation", "--no-html"],
                                  ["notebook", "all", "--no-html"]])
def test_analyses_not_yet_taking_a_joint_model_refuse_it_in_one_line(argv, tmp_path, capsys):
    """Every command takes a one-sided joint but the book's chapters written for the
    paper's spring (all but the model, joint, peaks, one-at-a-time and contributions
    chapters), which refuse it before any kernel starts (exit 2), where they would have
    answered without saying that some patterns had no equilibrium."""
    from jawlab import cli

    status = cli.main([*argv, "--set", 'tmj.model="unilateral"', "-o", str(tmp_path / "out")])
    lines = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(lines) == 1, lines
    assert "not yet supported" in lines[0] and "tmj.model" in lines[0], lines
    assert not (tmp_path / "out").exists()


def test_the_stiffness_demonstration_takes_the_joint_model(unilateral, tmp_path, capsys):
    """`jawlab stiffness` under the one-sided joint: each scaled model's peaks are its own
    sweep's (over the patterns with an equilibrium), with that model's counts beside them,
    and the line says how many patterns were left out."""
    from jawlab import cli

    out = tmp_path / "out"
    status = cli.main(["stiffness", "--solver", "kernel", "--tooth", "I1", "-o", str(out),
                       "--set", 'tmj.model="unilateral"'])
    lines = capsys.readouterr().err.strip().splitlines()
    assert status == 0 and len(lines) == 1 and "without a static equilibrium" in lines[0], lines
    table = pd.read_csv(out / "stiffness.csv")
    assert set(COUNT_COLUMNS) <= set(table.columns)
    picked = table[(table.case == "tmj") & (table.factor != 1.0)].factor.iloc[0]
    for case, factor, k_tmj in [("both", 1.0, unilateral.tmj_stiffness),
                                ("tmj", picked, unilateral.tmj_stiffness * picked)]:
        model = unilateral.replace(**{"tmj.stiffness": k_tmj})
        direct = peak_table(solve_teeth(model, ["I1"], solver="kernel"))
        rows = table[(table.case == case) & (table.factor == factor)]
        merged = rows.merge(direct, on=["location", "direction"], validate="one_to_one")
        assert len(merged) == 15
        assert np.abs(merged.force_N_x - merged.force_N_y).max() <= 1e-6
        for column in COUNT_COLUMNS:
            assert (merged[f"{column}_x"] == merged[f"{column}_y"]).all()
    assert f"{table.patterns_without_equilibrium.min()} to" in lines[0]
    # Under the spring, the same command writes no count columns.
    assert cli.main(["stiffness", "--solver", "kernel", "--tooth", "I1",
                     "-o", str(tmp_path / "spring")]) == 0
    spring = pd.read_csv(tmp_path / "spring" / "stiffness.csv")
    assert not set(COUNT_COLUMNS) & set(spring.columns)


def test_the_api_analyses_take_the_joint_model():
    import jawlab

    jaw = jawlab.Jaw(overrides={"tmj.model": "unilateral"})
    peaks = jaw.peaks(teeth="M1", solver="kernel")  # peaks take it, and count the patterns
    assert (peaks.patterns_without_equilibrium > 0).all()
    oat = jawlab.oat(jaw, parameters="tmj_stiffness", solver="kernel")  # and so does OAT
    assert (oat.peaks.patterns_without_equilibrium > 0).all()
    assert np.isfinite(oat.table4.percent).all()


# ------------------------------------------------------------------ global analyses
def test_global_peaks_are_the_maxima_over_the_patterns_with_an_equilibrium(unilateral,
                                                                           tmp_path):
    """The global analyses' fused peaks under the one-sided joint, row by row, against the
    per-pattern equilibria of the same parameter vectors: the same maxima over the
    patterns that have an equilibrium, and the same counts of those that have none or
    several.  (The vectors, not the rows applied to a parameter file and packed again:
    those differ by 1e-17 m, and a far root that Newton reaches after tens of steps in one
    and not the other can turn a pattern's "one" into "several".)  The spring's store keeps
    its layout (no count fields)."""
    from jawlab.experiments import global_sensitivity as gsa
    from jawlab.model.directions import directional

    factors = gsa.factors_for("paper")
    X = gsa.sample("sobol", gsa.problem(factors), n=2, seed=7)[:6]
    Y, counts = gsa.evaluate_counted(unilateral, "P4", X, factors=factors,
                                     store_root=tmp_path, identity={"t": "u"})
    assert counts.shape == (len(X), 2) and (counts[:, 0] > 0).all()
    eq = kernel.solve_equilibria(gsa.pack_samples(unilateral, "P4", X, factors), activations())
    for i in range(len(X)):
        has = eq["equilibrium"][i] != 1
        assert counts[i, 0] == (~has).sum() and counts[i, 1] == (eq["equilibrium"][i] == 2).sum()
        for (loc, d), y in zip(gsa.OUTPUTS, Y[i], strict=True):
            force = eq[dict(zip(("tooth", "tmj_left", "tmj_right"), FORCES, strict=True))[loc]][i]
            assert y == directional(force[has], d).max(), (loc, d)
        assert (eq["tmj_left"][i][has, 1] >= 0).all()  # the one-sided joint never pulls
    _, none = gsa.evaluate_counted(default_params(), "P4", X, factors=factors,
                                   store_root=tmp_path, identity={"t": "s"})
    assert none is None


@pytest.mark.parametrize("tooth", ["I1", "P4"])
def test_the_global_peaks_of_mujoco_static_are_the_kernels(unilateral, tooth, tmp_path):
    """The global analyses with MuJoCo static under the one-sided joint (each sample row's
    parameter set solved over the 256 patterns, once per contact set, through the case
    runner) give the kernel's outputs on the same parameter sets to 0.01 N, the solvers'
    cross-check, and the same count of patterns with no equilibrium in every row - on these
    rows.  Not on every row: where a contact set's only consistent root is a far one, one
    solver's Newton may reach it and the other's not (a hostile run found 2 of 60 Morris
    rows at I1 one pattern apart, and at M1 one row whose peak moved 8.1 N).

    The count of patterns with several is not compared: it includes far roots of a free
    contact set that Newton reaches only after tens of steps, and whether it does depends
    on rounding (at P4 here, pattern 44: set 2 reaches after 47 steps a root 45 degrees
    turned with the free condyle 4.9 cm from its fossa in the kernel, not in MuJoCo
    static, nor in the kernel given the sample's packed vectors, 1e-17 m away).  The first
    set's forces, those reported, are the same."""
    from jawlab.experiments import global_sensitivity as gsa
    from jawlab.experiments.cases import solve_cases

    factors = gsa.factors_for("paper")
    X = gsa.sample("sobol", gsa.problem(factors), n=2, seed=7)[:6]
    one = LocalExecutor(1, quiet=True)
    cases = [(gsa.apply_row(unilateral, row, factors), tooth) for row in X]
    ours = solve_cases(cases, solver="kernel", executor=one, store_root=tmp_path / "k")
    Y_k = ours.peaks().reshape(len(X), len(gsa.OUTPUTS))
    none_k = (ours.equilibrium == 1).sum(axis=1)
    Y_s, counts_s = gsa.evaluate_counted(unilateral, tooth, X, factors=factors, solver="static",
                                         executor=one, store_root=tmp_path)
    assert counts_s.shape == (len(X), 2) and (none_k > 0).all()  # patterns are left out
    np.testing.assert_array_equal(counts_s[:, 0], none_k)
    assert np.abs(Y_s - Y_k).max() <= 0.01
    # Read back from the store: the same outputs and counts, nothing solved again.
    again = gsa.evaluate_counted(unilateral, tooth, X, factors=factors, solver="static",
                                 executor=_Refusing(), store_root=tmp_path)
    np.testing.assert_array_equal(again[0], Y_s)
    np.testing.assert_array_equal(again[1], counts_s)


class _Refusing:
    """An executor that fails the test if asked to run anything."""

    workers = 1

    def run(self, fn, tasks, on_result, desc=""):
        raise AssertionError(f"{desc}: solved again instead of read from the store")


def test_a_design_whose_jaw_opens_under_every_pattern_is_refused(unilateral, monkeypatch,
                                                                 tmp_path):
    """A sample row none of whose patterns has an equilibrium has no peaks: the analysis is
    refused naming how many rows (it was refused by the results store instead, which takes
    no -inf peaks, with a message about a chunk that came back as no result)."""
    from jawlab.errors import NotSettledError
    from jawlab.experiments import global_sensitivity as gsa
    from jawlab.solvers import registry

    real = registry.kernel_peaks_counted

    def opened(packed, activation, threads=None):
        peaks, code, counts = real(packed, activation, threads=threads)
        counts[0, 0] = len(activation)  # the first row: no pattern has an equilibrium,
        peaks[0] = -np.inf  # so no peaks, as the kernel returns them (the store takes none)
        return peaks, code, counts

    monkeypatch.setattr(registry, "kernel_peaks_counted", opened)
    factors = gsa.factors_for("paper")
    X = gsa.sample("sobol", gsa.problem(factors), n=2, seed=7)[:4]
    with pytest.raises(NotSettledError, match=r"1 of 4 sample rows have no pattern with a "
                       r"static equilibrium"):
        gsa.evaluate(unilateral, "M1", X, factors=factors, store_root=tmp_path)


def test_the_cli_global_analysis_under_a_joint_model_counts_what_it_leaves_out(tmp_path,
                                                                              capsys):
    from jawlab import cli

    out = tmp_path / "u"
    status = cli.main(["sensitivity", "morris", "--r", "2", "--tooth", "I1", "--set",
                       'tmj.model="unilateral"', "-o", str(out), "--cache", str(tmp_path / "c")])
    err = capsys.readouterr().err
    assert status == 0, err
    saved = np.load(out / "samples.npz")
    none, several = saved["no_equilibrium"], saved["several"]
    assert none.shape == several.shape == (len(saved["X"]),) and (none > 0).all()
    line = next(x for x in err.splitlines() if "no static equilibrium" in x)
    assert f"in {len(none):,} of {len(none):,} sample rows" in line
    assert f"at most {none.max()} of 256" in line
    api = __import__("jawlab").morris(__import__("jawlab").Jaw(
        overrides={"tmj.model": "unilateral"}), tooth="I1", r=2,
        store_root=tmp_path / "c")
    np.testing.assert_array_equal(api.no_equilibrium, none)
    np.testing.assert_array_equal(api.Y, saved["Y"])


@pytest.mark.parametrize("solver", ["kernel", "static"])
def test_the_sweep_through_the_store_is_the_peaks_table(unilateral, solver, tmp_path):
    """The tooth sweep under the one-sided joint: its store keeps the patterns without an
    equilibrium as codes (no force is stored for them, none is read back), and its table
    is the peaks table of the same solver, counts included; read back from the store, the
    same again."""
    from jawlab.experiments import sweep, sweep_forces

    teeth = ["I1", "M1"]
    table = sweep(unilateral, solver=solver, teeth=teeth, store_root=tmp_path)
    direct = peak_table(solve_teeth(unilateral, teeth, solver=solver))
    pd.testing.assert_frame_equal(table, direct, check_exact=True)
    assert (table.patterns_without_equilibrium > 0).all()
    again = sweep(unilateral, solver=solver, teeth=teeth, store_root=tmp_path)
    pd.testing.assert_frame_equal(again, table, check_exact=True)
    if solver == "kernel":
        res = sweep_forces(unilateral, solver=solver, store_root=tmp_path)
        none = res.equilibrium == 1
        assert none.any() and np.isnan(res.food[none]).all() and np.isfinite(res.food[~none]).all()
        peaks = res.peaks()  # (teeth, 3, 5): the table's forces, tooth by tooth
        full = sweep(unilateral, solver=solver, store_root=tmp_path)
        np.testing.assert_array_equal(peaks.reshape(-1), full.force_N.to_numpy())


@pytest.mark.parametrize("solver", ["kernel", "static"])
def test_one_at_a_time_under_the_joint_model_leaves_out_and_counts(unilateral, solver, tmp_path,
                                                                    capsys):
    """``sensitivity oat`` under the one-sided joint: each set's peaks are the peaks table
    of that set's own solve (counts included), Table 4 is derived from them, and the raw
    results written carry the equilibrium codes, from which Table 4 is derived again."""
    from jawlab import cli
    from jawlab.experiments.designs import oat_design_for
    from jawlab.experiments.oat import table4_from_raw

    out = tmp_path / "oat"
    status = cli.main(["sensitivity", "oat", "--set", 'tmj.model="unilateral"', "--solver",
                       solver, "--parameters", "tmj_stiffness", "--tooth", "I1", "-o", str(out),
                       "--cache", str(tmp_path / "c")])
    err = capsys.readouterr().err
    assert status == 0, err
    assert "patterns with no static equilibrium left out of the peaks" in err
    peaks = pd.read_csv(out / "peaks.csv", keep_default_na=False)
    design = oat_design_for(unilateral, "tmj_stiffness", None)
    for i, s in enumerate(design):
        own = peak_table(solve_teeth(s.apply(unilateral), ["I1"], solver=solver))
        mine = peaks[peaks.set == i].reset_index(drop=True)
        np.testing.assert_allclose(mine.force_N, own.force_N, rtol=0, atol=5e-6)  # 6 decimals
        assert (mine[COUNT_COLUMNS].to_numpy() == own[COUNT_COLUMNS].to_numpy()).all()
    table4 = pd.read_csv(out / "table4.csv")
    assert np.isfinite(table4.percent).all()
    np.testing.assert_allclose(table4_from_raw(out).percent, table4.percent, rtol=0, atol=1e-5)
    with np.load(out / "raw.npz") as raw:
        assert (raw["equilibrium"] == 1).any()


# ------------------------------------------------------------------ optimisers
def test_graded_maxima_under_the_joint_start_from_its_peaks_and_never_pull(unilateral):
    """The graded maxima under the one-sided joint: each vertex value is the peak over the
    patterns that have an equilibrium, the graded optimum is at least that, is reproduced
    by its activations and has an equilibrium; no joint pulls at any optimum."""
    from jawlab.experiments import max_forces

    table = max_forces(unilateral, "M1", solver="kernel")
    peaks = peak_table(solve_teeth(unilateral, ["M1"], solver="kernel"))
    np.testing.assert_array_equal(table.vertex_N, peaks.force_N)
    assert (table.graded_N >= table.vertex_N).all()
    a = table[[c for c in table.columns if c.startswith("a_")]].to_numpy()
    out = kernel.solve_equilibria(kernel.pack_params(unilateral, "M1")[None], a)
    assert (out["equilibrium"][0] != 1).all()
    assert (out["tmj_left"][0][:, 1] >= 0).all() and (out["tmj_right"][0][:, 1] >= 0).all()


def test_a_recruitment_whose_spring_joint_pulls_is_found_again_pressing(unilateral, spring):
    """At M3 the spring's least-effort bite with the shear left free pulls the working
    condyle from the skull (the recruitment chapter's finding); under the one-sided joint
    the recruited bite hits the same target with both joints pushing or free, and the
    independent numpy active-set solve at the recruited activations gives its forces."""
    from jawlab.experiments import recruit

    target = (0.0, 338.0, 0.0)
    pulled = recruit(spring, "M3", target, free="xz", solver="kernel").iloc[0]
    assert min(pulled.tmj_left_y_N, pulled.tmj_right_y_N) < 0  # the spring pulls here
    row = recruit(unilateral, "M3", target, free="xz", solver="kernel").iloc[0]
    assert abs(row.food_y_N - target[1]) < 1e-6
    assert row.tmj_left_y_N >= 0 and row.tmj_right_y_N >= 0
    a = row[[c for c in row.index if c.startswith("a_")]].to_numpy(dtype=float)[None]
    ref = balance.active_set_equilibria(unilateral, "M3", a)
    assert ref["count"][0] >= 1
    for key in FORCES:
        ours = row[[f"{'food' if key == 'food' else key}_{c}_N" for c in "xyz"]].to_numpy(float)
        np.testing.assert_allclose(ours, ref[key][0], rtol=0, atol=1e-6)


def test_contributions_under_the_joint_model_regress_over_the_patterns_with_one(
        unilateral, tmp_path, capsys):
    """The regressions of Figs 5-6 under the one-sided joint: over the patterns that have
    an equilibrium (as many as the sweep finds), the same by the kernel and by MuJoCo
    static; the CLI says how many; the spring's tables keep their columns."""
    from jawlab import cli
    from jawlab.experiments import contributions, sweep
    from jawlab.model.params import default_params

    table, models = contributions(unilateral, tooth="M1", solver="kernel",
                                  store_root=tmp_path / "c")
    none = int(sweep(unilateral, solver="kernel", teeth=["M1"],
                     store_root=tmp_path / "c").patterns_without_equilibrium.iloc[0])
    assert none > 0 and (models.patterns == 256 - none).all()
    static_table, static_models = contributions(unilateral, tooth="M1", solver="static",
                                                store_root=tmp_path / "c")
    pd.testing.assert_frame_equal(models.drop(columns="steps"),
                                  static_models.drop(columns="steps"), atol=1e-4)
    assert (models.steps == static_models.steps).all()
    _, spring = contributions(default_params(), tooth="M1", solver="kernel",
                              store_root=tmp_path / "c")
    assert "patterns" not in spring and list(spring.columns) == list(models.columns[:-2])
    assert list(models.columns[-2:]) == ["patterns", "patterns_with_several"]
    status = cli.main(["contributions", "--solver", "kernel", "--set",
                       'tmj.model="unilateral"', "-o", str(tmp_path / "out"), "--cache",
                       str(tmp_path / "c")])
    err = capsys.readouterr().err
    assert status == 0, err
    assert f"over the {256 - none} of 256 patterns with a static equilibrium" in err
