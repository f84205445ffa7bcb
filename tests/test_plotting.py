"""The book's figure style, and what drawing it costs a page's start-up."""

from __future__ import annotations

import json
import subprocess
import sys

import matplotlib as mpl
import pytest
from matplotlib.colors import colorConverter

from jawlab.book import plotting

CODES = "bgrmyck"


def _settings() -> tuple[dict, dict]:
    rc = {k: v for k, v in mpl.rcParams.items() if k != "image.cmap"}
    return rc, {c: colorConverter.to_rgb(c) for c in CODES}


@pytest.fixture
def clean_style():
    saved = {c: colorConverter.colors[c] for c in CODES}
    with mpl.rc_context():
        mpl.rcdefaults()
        yield
    for code, colour in saved.items():
        colorConverter.colors[code] = colour


def test_the_book_style_is_seaborns_theme_without_seaborn(clean_style):
    """``set_style`` writes out seaborn's ``set_theme`` (the book's look), so a page that
    draws no seaborn plot need not import it: the same rcParams (all but the default
    colour map, which names a map only seaborn registers) and the same one-letter
    colours, then the book's own settings on top."""
    import seaborn as sns

    # seaborn's theme, then the book's settings on top, as set_style did with seaborn
    sns.set_theme(context="notebook", style="whitegrid", font_scale=0.95)
    plotting.set_style()
    expected_rc, expected_codes = _settings()
    mpl.rcdefaults()
    for code in CODES:  # matplotlib's own one-letter colours again
        colorConverter.colors[code] = mpl.colors.BASE_COLORS[code]
    assert _settings()[1] != expected_codes  # the reset undid seaborn's codes
    plotting.set_style()
    rc, codes = _settings()
    assert codes == expected_codes
    assert {k: v for k, v in rc.items() if rc[k] != expected_rc[k]} == {}
    assert mpl.rcParams["svg.hashsalt"] == "jawlab"


def test_a_page_that_solves_and_draws_starts_without_scipy_stats_or_seaborn():
    """Importing the experiments and setting the style leaves out scipy.optimize,
    scipy.stats and seaborn (together about two seconds of every notebook kernel's,
    worker's and CLI call's start-up): the code that needs them imports them when it
    runs.  Fails when a module imports one of them at its top."""
    code = ("import sys, json, jawlab.experiments, jawlab.cli\n"
            "from jawlab.book import plotting, pages, tables\n"
            "plotting.set_style()\n"
            "print(json.dumps(sorted(m for m in ('scipy.optimize', 'scipy.stats', 'seaborn',"
            " 'SALib') if m in sys.modules)))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env={"MPLBACKEND": "Agg", "PATH": ""})
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []
