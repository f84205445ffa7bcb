"""Experiments: OAT against the published Table 4, resume, atomic chunks, stepwise regression."""

import numpy as np
import pandas as pd
import pytest

from jawlab.cli import main
from jawlab.experiments import (
    contributions,
    oat,
    solve_cases,
    sweep,
    table4_from_raw,
)
from jawlab.experiments.designs import OAT_PARAMETERS, oat_design
from jawlab.experiments.execute import LocalExecutor
from jawlab.experiments.regression import stepwise
from jawlab.model.inputs import paper_groups
from jawlab.paper import published
from jawlab.paper.compare import compare_table4
from jawlab.solvers.peaks import peak_table
from jawlab.solvers.registry import solve_teeth


@pytest.fixture(scope="module")
def full_oat(tmp_path_factory, params):
    store = tmp_path_factory.mktemp("store")
    return oat(params, executor=LocalExecutor(2, quiet=True), store_root=store)


def test_oat_design_is_the_papers(params):
    design = oat_design(params)
    assert len(design) == 1 + 9 * 27 + 2 * 5  # best estimate, landmark grids, stiffness levels
    counts = pd.Series([s.parameter for s in design]).value_counts()
    assert counts["temporalis_origin"] == 27 and counts["food_stiffness"] == 5
    groups = {g.name: g for g in paper_groups()}
    assert groups["temporalis_origin"].entry["half_range"] == [1.0, 2.0, 2.0]
    assert groups["tmj_stiffness"].levels == (25e3, 50e3, 100e3, 200e3, 400e3)
    corner = next(s for s in design if s.label == "dx=-1,dy=-2,dz=-2 cm")
    moved = corner.apply(params)
    np.testing.assert_allclose(moved.origin("temporalis") - params.origin("temporalis"),
                               [-0.01, -0.02, -0.02])


@pytest.mark.once  # MuJoCo static's Table 4, the same C library on every Python
def test_oat_reproduces_published_table4(full_oat):
    """Target: outside the food-stiffness row every cell within 5 N of the published
    value (min and max), and at least 100 of the 110 cells (with the best estimate)
    within 2 N.  The food-stiffness row is not expected to match (see the book)."""
    ours = full_oat.table4()
    cmp = compare_table4(ours, published.table4())
    assert len(cmp) == 110 and cmp.min_N.notna().all()
    others = cmp[cmp.parameter != "food_stiffness"]
    assert (others.worst_abs_diff_N <= 5.0).all(), others.sort_values("worst_abs_diff_N").tail()
    best = published.best_estimate().merge(
        full_oat.peak_rows().query("parameter == 'best_estimate'"), on=["location", "direction"])
    within_2 = (others.worst_abs_diff_N <= 2.0).sum() + (
        (best.force_N_x - best.force_N_y).abs() <= 2.0).sum()
    assert within_2 >= 100
    # The paper's *** flags: ours agree on every flagged cell outside the food row.
    assert (others.flag == others.published_flag).all()


def test_food_stiffness_matters_in_this_model(full_oat):
    """Under this model food stiffness moves the peaks about as much as TMJ stiffness."""
    t = full_oat.table4().set_index(["parameter", "location", "direction"]).percent
    food = t.loc["food_stiffness"]
    tmj = t.loc["tmj_stiffness"]
    assert food.loc[("tooth", "retraction")] > 90
    assert np.corrcoef(food.values, tmj.values)[0, 1] > 0.8


def test_only_the_stiffness_ratio_matters_to_first_order(params):
    """Scaling TMJ and food stiffness together (x4) barely moves the bite forces, while
    food stiffness alone (x4) moves them by tens of newtons.  The TMJ forces keep a
    second-order effect: stiffer joints mean smaller rotations, so muscle lines differ."""
    base = peak_table(solve_teeth(params, ["M1"]))
    both = params.replace(**{"tmj.stiffness": 4e5, "food.stiffness": 4e6})
    food = params.replace(**{"food.stiffness": 4e6})
    scaled = peak_table(solve_teeth(both, ["M1"])).force_N - base.force_N
    alone = peak_table(solve_teeth(food, ["M1"])).force_N - base.force_N
    tooth = base.location == "tooth"
    assert scaled[tooth].abs().max() < 0.1 * alone[tooth].abs().max()
    assert alone[tooth].abs().max() > 50
    assert scaled.abs().max() < 0.5 * alone.abs().max()


