"""The uncertain inputs, declared once.

Every sensitivity analysis - the paper's one-at-a-time design, the Morris and Sobol'
problems, the book's input tables and the command line's ``--parameters`` and
``--inputs`` - is derived from :data:`KINDS` and a ranges file
(``jawlab/data/sensitivity_ranges.toml``, or the user's own: ``--ranges FILE``).

An input *kind* (landmark, spring stiffness, muscle strength) turns each entry of its
section of the ranges file into a :class:`Group` - one row of the paper's Table 4 -
made of scalar :class:`Factor` s, the inputs of the global analyses:

* a landmark is moved by an offset (cm) per axis, uniform over +/- its half-range, both
  sides together as mirror images; one-at-a-time: the 27 points of a -r/0/+r grid;
* a spring stiffness (N/m) is log-uniform over its bounds (sampled as log10);
  one-at-a-time: its listed levels;
* a muscle strength is a factor on Table 1's maximum force of one muscle (both sides),
  uniform over its bounds; one-at-a-time: its listed levels.

A factor says how it changes a parameter set (``how``: ``offset`` adds centimetres to
one component of a landmark, ``value`` sets the parameter, ``scale`` multiplies it), so
the same declaration serves both the checked path (:meth:`Factor.overrides`, on
:class:`JawParams`) and the fast one (the kernel's packed vectors, whose fields carry
the same dotted names).  Adding a kind is one :class:`InputKind` in :data:`KINDS` and
its section of the ranges file.
"""

from __future__ import annotations

import copy
import itertools
import numbers
import tomllib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from jawlab.errors import ParameterError
from jawlab.model.names import parameter_label
from jawlab.model.params import JawParams

AXES = "xyz"


@dataclass(frozen=True)
class Factor:
    """One scalar uncertain input."""

    name: str  # "masseter_origin_x", "tmj_stiffness", "masseter_force_scale"
    group: str  # its Table 4 row: "masseter_origin", "tmj_stiffness", ...
    kind: str  # the InputKind's name
    key: str  # the dotted parameter key it changes
    how: str  # "offset" (cm added to one component), "value" (set), "scale" (multiply)
    component: int | None  # the axis of a landmark offset, else None
    bounds: tuple[float, float]  # sampled range, in sampled units (log10 if ``log10``)
    log10: bool  # sampled as log10 of the value (log-uniform)
    unit: str  # of the value: "cm" (an offset), "N/m", "" (a factor)
    label: str  # "Masseter origin x"
    paper: bool  # part of the paper's analysis

    @property
    def distribution(self) -> str:
        return "log-uniform" if self.log10 else "uniform"

    def value(self, sample: float) -> float:
        """A sampled value in the factor's own unit (10**x for a log-uniform one)."""
        return float(10.0 ** sample) if self.log10 else float(sample)

    def best_estimate(self, base: JawParams) -> float:
        """The value the best estimate has: 0 cm offset, the stiffness, a factor of 1."""
        if self.how == "offset":
            return 0.0
        if self.how == "scale":
            return 1.0
        return float(base.get(self.key))

    def apply_doc(self, doc: dict[str, Any], sample: float) -> None:
        """Change a parameter document (paper units) in place by one sampled value."""
        from jawlab.model.params import get_dotted, set_dotted

        value = self.value(sample)
        if self.how == "offset":
            vec = [float(v) for v in get_dotted(doc, self.key)]
            vec[self.component] += value
            set_dotted(doc, self.key, vec)
        elif self.how == "scale":
            set_dotted(doc, self.key, float(get_dotted(doc, self.key)) * value)
        else:
            set_dotted(doc, self.key, value)

    def apply_packed(self, packed: np.ndarray, field: slice, samples: np.ndarray,
                     si_per_paper_unit: float) -> None:
        """Change packed parameter vectors (SI, rows) in place by one sampled value each;
        ``field`` is the slice of ``key`` in the packed layout."""
        values = 10.0 ** samples if self.log10 else samples
        if self.how == "offset":
            col = field.start + self.component
            packed[:, col] += values * si_per_paper_unit
        elif self.how == "scale":
            packed[:, field] *= values[:, None]
        else:
            packed[:, field] = values[:, None]


