"""A rerun is an edition of its own: its banner, its records (provenance.json, the
supplement's name), its headline numbers beside the paper's parameters', the progress it
prints while it computes, and its pages' links to pages it leaves out."""

from __future__ import annotations

import io
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import nbformat
import numpy as np
import pandas as pd
import pytest
from book_copy import copy_of_the_book

from jawlab.book import build as book
from jawlab.book import execute_notebooks as execution
from jawlab.book import headline, sources
from jawlab.book import notebook_params as nbparams
from jawlab.book import notebook_rerun as nbrerun
from jawlab.book import rerun as edition
from jawlab.book.supplement import archive_name
from jawlab.errors import UsageError
from jawlab.experiments import progress
from jawlab.model.params import default_params

ROOT = Path(__file__).resolve().parents[1]
CLI = "import sys; from jawlab.cli import main; sys.exit(main())"
PARAMS_TOML = "[food]\nstiffness = 4e6\n"


def _record(params_file=None, sets=(), pairs=(), notebooks=("model",)):
    declared = {n: nbparams.notebook_parameters(ROOT / "notebooks" / f"{n}.ipynb")
                for n in notebooks}
    known = {k: v for d in declared.values() for k, v in d.items()}
    values = nbparams.collect_parameters(known, pairs, params_file=params_file, sets=sets)
    per = {n: {k: v for k, v in values.items() if k in declared[n]} for n in notebooks}
    return edition.inputs_record(per, {n: {k: p.default for k, p in d.items()}
                                       for n, d in declared.items()})


def _jawlab(*argv, cwd=None, timeout=600):
    return subprocess.run([sys.executable, "-c", CLI, *argv], capture_output=True, text=True,
                          cwd=cwd, timeout=timeout)


# ------------------------------------------------------------------ the record and banner
def test_banner_names_every_changed_input_with_the_papers_value(tmp_path):
    toml = tmp_path / "mine.toml"
    toml.write_text(PARAMS_TOML)
    record = _record(str(toml), ["tmj.stiffness=5e4"], [("tooth", "P4")])
    paper = default_params()
    (override,) = record["overrides"]
    assert (override["key"], override["value"]) == ("tmj.stiffness", 5e4)
    assert override["paper"] == paper.get("tmj.stiffness") != 5e4
    pf = record["params_file"]
    assert pf["name"] == "mine.toml" and pf["content"] == PARAMS_TOML
    assert re.fullmatch(r"[0-9a-f]{64}", pf["sha256"])
    assert pf["changes"] == [{"key": "food.stiffness", "value": 4e6,
                              "paper": paper.get("food.stiffness")}]
    assert record["notebook_parameters"] == {"model": {"tooth": {"value": "P4",
                                                                 "default": "M1"}}}
    text = edition.banner_text(record, "model")
    assert text.startswith("```{admonition}") and text.rstrip().endswith("```")
    rows = {line.split("|")[1].strip(): [c.strip() for c in line.split("|")[2:4]]
            for line in text.splitlines() if line.startswith("| `") or "notebook" in line[:20]}
    assert rows["`tmj.stiffness` (`--set`)"] == ["50,000", f"{paper.get('tmj.stiffness'):,.0f}"]
    assert rows["`food.stiffness` (in `mine.toml`)"] == [
        "4,000,000", f"{paper.get('food.stiffness'):,.0f}"]
    assert rows["notebook parameter `tooth`"] == ["P4", "M1"]
    assert pf["sha256"] in text


def test_no_banner_when_nothing_differs():
    record = _record(pairs=[("tooth", "M1"), ("solver", "static")])
    assert not edition.is_changed(record)
    assert edition.banner_text(record, "model") is None


