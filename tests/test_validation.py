"""The compiled kernel against MuJoCo over the global analysis's inputs
(:mod:`jawlab.experiments.validation`), its numbers for the validation page, and the page."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from jawlab.book.chapters import validation as chapter
from jawlab.book.pages import sci_text
from jawlab.experiments import global_sensitivity as gsa
from jawlab.experiments import validation as kval
from jawlab.model.patterns import pattern_name

ROOT = Path(__file__).resolve().parents[1]
HTML = ROOT / "_build" / "html"
TEETH = ("I1", "M1")


@pytest.fixture(scope="module")
def agreement(params, tmp_path_factory):
    """Two parameter sets x two teeth against static; the first set against dynamic."""
    return kval.kernel_agreement(params, 2, 7, solvers=("static", "dynamic"),
                                 sets={"dynamic": 1}, teeth=TEETH,
                                 store_root=tmp_path_factory.mktemp("store"))


def test_agreement_table_shape_and_columns(agreement):
    assert tuple(agreement.columns) == kval.COLUMNS
    assert len(agreement) == (2 + 1) * len(TEETH) * 256
    counts = agreement.groupby("reference", sort=False).size()
    assert counts.to_dict() == {"static": 2 * len(TEETH) * 256, "dynamic": len(TEETH) * 256}
    static = agreement[agreement.reference == "static"]
    assert sorted(static.set.unique()) == [1, 2]
    assert set(agreement[agreement.reference == "dynamic"].set) == {1}
    assert list(static.tooth.unique()) == list(TEETH)
    assert (static.groupby(["set", "tooth"]).pattern.apply(sorted)
            .map(lambda p: p == list(range(256))).all())
    row = agreement.iloc[5]
    assert row.pattern_name == pattern_name(row.pattern)
    per_location = agreement[["tooth_abs_diff_N", "tmj_left_abs_diff_N", "tmj_right_abs_diff_N"]]
    np.testing.assert_array_equal(agreement.max_abs_diff_N, per_location.max(axis=1))
    worst = per_location.to_numpy().argmax(axis=1)
    assert (agreement.worst_location.to_numpy()
            == np.array(["tooth", "tmj_left", "tmj_right"])[worst]).all()
    assert agreement.largest_force_N.max() > 500  # the forces compared are not trivially small


def test_kernel_agrees_with_mujoco_to_its_stated_tolerance(agreement):
    """The kernel's stated agreement (0.01 N) against static, and against dynamic too."""
    worst = agreement.groupby("reference").max_abs_diff_N.max()
    assert (worst < kval.KERNEL_TOLERANCE_N).all(), worst
    assert kval.KERNEL_TOLERANCE_N == 0.01
    assert worst["static"] < worst["dynamic"]  # static and the kernel solve the same equations


def test_sample_is_drawn_from_the_global_input_space():
    factors = gsa.factors_for("all")
    bounds = np.asarray(gsa.problem(factors)["bounds"])
    X = kval.agreement_sample(16, 3)
    assert X.shape == (16, len(factors))
    assert ((X >= bounds[:, 0]) & (X <= bounds[:, 1])).all()
    np.testing.assert_array_equal(kval.agreement_sample(4, 3), X[:4])  # the first sets
    assert not np.array_equal(kval.agreement_sample(4, 4), X[:4])
    table = kval.sample_table(4, 3)
    assert list(table.columns) == ["set", *(f.name for f in factors)]
    assert table.set.tolist() == [1, 2, 3, 4]
    for bad in (0, 3, 12):
        with pytest.raises(ValueError, match="power of two"):
            kval.agreement_sample(bad, 3)


@pytest.mark.parametrize("kwargs, message", [
    ({"solvers": ("kernel",)}, "the kernel is what is compared"),
    ({"solvers": ("static",), "sets": {"dynamic": 1}}, "not among the solvers"),
    ({"sets": {"dynamic": 3}}, r"sets must lie in 1\.\.2"),
])
def test_bad_requests_are_refused(params, kwargs, message):
    with pytest.raises(ValueError, match=message):
        kval.kernel_agreement(params, 2, 7, **kwargs)