@dataclass(frozen=True)
class Group:
    """One row of the paper's Table 4: a landmark, a spring or a muscle's strength."""

    name: str
    kind: str
    label: str
    key: str
    factors: tuple[Factor, ...]
    levels: tuple[Any, ...]  # one-at-a-time points: offsets (cm) or values
    paper: bool
    entry: Mapping[str, Any]  # its entry in the ranges file

    def oat_points(self, base: JawParams) -> list[tuple[str, dict[str, Any]]]:
        """The one-at-a-time points: (label, overrides in paper units) each."""
        out = []
        for level in self.levels:
            doc = copy.deepcopy(base.doc)
            if self.kind == "landmark":
                for f, offset in zip(self.factors, level, strict=True):
                    f.apply_doc(doc, offset)
                label = ",".join(f"d{a}={o:+g}" for a, o in zip(AXES, level, strict=True)) + " cm"
            else:
                (f,) = self.factors
                f.apply_doc(doc, np.log10(level) if f.log10 else level)
                label = f"{level:g} N/m" if f.unit == "N/m" else f"× {level:g}"
            from jawlab.model.params import get_dotted

            out.append((label, {self.key: copy.deepcopy(get_dotted(doc, self.key))}))
        return out


@dataclass(frozen=True)
class InputKind:
    """A kind of uncertain input: its section of the ranges file and how an entry of it
    becomes a :class:`Group`."""

    name: str
    section: str
    paper: bool
    group: Callable[[str, Mapping[str, Any], bool], Group]


def _landmark(name: str, entry: Mapping[str, Any], paper: bool) -> Group:
    half = tuple(float(h) for h in _numbers(entry, "half_range", name, 3))
    label = parameter_label(name)
    factors = tuple(
        Factor(f"{name}_{axis}", name, "landmark", entry["key"], "offset", i, (-h, h), False,
               "cm", f"{label} {axis}", paper)
        for i, (axis, h) in enumerate(zip(AXES, half, strict=True)))
    levels = tuple(tuple(float(h * s) for h, s in zip(half, signs, strict=True))
                   for signs in itertools.product((-1, 0, 1), repeat=3))
    return Group(name, "landmark", label, entry["key"], factors, levels, paper, entry)


def _stiffness(name: str, entry: Mapping[str, Any], paper: bool) -> Group:
    lo, hi = _numbers(entry, "bounds", name, 2, positive=True)
    factor = Factor(name, name, "stiffness", entry["key"], "value", None,
                    (float(np.log10(lo)), float(np.log10(hi))), True, "N/m",
                    parameter_label(name), paper)
    levels = tuple(float(v) for v in _numbers(entry, "levels", name, None, positive=True))
    return Group(name, "stiffness", factor.label, entry["key"], (factor,), levels, paper, entry)


def _strength(name: str, entry: Mapping[str, Any], paper: bool) -> Group:
    lo, hi = _numbers(entry, "bounds", name, 2, positive=True)
    factor = Factor(name, name, "muscle_strength", entry["key"], "scale", None,
                    (float(lo), float(hi)), False, "", parameter_label(name), paper)
    levels = tuple(float(v) for v in _numbers(entry, "levels", name, None, positive=True))
    return Group(name, "muscle_strength", factor.label, entry["key"], (factor,), levels,
                 paper, entry)


#: The kinds of uncertain input, in the order of the paper's Table 4 (then ours).
KINDS: tuple[InputKind, ...] = (
    InputKind("landmark", "landmarks", True, _landmark),
    InputKind("stiffness", "stiffness", True, _stiffness),
    InputKind("muscle_strength", "muscle_strength", False, _strength),
)


def _numbers(entry: Mapping[str, Any], key: str, name: str, count: int | None,
             positive: bool = False) -> list[float]:
    values = entry.get(key)
    if (not isinstance(values, list) or (count is not None and len(values) != count)
            or not values or any(isinstance(v, bool) or not isinstance(v, int | float)
                                 for v in values)):
        size = f"{count} numbers" if count else "a list of numbers"
        raise ParameterError(f"ranges: {name}.{key}: expected {size}, got {values!r}")
    if positive and any(v <= 0 for v in values):
        raise ParameterError(f"ranges: {name}.{key}: values must be positive, got {values!r}")
    if key == "bounds" and not values[0] < values[1]:
        raise ParameterError(f"ranges: {name}.bounds: lower must be below upper, got {values!r}")
    return [float(v) for v in values]


def is_power_of_two(n: object, least: int = 2) -> bool:
    """Whether ``n`` is an integer power of two, at least ``least``: a Sobol' base sample
    size N (2, 4, 8, ...; the sequence's balance holds at powers of two), or with
    ``least=1`` a number of Sobol' points.  The one check behind ``--n``, ``n_start``,
    ``n_max`` and :func:`jawlab.sobol`'s ``n``; each caller words its own message.

    >>> [k for k in (0, 1, 2, 3, 256, 1000, True) if is_power_of_two(k)]
    [2, 256]
    """
    return (isinstance(n, numbers.Integral) and not isinstance(n, bool) and n >= least
            and not n & (n - 1))