def test_raw_results_rederive_table4(full_oat, tmp_path):
    full_oat.write(tmp_path)
    written = pd.read_csv(tmp_path / "table4.csv")
    assert list(written.columns) == ["parameter", "location", "direction", "min_N", "max_N",
                                     "best_N", "percent"]
    assert set(written.parameter) == set(OAT_PARAMETERS)
    assert set(written.location) == {"tooth", "tmj_left", "tmj_right"}
    pd.testing.assert_frame_equal(table4_from_raw(tmp_path), full_oat.table4())


class CountingExecutor(LocalExecutor):
    """In-process executor that counts tasks and can stop after ``stop_after`` of them."""

    def __init__(self, stop_after=None):
        super().__init__(1, quiet=True)
        self.stop_after, self.ran = stop_after, 0

    def run(self, fn, tasks, on_result, desc=""):
        for i, task in enumerate(tasks):
            if self.stop_after is not None and self.ran >= self.stop_after:
                raise KeyboardInterrupt
            on_result(i, fn(task))
            self.ran += 1


def _cases(params):
    return [(params.replace(**{"tmj.stiffness": k}), "P4") for k in (3e4, 6e4, 1.2e5, 2.4e5, 4.8e5)]


def test_interrupted_run_resumes_without_recomputing(params, tmp_path):
    cases = _cases(params)
    with pytest.raises(KeyboardInterrupt):
        solve_cases(cases, executor=CountingExecutor(stop_after=3), store_root=tmp_path,
                    chunk_cases=1)
    again = CountingExecutor()
    resumed = solve_cases(cases, executor=again, store_root=tmp_path, chunk_cases=1)
    assert again.ran == 2 and resumed.stats.computed == 2 and resumed.stats.reused == 3
    fresh = solve_cases(cases, executor=CountingExecutor(), store_root=tmp_path / "other",
                        chunk_cases=1)
    assert fresh.food.tobytes() == resumed.food.tobytes()
    assert fresh.qpos.tobytes() == resumed.qpos.tobytes()
    # A third run computes nothing at all.
    third = CountingExecutor()
    solve_cases(cases, executor=third, store_root=tmp_path, chunk_cases=1)
    assert third.ran == 0


def test_other_inputs_never_read_stored_chunks(params, tmp_path):
    a = solve_cases(_cases(params)[:2], executor=CountingExecutor(), store_root=tmp_path)
    changed = [(p.replace(**{"food.stiffness": 2e6}), t) for p, t in _cases(params)[:2]]
    counter = CountingExecutor()
    b = solve_cases(changed, executor=counter, store_root=tmp_path)
    assert counter.ran == 1 and a.stats.path != b.stats.path


def test_a_failed_write_leaves_no_chunk(params, tmp_path, monkeypatch):
    import jawlab.experiments.store as store

    def broken(fh, **arrays):
        fh.write(b"half a chunk")
        raise OSError("disk full")

    monkeypatch.setattr(store.np, "savez", broken)
    with pytest.raises(OSError, match="disk full"):
        solve_cases(_cases(params)[:1], executor=CountingExecutor(), store_root=tmp_path)
    assert not list(tmp_path.rglob("chunk-*.npz")) and not list(tmp_path.rglob("*.tmp"))


def test_local_processes_match_in_process(params, tmp_path):
    cases = _cases(params)
    a = solve_cases(cases, executor=LocalExecutor(2, quiet=True), store_root=tmp_path / "a",
                    chunk_cases=2)
    b = solve_cases(cases, executor=CountingExecutor(), store_root=tmp_path / "b",
                    chunk_cases=2)
    assert a.food.tobytes() == b.food.tobytes() and a.tmj_right.tobytes() == b.tmj_right.tobytes()


def test_sweep_has_every_tooth_location_direction(params, tmp_path):
    table = sweep(params, executor=CountingExecutor(), store_root=tmp_path)
    assert len(table) == 8 * 3 * 5
    occlusion = table.query("location == 'tooth' and direction == 'occlusion'").force_N.to_numpy()
    assert occlusion[-1] > occlusion[0]  # bite force rises from incisor (I1) to molar (M3)


