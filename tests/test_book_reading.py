"""The built book as its readers read it: every figure and table numbered once, the
paper's tables named as the paper's, one labelled code toggle per page, the intro's
at-a-glance scorecard.  Skips until `make book` has built _build/html."""

from __future__ import annotations

import collections
import html as htmllib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HTML = ROOT / "_build" / "html"
PAGES = sorted((HTML / "notebooks").glob("*.html")) + sorted((HTML / "book").glob("*.html"))
needs_html = pytest.mark.skipif(not (HTML / "index.html").is_file(),
                                reason="the book is not built (run `make book`)")
LABEL = re.compile(r"^(?:Fig\.|Table) [A-Z]?\d+\.")


def _captions(page: Path) -> list[str]:
    text = page.read_text("utf-8")
    caps = re.findall(r"<figcaption>(.*?)</figcaption>", text, flags=re.S)
    return [" ".join(htmllib.unescape(re.sub(r"<[^>]+>", "", c)).split()) for c in caps]


def _prose(page: Path) -> str:
    text = page.read_text("utf-8")
    main = text[text.find('<main'):text.rfind('</main>')]
    main = re.sub(r"<(script|style|pre|table|figure)\b.*?</\1>", " ", main, flags=re.S)
    text = htmllib.unescape(re.sub(r"<[^>]+>", " ", main)).replace("\u2019", "'")
    return " ".join(text.split())


@needs_html
def test_every_figure_and_table_is_numbered_and_no_label_is_used_twice():
    seen = collections.defaultdict(list)
    for page in PAGES:
        for cap in _captions(page):
            assert LABEL.match(cap), f"{page.name}: unnumbered caption {cap[:60]!r}"
            seen[LABEL.match(cap).group(0)].append(page.name)
    twice = {k: v for k, v in seen.items() if len(v) > 1}
    assert not twice, twice
    assert len(seen) > 50


@needs_html
def test_the_papers_tables_are_named_as_the_papers():
    bare = []
    for page in PAGES:
        prose = _prose(page)
        for m in re.finditer(r"(.{0,14})\bTables? \d", prose):
            before = m.group(1)
            if "paper's" not in before and "its " not in before[-9:]:
                bare.append(f"{page.name}: ...{before}{m.group(0)[len(before):]}")
    assert not bare, bare[:10]


@needs_html
def test_one_labelled_code_toggle_per_page():
    for page in sorted((HTML / "notebooks").glob("*.html")):
        text = page.read_text("utf-8")
        toggles = re.findall(r"How this page computes \(show the code\)", text)
        assert len(toggles) <= 1, f"{page.name}: {len(toggles)} code toggles"
        assert "Show code cell source" not in text, page.name


@needs_html
def test_the_intro_shows_the_scorecard_and_the_differences():
    intro = (HTML / "book" / "intro.html").read_text("utf-8")
    assert "Where this edition differs from the paper" in intro
    assert re.search(r"<table[^>]*jawlab-table", intro), "the at-a-glance scorecard"
    for mark in ("reproduced", "partly"):
        assert mark in intro


@needs_html
def test_the_peaks_page_shows_how_far_the_jaw_moves():
    page = (HTML / "notebooks" / "peaks.html").read_text("utf-8")
    assert 'id="how-far-the-jaw-moves"' in page
    caps = _captions(HTML / "notebooks" / "peaks.html")
    assert any(c.startswith("Fig. P1.") for c in caps)
    assert any(c.startswith("Table P5.") for c in caps) and any(c.startswith("Table P6.")
                                                                for c in caps)
    assert re.search(r'href="[^"]*_downloads/[^"]*/peaks-displacement[^"]*\.csv"', page) or \
        re.search(r'href="[^"]*displacement[^"]*\.csv"', page)


@needs_html
def test_the_scorecard_counts_add_up_on_the_page():
    page = (HTML / "notebooks" / "scorecard.html").read_text("utf-8")
    table = page[page.find('id="tbl-scorecard"'):]
    table = table[:table.find("</table>")]
    rows = re.findall(r"<tr>(.*?)</tr>", table, flags=re.S)[1:]
    cells = [[htmllib.unescape(re.sub(r"<[^>]+>", "", c)).strip()
              for c in re.findall(r"<t[dh][^>]*>(.*?)</t[dh]>", r, flags=re.S)] for r in rows]
    tests = sum(int(c[2].split(" of ")[1]) for c in cells)  # "Tests holding": "h of n"
    prose = _prose(HTML / "notebooks" / "scorecard.html")
    m = re.search(r"of the (\d+) tests hold", prose)
    assert m and int(m.group(1)) == tests


@needs_html
def test_the_recruitment_page_shows_its_figures_tables_and_sections():
    page = HTML / "notebooks" / "recruitment.html"
    text = page.read_text("utf-8")
    caps = _captions(page)
    for label in ("Fig. A1.", "Fig. A2.", "Fig. A3.", "Fig. A4.", "Table A1.", "Table A2.",
                  "Table A3.", "Table A4.", "Table A5."):
        assert sum(c.startswith(label) for c in caps) == 1, label
    for section in ("do-the-on-off-patterns-find-the-largest-forces",
                    "the-least-effort-for-a-given-bite", "working-and-balancing-joints",
                    "the-paper-s-question-asked-of-a-recruited-bite"):
        assert f'id="{section}"' in text, section
    prose = _prose(page)
    assert "beyond the muscles' reach" not in prose  # refusals live in the CSV, not the text
    m = re.search(r"Of the (\d+) recruitments, (\d+) have no solution", prose)
    assert m and int(m.group(2)) <= int(m.group(1))
    assert 'href="../book/rerun.html"' in text or "rerun.html" in text


