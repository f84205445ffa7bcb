"""The book: the build's order and shared results store, rerunning a notebook with other
parameters, the command's bad input, the reproduction rules, the HTML."""

from __future__ import annotations

import ast
import hashlib
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import nbformat
import numpy as np
import pandas as pd
import pytest
from book_copy import copy_of_the_book

from jawlab import experiments
from jawlab.book import build as book
from jawlab.book import execute_notebooks as execution
from jawlab.book import notebook_params as nbparams
from jawlab.book import notebook_rerun as nbrerun
from jawlab.book import plotting
from jawlab.book import tables as report
from jawlab.cli import main
from jawlab.experiments import stiffness as stiff
from jawlab.experiments.execute import LocalExecutor
from jawlab.model.drawing import jaw_drawing
from jawlab.model.inputs import paper_groups
from jawlab.model.params import default_params, load_params
from jawlab.paper import published
from jawlab.paper import scorecard as rr

ROOT = Path(__file__).resolve().parents[1]
HTML = ROOT / "_build" / "html"
CLI = "import sys; from jawlab.cli import main; sys.exit(main())"
NOTEBOOKS = sorted(p.stem for p in (ROOT / "notebooks").glob("*.ipynb"))
#: Pages that report facts in tables only (how the book was built).
PAGES_WITHOUT_FIGURES = {"provenance"}


def glued(nb: nbformat.NotebookNode) -> dict[str, str]:
    """The text/plain of every value the notebook glued, by name."""
    out = {}
    for cell in nb.cells:
        for output in cell.get("outputs", []):
            meta = output.get("metadata", {}).get("scrapbook")
            if meta:
                out[meta["name"]] = output["data"].get(meta["mime_prefix"] + "text/plain")
    return out


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


# ------------------------------------------------------------------ the committed notebooks
@pytest.mark.parametrize("name", NOTEBOOKS)
def test_committed_notebooks_are_clean_and_parameterised(name):
    nb = nbformat.read(ROOT / "notebooks" / f"{name}.ipynb", as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert all(not c.get("outputs") and c.get("execution_count") is None for c in code), \
        "commit notebooks without outputs; the book executes them"
    assert "parameters" in code[0].metadata.get("tags", []), "first code cell must be tagged"
    declared = nbparams.notebook_parameters(ROOT / "notebooks" / f"{name}.ipynb")
    assert set(nbparams.COMMON_PARAMETERS) <= set(declared)
    assert declared["tooth"].default == "M1" and declared["overrides"].default == []
    assert declared["solver"].default == nbparams.SOLVER_DEFAULTS.get(name, "static")
    assert declared["params_file"].default is None
    # Notebooks call jawlab and plot; no physics or statistics of their own.
    source = "\n".join(c.source for c in code)
    for banned in ("np.linalg", "scipy", "mujoco.mj_", "import numpy", ".mean()", ".std()"):
        assert banned not in source, f"{name}: {banned!r} belongs in jawlab, not in a notebook"


# Numbers typed into prose: tests/test_prose_numbers.py (every page, with reasons).


# ------------------------------------------------------------------ parameters
def test_parameter_coercion():
    declared = nbparams.notebook_parameters(ROOT / "notebooks" / "peaks.ipynb")
    values = nbparams.collect_parameters(
        declared, [("tooth", "P4"), ("workers", "2"), ("overrides", "tmj.stiffness=5e4")],
        sets=["food.stiffness=2e6"],
    )
    assert values == {"tooth": "P4", "workers": 2,
                      "overrides": ["tmj.stiffness=5e4", "food.stiffness=2e6"]}
    nbparams.check_values(values, declared, ("static", "dynamic", "kernel"))  # valid


# ------------------------------------------------------------------ Fig. 1 from MuJoCo
def test_fig1_geometry_is_read_from_the_compiled_model():
    params = default_params()
    drawing = jaw_drawing(params, "P4")
    assert len(drawing.muscles) == 8 and {"tmj_left", "tmj_right", "food"} == set(drawing.springs)
    for muscle, side, path, _ in drawing.muscles:
        if side == "left":
            np.testing.assert_allclose(path[0], params.origin(muscle), atol=1e-12)
            np.testing.assert_allclose(path[-1], params.insertion(muscle), atol=1e-12)
    np.testing.assert_allclose(drawing.springs["food"][1], params.tooth("P4"), atol=1e-12)
    assert sum(c[4] for c in drawing.capsules) > 10  # the mandible's capsules


# ------------------------------------------------------------------ jawlab notebook
@pytest.mark.slow
def test_rerun_model_notebook_with_other_parameters(tmp_path):
    """`jawlab notebook model -p tooth P4 --set tmj.stiffness=5e4`: what depends on the tooth
    and the TMJ stiffness changes, the landmarks and the muscles do not, and the committed
    notebook is untouched."""
    committed = ROOT / "notebooks" / "model.ipynb"
    before = digest(committed)
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-c", CLI, "notebook", "model", "-p", "tooth", "P4",
         "--set", "tmj.stiffness=5e4", "-o", str(out)],
        capture_output=True, text=True, cwd=tmp_path, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert digest(committed) == before

    nb = nbformat.read(out / "model.ipynb", as_version=4)
    injected = [c for c in nb.cells if "injected-parameters" in c.metadata.get("tags", [])]
    assert len(injected) == 1 and "P4" in injected[0].source
    values = glued(nb)
    changed = load_params(None, ["tmj.stiffness=5e4"])
    # Different where it should be: the food spring's tooth and the TMJ stiffness ...
    assert ast.literal_eval(values["tooth"]) == "P4"
    bite = [float(values[f"bite_{a}"]) for a in "xyz"]
    np.testing.assert_allclose(bite, changed.tooth("P4") * 100)
    assert not np.allclose(bite, default_params().tooth("M1") * 100)
    assert float(values["tmj_stiffness"]) == 5e4 != default_params().tmj_stiffness
    # ... the same where it should be: food stiffness, muscles and landmarks.
    assert float(values["food_stiffness"]) == default_params().food_stiffness
    landmarks = pd.read_csv(out / "tables" / "model-table2-landmarks.csv")
    pd.testing.assert_frame_equal(landmarks, report.landmark_table(default_params()),
                                  check_dtype=False)
    muscles = pd.read_csv(out / "tables" / "model-table1-muscles.csv")
    pd.testing.assert_frame_equal(muscles, report.muscle_table(default_params()),
                                  check_dtype=False)
    mechanics = pd.read_csv(out / "tables" / "model-mechanics.csv").set_index("parameter")
    assert mechanics.loc["TMJ spring stiffness (each side)", "value"] == 5e4

    page = out / "html" / "notebooks" / "model.html"
    assert page.is_file() and (out / "html" / "index.html").is_file()
    assert book.check_html(out / "html") == []
    html = page.read_text("utf-8")
    assert "P4" in html and re.search(r'<img[^>]+src="[^"]*_images/[^"]+\.svg"', html)


