"""Citing the edition (issue 17, item 8): the licence the metadata declares exists, and a
build with a public address set writes it into the citation it stages and archives."""

from __future__ import annotations

import re
import shutil
import zipfile
from pathlib import Path

import pytest
import yaml

from jawlab.book import provenance, sources, supplement
from jawlab.book.citation import REPOSITORY_KEY, with_repository

ROOT = Path(__file__).resolve().parents[1]
URL = "https://example.org/jawlab/jawlab"


def test_the_licence_the_metadata_declares_is_there():
    text = (ROOT / "LICENSE").read_text("utf-8")
    assert text.startswith("MIT License")
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text("utf-8"))
    assert cff["license"] == "MIT"
    assert 'license = { text = "MIT" }' in (ROOT / "pyproject.toml").read_text("utf-8")
    holder = cff["authors"][0]["name"]
    year = str(cff["date-released"])[:4]
    assert re.search(rf"Copyright \(c\) {year} {re.escape(holder)}", text)


def test_the_committed_citation_names_no_address_until_there_is_one():
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text("utf-8"))
    assert REPOSITORY_KEY not in cff or provenance.repository_url(ROOT)


def test_with_repository_adds_one_key_and_keeps_the_rest():
    text = (ROOT / "CITATION.cff").read_text("utf-8")
    out = with_repository(text, URL)
    doc, before = yaml.safe_load(out), yaml.safe_load(text)
    assert doc[REPOSITORY_KEY] == URL
    assert {k: v for k, v in doc.items() if k != REPOSITORY_KEY} == before
    assert with_repository(out, URL) == out  # once, however often it is applied
    assert with_repository(text, "") == text
    other = yaml.safe_load(with_repository(out, URL + "2"))
    assert other[REPOSITORY_KEY] == URL + "2"
    with pytest.raises(ValueError):
        with_repository(text, "not a url")


def test_a_build_with_an_address_stages_and_archives_a_citation_naming_it(tmp_path):
    root = tmp_path / "root"
    root.mkdir()
    config = yaml.safe_load((ROOT / "_config.yml").read_text("utf-8"))
    config["repository"]["url"] = URL
    (root / "_config.yml").write_text(yaml.safe_dump(config), "utf-8")
    staging = tmp_path / "executed"
    (staging / "notebooks" / "tables").mkdir(parents=True)
    for name in ("_config.yml", "CITATION.cff"):
        shutil.copy2(ROOT / name, staging / name)
    sources.stage_repository(root, staging)
    staged = yaml.safe_load((staging / "CITATION.cff").read_text("utf-8"))
    assert staged[REPOSITORY_KEY] == URL
    assert REPOSITORY_KEY not in yaml.safe_load((ROOT / "CITATION.cff").read_text("utf-8"))
    facts = provenance.write(tmp_path / "provenance.json", {"jawlab_version": "x"})
    archive = supplement.write_supplement(ROOT, staging, facts, tmp_path / "s.zip")
    with zipfile.ZipFile(archive) as zf:
        archived = yaml.safe_load(zf.read("CITATION.cff"))
    assert archived[REPOSITORY_KEY] == URL


def test_a_build_without_an_address_archives_the_committed_citation(tmp_path):
    root = tmp_path / "root"
    root.mkdir()
    shutil.copy2(ROOT / "_config.yml", root / "_config.yml")
    staging = tmp_path / "executed"
    (staging / "notebooks").mkdir(parents=True)
    shutil.copy2(ROOT / "CITATION.cff", staging / "CITATION.cff")
    sources.stage_repository(root, staging)
    assert (staging / "CITATION.cff").read_bytes() == (ROOT / "CITATION.cff").read_bytes()