@needs_html
def test_the_global_page_shows_the_analysis_at_every_tooth():
    path = HTML / "notebooks" / "global.html"
    page = path.read_text("utf-8")
    assert 'id="at-every-tooth"' in page
    caps = _captions(path)
    labels = [LABEL.match(c).group(0) for c in caps if LABEL.match(c)]
    for label in ("Fig. G9.", "Fig. G10.", "Table G6."):
        assert label in labels, label
    # numbered in page order: figures and tables each count up as the page goes
    for kind in ("Fig. G", "Table G"):
        numbers = [int(lab[len(kind):-1]) for lab in labels if lab.startswith(kind)]
        assert numbers == list(range(1, len(numbers) + 1)), (kind, numbers)
    section = page[page.find('id="at-every-tooth"'):]
    assert section.count("<img") >= 2, "the two input x tooth heat maps"
    table = section[section.find('id="tbl-global-teeth"'):]
    rows = re.findall(r"<tr>", table[:table.find("</table>")])
    assert len(rows) == 1 + 2 * 8, "a header and a row per tooth for each input set"
    for csv in ("global-teeth.csv", "global-teeth-indices.csv"):
        assert re.search(rf'href="[^"]*{re.escape(csv)}"', section), csv


# ------------------------------------------------------------------ issue 17, item 6:
# what a reader found on the sensitivity, global and recruitment pages
def _page_text(name: str) -> str:
    return (HTML / "notebooks" / f"{name}.html").read_text("utf-8")


#: A count of one beside a plural noun ("1 cells pass"), on any page.
ONE_PLURAL = re.compile(r"(?<![\d.,])1 (cells|inputs|recruitments|maxima|teeth|pairs|outputs|"
                        r"muscles|rows|forces)\b")


@needs_html
def test_no_page_counts_one_in_the_plural():
    found = [f"{page.name}: {m.group(0)}" for page in PAGES
             for m in ONE_PLURAL.finditer(_prose(page) + " ".join(_captions(page)))]
    assert not found, found


@needs_html
def test_the_global_page_opens_with_its_own_words_and_cites_the_paper():
    prose = _prose(HTML / "notebooks" / "global.html")
    opening = prose[:prose.find("Morris's screening")]
    assert "was out computational" not in opening and "was out of" not in opening
    assert "multifactorial" in opening
    assert "Sellers and Crompton, 2004" in opening, "the paper cited in the opening"


@needs_html
def test_table_s4_is_shown_not_folded():
    page = _page_text("sensitivity")
    at = page.find('id="tbl-sens-tmj-left"')
    assert at > 0, "Table S4 on the page"
    before = page[:at]
    # not inside an unclosed <details> (a dropdown) when the table starts
    assert before.count("<details") == before.count("</details>"), "Table S4 is in a dropdown"


@needs_html
def test_the_food_stiffness_row_is_set_aside_consistently():
    prose = _prose(HTML / "notebooks" / "sensitivity.html")
    start = prose.find("With food stiffness set aside")
    assert start >= 0
    rest = prose[start:]
    m = re.search(r"cells it marks that the paper does not, outside the food-stiffness row: (.*?)"
                  r"(?:; and, in the food-stiffness row|; cells the paper marks)", rest)
    assert m, rest[:400]
    assert "food stiffness" not in m.group(1), m.group(1)


@needs_html
def test_fig_s1_caption_says_which_rows_stay_within_the_tolerance():
    cap = next(c for c in _captions(HTML / "notebooks" / "sensitivity.html")
               if c.startswith("Fig. S1."))
    assert "a few newtons" not in cap
    assert re.search(r"(Every row|No row|Only .+) .*within \d+ N", cap), cap


@needs_html
def test_fig_g4_caption_says_only_resolved_pairs_are_coloured():
    cap = next(c for c in _captions(HTML / "notebooks" / "global.html")
               if c.startswith("Fig. G4."))
    assert "Only those pairs are coloured" in cap and "grey" in cap, cap


def _table_after(page: str, anchor: str) -> str:
    """The HTML of the table a ``{glue:figure}`` named ``anchor`` holds."""
    at = page.find(f'id="{anchor}"')
    assert at > 0, anchor
    start = page.rfind("<table", 0, at)
    if start < page.rfind("</table>", 0, at):
        start = page.find("<table", at)
    return page[start:page.find("</table>", start)]


def _min_width_px(table: str) -> float:
    """The narrowest a browser can lay ``table`` out: per column, its longest unbreakable
    word (cells break at plain spaces only) at about 7.5 px a character, plus the cell's
    padding (about 24 px)."""
    def words(cell: str) -> list[str]:
        text = htmllib.unescape(re.sub(r"<[^>]+>", "", cell)).strip()
        return text.split(" ") or [""]

    rows = [re.findall(r"<t[hd][^>]*>(.*?)</t[hd]>", r, flags=re.S)
            for r in re.findall(r"<tr[^>]*>(.*?)</tr>", table, flags=re.S)]
    columns = zip(*[r for r in rows if r], strict=False)
    return sum(max(len(w) for cell in col for w in words(cell)) * 7.5 + 24 for col in columns)


#: The text column of a page at a 1300 px window (measured on a screenshot).
TEXT_COLUMN_PX = 690


@needs_html
def test_table_a2_fits_the_page():
    """Table A2 fits the text column at 1300 px (it did not: its "Ratio" column was cut
    off at the right)."""
    table = _table_after(_page_text("recruitment"), "tbl-recruitment-tooth")
    assert "Ratio" in table
    assert _min_width_px(table) <= TEXT_COLUMN_PX, _min_width_px(table)
