"""The supplement archive: everything a reader needs to cite, check and rebuild this
edition, in one zip that ``make book`` writes to ``_build/jawlab-<version>-supplement.zip``.

============================  ===========================================================
``source/``                   the project as committed (``git archive HEAD``): it rebuilds
                              with the README's two commands
``notebooks/``                every executed notebook of this build
``tables/``                   every table of the book as a tidy CSV (numbers as numbers, at
                              full precision; units in the column names), and
                              ``columns.csv``: each table's columns with the header the
                              page shows
``model/``                    the MJCF of the jaw with the food at each tooth (loads in
                              plain MuJoCo) and ``params.toml``, the parameters used
``provenance.json``           what built it (:mod:`jawlab.book.provenance`)
``CITATION.cff``              how to cite it
``MANIFEST.sha256``           every other file with its SHA-256 (``sha256sum -c`` reads it)
============================  ===========================================================

The zip is deterministic for given contents: members in sorted order, one fixed time stamp.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import subprocess
import tarfile
import zipfile
from collections.abc import Iterator
from pathlib import Path

from jawlab import __version__
from jawlab.book.pages import COLUMNS_SUFFIX, TABLE_DIR

#: Folders of a working tree that are not the project (used outside a git checkout).
NOT_SOURCE = {".git", ".venv", "_build", "out", ".jawlab-cache", "results", "__pycache__",
              ".pytest_cache", ".ruff_cache", "build", "dist"}
MANIFEST = "MANIFEST.sha256"
MODEL_DIR = "model"  # written next to the model notebook (jawlab.model.mjcf.write_model_files)
_STAMP = (2004, 1, 1, 0, 0, 0)  # the paper's year: a fixed time stamp for every member


def archive_name(version: str = __version__, *, rerun: str | None = None) -> str:
    """``jawlab-<version>-supplement.zip``; a rerun's (``rerun``: the SHA-256 of its inputs,
    :func:`jawlab.book.rerun.record_hash`) is ``jawlab-<version>-rerun-<8 hex>-supplement.zip``."""
    if rerun:
        return f"jawlab-{version}-rerun-{rerun[:8]}-supplement.zip"
    return f"jawlab-{version}-supplement.zip"


def source_files(root: Path) -> Iterator[tuple[str, bytes]]:
    """(path, bytes) of the project as committed: ``git archive HEAD`` in a checkout; in a
    tree that is not one (a rebuild from the archive's ``source/``), every file but the
    build outputs."""
    try:
        proc = subprocess.run(["git", "-C", str(root), "archive", "--format=tar", "HEAD"],
                              capture_output=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired):
        proc = None
    if proc is not None and proc.returncode == 0:
        with tarfile.open(fileobj=io.BytesIO(proc.stdout)) as tar:
            for member in tar.getmembers():
                if member.isfile():
                    yield member.name, tar.extractfile(member).read()
        return
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = sorted(d for d in dirnames
                             if d not in NOT_SOURCE and not d.endswith(".egg-info"))
        for name in sorted(filenames):
            path = Path(dirpath) / name
            yield path.relative_to(root).as_posix(), path.read_bytes()


def _tables(tables: Path) -> Iterator[tuple[str, bytes]]:
    """Every CSV table, and ``columns.csv`` gathered from their column notes."""
    rows = []
    for path in sorted(tables.glob("*.csv")):
        yield path.name, path.read_bytes()
        note = path.with_name(path.name + COLUMNS_SUFFIX)
        for col in (json.loads(note.read_text("utf-8")) if note.is_file() else []):
            rows.append((path.name, col["column"], col["dtype"], col["label"]))
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(["file", "column", "dtype", "label"])
    writer.writerows(rows)
    yield "columns.csv", text.getvalue().encode()


def members(root: Path, executed: Path, provenance: Path) -> dict[str, bytes]:
    """Every file of the archive but the manifest, by its path in the archive.

    ``executed``: the staged book of this build (``_build/executed``): its ``notebooks/``
    hold the executed notebooks, their ``tables/`` and ``model/``."""
    out: dict[str, bytes] = {}
    for name, data in source_files(root):
        out[f"source/{name}"] = data
    notebooks = executed / "notebooks"
    for path in sorted(notebooks.glob("*.ipynb")):
        out[f"notebooks/{path.name}"] = path.read_bytes()
    for name, data in _tables(notebooks / TABLE_DIR):
        out[f"tables/{name}"] = data
    for path in sorted((notebooks / MODEL_DIR).glob("*")):
        if path.is_file():
            out[f"model/{path.name}"] = path.read_bytes()
    out["provenance.json"] = provenance.read_bytes()
    out["CITATION.cff"] = (root / "CITATION.cff").read_bytes()
    return out


def manifest(files: dict[str, bytes]) -> bytes:
    return "".join(f"{hashlib.sha256(data).hexdigest()}  {name}\n"
                   for name, data in sorted(files.items())).encode()


def write_supplement(root: Path, executed: Path, provenance: Path, target: Path) -> Path:
    """Write the archive to ``target`` (atomically: a partial zip is never left there)."""
    files = members(root, executed, provenance)
    files[MANIFEST] = manifest(files)
    tmp = target.with_name(target.name + ".tmp")
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name in sorted(files):
            info = zipfile.ZipInfo(name, date_time=_STAMP)
            info.external_attr = 0o644 << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, files[name])
    os.replace(tmp, target)
    return target


def verify(archive: Path) -> list[str]:
    """Problems with an archive's manifest (empty if every file is listed and matches)."""
    problems = []
    with zipfile.ZipFile(archive) as zf:
        names = set(zf.namelist())
        listed = {}
        for line in zf.read(MANIFEST).decode().splitlines():
            digest, name = line.split("  ", 1)
            listed[name] = digest
        for name in sorted(names - {MANIFEST} - set(listed)):
            problems.append(f"{name}: not in the manifest")
        for name, digest in sorted(listed.items()):
            if name not in names:
                problems.append(f"{name}: listed but missing")
            elif hashlib.sha256(zf.read(name)).hexdigest() != digest:
                problems.append(f"{name}: checksum differs")
    return problems