def test_supplement_name_hashes_the_inputs_stably(tmp_path):
    toml = tmp_path / "mine.toml"
    toml.write_text(PARAMS_TOML)
    a = _record(str(toml), ["tmj.stiffness=5e4"])
    again = _record(str(toml), ["tmj.stiffness=5e4"])
    name = archive_name(rerun=edition.record_hash(a))
    assert name == archive_name(rerun=edition.record_hash(again))
    assert re.fullmatch(r"jawlab-.+-rerun-[0-9a-f]{8}-supplement\.zip", name)
    assert name != archive_name(rerun=edition.record_hash(_record(str(toml),
                                                                  ["tmj.stiffness=6e4"])))
    assert name != archive_name(rerun=edition.record_hash(_record(None, ["tmj.stiffness=5e4"])))
    toml.write_text(PARAMS_TOML + "\n[tmj]\nstiffness = 5e4\n")  # same name, other content
    assert name != archive_name(rerun=edition.record_hash(_record(str(toml),
                                                                  ["tmj.stiffness=5e4"])))
    assert archive_name() == archive_name(rerun=None)
    assert "rerun" not in archive_name()


# ------------------------------------------------------------------ cross-references
def test_links_to_pages_left_out_become_their_titles():
    titles = sources.page_titles(ROOT)
    assert titles["book/rerun"] == "Rerunning with your own parameters"
    text = ("see {doc}`../book/rerun`, {doc}`peaks`, {doc}`the methods <../book/methods>` "
            "and {doc}`sensitivity`")
    out = edition.unlink_missing(text, "notebooks/peaks", {"notebooks/peaks",
                                                           "notebooks/sensitivity"}, titles)
    assert out == ("see *Rerunning with your own parameters*, {doc}`peaks`, *the methods* "
                   "and {doc}`sensitivity`")


def test_the_rerun_page_names_every_notebook():
    text = (ROOT / "book" / "rerun.md").read_text("utf-8")
    paragraph = text[text.index("The name is that of a notebook"):].split("\n\n")[0]
    named = set(re.findall(r"`([a-z_]+)`", paragraph))
    assert set(book.notebook_names(ROOT)) <= named, set(book.notebook_names(ROOT)) - named


# ------------------------------------------------------------------ headline numbers
def _peaks_table(scale=1.0):
    rows = [(t, loc, d, scale * (100 * i + 10 * j + k), "p")
            for i, t in enumerate(["I1", "M1"]) for j, loc in enumerate(["tooth", "tmj_left",
                                                                         "tmj_right"])
            for k, d in enumerate(["occlusion", "protrusion", "retraction", "left", "right"])]
    return pd.DataFrame(rows, columns=["tooth", "location", "direction", "force_N", "pattern"])


def test_peaks_headlines_and_their_difference():
    rerun = headline.headlines("peaks", headline.frames_reader({"peaks-all.csv":
                                                                _peaks_table(2.0)}), "M1")
    paper = headline.headlines("peaks", headline.frames_reader({"peaks-all.csv":
                                                                _peaks_table()}), "M1")
    assert len(rerun) == 15 + 1  # the 15 at M1, and the occlusal peak at the other tooth
    table = headline.side_by_side(rerun, paper)
    np.testing.assert_allclose(table.rerun_value, 2 * table.paper_value)
    np.testing.assert_allclose(table.difference, table.rerun_value - table.paper_value)
    assert table.changed.sum() == (table.difference.abs() >= 0.05).sum()
    missing = headline.side_by_side(rerun, None)
    assert missing.paper_value.isna().all() and missing.changed.isna().all()
    assert (headline.display_frame(missing)["Paper's parameters"] == "not computed").all()


def test_global_keeps_the_top_three_of_either_run_and_marks_are_text():
    def sobol(st):
        return pd.DataFrame([{"location": "tooth", "direction": d, "parameter": p, "input": p,
                              "ST": v} for d in ("retraction", "protrusion", "occlusion")
                             for p, v in st.items()])
    read = headline.frames_reader
    rerun = headline.headlines("global", read({"global-sobol.csv": sobol(
        {"a": .5, "b": .4, "c": .3, "d": .2, "e": .1})}), "M1")
    paper = headline.headlines("global", read({"global-sobol.csv": sobol(
        {"a": .1, "b": .2, "c": .3, "d": .4, "e": .5})}), "M1")
    table = headline.side_by_side(rerun, paper)
    assert len(table) == 3 * 5  # a b c (top here), c d e (top in the paper's): all five
    only_rerun = headline.side_by_side(rerun, None)
    assert len(only_rerun) == 3 * 3

    card = pd.DataFrame({"item": ["Fig. 2", "Table 4"], "mark": ["reproduced", "partly"],
                         "numbers_mark": ["reproduced", "partly"], "shows": ["x", "y"]})
    other = card.assign(mark=["partly", "partly"])
    t = headline.side_by_side(headline.headlines("scorecard", read({"scorecard.csv": other}), ""),
                              headline.headlines("scorecard", read({"scorecard.csv": card}), ""))
    assert list(t.changed) == [True, False, False, False]
    assert list(headline.display_frame(t).Difference) == ["changed", "same", "same", "same"]