@pytest.mark.parametrize("argv, message", [
    (["notebook", "no-such-notebook"], "unknown notebook"),
    (["notebook", "model", "-p", "no_such_parameter", "1"], "unknown parameter"),
    (["notebook", "model", "-p", "tooth", "X9"], "-p tooth X9: unknown tooth"),
    (["notebook", "model", "--set", "tmj.no_such_key=1"], "tmj.no_such_key"),
    (["notebook", "peaks", "-p", "solver", "quasi"], "solver"),
])
def test_notebook_command_rejects_bad_input(argv, message, tmp_path, capsys):
    assert main([*argv, "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("jawlab: error:") and message in err
    assert not (tmp_path / "out").exists()


def test_notebook_command_exit_status_from_the_shell(tmp_path):
    proc = subprocess.run([sys.executable, "-c", CLI, "notebook", "nope", "-o",
                           str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "unknown notebook" in proc.stderr


# ------------------------------------------------------------------ build order and store
def test_summarising_notebooks_run_after_the_chapters_they_read():
    order = execution.execution_order(NOTEBOOKS)
    assert sorted(order) == NOTEBOOKS
    for name, deps in execution.RUNS_AFTER.items():
        for dep in deps:
            if name in order and dep in order:
                assert order.index(dep) < order.index(name), (dep, name)
    assert order.index("sensitivity") < order.index("scorecard")
    assert order.index("sensitivity") < order.index("discussion")
    assert order[:2] == ["sensitivity", "global"]  # the long ones start first
    with pytest.raises(book.BookError, match="cycle"):
        execution.execution_order(["a", "b"], {"a": ("b",), "b": ("a",)})


def _tiny_notebook(path: Path, source: str) -> None:
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(
        "x = 0", metadata={"tags": ["parameters"]}), nbformat.v4.new_code_cell(source)])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nbformat.write(nb, path)


@pytest.mark.slow
def test_notebooks_share_one_store_and_wait_for_what_they_read(tmp_path):
    """Two kernels at once: 'reader' waits for 'writer' and finds, in the store named by
    $JAWLAB_CACHE, what 'writer' put there; 'other' runs beside them, unordered."""
    src = tmp_path / "src"
    src.mkdir()
    write = ("import os, pathlib, time; time.sleep(2); "
             "pathlib.Path(os.environ['JAWLAB_CACHE'], 'result').write_text('42')")
    read = ("import os, pathlib; "
            "assert pathlib.Path(os.environ['JAWLAB_CACHE'], 'result').read_text() == '42'")
    _tiny_notebook(src / "writer.ipynb", write)
    _tiny_notebook(src / "reader.ipynb", read)
    _tiny_notebook(src / "other.ipynb", "import os; assert os.environ['JAWLAB_CACHE']")
    cache = tmp_path / "cache"
    cache.mkdir()
    out = tmp_path / "out"
    jobs = [(src / f"{n}.ipynb", out / f"{n}.ipynb", {}) for n in ("reader", "other", "writer")]
    seen = []
    seconds = book.execute_all(jobs, 2, after={"reader": ("writer",)},
                               env={book.CACHE_ENV: str(cache)},
                               report=lambda name, s, error: seen.append((name, error)))
    assert set(seconds) == {"reader", "other", "writer"}
    assert all(error is None for _, error in seen)
    assert [n for n, _ in seen].index("writer") < [n for n, _ in seen].index("reader")
    assert book.CACHE_ENV not in os.environ or os.environ[book.CACHE_ENV] != str(cache)


def test_build_and_reruns_point_every_kernel_at_one_store(tmp_path, monkeypatch):
    """`make book` empties and shares _build/cache; a rerun uses OUTDIR/cache unless
    $JAWLAB_CACHE is set (no kernel is started here)."""
    calls = []
    last = []  # the provenance page: executed alone, after the others, told the facts
    def execute_all(jobs, workers, **kw):  # writes what a run writes: the rerun commits it
        calls.append((jobs, kw))
        for _, dst, _ in jobs:
            dst.parent.mkdir(parents=True, exist_ok=True)
            nbformat.write(nbformat.v4.new_notebook(), dst)
        return {}

    for module in (book, nbrerun):  # the build and the rerun
        monkeypatch.setattr(module, "execute_all", execute_all)
        monkeypatch.setattr(module, "execute_notebook",
                            lambda src, dst, params, env, **kw: last.append((src, env)) or (None, 0.0))
    monkeypatch.setattr(book, "jupyter_book", lambda src, out, **kw: (out / "_build" / "html", ""))
    monkeypatch.setattr(book, "check_html", lambda html: [])
    root = copy_of_the_book(tmp_path / "project")
    stale = book.build_cache(root) / "sweep-old" / "chunk-00000.npz"
    stale.parent.mkdir(parents=True)
    stale.write_bytes(b"")
    book.build(root, workers=2)
    (jobs, kw), = calls
    assert kw["env"] == {book.CACHE_ENV: str((root / "_build" / "cache").resolve())}
    assert not stale.exists(), "a build starts from an empty store"
    assert {dst.stem for _, dst, _ in jobs} == set(book.notebook_names(root)) - {"provenance"}
    (src, env), = last
    assert src.stem == "provenance" and env[book.provenance.PROVENANCE_ENV].endswith(
        "provenance.json")
    assert (root / "_build" / book.archive_name()).is_file()

    calls.clear()
    monkeypatch.delenv(book.CACHE_ENV, raising=False)
    nbrerun.rerun(root, ["model"], {"model": {}}, tmp_path / "out", html=False)
    assert calls[-1][1]["env"] == {book.CACHE_ENV: str((tmp_path / "out" / "cache").resolve())}
    monkeypatch.setenv(book.CACHE_ENV, str(tmp_path / "mine"))
    nbrerun.rerun(root, ["model"], {"model": {}}, tmp_path / "out", html=False)
    assert calls[-1][1]["env"] == {book.CACHE_ENV: str(tmp_path / "mine")}


def test_a_second_build_in_the_same_tree_waits_for_the_first(tmp_path):
    probe = ("import fcntl, sys\n"
             "fh = open(sys.argv[1], 'w')\n"
             "try:\n    fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)\n"
             "except BlockingIOError:\n    sys.exit(3)\n")
    lock = tmp_path / "_build" / ".build.lock"
    with book._lock_build(tmp_path / "_build"):
        held = subprocess.run([sys.executable, "-c", probe, str(lock)], timeout=60)
    free = subprocess.run([sys.executable, "-c", probe, str(lock)], timeout=60)
    assert (held.returncode, free.returncode) == (3, 0)


# ------------------------------------------------------------------ the reproduction rules
@pytest.fixture(scope="module")
def store(tmp_path_factory):
    return tmp_path_factory.mktemp("store")


@pytest.fixture(scope="module")
def sweep_peaks(store):
    return experiments.sweep(default_params(), executor=LocalExecutor(quiet=True),
                             store_root=store)


@pytest.fixture(scope="module")
def contribution_table(store):
    table, _ = experiments.contributions(default_params(), executor=LocalExecutor(quiet=True),
                                         store_root=store)
    return table


def _by_short(checks):
    return {c.short or c.claim: c.holds for c in checks}


def test_mark_rule():
    assert rr.mark([True, True]) == "reproduced"
    assert rr.mark([True, False]) == "partly"
    assert rr.mark([False, False]) == "not reproduced"
    with pytest.raises(ValueError):
        rr.mark([])


def test_input_checks_fail_when_an_input_differs_from_the_paper():
    params = default_params()
    assert all(c.holds for c in rr.table1_checks(params))
    assert all(c.holds for c in rr.table2_checks(params))
    assert all(c.holds for c in rr.table3_checks(paper_groups()))
    assert all(c.holds for c in rr.fig1_checks(params, jaw_drawing(params, "M1")))
    changed = params.replace(**{"muscles.masseter.max_force": 331.0,
                                "teeth.M2": [2.61, -4.03, 4.28]})
    assert [c.holds for c in rr.table1_checks(changed)].count(False) == 1
    failed = [c.claim for c in rr.table2_checks(changed) if not c.holds]
    assert len(failed) == 1 and "Second Molar" in failed[0]
    printed = rr.published_table3()
    printed["landmarks"]["masseter_origin"]["half_range"] = [1.0, 1.0, 1.0]
    printed["simulations_over"] = 70000
    assert [c.holds for c in rr.table3_checks(paper_groups(), printed)].count(False) == 2


def _printed_as_ours(printed: pd.DataFrame) -> pd.DataFrame:
    """The printed Table 4 in the shape of experiments.OATResult.table4()."""
    best = printed[printed.parameter == "best_estimate"].set_index(["location", "direction"])
    rows = printed[printed.parameter != "best_estimate"].copy()
    rows["best_N"] = best.min_N.reindex(pd.MultiIndex.from_frame(
        rows[["location", "direction"]])).to_numpy()
    return rows.astype({"min_N": float, "max_N": float})


def test_table4_rule_on_the_printed_table_and_on_a_computed_row(store):
    printed = published.table4()
    ours = _printed_as_ours(printed)
    assert all(c.holds for c in rr.table4_checks(ours, printed))
    assert rr.mark([c.holds for c in rr.table4_checks(ours, printed)]) == "reproduced"
    off = ours.copy()
    off.loc[(off.parameter == "masseter_origin") & (off.direction == "left")
            & (off.location == "tooth"), "max_N"] += rr.CELL_TOLERANCE_N + 1
    rows = rr.table4_rows(off, printed).set_index("parameter")
    assert not rows.at["masseter_origin", "holds"] and rows["holds"].sum() == len(rows) - 1
    off = ours.copy()
    off["best_N"] += rr.BEST_TOLERANCE_N + 1
    assert not rr.table4_rows(off, printed).set_index("parameter").at["best_estimate", "holds"]
    # A real one-at-a-time run of the two stiffness rows: the TMJ row is reproduced, the
    # food row is not (the paper prints no effect of the food's stiffness).
    oat = experiments.oat(default_params(), executor=LocalExecutor(quiet=True), store_root=store,
                          parameters=("tmj_stiffness", "food_stiffness")).table4()
    rows = rr.table4_rows(oat, printed).set_index("parameter")
    assert rows.at["best_estimate", "holds"] and rows.at["tmj_stiffness", "holds"]
    assert not rows.at["food_stiffness", "holds"]


def test_peak_statements_on_the_sweep_and_on_altered_peaks(sweep_peaks):
    params = default_params()
    teeth = rr.teeth_front_to_back(params)
    assert teeth == ["I1", "I2", "C1", "P3", "P4", "M1", "M2", "M3"]
    printed = published.table4()
    assert rr.m1_check(sweep_peaks, "tooth", printed, "Fig. 2").holds
    assert rr.m1_check(sweep_peaks, "tmj_left", printed, "Fig. 3").holds
    # Today's verdicts on these statements are pinned in tests/test_verdicts.py; here, that
    # the rules turn when the numbers do.
    altered = sweep_peaks.copy()

    def cell(tooth=None, location="tooth", direction="occlusion"):
        sel = (altered.location == location) & (altered.direction == direction)
        return sel & (altered.tooth == tooth) if tooth else sel

    altered.loc[cell("M2", direction="retraction"), "force_N"] = 400.0
    altered.loc[cell("M3", direction="occlusion"), "force_N"] = 600.0
    for d in ("retraction", "right"):  # the balancing side now higher everywhere
        altered.loc[cell(location="tmj_right", direction=d), "force_N"] = 500.0
    got = _by_short(rr.fig2_checks(altered, teeth) + rr.fig34_checks(altered, teeth))
    assert not got["protrusion > retraction at every tooth"]
    assert not got["forces rise posteriorly"] and not got["occlusal ≈ 3 × shearing"]
    assert got["contralateral joint higher (all directions)"]
    # The compressive reading turns on the joints' occlusal (+y) peaks alone.
    altered.loc[cell(location="tmj_right", direction="occlusion"), "force_N"] = 1.0
    assert not _by_short(rr.fig34_checks(altered, teeth))[
        "contralateral joint higher (compression)"]
    assert not rr.m1_check(altered.assign(force_N=altered.force_N + 2), "tooth", printed,
                           "Fig. 2").holds


def test_contribution_statements_and_their_flips(contribution_table):
    params = default_params()
    got = _by_short(rr.contribution_checks(contribution_table, params))
    assert sum(got.values()) == len(got) - 1 and not got["masseters for joint compression"]
    assert rr.mirror_difference(contribution_table) < 1e-6
    altered = contribution_table.copy()

    def where(location, direction, muscle):
        return ((altered.location == location) & (altered.direction == direction)
                & (altered.muscle == muscle))

    altered.loc[where("tmj_left", "occlusion", "masseter_right"), "contribution_N"] = 120.0
    altered.loc[where("tooth", "left", "temporalis_right"), "contribution_N"] = -50.0
    altered.loc[where("tooth", "right", "temporalis_right"), "contribution_N"] = 50.0
    got = _by_short(rr.contribution_checks(altered, params))
    assert got["masseters for joint compression"]
    assert not got["contralateral temporalis for lateral"]


def test_scorecard_counts_and_marks(sweep_peaks, contribution_table):
    printed = published.table4()
    checks = rr.paper_checks(default_params(), peaks=sweep_peaks,
                             drawing=jaw_drawing(default_params(), "M1"), groups=paper_groups(),
                             table4=_printed_as_ours(printed), printed=printed,
                             contributions=contribution_table)
    card = rr.scorecard(checks).set_index("item")
    assert list(card.index) == list(rr.ITEMS)
    assert card.at["Table 4", "mark"] == "reproduced"  # the printed table against itself
    assert card.at["Table 4", "numbers_mark"] == "reproduced"
    # Numbers only where the paper prints them; statements only where it makes them.
    for item in ("Fig. 1", "Fig. 4", "Figs 3–4", "Fig. 5", "Fig. 6"):
        assert card.at[item, "numbers_mark"] == rr.NOT_APPLICABLE, item
    for item in ("Table 1", "Table 2", "Table 3", "Table 4"):
        assert card.at[item, "statement_mark"] == rr.NOT_APPLICABLE, item
    assert (card["numbers_checks"] + card["statement_checks"] == card["checks"]).all()
    assert (card["numbers_hold"] + card["statement_hold"] == card["hold"]).all()
    named = [c.short or c.claim for c in checks]  # the page lists failed tests by these
    assert len(set(named)) == len(named), [n for n in named if named.count(n) > 1]
    assert card["checks"].sum() == len(checks)  # every check belongs to one item
    assert (card["hold"] <= card["checks"]).all()
    assert sum(rr.mark_counts(card.reset_index()).values()) == len(card)


def test_discussion_claims_on_computed_and_printed_rows(store, sweep_peaks):
    params = default_params()
    printed = published.table4()
    demo = experiments.stiffness_demo(params, factors=(0.25, 1.0, 4.0),
                             executor=LocalExecutor(quiet=True), store_root=store)
    loads = experiments.total_tmj_load(experiments.sweep_forces(params, executor=LocalExecutor(quiet=True),
                                              store_root=store))
    assert loads.loc[loads.occlusal_sum_N.idxmax(), "tooth"] in rr.INCISORS
    oat = experiments.oat(params, executor=LocalExecutor(quiet=True), store_root=store,
                          parameters=("tmj_stiffness", "food_stiffness")).table4()
    got = _by_short(rr.discussion_checks(sweep_peaks, loads, oat, printed, stiff.stiffness_ranges(demo)))
    assert set(got) >= {"total joint load highest at incisors (compression)",
                        "total joint load highest at incisors (magnitude)"}
    # With the printed table as ours, the printed food row (no effect) passes the same test.
    ours = _printed_as_ours(printed).assign(percent=lambda t: t.percent.astype(float))
    assert _by_short(rr.discussion_checks(sweep_peaks, loads, ours, printed, stiff.stiffness_ranges(demo)))[
        "food stiffness harmless"]


def test_stiffness_demonstration_only_the_ratio_matters_to_first_order(store):
    demo = experiments.stiffness_demo(default_params(), factors=(0.5, 1.0, 2.0),
                             executor=LocalExecutor(quiet=True), store_root=store)
    both = stiff.largest_change(demo, "both", "tooth")
    food = stiff.largest_range(demo, "food", "tooth")
    tmj = stiff.largest_range(demo, "tmj", "tooth")
    assert both < 5.0 < 20.0 < min(food, tmj)
    assert stiff.ratio_difference(demo)["tooth"] < 0.2 * food
    effects = stiff.stiffness_effects(demo)
    assert set(effects.case) == set(stiff.STIFFNESS_CASES) and 1.0 not in set(effects.factor)


# ------------------------------------------------------------------ the built book
needs_html = pytest.mark.skipif(
    not (HTML / "index.html").is_file(),
    reason="the book is not built (run `make book` to create _build/html)",
)


@needs_html
def test_built_book_has_no_errors_and_is_offline():
    assert book.check_html(HTML) == []
    for page in HTML.rglob("*.html"):
        if "_static" in page.parts:
            continue
        html = page.read_text("utf-8")
        assert "Traceback" not in html, page
        assert not re.search(r'class="[^"]*output (?:error|traceback|stderr)', html), page
        assert not re.search(r'<(?:script|link|img)[^>]+(?:src|href)="https?://', html), page
    assert (HTML / "_static" / "mathjax" / "tex-chtml.js").is_file()


#: Pages of code examples (the Python face): no figures or glued tables of their own;
#: tests/test_book_api.py reads them.
CODE_PAGES = {"api"}


@needs_html
@pytest.mark.parametrize("name", [n for n in NOTEBOOKS if n not in CODE_PAGES])
def test_built_pages_show_figures_and_link_their_tables(name):
    page = HTML / "notebooks" / f"{name}.html"
    html = page.read_text("utf-8")
    images = re.findall(r'<img[^>]+src="([^"]+)"', html)
    assert images or name in PAGES_WITHOUT_FIGURES, f"{name}: no figure"
    for src in images:
        assert (page.parent / src).resolve().is_file(), src
    downloads = re.findall(r'<a class="reference download[^"]*"[^>]*href="([^"]+\.csv)"', html)
    tables = len(re.findall(r'<table[^>]*jawlab-table', html))
    assert tables and len(downloads) >= tables, f"{name}: {tables} tables, {len(downloads)} CSVs"
    for href in downloads:
        assert (page.parent / href).resolve().is_file(), href
    # Every glue reference was resolved (myst-nb leaves nothing behind on failure, so the
    # build's -W is what guarantees it); the bold pasted numbers are there.
    assert 'class="pasted-text"' in html


#: Where the book shows each of the paper's figures and Table 4.
PAPER_ITEMS = {"Fig. 1": "model", "Fig. 2": "peaks", "Fig. 3": "peaks", "Fig. 4": "peaks",
               "Fig. 5": "contributions", "Fig. 6": "contributions", "Table 4": "sensitivity"}


@needs_html
@pytest.mark.parametrize("item, page", PAPER_ITEMS.items())
def test_built_book_shows_the_papers_figures_and_table4(item, page):
    """Each of the paper's Figs 1-6 is a figure whose caption names it, and Table 4 is named
    in a heading or caption of the sensitivity chapter."""
    html = (HTML / "notebooks" / f"{page}.html").read_text("utf-8")
    captions = re.findall(r"<figcaption>(.*?)</figcaption>", html, flags=re.S)
    headings = re.findall(r"<h[1-6][^>]*>(.*?)</h[1-6]>", html, flags=re.S)
    label = re.compile(re.escape(item).replace(r"\ ", r"(?:\s|&nbsp;)+") + r"\b")
    if item.startswith("Fig"):
        named = [c for c in captions if label.search(re.sub(r"<[^>]+>", "", c)[:40])]
        assert named, f"{page}: no figure captioned {item!r}"
        figure = html[:html.index(named[0])].rsplit("<figure", 1)[-1]
        assert "<img" in figure or "<svg" in figure, f"{page}: {item} caption has no image"
    else:
        text = [re.sub(r"<[^>]+>", "", t) for t in captions + headings]
        assert any(label.search(t) for t in text), f"{page}: no heading or caption names {item}"


def test_a_cell_that_runs_too_long_is_one_line_not_an_internal_error(tmp_path, monkeypatch):
    """A timed-out cell (a busy machine, sizes too large) ends the notebook with one line
    naming the notebook and what to try, not papermill's exception."""
    nb = nbformat.v4.new_notebook(cells=[
        nbformat.v4.new_code_cell("x = 1", metadata={"tags": ["parameters"]}),
        nbformat.v4.new_code_cell("import time\ntime.sleep(30)")])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    src = tmp_path / "slow.ipynb"
    nbformat.write(nb, src)
    monkeypatch.setattr(execution, "CELL_TIMEOUT", 2)
    error, seconds = execution.execute_notebook(src, tmp_path / "out" / "slow.ipynb")
    assert error is not None and error.startswith("slow: a cell ran longer than 2 s")
    assert "\n" not in error and seconds < 30


def test_kernels_talk_over_sockets_of_their_own_not_tcp_ports(tmp_path, monkeypatch):
    """Two kernels started at once (the book runs two notebooks at a time) could pick the
    same free TCP port, and the second died as "Kernel didn't respond in 60 seconds"
    (seen in the slow tests).  Each execution's kernel uses Unix sockets in a folder of its
    own, removed when the notebook ends."""
    made = []
    real = execution.tempfile.mkdtemp
    monkeypatch.setattr(execution.tempfile, "mkdtemp",
                        lambda **kw: made.append(real(**kw)) or made[-1])
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(
        "from ipykernel import get_connection_info\nprint(get_connection_info())")])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nbformat.write(nb, tmp_path / "ports.ipynb")
    error, _ = execution.execute_notebook(tmp_path / "ports.ipynb", tmp_path / "out" / "ports.ipynb")
    assert error is None
    out = nbformat.read(tmp_path / "out" / "ports.ipynb", as_version=4)
    info = json.loads(out.cells[0].outputs[0].text)
    assert info["transport"] == "ipc"
    assert len(made) == 1 and info["ip"].startswith(made[0]) and not Path(made[0]).exists()
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["ports.ipynb"]


