"""The notebooks' parameters: what each notebook's ``parameters`` cell declares, and the
values ``jawlab notebook -p KEY VALUE``, ``--params`` and ``--set`` give them, checked
before any kernel starts (bad input is a :class:`UsageError`, exit 2 with one line).
"""

from __future__ import annotations

import ast
import io
import tokenize
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from jawlab.errors import BookError, UsageError

#: Every notebook's parameters cell defines at least these (papermill's ``parameters`` tag).
COMMON_PARAMETERS = ("params_file", "overrides", "tooth", "solver", "workers", "scheduler")


@dataclass(frozen=True)
class Parameter:
    name: str
    default: Any
    help: str


def notebook_parameters(path: Path) -> dict[str, Parameter]:
    """The assignments of the notebook's cell tagged ``parameters``, with their literal
    defaults and the trailing comment of each line as help."""
    import nbformat

    nb = nbformat.read(path, as_version=4)
    cell = next((c for c in nb.cells if c.cell_type == "code"
                 and "parameters" in c.get("metadata", {}).get("tags", [])), None)
    if cell is None:
        raise BookError(f"{path}: no cell tagged 'parameters'")
    source = cell.source
    comments = {}
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT:
            comments[tok.start[0]] = tok.string.lstrip("#").strip()
    out = {}
    for node in ast.parse(source).body:
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(
                node.targets[0], ast.Name):
            name = node.targets[0].id
            try:
                default = ast.literal_eval(node.value)
            except ValueError as exc:
                raise BookError(f"{path}: parameter {name} is not a literal") from exc
            out[name] = Parameter(name, default, comments.get(node.lineno, ""))
    return out


# ------------------------------------------------------------------ parameters
def coerce_value(param: Parameter, text: str) -> Any:
    """A ``-p KEY VALUE`` string as the type of the parameter's default.

    Lists take one item per ``-p`` (so ``-p overrides tmj.stiffness=5e4`` may be repeated);
    a default of ``None`` takes a Python literal if the text is one, else the text.
    """
    default = param.default
    if isinstance(default, bool):
        if text.lower() in {"true", "1", "yes"}:
            return True
        if text.lower() in {"false", "0", "no"}:
            return False
        raise UsageError(f"-p {param.name}: expected true or false, got {text!r}")
    if isinstance(default, int | float):
        try:
            return type(default)(text) if isinstance(default, float) else int(text)
        except ValueError:
            raise UsageError(
                f"-p {param.name}: expected {type(default).__name__}, got {text!r}") from None
    if isinstance(default, str):
        return text
    if text == "None":
        return None
    try:
        value = ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text
    return value if isinstance(value, int | float | bool | str) else text


def collect_parameters(
    declared: Mapping[str, Parameter],
    pairs: Sequence[Sequence[str]] = (),
    *,
    params_file: str | None = None,
    sets: Sequence[str] = (),
) -> dict[str, Any]:
    """Parameter values from ``-p KEY VALUE`` pairs, ``--params`` and ``--set``.

    Only parameters that differ from the notebook's defaults are returned (papermill
    injects exactly those).  Unknown names are usage errors.
    """
    values: dict[str, Any] = {}
    for key, text in pairs:
        if key not in declared:
            known = ", ".join(declared)
            raise UsageError(f"-p {key}: unknown parameter (known: {known})")
        param = declared[key]
        if isinstance(param.default, list):
            values.setdefault(key, list(param.default)).append(text)
        else:
            values[key] = coerce_value(param, text)
    if params_file is not None:
        values["params_file"] = params_file
    if sets:
        values["overrides"] = [*values.get("overrides", declared["overrides"].default), *sets]
    if values.get("params_file") is not None:
        # The kernel runs in the output folder: make a relative path absolute here.
        values["params_file"] = str(Path(values["params_file"]).expanduser().resolve())
    return values


def check_values(values: Mapping[str, Any], defaults: Mapping[str, Parameter],
                 solvers: Sequence[str]) -> None:
    """Reject, before any kernel starts, values that jawlab itself would reject;
    ``solvers``: the registered solvers' names (the command line passes them)."""
    from jawlab.model.params import load_params

    def value(name: str) -> Any:
        return values[name] if name in values else defaults[name].default

    params = load_params(value("params_file"), value("overrides"))  # ParameterError -> exit 2
    params.tooth(value("tooth"))
    if value("solver") not in solvers:
        raise UsageError(f"-p solver: {value('solver')!r} is not one of {', '.join(solvers)}")
    workers = value("workers")
    if workers is not None and (not isinstance(workers, int) or isinstance(workers, bool)
                                or workers < 1):
        raise UsageError(f"-p workers: expected a positive integer or None, got {workers!r}")