def default_ranges_text() -> str:
    """The shipped ranges file (the paper's Table 3 and stiffness ranges, and ours)."""
    return resources.files("jawlab.data").joinpath("sensitivity_ranges.toml").read_text("utf-8")


def read_ranges(path: str | Path | None = None) -> dict[str, Any]:
    """The ranges document: the shipped file, with the tables of ``path`` (if given)
    merged onto it entry by entry."""
    doc = tomllib.loads(default_ranges_text())
    if path is None:
        return doc
    from jawlab.model.params import read_toml_file

    path = Path(path)
    # The parameter file's guard: at most 1 MiB read (a device never hangs the run),
    # UTF-8 TOML, nested no deeper than the schema (the ranges file's is as deep).
    user = read_toml_file(path, "--ranges", "not a ranges file (see "
                          "jawlab/data/sensitivity_ranges.toml for one)")
    sections = {k.section for k in KINDS}
    for section, entries in user.items():
        if section not in sections or not isinstance(entries, dict):
            raise ParameterError(f"--ranges {path}: unknown section [{section}] "
                                 f"(known: {', '.join(sorted(sections))})")
        for name, entry in entries.items():
            if not isinstance(entry, dict):
                raise ParameterError(f"--ranges {path}: {section}.{name} must be a table")
            doc.setdefault(section, {}).setdefault(name, {}).update(entry)
    return doc


def input_groups(ranges: Mapping[str, Any] | None = None, *, paper_only: bool = False
                 ) -> list[Group]:
    """Every declared group, kind by kind in :data:`KINDS` order (``paper_only``: the
    paper's Table 4 rows alone)."""
    doc = read_ranges() if ranges is None else ranges
    out = []
    for kind in KINDS:
        if paper_only and not kind.paper:
            continue
        for name, entry in doc.get(kind.section, {}).items():
            if "key" not in entry:
                raise ParameterError(f"ranges: {kind.section}.{name}: no 'key'")
            out.append(kind.group(name, entry, kind.paper))
    return out


def paper_groups(ranges: Mapping[str, Any] | None = None) -> list[Group]:
    """The rows of the paper's Table 4, in its order."""
    return input_groups(ranges, paper_only=True)


#: The rows of the paper's Table 4, in its order (the shipped ranges file).
OAT_PARAMETERS: tuple[str, ...] = tuple(g.name for g in paper_groups())


def all_factors(groups: Iterable[Group]) -> list[Factor]:
    return [f for g in groups for f in g.factors]


def select_factors(spec: str, ranges: Mapping[str, Any] | None = None) -> list[Factor]:
    """The inputs a global analysis varies: ``paper`` (the paper's 29), ``all`` (every
    declared input) or a comma-separated list of input or group names, in declaration
    order.  :class:`ParameterError` naming an unknown name."""
    groups = input_groups(ranges)
    factors = all_factors(groups)
    if spec == "paper":
        return [f for f in factors if f.paper]
    if spec == "all":
        return factors
    names = [s.strip() for s in str(spec).split(",") if s.strip()]
    if not names:
        raise ParameterError("--inputs: give paper, all or a list of input names")
    known = {f.name for f in factors} | {g.name for g in groups}
    for n in names:
        if n not in known:
            raise ParameterError(f"--inputs: unknown input {n!r} (known: paper, all, "
                                 f"{', '.join(f.name for f in factors)})")
    chosen = [f for f in factors if f.name in names or f.group in names]
    if len(chosen) < 2:
        raise ParameterError("--inputs: a global analysis needs at least two inputs")
    return chosen


def select_groups(spec: str | Sequence[str] | None, ranges: Mapping[str, Any] | None = None
                  ) -> list[Group]:
    """The rows of a one-at-a-time design: ``None`` or ``paper`` (the paper's 11),
    ``all``, or group names (a string with commas, or a sequence)."""
    groups = input_groups(ranges)
    if spec is None or spec == "paper":
        return [g for g in groups if g.paper]
    if spec == "all":
        return groups
    names = [s.strip() for s in spec.split(",")] if isinstance(spec, str) else list(spec)
    names = [n for n in names if n]
    if not names:
        raise ParameterError("--parameters: give paper, all or a list of input names")
    by_name = {g.name: g for g in groups}
    for n in names:
        if n not in by_name:
            raise ParameterError(f"--parameters: unknown {n!r} (known: paper, all, "
                                 f"{', '.join(by_name)})")
    return [g for g in groups if g.name in names]