def test_a_glue_from_another_page_names_its_format():
    """``{glue:text}`/notebooks/x.ipynb::key``` without ``:fmt`` is read by myst-nb as the key
    ``/notebooks/x.ipynb:`` with the format ``key``: the strict build fails on it (text
    takes ``:s``)."""
    pages = [*(ROOT / "book").glob("*.md"), *(ROOT / "notebooks").glob("*.ipynb")]
    bare = [f"{p.name}: {m.group(0)}" for p in pages
            for m in re.finditer(r"\{glue(?::\w+)?\}`[^`]*::\w+`", p.read_text("utf-8"))]
    assert not bare, bare


def test_kernels_read_this_venvs_font_list_not_a_shared_one(monkeypatch):
    """A font list another matplotlib wrote in ~/.cache lacks the bundled fonts: every
    figure's mathtext then warns on stderr and the strict build fails.  The book's kernels
    use one kept in this venv, unless the user chose one."""
    from jawlab.book import execute_notebooks as ex

    monkeypatch.setattr(os, "environ", dict(os.environ))  # this process's own is left alone
    monkeypatch.delitem(os.environ, "MPLCONFIGDIR", raising=False)
    ex._kernel_environment()
    assert os.environ["MPLCONFIGDIR"] == str(Path(sys.prefix) / "var" / "matplotlib")
    os.environ["MPLCONFIGDIR"] = "/somewhere/mine"
    ex._kernel_environment()
    assert os.environ["MPLCONFIGDIR"] == "/somewhere/mine"


