"""The package's layers import one way: model -> solvers -> experiments, paper -> book -> cli.

Every import of every module is read from its source (including imports inside
functions), so a lazy import against the direction fails here as surely as one at the
top of a module.
"""

from __future__ import annotations

import ast
import functools
import subprocess
import sys
from pathlib import Path

import pytest

import jawlab

PACKAGE = Path(jawlab.__file__).parent
#: What each layer may import of jawlab besides itself.  ``jawlab`` (the version),
#: ``jawlab.errors`` (the error classes) and ``jawlab.outputs`` (output folders) are leaves
#: every layer may use.
ALLOWED = {
    "model": set(),
    "solvers": {"model"},
    "experiments": {"model", "solvers"},
    "paper": {"model"},
    "book": {"model", "paper"},
    # The reader's door (``import jawlab``'s face): the analyses in the CLI's words.
    "api": {"model", "solvers", "experiments", "paper"},
    "cli": {"model", "solvers", "experiments", "paper", "book", "api"},
    "errors": set(),
    "outputs": set(),
    "interrupts": set(),  # Ctrl-C and SIGTERM: the console script's start, workers' ends
    "__main__": {"cli"},  # the console script: signals handled, then the command line
    "data": set(),  # package data (TOML, CSV), read through importlib.resources
}
LEAVES = {"jawlab", "jawlab.errors", "jawlab.outputs", "jawlab.interrupts"}
#: The model's modules that load MuJoCo or dm_control; the book may not use them.
#: (:mod:`jawlab.model.drawing` loads MuJoCo only inside ``jaw_drawing``: the book takes
#: its result type, a drawing made by the notebook.)
HEAVY_MODEL = {"jawlab.model.mjcf", "jawlab.model.compiled"}
#: Third-party packages the book never imports (it takes results; it does not solve).
BOOK_FORBIDDEN = ("mujoco", "numba", "dask", "distributed", "dm_control")


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _imports(name: str, path: Path) -> list[str]:
    """Every module ``name`` imports (absolute names; relative imports resolved)."""
    tree = ast.parse(path.read_text("utf-8"))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            # ``from jawlab.book import tables`` imports the module jawlab.book.tables (its
            # package is already initialised by then); other names come from ``base``.
            subs = [f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in MODULES]
            found += subs
            if len(subs) < len(node.names):
                found.append(base)
    return found


MODULES = _modules()


def _layer(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "jawlab" or len(parts) == 1:
        return None
    return parts[1]


#: Imports the root package makes lazily, in its module ``__getattr__`` (PEP 562): they
#: run only when a reader first asks ``jawlab.Jaw``, long after every module is loaded, so
#: they close no cycle at import time (``test_the_face_loads_lazily`` holds them lazy).
LAZY_FACE = {"jawlab.api", "jawlab.errors"}


@functools.cache
def _graph() -> dict[str, set[str]]:
    """Read once per session (every module's source parsed): each parametrised test asks."""
    graph = {name: {m for m in _imports(name, path) if m.startswith("jawlab")}
             for name, path in MODULES.items()}
    graph["jawlab"] -= LAZY_FACE
    return graph


def test_the_face_loads_lazily():
    """The root package imports its face only inside ``__getattr__``."""
    tree = ast.parse(MODULES["jawlab"].read_text("utf-8"))
    top = [n for n in tree.body if isinstance(n, ast.Import | ast.ImportFrom)]
    assert not any(isinstance(n, ast.ImportFrom) and (n.module or "").startswith("jawlab")
                   for n in top)
    getattr_ = next(n for n in tree.body if isinstance(n, ast.FunctionDef)
                    and n.name == "__getattr__")
    lazy = {f"{n.module}.{a.name}" for n in ast.walk(getattr_) if isinstance(n, ast.ImportFrom)
            for a in n.names}
    assert lazy == LAZY_FACE


def test_every_module_is_in_a_layer():
    layers = {_layer(m) for m in MODULES} - {None}
    assert layers <= set(ALLOWED), layers - set(ALLOWED)


@pytest.mark.parametrize("module", sorted(m for m in MODULES if _layer(m)))
def test_imports_follow_the_layers(module):
    own = _layer(module)
    for imported in sorted(_graph()[module]):
        if imported in LEAVES or _layer(imported) == own:
            continue
        assert _layer(imported) in ALLOWED[own], (
            f"{module} imports {imported}: {own} may import only "
            f"{', '.join(sorted(ALLOWED[own])) or 'nothing else of jawlab'}")


@pytest.mark.parametrize("module", sorted(m for m in MODULES if _layer(m) == "book"))
def test_the_book_imports_no_solver_machinery(module):
    for imported in _imports(module, MODULES[module]):
        assert imported.split(".")[0] not in BOOK_FORBIDDEN, f"{module} imports {imported}"
        assert imported not in HEAVY_MODEL, f"{module} imports {imported}"


def test_no_import_cycles_between_modules():
    graph = {m: {i for i in deps if i in MODULES and i != m} for m, deps in _graph().items()}
    # A module's package __init__ is loaded with it; an edge into a package is an edge
    # into its __init__ only.
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                cycle = stack[stack.index(nxt):] + [nxt]
                # A package importing its own submodule in __init__ is the API, not a cycle,
                # unless the submodule imports the package back.
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node)


def test_the_layer_rule_can_fail(tmp_path):
    """The checker itself: a book module importing a solver is reported."""
    path = tmp_path / "bad.py"
    path.write_text("def f():\n    from jawlab.solvers import solve_teeth\n")
    imported = _imports("jawlab.book.bad", path)
    assert "jawlab.solvers" in imported and _layer("jawlab.solvers") not in ALLOWED["book"]


def test_importing_the_book_loads_no_solver_machinery():
    """At run time too: every book module, imported in a fresh interpreter, leaves MuJoCo,
    numba and dask unloaded."""
    book = sorted(m for m in MODULES if _layer(m) == "book" and not m.endswith("__main__"))
    code = ("import sys\n" + "".join(f"import {m}\n" for m in book)
            + f"print(sorted(m for m in sys.modules if m.split('.')[0] in {BOOK_FORBIDDEN!r}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]", out
