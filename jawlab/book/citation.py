"""``CITATION.cff`` as a build publishes it.

The committed file cannot name the project's public address before there is one; once
``repository.url`` is set in ``_config.yml``, the build writes ``repository-code`` into the
copy it stages and archives (:func:`with_repository`), so that the citation a reader takes
from the supplement points to the code.  The committed file itself is never rewritten.
"""

from __future__ import annotations

import re

#: The top-level CFF key for the address of the source code (CFF 1.2.0).
REPOSITORY_KEY = "repository-code"
_TOP_KEY = re.compile(r"^([A-Za-z][A-Za-z0-9-]*):")


def with_repository(cff_text: str, url: str) -> str:
    """``cff_text`` with ``repository-code: "<url>"`` as a top-level key (replacing one
    already there), placed after ``license:`` (or at the end of the top-level keys before
    ``references:``); unchanged when ``url`` is empty.  The rest of the file, comments and
    layout included, is kept byte for byte."""
    if not url:
        return cff_text
    if not re.match(r"^https?://\S+$", url):
        raise ValueError(f"repository.url {url!r}: not an http(s) address")
    lines = [line for line in cff_text.splitlines(keepends=True)
             if not line.startswith(f"{REPOSITORY_KEY}:")]
    entry = f'{REPOSITORY_KEY}: "{url}"\n'
    keys = [(i, m.group(1)) for i, line in enumerate(lines) if (m := _TOP_KEY.match(line))]
    after = next((i for i, k in keys if k == "license"), None)
    if after is not None:
        at = after + 1
    else:
        at = next((i for i, k in keys if k == "references"), len(lines))
    if at == len(lines) and lines and not lines[-1].endswith("\n"):
        lines[-1] += "\n"
    lines.insert(at, entry)
    return "".join(lines)
