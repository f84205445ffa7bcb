"""No number typed into the book's prose may depend on the parameters.

Every number in a sentence or caption is glued from the computation, or listed with its
reason in ``tests/prose_allow/<page>.toml`` (see ``tests/prose_numbers.py``): a count fixed by
the design (2⁸ = 256 patterns), a value quoted from the paper as the paper's, a version of a
file format.  A listing that no longer finds its number fails too, so the lists stay true.
"""

from __future__ import annotations

import pytest
from prose_numbers import Allowed, allowlist, pages, prose, typed_numbers, unlisted

PAGES = pages()


@pytest.mark.parametrize("page", sorted(PAGES))
def test_no_unlisted_number_is_typed_into_the_prose(page):
    bad, stale = unlisted(page, PAGES[page])
    assert not bad, "typed, not glued (glue it, or list it with its reason):\n" + "\n".join(
        map(str, bad))
    assert not stale, "listed but not on the page any more:\n" + "\n".join(
        f"{a.text!r} / {a.context!r}" for a in stale)


def test_every_allowlist_names_a_page():
    from prose_numbers import ALLOW_DIR

    names = {p.replace("/", "-") for p in PAGES}
    orphans = [p.name for p in ALLOW_DIR.glob("*.toml") if p.stem not in names]
    assert not orphans, orphans


# ------------------------------------------------------------------ the detector itself
PAGE = """# A page

The peak is 1134.1 N at {glue:text}`tooth`, and {glue:text}`m1:.1f` N with the paper's
parameters (see Fig. 2 and Tables 1–3, after Smith 1978).

```{glue:figure} fig2
:name: fig-2
:alt: 42 things

**Fig. 3.** Within 64.8 N of the paper.
```

```console
$ jawlab peaks --set tmj.stiffness=5e4
```

Inline `--n 1024` code and $F = 2 k x$ math are not prose.
"""


def test_the_detector_finds_typed_numbers_in_sentences_and_captions():
    found = [t.text for t in typed_numbers("x", PAGE)]
    assert found == ["1134.1", "64.8"]


def test_the_detector_leaves_glue_roles_code_math_labels_and_years_alone():
    text = prose(PAGE)
    for gone in ("glue", "5e4", "1024", "fig-2", "42 things", "2 k x"):
        assert gone not in text
    assert "Within 64.8 N" in text


def test_an_entry_allows_only_the_number_it_names_in_its_context(tmp_path, monkeypatch):
    import prose_numbers

    monkeypatch.setattr(prose_numbers, "ALLOW_DIR", tmp_path)
    (tmp_path / "x.toml").write_text(
        '[[allow]]\ntext = "64.8"\ncontext = "Within 64.8 N"\nwhy = "quoted"\n'
        '[[allow]]\ntext = "7"\ncontext = "seven"\nwhy = "gone"\n', "utf-8")
    bad, stale = unlisted("x", PAGE)
    assert [t.text for t in bad] == ["1134.1"]
    assert stale == [Allowed("x", "7", "seven", "gone")]
    (tmp_path / "x.toml").write_text('[[allow]]\ntext = "1"\ncontext = "a"\n', "utf-8")
    with pytest.raises(ValueError, match="why"):
        allowlist("x")
