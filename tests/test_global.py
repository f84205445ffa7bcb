"""Global sensitivity analysis: the SALib pipeline, its guards, and the jaw outputs."""

import numpy as np
import pandas as pd
import pytest

from jawlab.cli import main
from jawlab.experiments import global_sensitivity as gsa
from jawlab.experiments.execute import DaskExecutor, LocalExecutor
from jawlab.solvers.peaks import peak_table
from jawlab.solvers.registry import solve_teeth

ISHIGAMI = {"num_vars": 3, "names": ["x1", "x2", "x3"], "bounds": [[-np.pi, np.pi]] * 3}
# Analytic indices of the Ishigami function with a = 7, b = 0.1.
ISHIGAMI_S1 = [0.3139, 0.4424, 0.0]
ISHIGAMI_ST = [0.5576, 0.4424, 0.2437]


def _ishigami(X, a=7.0, b=0.1):
    return np.sin(X[:, 0]) + a * np.sin(X[:, 1]) ** 2 + b * X[:, 2] ** 4 * np.sin(X[:, 0])


def test_pipeline_reproduces_ishigami_indices():
    X = gsa.sample("sobol", ISHIGAMI, n=4096, seed=3, second_order=True)
    table, s2 = gsa.analyze("sobol", ISHIGAMI, X, _ishigami(X), seed=3, second_order=True,
                            outputs=("ishigami",), num_resamples=200)
    np.testing.assert_allclose(table.S1, ISHIGAMI_S1, atol=0.03)
    np.testing.assert_allclose(table.ST, ISHIGAMI_ST, atol=0.03)
    s13 = s2.query("parameter_1 == 'x1' and parameter_2 == 'x3'").S2.item()
    assert abs(s13 - 0.2437) < 0.06


def test_morris_screens_ishigami():
    X = gsa.sample("morris", ISHIGAMI, n=200, seed=3)
    table, _ = gsa.analyze("morris", ISHIGAMI, X, _ishigami(X), seed=3, outputs=("ishigami",))
    mu_star = table.set_index("parameter").mu_star
    assert mu_star["x2"] > mu_star["x1"] > mu_star["x3"] > 0  # x3 acts only with x1
    assert abs(table.set_index("parameter").mu["x2"]) < 0.5 * mu_star["x2"]  # non-monotonic


def test_a_nan_output_is_refused_loudly():
    X = gsa.sample("sobol", ISHIGAMI, n=64, seed=1)
    Y = _ishigami(X)
    Y[17] = np.nan
    with pytest.raises(ValueError, match="non-finite output .* first row 17"):
        gsa.analyze("sobol", ISHIGAMI, X, Y, seed=1, outputs=("ishigami",))
    with pytest.raises(ValueError, match="rows"):
        gsa.analyze("sobol", ISHIGAMI, X, Y[:-1], seed=1, outputs=("ishigami",))


@pytest.mark.parametrize("n", [0, 1, 100, 1000])
def test_sobol_n_must_be_a_power_of_two(n):
    with pytest.raises(ValueError, match="power of two"):
        gsa.sample("sobol", gsa.problem(), n=n, seed=1)


def test_problem_has_the_29_named_inputs():
    spec = gsa.problem()
    assert spec["num_vars"] == 29 and spec["names"][:3] == [
        "temporalis_origin_x", "temporalis_origin_y", "temporalis_origin_z"]
    assert spec["names"][-2:] == ["tmj_stiffness", "food_stiffness"]
    bounds = dict(zip(spec["names"], spec["bounds"], strict=True))
    assert bounds["temporalis_origin_y"] == [-2.0, 2.0]
    np.testing.assert_allclose(10 ** np.array(bounds["food_stiffness"]), [250e3, 4e6])


def test_fast_path_matches_mujoco_on_sample_rows(params, tmp_path):
    """The packed kernel inputs of a sample row are that row's parameter set."""
    X = gsa.sample("morris", gsa.problem(), n=2, seed=5)[:3]
    Y = gsa.evaluate(params, "M1", X, store_root=tmp_path)
    for row, y in zip(X, Y, strict=True):
        ref = peak_table(solve_teeth(gsa.apply_row(params, row), ["M1"]))
        np.testing.assert_allclose(y, ref.force_N.to_numpy(), atol=0.01)


@pytest.fixture(scope="module")
def sobol_store(tmp_path_factory):
    return tmp_path_factory.mktemp("sobol")


@pytest.fixture(scope="module")
def small_sobol(params, sobol_store):
    return gsa.run("sobol", params, n=256, seed=11, store_root=sobol_store)


def test_total_index_is_at_least_first_order(small_sobol):
    """ST >= S1 up to sampling error.  With 435 input x output pairs at 95% bootstrap
    confidence a few near-zero indices would straddle by chance, so 0.005 of slack
    is allowed on top of the two half-widths (measured at N=256: worst excess 6e-6)."""
    t = small_sobol.indices
    assert len(t) == 29 * 15 and np.isfinite(t[["S1", "ST"]].to_numpy()).all()
    assert (t.ST >= t.S1 - (t.S1_conf + t.ST_conf) - 0.005).all()
    # and the large effects are resolved: retraction at the tooth is mostly stiffness + temporalis
    top = t.query("location == 'tooth' and direction == 'retraction'").nlargest(3, "ST")
    assert set(top.parameter) <= {"tmj_stiffness", "food_stiffness", "temporalis_origin_z",
                                  "masseter_origin_z"}


class _NoWork(LocalExecutor):
    def run(self, fn, tasks, on_result, desc=""):
        raise AssertionError(f"{len(tasks)} chunks recomputed")


def test_rerun_reads_the_store_and_is_identical(small_sobol, params, sobol_store):
    again = gsa.run("sobol", params, n=256, seed=11, store_root=sobol_store, executor=_NoWork(1))
    pd.testing.assert_frame_equal(again.indices, small_sobol.indices)
    other_seed = gsa.sample("sobol", gsa.problem(), n=256, seed=12)
    assert not np.array_equal(other_seed, small_sobol.X)


@pytest.mark.cluster
def test_distributed_gives_the_same_indices(cluster, params, tmp_path):
    address, _, _ = cluster
    local = gsa.run("sobol", params, n=32, seed=2, store_root=tmp_path / "a",
                    executor=LocalExecutor(2, quiet=True))
    remote = gsa.run("sobol", params, n=32, seed=2, store_root=tmp_path / "b",
                     executor=DaskExecutor(address, quiet=True))
    assert local.Y.tobytes() == remote.Y.tobytes()
    pd.testing.assert_frame_equal(local.indices, remote.indices)


def test_cli_morris_writes_the_table(tmp_path):
    code = main(["sensitivity", "morris", "--r", "4", "--seed", "1", "--quiet",
                 "--cache", str(tmp_path / "c"), "--out", str(tmp_path / "o")])
    assert code == 0
    t = pd.read_csv(tmp_path / "o" / "morris.csv")
    assert list(t.columns) == ["parameter", "location", "direction", "mu", "mu_star", "sigma",
                               "mu_star_conf"]
    assert len(t) == 29 * 15
    assert main(["sensitivity", "sobol", "--n", "48", "--out", str(tmp_path)]) == 2
