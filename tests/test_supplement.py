"""The supplement archive, provenance and citation metadata (issue: a citable, portable
edition).  The checks of the archive `make book` wrote skip until the book is built."""

from __future__ import annotations

import json
import re
import zipfile
from pathlib import Path

import pandas as pd
import pytest
import yaml

import jawlab
from jawlab.book import provenance, supplement

ROOT = Path(__file__).resolve().parents[1]
ARCHIVE = ROOT / "_build" / supplement.archive_name()
HTML = ROOT / "_build" / "html"
needs_archive = pytest.mark.skipif(not ARCHIVE.is_file(),
                                   reason="the book is not built (run `make book`)")


def _fake_build(tmp: Path) -> tuple[Path, Path]:
    executed = tmp / "executed"
    (executed / "notebooks" / "tables").mkdir(parents=True)
    (executed / "notebooks" / "model").mkdir()
    (executed / "notebooks" / "a.ipynb").write_text("{}")
    (executed / "notebooks" / "tables" / "t.csv").write_text("x_N,name\n1.5,a\n")
    (executed / "notebooks" / "model" / "params.toml").write_text("gravity = 9.81\n")
    facts = provenance.write(tmp / "provenance.json", {"jawlab_version": "x"})
    return executed, facts


def test_the_archive_is_deterministic_and_its_manifest_catches_tampering(tmp_path):
    executed, facts = _fake_build(tmp_path)
    a = supplement.write_supplement(ROOT, executed, facts, tmp_path / "a.zip")
    b = supplement.write_supplement(ROOT, executed, facts, tmp_path / "b.zip")
    assert a.read_bytes() == b.read_bytes()
    assert supplement.verify(a) == []
    with zipfile.ZipFile(a) as zf:
        names = zf.namelist()
        files = {n: zf.read(n) for n in names}
    assert "source/Makefile" in names and "tables/columns.csv" in names
    files["tables/t.csv"] = b"x_N,name\n2.5,a\n"
    with zipfile.ZipFile(tmp_path / "bad.zip", "w") as zf:
        for name, data in files.items():
            zf.writestr(name, data)
    assert supplement.verify(tmp_path / "bad.zip") == ["tables/t.csv: checksum differs"]


def test_provenance_has_every_key(tmp_path):
    facts = provenance.collect(ROOT, build_start="a", build_end="b", chapters_seconds={"x": 1})
    assert set(facts) == set(provenance.KEYS)
    assert facts["jawlab_version"] == jawlab.__version__
    assert set(facts["packages"]) == set(provenance.PACKAGES)
    assert all(v != "not installed" for v in facts["packages"].values())
    assert re.fullmatch(r"[0-9a-f]{40}", facts["git_commit"] or "0" * 40)
    # Outside a checkout: no commit, and the dirty state is unknown rather than false.
    assert provenance.git_state(tmp_path) == (None, None)


def test_citation_file_is_cff_1_2_with_the_packages_version_and_date():
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text("utf-8"))
    assert cff["cff-version"] == "1.2.0"
    for key in ("message", "title", "authors", "version", "date-released", "references"):
        assert cff.get(key), key
    assert cff["version"] == jawlab.__version__
    assert str(cff["date-released"]) == jawlab.__release_date__
    assert re.fullmatch(r"\d{4}-\d{2}-\d{2}", str(cff["date-released"]))
    assert all("name" in a or "family-names" in a for a in cff["authors"])
    paper = cff["references"][0]
    assert paper["type"] == "article" and paper["year"] == 2004
    assert "sensitivity analysis" in paper["title"]
    for ref in cff["references"]:
        assert ref["type"] and ref["title"] and ref["authors"]


# ------------------------------------------------------------------ the built archive
@needs_archive
def test_the_built_archive_verifies_and_holds_every_part():
    assert supplement.verify(ARCHIVE) == []
    with zipfile.ZipFile(ARCHIVE) as zf:
        names = set(zf.namelist())
    for required in ("source/Makefile", "source/environment.lock", "source/jawlab/__init__.py",
                     "source/README.md", "provenance.json", "CITATION.cff", "MANIFEST.sha256",
                     "tables/columns.csv", "model/params.toml"):
        assert required in names, required
    notebooks = {n for n in names if n.startswith("notebooks/")}
    assert {f"notebooks/{p.name}" for p in (ROOT / "notebooks").glob("*.ipynb")} == notebooks
    teeth = ("I1", "I2", "C1", "P3", "P4", "M1", "M2", "M3")
    assert {f"model/jaw-{t}.xml" for t in teeth} <= names


@needs_archive
def test_every_table_in_the_archive_is_tidy(tmp_path):
    with zipfile.ZipFile(ARCHIVE) as zf:
        zf.extractall(tmp_path)
    columns = pd.read_csv(tmp_path / "tables" / "columns.csv")
    tables = sorted((tmp_path / "tables").glob("*.csv"))
    assert len(tables) > 40
    for path in tables:
        text = path.read_text("utf-8")
        assert "\u2212" not in text and "\u2060" not in text, path.name
        if path.name == "columns.csv":
            continue
        frame = pd.read_csv(path)
        documented = columns[columns.file == path.name].column.tolist()
        assert list(frame.columns) == documented, path.name


@needs_archive
def test_every_model_file_loads_in_plain_mujoco(tmp_path):
    import mujoco

    with zipfile.ZipFile(ARCHIVE) as zf:
        zf.extractall(tmp_path, members=[n for n in zf.namelist() if n.startswith("model/")])
    models = sorted((tmp_path / "model").glob("jaw-*.xml"))
    assert len(models) == 8
    for path in models:
        m = mujoco.MjModel.from_xml_path(str(path))
        assert m.nu == 8, path.name
    assert (tmp_path / "model" / "params.toml").read_text().startswith("gravity")


@needs_archive
def test_provenance_in_the_archive_has_every_key():
    with zipfile.ZipFile(ARCHIVE) as zf:
        facts = json.loads(zf.read("provenance.json"))
    assert set(facts) == set(provenance.KEYS)
    notebooks = {p.stem for p in (ROOT / "notebooks").glob("*.ipynb")}
    assert set(facts["chapters_seconds"]) == notebooks - {"provenance"}
    assert facts["build_start"] <= facts["build_end"]


@needs_archive
@pytest.mark.parametrize("page", ["book/cite.html", "book/intro.html"])
def test_the_archive_is_linked(page):
    path = HTML / page
    if not path.is_file():
        pytest.skip(f"{page} is not a page of this build")
    assert re.search(rf'href="[^"]*_downloads/[^"]*/{re.escape(ARCHIVE.name)}"',
                     path.read_text("utf-8")), page


@needs_archive
def test_the_cite_page_offers_the_citation_file_and_the_model_page_the_model():
    cite = (HTML / "book" / "cite.html").read_text("utf-8")
    assert re.search(r'href="[^"]*_downloads/[^"]*/CITATION\.cff"', cite)
    assert "source/" in cite  # no public address yet: take the source from the archive
    model = (HTML / "notebooks" / "model.html").read_text("utf-8")
    for name in ("params.toml", "jaw-M1.xml", "jaw-I1.xml"):
        assert re.search(rf'href="[^"]*_downloads/[^"]*/{re.escape(name)}"', model), name
    prov = (HTML / "notebooks" / "provenance.html").read_text("utf-8")
    assert jawlab.__version__ in prov and "make book" in prov
