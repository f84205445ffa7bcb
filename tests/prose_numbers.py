"""Numbers typed into the book's prose, for ``tests/test_prose_numbers.py``.

A number in a sentence or a caption either reaches it through myst-nb's ``glue`` (and so
follows the parameters of the build) or is typed.  A typed number is allowed only where it
cannot depend on the parameters, and then it is listed, with its reason, in
``tests/prose_allow/<page>.toml`` (``[[allow]]`` entries of ``text``, the number as typed;
``context``, a phrase around it that finds it on the page; ``why``).  Figure, table and
equation numbers and years are exempt without a listing.

What is read as prose: the markdown cells of ``notebooks/*.ipynb`` and the pages of
``book/*.md``, less code (fenced blocks that are not MyST directives, inline code), math,
directive options, HTML comments, link targets and MyST roles (``{glue:text}`…```,
``{cite:p}`…```, ``{doc}`…```, …).  Directive bodies (captions, admonitions) are prose.
"""

from __future__ import annotations

import json
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ALLOW_DIR = Path(__file__).resolve().parent / "prose_allow"
#: How far around a number (characters of the cleaned prose) an allowlist's context is sought.
WINDOW = 120

_FENCE = re.compile(r"^(`{3,}|~{3,})(.*)$")
_ROLE = re.compile(r"\{[\w:.-]+\}`[^`]*`")
_CODE = re.compile(r"`[^`]*`")
_MATH_BLOCK = re.compile(r"\$\$.*?\$\$", re.S)
_MATH = re.compile(r"(?<![\\$])\$[^$\n]+\$")
_COMMENT = re.compile(r"<!--.*?-->", re.S)
_LINK = re.compile(r"\]\([^)]*\)")
_URL = re.compile(r"<?https?://\S+>?")
_HTML = re.compile(r"<[^>\n]+>")
_LABEL = re.compile(r"^\s*\([\w-]+\)=\s*$", re.M)
#: "Fig. 2", "Figs 2–4", "Tables 1–3", "Table 4", "Eq. 3", "Eqs 1 and 2", "Section 2".
_NUMBERED = re.compile(
    r"\b(?:Fig(?:ure)?s?\.?|Tables?|Eqs?\.?|[Ee]quations?|Sections?|§)\s*\d+"
    r"(?:\s*(?:[–-]|,|and|or|&)\s*\d+)*")
_YEAR = re.compile(r"^(19[5-9]\d|20[0-3]\d)$")
#: A number: digits with thousands separators or a decimal point, optionally signed.
_NUMBER = re.compile(r"(?<![\w.,⁰¹²³⁴⁵⁶⁷⁸⁹])[-−]?\d+(?:[.,]\d+)*(?![\w])")
_UNIT_AFTER = re.compile(r"^\s*(?:%|N\b|mm\b|cm\b|m\b|s\b|N/m|µs|ms|GiB|MB|°)")


@dataclass(frozen=True)
class Typed:
    """A number typed into a page's prose: the page, the number, and the prose around it."""

    page: str
    text: str
    context: str

    def __str__(self) -> str:
        return f"{self.page}: {self.text!r} in ...{self.context}..."


def pages() -> dict[str, str]:
    """Page name (``notebooks/NAME`` or ``book/NAME``) -> its markdown."""
    out = {}
    for path in sorted((ROOT / "notebooks").glob("*.ipynb")):
        nb = json.loads(path.read_text("utf-8"))
        out[f"notebooks/{path.stem}"] = "\n\n".join(
            "".join(c["source"]) if isinstance(c["source"], list) else c["source"]
            for c in nb["cells"] if c["cell_type"] == "markdown")
    for path in sorted((ROOT / "book").glob("*.md")):
        out[f"book/{path.stem}"] = path.read_text("utf-8")
    return out


def prose(markdown: str) -> str:
    """The prose of a MyST page, everything that is not prose removed (see the module doc)."""
    lines, fence, keep = [], None, True
    for line in markdown.splitlines():
        m = _FENCE.match(line.strip())
        if fence is None and m:
            fence = m.group(1)[0] * 3
            info = m.group(2).strip()
            # A MyST directive's body is prose; a literal block (code, console, toml) is not.
            keep = info.startswith("{") and not info.startswith(("{code", "{glue}"))
            continue
        if fence is not None and line.strip().startswith(fence) and line.strip(fence[0]) == "":
            fence = None
            continue
        if fence is not None and (not keep or re.match(r"^\s*:[\w-]+:", line)):
            continue  # literal code, or a directive option (:name:, :alt:, :doc:)
        lines.append(line)
    text = "\n".join(lines)
    for pattern in (_COMMENT, _MATH_BLOCK, _ROLE, _CODE, _MATH, _LINK, _URL, _HTML, _LABEL):
        text = pattern.sub(" ", text)
    text = _NUMBERED.sub(" ", text)
    return " ".join(text.split())


def typed_numbers(page: str, markdown: str) -> list[Typed]:
    """Every number typed into the page's prose that is not exempt (figure numbers, years)."""
    text = prose(markdown)
    out = []
    for m in _NUMBER.finditer(text):
        number = m.group(0)
        if _YEAR.match(number) and not _UNIT_AFTER.match(text[m.end():]):
            continue
        lo, hi = max(0, m.start() - WINDOW), min(len(text), m.end() + WINDOW)
        out.append(Typed(page, number, text[lo:hi]))
    return out


@dataclass(frozen=True)
class Allowed:
    page: str
    text: str
    context: str
    why: str


def allowlist(page: str) -> list[Allowed]:
    """The page's listed typed numbers (``tests/prose_allow/<page name>.toml``, the page
    name's slash as a dash: ``notebooks-peaks.toml``)."""
    path = ALLOW_DIR / f"{page.replace('/', '-')}.toml"
    if not path.is_file():
        return []
    doc = tomllib.loads(path.read_text("utf-8"))
    out = []
    for entry in doc.get("allow", []):
        missing = {"text", "context", "why"} - set(entry)
        if missing or not str(entry.get("why", "")).strip():
            raise ValueError(f"{path}: an entry lacks {', '.join(sorted(missing)) or 'a why'}")
        out.append(Allowed(page, str(entry["text"]), " ".join(str(entry["context"]).split()),
                           str(entry["why"])))
    return out


def unlisted(page: str, markdown: str) -> tuple[list[Typed], list[Allowed]]:
    """(typed numbers no entry allows, entries that allow nothing on the page)."""
    allowed = allowlist(page)
    used: set[Allowed] = set()
    bad = []
    for typed in typed_numbers(page, markdown):
        hit = next((a for a in allowed if a.text == typed.text and a.context in typed.context),
                   None)
        if hit is None:
            bad.append(typed)
        else:
            used.add(hit)
    return bad, [a for a in allowed if a not in used]
