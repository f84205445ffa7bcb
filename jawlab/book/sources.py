"""The book's sources in a checkout, and the staged copies a build or a rerun makes.

A checkout holds ``_toc.yml``, ``_config.yml``, ``references.bib``, ``CITATION.cff``,
``book/`` (the markdown pages), ``_static/`` and ``notebooks/`` (the chapters).  A build
(:mod:`jawlab.book.build`) and a rerun (:mod:`jawlab.book.notebook_rerun`) copy them
into a staging folder and adapt the copies there; the sources are never written to.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

from jawlab.book import rerun as edition
from jawlab.errors import UsageError

NOTEBOOK_DIR = "notebooks"
BOOK_FILES = ("_config.yml", "_toc.yml", "references.bib", "CITATION.cff")
BOOK_DIRS = ("book", "_static")
REFERENCES_PAGE = "book/references"  # the page holding the bibliography
#: The page reporting how the book was built: it runs last, once the others' times are known.
PROVENANCE_PAGE = "provenance"
#: Written in the book's sources where the supplement archive is linked; the staged copies
#: name the archive of this version (jawlab.book.supplement.archive_name).
SUPPLEMENT_MARKER = "jawlab-VERSION-supplement.zip"


def project_root(start: Path | None = None) -> Path:
    """The source tree holding ``_toc.yml`` and ``notebooks/``: the current directory or
    one of its parents, else the checkout jawlab is installed from (editable install)."""
    candidates = []
    here = (start or Path.cwd()).resolve()
    candidates += [here, *here.parents]
    candidates.append(Path(__file__).resolve().parents[2])
    for c in candidates:
        if (c / "_toc.yml").is_file() and (c / NOTEBOOK_DIR).is_dir():
            return c
    raise UsageError(
        "cannot find the book's sources (_toc.yml and notebooks/); run from a jawlab checkout"
    )


def notebook_names(root: Path) -> list[str]:
    """Names of the book's notebooks (``notebooks/NAME.ipynb``)."""
    return sorted(p.stem for p in (root / NOTEBOOK_DIR).glob("*.ipynb"))



# ------------------------------------------------------------------ staged copies
def copy_sources(root: Path, staging: Path) -> None:
    staging.mkdir(parents=True, exist_ok=True)
    for name in BOOK_FILES:
        shutil.copy2(root / name, staging / name)
    for name in BOOK_DIRS:
        shutil.copytree(root / name, staging / name, dirs_exist_ok=True)
    stage_repository(root, staging)


def stage_repository(root: Path, staging: Path) -> None:
    """With a public address set (``repository.url`` in ``_config.yml``), the staged
    configuration shows the repository button; without one, none."""
    import yaml

    from jawlab.book.provenance import repository_url

    url = repository_url(root)
    if not url:
        return
    from jawlab.book.citation import with_repository  # the archived citation names it too

    cff = staging / "CITATION.cff"
    cff.write_text(with_repository(cff.read_text("utf-8"), url), "utf-8")
    config = yaml.safe_load((staging / "_config.yml").read_text("utf-8"))
    config.setdefault("html", {})["use_repository_button"] = True
    theme = config.setdefault("sphinx", {}).setdefault("config", {}).setdefault(
        "html_theme_options", {})
    theme["use_repository_button"] = True
    theme["repository_url"] = url
    config.setdefault("parse", {}).setdefault("myst_substitutions", {})["get_the_code"] = (
        f"The project's public repository is <{url}>; the supplement archive holds the same "
        "source as committed.")
    (staging / "_config.yml").write_text(yaml.safe_dump(config, sort_keys=False), "utf-8")


def stage_supplement(staging: Path, archive: Path) -> None:
    """Put the archive where the staged pages link it, under its versioned name."""
    shutil.copy2(archive, staging / "book" / archive.name)
    for page in (staging / "book").glob("*.md"):
        text = page.read_text("utf-8")
        if SUPPLEMENT_MARKER in text:
            page.write_text(text.replace(SUPPLEMENT_MARKER, archive.name), "utf-8")


# ------------------------------------------------------------------ pages
def _toc_pages(toc: Path) -> list[str]:
    """Every page of a ``_toc.yml`` (paths from the book's root, no suffix)."""
    import yaml

    found: list[str] = []

    def walk(node: Any) -> None:
        if isinstance(node, dict):
            for key in ("root", "file"):
                if isinstance(node.get(key), str):
                    found.append(str(Path(node[key]).with_suffix("")))
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for value in node:
                walk(value)

    walk(yaml.safe_load(toc.read_text("utf-8")))
    return found


def page_titles(root: Path) -> dict[str, str]:
    """Each page of the book by its path (``notebooks/peaks``, ``book/rerun``): its title."""
    out = {}
    for page in _toc_pages(root / "_toc.yml"):
        for suffix in (".md", ".ipynb"):
            source = root / f"{page}{suffix}"
            if source.is_file():
                title = edition.page_title(source)
                if title:
                    out[page] = title
    return out

