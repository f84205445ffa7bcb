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
#: The default ``solver`` of every notebook is MuJoCo static, except these: the joint
#: chapter solves each pattern under four contact sets at every tooth and for every row of
#: Table 4, which MuJoCo would take minutes over; the kernel agrees with it to 0.01 N.
SOLVER_DEFAULTS = {"joints": "kernel"}
#: Notebooks that take any ``tmj.model``: the joint chapter sets it itself, model by model,
#: and the others say what a one-sided joint leaves out (the patterns without an
#: equilibrium; the peaks chapter also the condyles it leaves free).  The rest's prose was
#: written for the spring, and some of their analyses need every pattern's equilibrium.
JOINT_MODEL_NOTEBOOKS = ("contributions", "joints", "model", "peaks", "sensitivity")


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


# ------------------------------------------------------------------ declarations
@dataclass(frozen=True)
class Declaration:
    """What a notebook parameter takes: ``kind`` (``int``, ``float``, ``str``, ``bool`` or
    ``list`` of ``item``), inclusive bounds ``low``/``high`` (``low_open``: ``low``
    excluded), ``choices``, ``power_of_two``, ``optional`` (``None`` allowed), and ``rule``:
    the words of the one-line error (``-p NAME VALUE: give RULE``)."""

    kind: type
    rule: str
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    choices: tuple[str, ...] | None = None
    item: type | None = None
    power_of_two: bool = False
    optional: bool = False


def _sizes(low: int, high: int, what: str) -> Declaration:
    return Declaration(int, f"{what}, a power of two from {low} to {high}", low=low, high=high,
                       power_of_two=True)


_SEED = Declaration(int, "a seed, an integer from 0 to 2**32 - 1", low=0, high=2**32 - 1)
_FRACTION = "in (0, 1]"
#: Every parameter of every notebook (the ``parameters`` cell of ``notebooks/*.ipynb``),
#: declared once: a test holds each notebook's cell to it.  The sample sizes' upper bounds
#: keep one notebook run within about the command line's cap on equilibria (2**30,
#: ``jawlab.cli.MAX_EQUILIBRIA``) at the eight teeth; larger runs belong to
#: ``jawlab sensitivity ... --allow-large``.
PARAMETERS: dict[str, Declaration] = {
    # The model's inputs and where it runs: in every notebook.
    "params_file": Declaration(str, "a TOML parameter file", optional=True),
    "overrides": Declaration(list, "KEY=VALUE overrides, comma-separated or one per -p, "
                             "as given to --set", item=str),
    "tooth": Declaration(str, "a tooth of the parameter set, e.g. M1"),
    "solver": Declaration(str, "one of the registered solvers"),  # names: check_values
    "workers": Declaration(int, "a positive integer or None", low=1, optional=True),
    "scheduler": Declaration(str, "a dask scheduler address or None", optional=True),
    # global
    "morris_r": Declaration(int, "Morris trajectories, an integer from 2 to 1000", low=2,
                            high=1000),
    "sobol_n": _sizes(4, 65536, "Sobol' N"),
    "sobol_s2_n": _sizes(4, 16384, "Sobol' N of the second-order run"),
    "rule_n_start": _sizes(4, 32768, "the rule's first N"),
    "rule_n_max": _sizes(4, 32768, "the rule's largest N"),
    "seed": _SEED,
    # recruitment
    "fractions": Declaration(list, f"fractions {_FRACTION}, comma-separated, e.g. "
                             "0.25,0.5,0.75", item=float, low=0, high=1, low_open=True),
    "oat_fraction": Declaration(float, f"one fraction {_FRACTION}, e.g. 0.5", low=0, high=1,
                                low_open=True),
    "criterion": Declaration(str, "sumsq or minmax", choices=("sumsq", "minmax")),
    "bite": Declaration(str, "free_shear or straight", choices=("free_shear", "straight")),
    # validation
    "kernel_sets": _sizes(2, 4096, "parameter sets"),
    "kernel_dynamic_sets": Declaration(
        int, "how many of kernel_sets the dynamic solver solves, an integer from 1 to "
        "kernel_sets", low=1),
    "kernel_seed": _SEED,
}


def declaration(name: str) -> Declaration:
    try:
        return PARAMETERS[name]
    except KeyError:
        raise BookError(f"notebook parameter {name} has no declaration in "
                        "jawlab.book.notebook_params.PARAMETERS") from None


def describe(name: str) -> str:
    """The declaration in a few words (``jawlab notebook NAME --list-parameters``)."""
    d = declaration(name)
    return d.rule