def test_a_failed_cell_points_to_its_notebook_only_where_that_notebook_is_kept(tmp_path,
                                                                               monkeypatch):
    """The build keeps _build/executed, so its line names the failed notebook; a rerun
    discards its staging folder on failure, and its line used to point into it all the
    same ("see …/.jawlab-staging-…/peaks.ipynb", a path that led nowhere)."""
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(
        "raise ValueError('no equilibrium here')")])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nbformat.write(nb, tmp_path / "bad.ipynb")
    dst = tmp_path / "out" / "bad.ipynb"
    kept, _ = execution.execute_notebook(tmp_path / "bad.ipynb", dst)
    assert kept == f"bad: cell 1 raised ValueError: no equilibrium here (see {dst})"
    gone, _ = execution.execute_notebook(tmp_path / "bad.ipynb", dst, kept=False)
    assert gone == "bad: cell 1 raised ValueError: no equilibrium here"

    seen = {}

    def execute_all(jobs, workers, **kw):
        seen.update(kw)
        raise book.BookError("stop here")

    monkeypatch.setattr(nbrerun, "execute_all", execute_all)
    root = copy_of_the_book(tmp_path / "project")
    with pytest.raises(book.BookError):
        nbrerun.rerun(root, ["model"], {"model": {}}, tmp_path / "rerun", html=False)
    assert seen.get("kept") is False