def test_a_number_changed_only_if_it_shows_changed_and_no_zero_has_a_sign():
    """A peak that moved by 1e-11 N is shown the same, so it is "0" and not changed (it was
    "+0.0" and changed, or "−0.0"); the difference shown is that of the numbers shown."""
    def rows(values):
        return pd.DataFrame([{"page": "peaks", "key": f"k{i}", "quantity": f"q{i}", "unit": u,
                              "value": v, "text": "", "rank": np.nan}
                             for i, (v, u) in enumerate(values)])
    paper = rows([(100.0, "N"), (100.0, "N"), (1.04, "N"), (0.5, ""), (12.0, "%")])
    rerun = rows([(100.0 + 1e-11, "N"), (100.0 - 1e-11, "N"), (1.06, "N"), (0.499, ""),
                  (12.4, "%")])
    table = headline.side_by_side(rerun, paper)
    assert list(table.changed) == [False, False, True, False, False]
    assert list(headline.display_frame(table).Difference) == ["0", "0", "+0.1", "0", "0"]
    bigger = headline.side_by_side(rows([(90.0, "N")]), rows([(100.0, "N")]))
    assert list(headline.display_frame(bigger).Difference) == ["\u221210.0"]


@pytest.mark.parametrize("page", sorted(headline.PAGES))
def test_each_page_writes_the_tables_its_headline_numbers_are_read_from(page):
    source = "".join(c.source for c in nbformat.read(ROOT / "notebooks" / f"{page}.ipynb",
                                                     as_version=4).cells)
    for csv in headline.PAGES[page][1]:
        assert f'"{csv}"' in source, f"{page} no longer writes {csv}"