def split_items(text: str) -> list[str]:
    """``text`` split at the commas outside brackets and quotes (an override's value may
    be a TOML array: ``muscles.masseter.origin=[6,0.3,4.4]``)."""
    items, depth, quote, part = [], 0, "", []
    for ch in text:
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{(":
            depth += 1
        elif ch in "]})":
            depth -= 1
        elif ch == "," and depth <= 0:
            items.append("".join(part).strip())
            part = []
            continue
        part.append(ch)
    items.append("".join(part).strip())
    return [i for i in items if i]


def _bad(name: str, text: str, d: Declaration) -> UsageError:
    return UsageError(f"-p {name} {text}: give {d.rule}")


def _number(name: str, text: str, kind: type, d: Declaration) -> float | int:
    import math

    try:
        value = int(text) if kind is int else float(text)
    except ValueError:
        raise _bad(name, text, d) from None
    if kind is float and not math.isfinite(value):
        raise _bad(name, text, d)
    return value


def check_value(name: str, value: Any, text: str | None = None) -> None:
    """Raise :class:`UsageError` (``-p NAME VALUE: give RULE``) unless ``value`` is what
    the declaration of ``name`` takes."""
    d = declaration(name)
    shown = text if text is not None else (
        ",".join(map(str, value)) if isinstance(value, list) else str(value))
    if value is None:
        if not d.optional:
            raise _bad(name, shown, d)
        return
    items = value if d.kind is list else [value]
    kind = d.item if d.kind is list else d.kind
    if d.kind is list and (not isinstance(value, list) or (d.item is float and not value)):
        raise _bad(name, shown, d)
    for v in items:
        if kind is float and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        if not isinstance(v, kind) or (kind is int and isinstance(v, bool)):
            raise _bad(name, shown, d)
        if d.choices is not None and v not in d.choices:
            raise _bad(name, shown, d)
        if kind in (int, float):
            if d.low is not None and (v < d.low or (d.low_open and v == d.low)):
                raise _bad(name, shown, d)
            if d.high is not None and v > d.high:
                raise _bad(name, shown, d)
            if d.power_of_two and (v < 1 or int(v) & (int(v) - 1)):
                raise _bad(name, shown, d)


def coerce_value(param: Parameter, text: str) -> Any:
    """A ``-p KEY VALUE`` string as its declared type (a list: comma-separated items),
    checked against the declaration; ``None`` (or ``none``) where it is allowed."""
    d = declaration(param.name)
    if d.optional and text.strip() in ("None", "none"):
        return None
    if d.kind is bool:
        if text.lower() in {"true", "1", "yes"}:
            return True
        if text.lower() in {"false", "0", "no"}:
            return False
        raise _bad(param.name, text, d)
    if d.kind is list:
        items = split_items(text)
        value: Any = items
        if d.item in (int, float):
            try:
                value = [_number(param.name, item, d.item, d) for item in items]
            except UsageError:
                raise _bad(param.name, text, d) from None
    elif d.kind in (int, float):
        value = _number(param.name, text, d.kind, d)
    else:
        value = text
    check_value(param.name, value, text)
    return value


def collect_parameters(
    declared: Mapping[str, Parameter],
    pairs: Sequence[Sequence[str]] = (),
    *,
    params_file: str | None = None,
    sets: Sequence[str] = (),
) -> dict[str, Any]:
    """Parameter values from ``-p KEY VALUE`` pairs, ``--params`` and ``--set``, each
    checked against its declaration (:data:`PARAMETERS`).

    A list parameter takes comma-separated items; given more than once, the items add up
    (the default is replaced, never extended).  Only parameters given are returned
    (papermill injects exactly those).  Unknown names are usage errors.
    """
    values: dict[str, Any] = {}
    for key, text in pairs:
        if key not in declared:
            known = ", ".join(declared)
            raise UsageError(f"-p {key}: unknown parameter (known: {known})")
        value = coerce_value(declared[key], text)
        if isinstance(value, list) and isinstance(values.get(key), list):
            values[key] = [*values[key], *value]
        else:
            values[key] = value
    if params_file is not None:
        values["params_file"] = params_file
    if sets:
        values["overrides"] = [*values.get("overrides", declared["overrides"].default), *sets]
    if values.get("params_file") is not None:
        # The kernel runs in the output folder: make a relative path absolute here.
        values["params_file"] = str(Path(values["params_file"]).expanduser().resolve())
    return values


def check_values(values: Mapping[str, Any], defaults: Mapping[str, Parameter],
                 solvers: Sequence[str], notebook: str | None = None) -> None:
    """Reject, before any kernel starts, values that jawlab itself would reject;
    ``solvers``: the registered solvers' names (the command line passes them);
    ``notebook``: its name (a joint model other than the spring is refused except by
    :data:`JOINT_MODEL_NOTEBOOKS`)."""
    from jawlab.model.params import check_joint_model, load_params

    def value(name: str) -> Any:
        return values[name] if name in values else defaults[name].default

    for name, given in values.items():
        check_value(name, given)
    # Bounds that one parameter sets another (only where the notebook has both).
    for low, high in (("rule_n_start", "rule_n_max"), ("kernel_dynamic_sets", "kernel_sets")):
        if low in defaults and high in defaults and value(low) > value(high):
            shown = low if low in values else high
            raise UsageError(f"-p {shown} {value(shown)}: {low} ({value(low)}) must be at most "
                             f"{high} ({value(high)})")
    params = load_params(value("params_file"), value("overrides"))  # ParameterError -> exit 2
    if value("tooth") not in params.teeth:  # exit 2 before any kernel starts
        tooth = value("tooth")  # quoted where spaces or nothing would hide it
        shown = tooth if isinstance(tooth, str) and tooth and tooth == tooth.strip() else repr(tooth)
        raise UsageError(f"-p tooth {shown}: unknown tooth (known: {', '.join(params.teeth)})")
    if notebook not in JOINT_MODEL_NOTEBOOKS:
        from jawlab.book.prose import and_list

        check_joint_model(params, f"the book's notebooks but {and_list(JOINT_MODEL_NOTEBOOKS)}")
    if value("solver") not in solvers:
        raise UsageError(f"-p solver: {value('solver')!r} is not one of {', '.join(solvers)}")
    workers = value("workers")
    if workers is not None and (not isinstance(workers, int) or isinstance(workers, bool)
                                or workers < 1):
        raise UsageError(f"-p workers: expected a positive integer or None, got {workers!r}")