def test_stepwise_recovers_known_coefficients():
    rng = np.random.default_rng(7)
    X = rng.integers(0, 2, size=(256, 6)) * np.array([400.0, 300, 250, 40, 100, 50])
    y = 5.0 + 0.6 * X[:, 0] - 0.3 * X[:, 2] + 0.1 * X[:, 4] + rng.normal(scale=2.0, size=256)
    fit = stepwise(y, X, [f"m{i}" for i in range(6)])
    assert fit.retained == ("m0", "m2", "m4")
    assert np.all(np.abs(fit.fit.params[1:] - [0.6, -0.3, 0.1]) < 4 * fit.fit.bse[1:])
    assert abs(fit.fit.params[0] - 5.0) < 4 * fit.fit.bse[0]


def test_stepwise_refuses_bad_input():
    with pytest.raises(ValueError, match="finite"):
        stepwise(np.array([1.0, np.nan]), np.ones((2, 1)), ["a"])
    with pytest.raises(ValueError, match="p_remove"):
        stepwise(np.ones(3), np.ones((3, 1)), ["a"], p_enter=0.2, p_remove=0.1)


def test_contributions_tables(params, tmp_path):
    table, models = contributions(params, executor=CountingExecutor(), store_root=tmp_path)
    assert len(models) == 10 and len(table) == 80
    assert (models.r_squared > 0.99).all()
    occ = table.query("location == 'tooth' and direction == 'occlusion'").set_index("muscle")
    # Both temporalis muscles drive occlusion at M1 (as the paper reports).
    assert occ.contribution_N["temporalis_left"] > 100 and occ.contribution_N["temporalis_right"] > 100
    retained = table[table.retained]
    np.testing.assert_allclose(retained.contribution_N,
                               retained.coefficient * retained.muscle.map(
                                   lambda m: params.max_force(m.rsplit("_", 1)[0])))


def test_cli_sensitivity_oat_subset(tmp_path, capsys):
    code = main(["sensitivity", "oat", "--parameters", "lateral_pterygoid_insertion",
                 "--workers", "1", "--quiet", "--cache", str(tmp_path / "c"),
                 "--out", str(tmp_path / "o")])
    assert code == 0
    t = pd.read_csv(tmp_path / "o" / "table4.csv")
    assert set(t.parameter) == {"lateral_pterygoid_insertion"} and len(t) == 15
    code = main(["sensitivity", "oat", "--parameters", "jaw_size", "--out", str(tmp_path)])
    assert code == 2 and "jaw_size" in capsys.readouterr().err
    code = main(["sweep", "--workers", "0", "-o", str(tmp_path)])
    assert code == 2


# ------------------------------------------------------------------ the executor protocol
def test_an_executor_is_anything_with_run(params, tmp_path, monkeypatch):
    """jawlab's two executors satisfy :class:`Executor`; so does a caller's own (here one
    that records the chunks it was given), and the experiments use it as they use theirs."""
    from jawlab.experiments.execute import DaskExecutor, Executor

    assert isinstance(LocalExecutor(1), Executor)
    assert isinstance(DaskExecutor("tcp://127.0.0.1:9"), Executor)
    assert not isinstance(object(), Executor)

    class Recording:
        def __init__(self):
            self.tasks = 0

        def run(self, fn, tasks, on_result, desc=""):
            for i, task in enumerate(tasks):
                self.tasks += 1
                on_result(i, fn(task))

    mine = Recording()
    assert isinstance(mine, Executor)
    res = solve_cases([(params, "M1")], executor=mine, store_root=tmp_path, kind="t")
    assert mine.tasks == 1
    again = solve_cases([(params, "M1")], executor=LocalExecutor(1), store_root=tmp_path,
                        kind="t")
    assert again.stats.reused == 1 and np.array_equal(res.food, again.food)


def test_the_kernel_runs_in_this_process_unless_told_otherwise(monkeypatch):
    from jawlab.experiments.execute import (
        SCHEDULER_ENV,
        default_executor,
        executor_for,
        kernel_in_process,
    )

    monkeypatch.delenv(SCHEDULER_ENV, raising=False)
    assert kernel_in_process("kernel") and not kernel_in_process("static")
    assert not kernel_in_process("kernel", workers=2)
    assert not kernel_in_process("kernel", scheduler="tcp://127.0.0.1:9")
    assert default_executor("kernel").workers == 1
    assert default_executor("static").workers == LocalExecutor().workers
    assert executor_for("kernel").workers == 1
    assert executor_for("kernel", workers=2).workers == 2
    monkeypatch.setenv(SCHEDULER_ENV, "tcp://127.0.0.1:9")
    assert not hasattr(executor_for("kernel"), "workers")  # the cluster, as asked
    assert default_executor("kernel").workers == 1  # a script without an executor: here