def test_a_bad_baseline_is_refused_in_one_line(tmp_path):
    with pytest.raises(UsageError, match="not a folder"):
        headline.baseline_tables(tmp_path / "nowhere")
    with pytest.raises(UsageError, match="no tables"):
        headline.baseline_tables(tmp_path)
    (tmp_path / "tables").mkdir()
    with pytest.raises(UsageError, match="provenance.json"):
        headline.baseline_tables(tmp_path)
    (tmp_path / "provenance.json").write_text(json.dumps(
        {"rerun": _record(sets=["tmj.stiffness=5e4"])}))
    with pytest.raises(UsageError, match="tmj.stiffness=5e4"):
        headline.baseline_tables(tmp_path)
    # Only a notebook's sizes changed: still the paper's model, accepted.
    (tmp_path / "provenance.json").write_text(json.dumps(
        {"rerun": _record(pairs=[("tooth", "P4")])}))
    _peaks_table().to_csv(tmp_path / "tables" / "peaks-all.csv", index=False)
    assert headline.baseline_tables(tmp_path) == (tmp_path / "tables").resolve()
    # The executed tree of a build: tables in notebooks/tables, provenance.json one level up.
    build = tmp_path / "_build" / "executed"
    (build / "notebooks" / "tables").mkdir(parents=True)
    _peaks_table().to_csv(build / "notebooks" / "tables" / "peaks-all.csv", index=False)
    (build.parent / "provenance.json").write_text(json.dumps({"jawlab_version": "x"}))
    assert headline.baseline_tables(build) == (build / "notebooks" / "tables").resolve()

    proc = _jawlab("notebook", "model", "--set", "tmj.stiffness=5e4", "--baseline",
                   str(tmp_path / "nowhere"), "-o", str(tmp_path / "out"), timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "--baseline" in proc.stderr
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------ progress
def test_progress_variable_is_the_same_on_both_sides():
    assert execution.PROGRESS_ENV == progress.PROGRESS_ENV


def test_report_writes_only_when_asked_and_says_how_far(tmp_path, monkeypatch):
    path = tmp_path / "p.json"
    monkeypatch.delenv(progress.PROGRESS_ENV, raising=False)
    progress.report("nothing", 1, 2)
    assert not path.exists()
    monkeypatch.setenv(progress.PROGRESS_ENV, str(path))
    monkeypatch.setattr(progress, "_steps", {})
    monkeypatch.setattr(progress, "_written", {})
    progress.report("tooth sweep (chunks)", 0, 4)
    time.sleep(0.05)
    progress._written.clear()  # past the rate limit
    progress.report("tooth sweep (chunks)", 1, 4)
    line = execution.progress_line(path)
    assert line.startswith("tooth sweep (chunks), 1 of 4 done, about ") and "s left" in line
    progress.report("tooth sweep (chunks)", 4, 4)  # the last case always writes
    assert execution.progress_line(path) == "tooth sweep (chunks), 4 of 4 done"


def test_progress_lines_name_their_units_in_the_plural(tmp_path, monkeypatch):
    """The line of a step counted in teeth says "teeth" (it said "tooths")."""
    from jawlab.experiments.execute import _progress

    path = tmp_path / "p.json"
    monkeypatch.setenv(progress.PROGRESS_ENV, str(path))
    monkeypatch.setattr(progress, "_steps", {})
    monkeypatch.setattr(progress, "_written", {})
    for unit, plural in (("tooth", "teeth"), ("set", "sets")):
        with _progress(2, "recruited bites", True, unit=unit) as bar:
            bar.update()
            bar.update()
        assert execution.progress_line(path) == f"recruited bites ({plural}), 2 of 2 done"


def test_plain_progress_lines_come_every_interval_and_never_after_an_interrupt():
    """Where no bar is drawn (stderr a log or a pipe): a line at most every interval, the
    first only after one (a short run prints none), none for the last case (the result's
    line follows) and none once interrupted (its one line is the last)."""
    now, stopped, out = [0.0], [False], io.StringIO()
    line = progress.plain_lines("global sensitivity (chunks)", 100, every=15.0, stream=out,
                                clock=lambda: now[0], stop=lambda: stopped[0])
    for t, done in ((5.0, 1), (16.0, 10), (20.0, 12), (32.0, 90), (200.0, 100)):
        now[0] = t
        line(done)
    assert out.getvalue().splitlines() == [
        "jawlab: global sensitivity (chunks): 10 of 100 done, about 2 min left",
        "jawlab: global sensitivity (chunks): 90 of 100 done, about 4 s left"]
    stopped[0], now[0] = True, 400.0
    line(50)
    assert len(out.getvalue().splitlines()) == 2


def test_a_run_without_a_terminal_prints_progress_lines_unless_quiet_or_in_the_book(
        monkeypatch, capsys):
    """The executors' progress: a bar on a terminal only, so a run logged to a file said
    nothing for minutes; now plain lines there, but not when quiet, and not inside the
    book's build (its chapters report to their files; the build prints the lines)."""
    from jawlab.experiments.execute import LocalExecutor

    monkeypatch.setattr(progress, "LINE_EVERY", 0.0)
    monkeypatch.delenv(progress.PROGRESS_ENV, raising=False)

    def run(quiet):
        LocalExecutor(1, quiet=quiet).run(abs, [-1, -2, -3], lambda i, r: None, desc="sweep")
        return capsys.readouterr().err.splitlines()

    assert run(False) == ["jawlab: sweep (chunks): 1 of 3 done, about 0 s left",
                          "jawlab: sweep (chunks): 2 of 3 done, about 0 s left"]
    assert run(True) == []
    monkeypatch.setenv(progress.PROGRESS_ENV, str(Path(os.devnull)))
    assert run(False) == []


def test_progress_printer_prints_a_line_per_chapter_every_interval(tmp_path):
    with execution.ProgressPrinter("jawlab", io.StringIO(), every=15.0, poll=3600) as printer:
        _printer_lines(printer)
    assert not printer.folder.exists()


def _printer_lines(printer):
    printer.started("peaks")
    printer.started("global")
    t0 = printer._running["peaks"][0]
    assert printer.lines(t0 + 5) == []
    path = printer.path("global")
    path.write_text(json.dumps({"last": "Sobol' rule at every tooth (teeth)", "steps": {
        "Sobol' rule at every tooth (teeth)": {"done": 2, "total": 8, "seconds_left": 30.0}}}))
    lines = printer.lines(t0 + 16)
    assert sorted(lines) == [
        "jawlab: global: Sobol' rule at every tooth (teeth), 2 of 8 done, about 30 s left in "
        "this step; running 16 s",
        "jawlab: peaks: running, 16 s"]
    assert printer.lines(t0 + 20) == []  # not again before another 15 s
    printer.finished("peaks")
    assert [ln.split(":")[1] for ln in printer.lines(t0 + 32)] == [" global"]


@pytest.mark.slow
def test_progress_lines_appear_while_a_notebook_computes(tmp_path):
    """A kernel reporting through jawlab.experiments.progress: the build's printer shows its
    step and cases while it runs (intervals shortened for the test)."""
    src, out = tmp_path / "src", tmp_path / "out"
    src.mkdir()
    nb = nbformat.v4.new_notebook(cells=[
        nbformat.v4.new_code_cell("x = 0", metadata={"tags": ["parameters"]}),
        nbformat.v4.new_code_cell(
            "import time\nfrom jawlab.experiments import progress\n"
            "for i in range(9):\n    progress.report('demo step', i, 8)\n    time.sleep(0.6)\n")])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nbformat.write(nb, src / "demo.ipynb")
    stream = io.StringIO()
    with execution.ProgressPrinter("jawlab", stream, every=1.0, poll=0.2) as printer:
        book.execute_all([(src / "demo.ipynb", out / "demo.ipynb", {})], 1, progress=printer)
    lines = stream.getvalue().splitlines()
    assert any(re.fullmatch(r"jawlab: demo: demo step, \d of 8 done, about \d+ s left in this "
                            r"step; running \d+ s", ln) for ln in lines), lines


def test_the_executors_progress_bar_reports(tmp_path, monkeypatch):
    from jawlab.experiments.execute import LocalExecutor

    path = tmp_path / "p.json"
    monkeypatch.setenv(progress.PROGRESS_ENV, str(path))
    LocalExecutor(1, quiet=True).run(abs, [-1, -2, -3], lambda i, r: None, desc="demo")
    assert execution.progress_line(path) == "demo (chunks), 3 of 3 done"


# ------------------------------------------------------------------ reruns, end to end
@pytest.mark.slow
def test_model_rerun_opens_with_the_banner_and_records_its_inputs(tmp_path):
    toml = tmp_path / "mine.toml"
    toml.write_text(PARAMS_TOML)
    out = tmp_path / "out"
    proc = _jawlab("notebook", "model", "--params", str(toml), "--set", "tmj.stiffness=5e4",
                   "-p", "tooth", "P4", "-o", str(out), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert re.search(r"^jawlab: executed model in \d+ s$", proc.stderr, re.M)
    nb = nbformat.read(out / "model.ipynb", as_version=4)
    first = nb.cells[0].source
    title, rest = first.split("\n", 1)
    assert title.startswith("# ") and rest.lstrip().startswith("```{admonition} A rerun")
    for shown in ("`tmj.stiffness` (`--set`)", "`food.stiffness` (in `mine.toml`)",
                  "notebook parameter `tooth`"):
        assert shown in first
    assert "{doc}`../book/rerun`" not in "".join(c.source for c in nb.cells)
    facts = json.loads((out / "provenance.json").read_text())
    record = facts["rerun"]
    assert record["params_file"]["content"] == PARAMS_TOML
    assert [o["text"] for o in record["overrides"]] == ["tmj.stiffness=5e4"]
    assert record["notebook_parameters"]["model"]["tooth"]["value"] == "P4"
    assert facts["rebuild_command"].startswith("jawlab notebook model --params mine.toml")
    # The page as a reader sees it: the box, and no raw link to a page left out.
    html = (out / "html" / "notebooks" / "model.html").read_text("utf-8")
    assert "jawlab-rerun-banner" in html and "50,000" in html
    assert "std-doc" not in html and "../book/rerun" not in html
    assert book.check_html(out / "html") == []


@pytest.mark.slow
def test_a_default_rerun_has_no_banner(tmp_path):
    out = tmp_path / "out"
    proc = _jawlab("notebook", "model", "-p", "tooth", "M1", "--no-html", "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    nb = nbformat.read(out / "model.ipynb", as_version=4)
    committed = nbformat.read(ROOT / "notebooks" / "model.ipynb", as_version=4)
    assert nb.cells[0].source == committed.cells[0].source.replace(
        "{doc}`../book/rerun`", "*Rerunning with your own parameters*").replace(
        "{doc}`../book/methods`", "*" + sources.page_titles(ROOT)["book/methods"] + "*")
    assert "admonition" not in nb.cells[0].source
    assert not edition.is_changed(json.loads((out / "provenance.json").read_text())["rerun"])
    assert not any("rerun-side-by-side" in c.source for c in nb.cells)


@pytest.mark.slow
def test_peaks_rerun_shows_its_own_tables_beside_the_papers(tmp_path):
    """The side-by-side table of a peaks rerun: its values are the page's own table's, the
    paper's are the tooth sweep at the defaults (computed in the rerun), and a baseline
    folder gives the same."""
    out = tmp_path / "out"
    proc = _jawlab("notebook", "peaks", "--set", "tmj.stiffness=5e4", "--no-html", "-o",
                   str(out))
    assert proc.returncode == 0, proc.stderr
    table = pd.read_csv(out / "tables" / "rerun-side-by-side-peaks.csv")
    mine = pd.read_csv(out / "tables" / "peaks-all.csv")
    paper = _jawlab("peaks", "--teeth", "all", "--format", "csv", timeout=300)
    assert paper.returncode == 0, paper.stderr
    paper = pd.read_csv(io.StringIO(paper.stdout))
    expect = headline.side_by_side(
        headline.headlines("peaks", headline.frames_reader({"peaks-all.csv": mine}), "M1"),
        headline.headlines("peaks", headline.frames_reader({"peaks-all.csv": paper}), "M1"))
    assert len(table) == 15 + 7
    np.testing.assert_allclose(table.rerun_value, expect.rerun_value)
    # The command prints six decimals.
    np.testing.assert_allclose(table.paper_value, expect.paper_value, rtol=0, atol=1e-6)
    assert list(table.quantity[:5]) == [f"Tooth, {d}, food at M1" for d in (
        "occlusal", "protrusive", "retractive", "left", "right")]
    np.testing.assert_allclose(table.difference, table.rerun_value - table.paper_value)
    occlusal = mine[(mine.location == "tooth") & (mine.direction == "occlusion")
                    & (mine.tooth == "M1")].force_N.item()
    assert occlusal in set(table.rerun_value)
    assert (table.difference.abs() > 0).any()  # a softer joint changes the peaks
    nb = nbformat.read(out / "peaks.ipynb", as_version=4)
    assert "{ref}`at the end of this page <rerun-side-by-side-peaks>`" in nb.cells[0].source


def test_whole_book_rerun_stages_the_banner_the_intro_table_and_its_own_supplement(
        tmp_path, monkeypatch):
    """`jawlab notebook all --set ...` with nothing executed or built (stubs): what it
    stages for Jupyter Book."""
    import shutil

    root = copy_of_the_book(tmp_path / "project")
    executed = []

    def execute(src, dst):  # the notebook as it would run, unexecuted
        executed.append(src)
        shutil.copy2(src, dst)

    monkeypatch.setattr(nbrerun, "execute_all", lambda jobs, workers, **kw: [
        execute(src, dst) for src, dst, _ in jobs] and {})
    monkeypatch.setattr(nbrerun, "execute_notebook",
                        lambda src, dst, params, env, **kw: execute(src, dst) or (None, 0.0))
    monkeypatch.setattr(nbrerun, "write_supplement",
                        lambda root, staging, facts, target: target.write_bytes(b"") or target)

    def jupyter_book(src, work, strict, log):
        (work / "_build" / "html").mkdir(parents=True)
        log.write_text("")
        return work / "_build" / "html", ""

    monkeypatch.setattr(nbrerun, "jupyter_book", jupyter_book)
    names = book.notebook_names(root)
    record = _record(sets=["tmj.stiffness=5e4"], notebooks=names)
    out = tmp_path / "out"
    nbrerun.rerun(root, names, {n: {"overrides": ["tmj.stiffness=5e4"]} for n in names}, out,
               record=record)
    assert [p.stem for p in executed][-1] == "provenance"  # last: it gathers the others
    staged = out / ".pages" / "src" / "book"
    for page in staged.glob("*.md"):
        title, rest = page.read_text("utf-8").split("\n", 1)
        assert title.startswith("# ") and rest.lstrip().startswith("```{admonition} A rerun"), page
    intro = (staged / "intro.md").read_text("utf-8")
    assert "```{glue} rerun_side_by_side\n:doc: ../notebooks/provenance.ipynb" in intro
    archive = archive_name(rerun=edition.record_hash(record))
    assert (out / archive).is_file() and (staged / archive).is_file()
    cite = (staged / "cite.md").read_text("utf-8")
    assert "a rerun of jawlab" in cite and archive in cite
    assert "{download}`" + archive + "`" in cite  # the link points at this rerun's archive
    for name in names:
        nb = nbformat.read(out / ".sources" / f"{name}.ipynb", as_version=4)
        assert "A rerun" in nb.cells[0].source
        assert any("show_side_by_side" in c.source for c in nb.cells) == (name in headline.PAGES)
    assert json.loads((out / "provenance.json").read_text())["rerun"] == record


def test_side_by_side_reads_the_page_and_the_baseline(tmp_path, monkeypatch):
    """What the cell a rerun appends writes: the rerun's numbers from its own tables, the
    paper's from the baseline's, rerun minus paper between them."""
    base = tmp_path / "base"
    (base / "tables").mkdir(parents=True)
    (base / "provenance.json").write_text(json.dumps({"rerun": _record()}))
    _peaks_table().to_csv(base / "tables" / "peaks-all.csv", index=False)
    page = tmp_path / "page"
    (page / "tables").mkdir(parents=True)
    _peaks_table(1.5).to_csv(page / "tables" / "peaks-all.csv", index=False)
    monkeypatch.chdir(page)
    headline.show_side_by_side("peaks", tooth="I1",
                               baseline=str(headline.baseline_tables(base)))
    table = pd.read_csv(page / "tables" / headline.TABLE.format(page="peaks"))
    mine, theirs = _peaks_table(1.5), _peaks_table()
    at = (mine.tooth == "I1")
    assert sorted(table.rerun_value[:15]) == sorted(mine.force_N[at])
    assert sorted(table.paper_value[:15]) == sorted(theirs.force_N[at])
    m1 = mine[(mine.tooth == "M1") & (mine.location == "tooth")
              & (mine.direction == "occlusion")].force_N.item()
    assert table.rerun_value.iloc[15] == m1 and table.quantity.iloc[15].endswith("food at M1")
    np.testing.assert_allclose(table.difference, table.rerun_value - table.paper_value)


def test_the_default_build_carries_none_of_it(tmp_path, monkeypatch):
    """`make book` (stubbed: nothing executed or rendered): the committed notebooks run as
    they are, no page has a banner, the supplement keeps its name, provenance.json has no
    rerun record."""

    root = copy_of_the_book(tmp_path / "project")
    sources = []
    monkeypatch.setattr(book, "execute_all", lambda jobs, workers, **kw: sources.extend(
        src for src, _, _ in jobs) or {})
    monkeypatch.setattr(book, "execute_notebook",
                        lambda src, dst, params, env, **kw: sources.append(src) or (None, 0.0))
    monkeypatch.setattr(book, "write_supplement",
                        lambda root, staging, facts, target: target.write_bytes(b"") or target)
    monkeypatch.setattr(book, "jupyter_book", lambda src, out, **kw: (out / "_build" / "html", ""))
    monkeypatch.setattr(book, "check_html", lambda html: [])
    book.build(root, workers=1)
    assert {p.parent for p in sources} == {root / "notebooks"}
    staged = root / "_build" / "executed" / "book"
    assert not any("jawlab-rerun-banner" in p.read_text("utf-8") for p in staged.glob("*.md"))
    assert (staged / archive_name()).is_file()
    assert "rerun" not in json.loads((root / "_build" / "provenance.json").read_text())