def test_summary_worst_rows_and_page_numbers(agreement):
    summary = kval.agreement_summary(agreement, TEETH)
    assert list(summary.columns) == ["reference", "tooth", "sets", "cases", "median_N", "p95_N",
                                     "max_N"]
    assert list(zip(summary.reference, summary.tooth, strict=True)) == [
        ("static", "I1"), ("static", "M1"), ("dynamic", "I1"), ("dynamic", "M1")]
    assert summary.cases.tolist() == [512, 512, 256, 256]
    worst = kval.worst_per_set(agreement)
    assert len(worst) == 2 * len(TEETH) + len(TEETH)
    assert worst.max_abs_diff_N.max() == agreement.max_abs_diff_N.max()
    numbers = chapter.kernel_validation_numbers(
        agreement=agreement, n_sets=2, seed=7, n_inputs=33,
        tolerance=kval.KERNEL_TOLERANCE_N, seconds=1.5)
    for ref in ("static", "dynamic"):
        rows = agreement[agreement.reference == ref]
        top = rows.loc[rows.max_abs_diff_N.idxmax()]
        assert numbers[f"kv_{ref}_max"] == sci_text(top.max_abs_diff_N)
        assert (numbers[f"kv_{ref}_tooth"], numbers[f"kv_{ref}_set"],
                numbers[f"kv_{ref}_pattern"]) == (top.tooth, top.set, top.pattern)
        assert numbers[f"kv_{ref}_cases"] == len(rows)
        assert numbers[f"kv_{ref}_verdict"] == "no case exceeds it"
    assert numbers["kv_static_sets"] == 2 and numbers["kv_dynamic_sets"] == 1
    assert numbers["kv_tolerance"] == "0.01" and numbers["kv_teeth"] == len(TEETH)
    assert all(isinstance(v, (str, int, float)) for v in numbers.values())
    tight = chapter.kernel_validation_numbers(
        agreement=agreement, n_sets=2, seed=7, n_inputs=33, tolerance=1e-12, seconds=1.5)
    assert tight["kv_static_verdict"].endswith("cases exceed it")


# ------------------------------------------------------------------ the built page
@pytest.mark.skipif(not (HTML / "index.html").is_file(),
                    reason="the book is not built (run `make book` to create _build/html)")
def test_built_validation_page_shows_the_kernel_check():
    page = HTML / "notebooks" / "validation.html"
    html = page.read_text("utf-8")
    assert 'id="the-compiled-kernel-against-mujoco"' in html
    captions = [re.sub(r"<[^>]+>", "", c) for c in
                re.findall(r"<figcaption>(.*?)</figcaption>", html, flags=re.S)]
    fig = [c for c in captions if re.match(r"\s*Fig\.(?:\s|&nbsp;)+V3\.", c)]
    assert fig and "kernel" in fig[0], "no figure captioned Fig. V3"
    figure = html[:html.index("Fig. V3.")].rsplit("<figure", 1)[-1]
    assert "<img" in figure or "<svg" in figure, "Fig. V3 has no image"
    assert any(re.match(r"\s*Table(?:\s|&nbsp;)+V4\.", c) for c in captions)
    # The worst case, as the page's own downloadable summary gives it, is quoted in the prose.
    href = re.search(r'href="([^"]*validation-kernel-summary\.csv)"', html).group(1)
    summary = pd.read_csv((page.parent / href).resolve())
    section = html[html.index('id="the-compiled-kernel-against-mujoco"'):]
    for ref in ("static", "dynamic"):
        rows = summary[summary.reference == ref]
        worst = rows.loc[rows.max_N.idxmax()]
        assert worst.max_N < kval.KERNEL_TOLERANCE_N
        pasted = '<span class="pasted-text">{}</span>'
        assert pasted.format(sci_text(worst.max_N)) + " N" in section, \
            f"{ref}: the worst case ({sci_text(worst.max_N)} N) is not quoted"
        assert pasted.format(worst.tooth) in section, f"{ref}: its tooth is not named"
