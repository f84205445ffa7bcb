"""The harness that reruns pages under contrasting parameters (tests/rerun_pages.py) reads
what a page glued and its tables; checked here on a notebook made by hand and on one page."""

from __future__ import annotations

import pytest
from rerun_pages import CONTRASTS, JOINT_CONTRASTS, glue_values, rerun_page

from jawlab.model.params import default_params, load_params


def _glued(name, mime, text):
    return {"output_type": "display_data", "metadata": {"scrapbook": {
        "name": name, "mime_prefix": mime}}, "data": {mime + "text/plain": text}}


def test_glue_values_reads_numbers_as_numbers_and_text_as_text():
    p = "application/papermill.record/"
    nb = {"cells": [{"cell_type": "code", "outputs": [
        _glued("force", p, "1134.1"), _glued("word", p, "'holds'"), _glued("shown", "", ["[1, ", "2]"]),
        {"output_type": "stream", "text": "noise"}]}]}
    assert glue_values(nb) == {"force": 1134.1, "word": "holds", "shown": [1, 2]}


def test_each_contrast_is_a_valid_change_of_the_papers_parameters():
    from jawlab.book.notebook_params import JOINT_MODEL_NOTEBOOKS

    default = default_params()
    for sets in [*CONTRASTS.values(), *(sets for sets, _ in JOINT_CONTRASTS.values())]:
        assert load_params(None, list(sets)).canonical_json() != default.canonical_json()
    for _, pages in JOINT_CONTRASTS.values():  # only pages that take a joint model
        assert set(pages) <= set(JOINT_MODEL_NOTEBOOKS)
    with pytest.raises(KeyError, match="reruns only"):
        rerun_page("validation", "unilateral")


@pytest.mark.slow
def test_a_rerun_page_glues_the_rerun_values():
    page = rerun_page("peaks", "tmj_25k")
    peaks = page.tables["peaks-all.csv"].set_index(["tooth", "location", "direction"])
    m1 = peaks.loc[("M1", "tooth", "occlusion"), "force_N"]
    assert page.glue["m1_occlusion"] == pytest.approx(m1, rel=1e-12)
    default = rerun_page("peaks", "tmj_25k")  # cached: the same execution
    assert default is page
