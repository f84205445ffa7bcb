"""How this edition was built: the facts ``provenance.json`` records and the book's
provenance page shows.

Collected without importing any of the packages it names (versions come from their
installed metadata), so it can run anywhere the book's build runs.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
from collections.abc import Mapping
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import Any

#: The packages whose versions decide the numbers (and the pages), by distribution name.
PACKAGES = ("mujoco", "dm-control", "numpy", "scipy", "pandas", "statsmodels", "SALib",
            "numba", "dask", "distributed", "papermill", "jupyter-book", "matplotlib")
#: Every key of ``provenance.json``.
KEYS = ("jawlab_version", "git_commit", "git_dirty", "build_start", "build_end", "python",
        "platform", "cpu_model", "cores", "packages", "chapters_seconds", "repository_url",
        "rebuild_command")
#: Only in a rerun's ``provenance.json``: what it changed (:func:`jawlab.book.rerun.inputs_record`).
RERUN_KEY = "rerun"
REBUILD_COMMAND = "make book"
#: Set by the build for the provenance notebook: the path of the provenance file.
PROVENANCE_ENV = "JAWLAB_PROVENANCE"


def now() -> str:
    """The time now, UTC, ISO 8601 to the second."""
    return datetime.now(UTC).replace(microsecond=0).isoformat()


def _git(root: Path, *args: str) -> str | None:
    try:
        proc = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True,
                              timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return proc.stdout.strip() if proc.returncode == 0 else None


def git_state(root: Path) -> tuple[str | None, bool | None]:
    """(commit, whether tracked files differ from it), or (None, None) outside a checkout
    (e.g. the supplement's ``source/``)."""
    commit = _git(root, "rev-parse", "HEAD")
    if commit is None:
        return None, None
    status = _git(root, "status", "--porcelain", "--untracked-files=no")
    return commit, bool(status)


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def package_versions(names=PACKAGES) -> dict[str, str]:
    out = {}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def repository_url(root: Path) -> str:
    """The project's public address: ``repository.url`` in ``_config.yml`` (empty until
    the project is published)."""
    import yaml

    try:
        config = yaml.safe_load((root / "_config.yml").read_text("utf-8")) or {}
    except OSError:
        return ""
    return str((config.get("repository") or {}).get("url") or "")


def collect(root: Path, *, build_start: str, build_end: str,
            chapters_seconds: Mapping[str, float],
            rerun: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Every key of :data:`KEYS`, for a build of the book in ``root``; for a rerun
    (``rerun``: its record of inputs), :data:`RERUN_KEY` too."""
    from jawlab import __version__

    commit, dirty = git_state(root)
    facts = {
        "jawlab_version": __version__, "git_commit": commit, "git_dirty": dirty,
        "build_start": build_start, "build_end": build_end,
        "python": platform.python_version(), "platform": platform.platform(),
        "cpu_model": cpu_model(), "cores": cores(), "packages": package_versions(),
        "chapters_seconds": {k: round(float(v), 2) for k, v in chapters_seconds.items()},
        "repository_url": repository_url(root), "rebuild_command": REBUILD_COMMAND,
    }
    if rerun is not None:
        facts[RERUN_KEY] = dict(rerun)
    return facts


def write(path: Path, facts: Mapping[str, Any]) -> Path:
    path.write_text(json.dumps(facts, indent=1, sort_keys=False) + "\n", "utf-8")
    return path


def read(path: str | Path | None = None) -> dict[str, Any] | None:
    """The provenance file the build wrote (``$JAWLAB_PROVENANCE``), or None in a rerun."""
    path = path or os.environ.get(PROVENANCE_ENV)
    if not path or not Path(path).is_file():
        return None
    return json.loads(Path(path).read_text("utf-8"))