def test_table_p2_marks_each_peak_whose_equilibrium_leaves_a_condyle_free():
    """Under a one-sided joint Table P2 shows the free condyle as a superscript on the force
    (a column more did not fit the page) and downloads it as a column; the table is
    otherwise the spring's."""
    peaks = pd.DataFrame([("M1", loc, d, 10.0 * i + j, "none")
                          for i, loc in enumerate(["tooth", "tmj_left", "tmj_right"])
                          for j, d in enumerate(report.DIRECTION_ORDER)],
                         columns=["tooth", "location", "direction", "force_N", "pattern"])
    poses = peaks[["location", "direction"]].assign(free="none")
    poses.loc[(poses.location == "tmj_right") & (poses.direction == "occlusion"), "free"] = "left"
    poses.loc[(poses.location == "tooth") & (poses.direction == "left"), "free"] = "both"
    at = report.peaks_at(peaks, "M1", poses)
    plain = report.peaks_at(peaks, "M1")
    pd.testing.assert_frame_equal(at.drop(columns="free"), plain)
    marked = report.peak_force_marked(at)
    assert sorted(m for m in marked if "<sup>" in m) == ["20.0<sup>L</sup>",
                                                         "3.0<sup>L + R</sup>"]
    assert [m for m, f in zip(marked, at.free, strict=True) if f == "none"] == [
        f"{v:.1f}" for v, f in zip(at.force_N, at.free, strict=True) if f == "none"]


