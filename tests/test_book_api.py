"""The built API page (notebooks/api.ipynb): every function of ``import jawlab``'s face is
shown at work, each example followed by its result.  Skips until `make book` has built
_build/html."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "_build" / "html" / "notebooks" / "api.html"
needs_html = pytest.mark.skipif(not PAGE.is_file(), reason="the book is not built")
FACE = ("jawlab.Jaw(", "jaw.peaks(", "jaw.equilibria(", "jawlab.oat(", "jawlab.sobol(",
        "jawlab.morris(", "jawlab.max_forces(", "jawlab.recruit(")


@needs_html
def test_the_api_page_runs_an_example_of_every_function():
    text = PAGE.read_text("utf-8")
    code = " ".join(re.sub(r"<[^>]+>", "", block) for block in
                    re.findall(r'<div class="highlight-ipython3.*?</pre>', text, flags=re.S))
    code = code.replace("&quot;", '"')
    missing = [f for f in FACE if f not in code]
    assert not missing, missing
    assert text.count('class="dataframe') >= 8  # a table after the examples that make one
    assert "InputError" in text and "unknown key" in text  # the error example printed its line