def test_tables_p1_p3_p4_and_figs_2_to_4_mark_the_peaks_with_a_condyle_free():
    """A superscript on the cell, a column of the download, and a ring in the figure, for
    the peaks whose equilibrium leaves a condyle free; nothing of it under the spring."""
    teeth = ["I1", "M1"]
    peaks = pd.DataFrame([(t, "tooth", d, 100.0 + i + j, "none") for i, t in enumerate(teeth)
                          for j, d in enumerate(report.DIRECTION_ORDER)],
                         columns=["tooth", "location", "direction", "force_N", "pattern"])
    poses = peaks[["tooth", "location", "direction"]].assign(free="none")
    poses.loc[(poses.tooth == "M1") & (poses.direction == "right"), "free"] = "left"
    wide = report.peak_pivot(peaks, "tooth", teeth)
    free = report.free_pivot(poses, "tooth", teeth)
    shown = report.marked_pivot(wide, free)
    assert shown.loc[1, "right"] == "105.0<sup>L</sup>" and shown.loc[0, "right"] == "104.0"
    tidy = report.peaks_tidy(peaks, "tooth", teeth, poses)
    assert list(tidy.free) == ["none"] * 9 + ["left"]
    assert "free" not in report.peaks_tidy(peaks, "tooth", teeth)
    ringed = plotting.peak_force_figure(wide, "tooth", free=free)
    plain = plotting.peak_force_figure(wide, "tooth")
    labels = [t.get_text() for t in ringed.axes[0].get_legend().get_texts()]
    assert labels[-1] == "A condyle free" and len(labels) == 6
    assert len(plain.axes[0].get_legend().get_texts()) == 5
    (ring,) = ringed.axes[0].collections
    assert ring.get_offsets().tolist() == [[1.0, 105.0]]
