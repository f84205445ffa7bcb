"""The model's parameters: the paper's Tables 1-2 as validated data.

The TOML schema (``jawlab/data/sellers2004.toml``) is the public contract and is
in the paper's units (centimetres for landmarks).  :class:`JawParams` exposes the
same values in SI units; nothing downstream of this module sees centimetres.

Loading is ``defaults <- --params FILE <- --set key=value ...``: a parameter file
is merged onto the defaults table by table, so a file may hold only what it
changes, and a ``[teeth]`` table adds bite points to the paper's eight (or
replaces one of the same name).
"""

from __future__ import annotations

import copy
import json
import math
import tomllib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

CM = 0.01  # metres per centimetre
MUSCLE_NAMES = ("temporalis", "masseter", "medial_pterygoid", "lateral_pterygoid")
SIDES = ("left", "right")
DEFAULT_TEETH = ("I1", "I2", "C1", "P3", "P4", "M1", "M2", "M3")

#: Every key of the schema, the kind of value it holds, and whether it must be > 0.
#: Kinds: "number", "vector" (three numbers).  Muscles and teeth are checked separately.
_SCALARS = {
    "gravity": (True,),
    "mandible.mass": (True,),
    "tmj.stiffness": (True,),
    "tmj.damping": (False,),
    "food.stiffness": (True,),
    "food.damping": (False,),
}
_VECTORS = {
    "mandible.inertia": True,  # every component > 0
    "mandible.centre_of_mass": False,
    "tmj.position": False,
}
_MUSCLE_KEYS = {"max_force", "origin", "insertion"}
#: The joint models ``tmj.model`` may name, and those declared but not yet available.
TMJ_MODELS = ("spring", "unilateral")
_TMJ_MODELS_LATER = ("eminence",)
#: Largest parameter file read, bytes (the paper's is under 2 KiB; a file this large, or a
#: device such as /dev/zero, is not a parameter set).
MAX_PARAMS_BYTES = 1 << 20
#: Deepest nesting of tables and lists the schema has, the document itself counted: the
#: document, [muscles], [muscles.masseter], its origin = [x, y, z].
MAX_PARAMS_DEPTH = 4


from jawlab.errors import ParameterError  # noqa: E402  (re-exported: part of this module's API)


def default_params_text() -> str:
    """The paper's parameters as TOML text (what ``jawlab params`` prints)."""
    return resources.files("jawlab.data").joinpath("sellers2004.toml").read_text("utf-8")


def _default_doc() -> dict[str, Any]:
    return tomllib.loads(default_params_text())


def _merge(base: dict[str, Any], update: Mapping[str, Any]) -> dict[str, Any]:
    """Merge ``update`` into a copy of ``base``, table by table."""
    out = copy.deepcopy(base)
    for key, value in update.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def parse_override(text: str) -> tuple[list[str], Any]:
    """Parse ``dotted.key=VALUE`` where VALUE is in TOML syntax (``1e5``, ``[6, 0.3, 4.4]``)."""
    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ParameterError(f"--set {text!r}: expected dotted.key=VALUE")
    parts = key.split(".")
    if any(not p for p in parts):
        raise ParameterError(f"{key}: empty part in dotted key")
    if len(value) > MAX_PARAMS_BYTES:
        raise ParameterError(f"{key}: value longer than {MAX_PARAMS_BYTES >> 20} MiB")
    try:
        parsed = tomllib.loads(f"v = {value.strip()}")["v"]
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{key}: value {value.strip()[:80]!r} is not TOML ({exc})") from None
    except RecursionError:
        raise ParameterError(f"{key}: value nested too deep") from None
    if _too_deep(parsed, key, len(parts) + 1):
        raise ParameterError(f"{key}: value nested too deep (the schema nests at most "
                             f"{MAX_PARAMS_DEPTH} tables and lists)")
    return parts, parsed


def _apply_override(doc: dict[str, Any], parts: list[str], value: Any) -> None:
    node = doc
    for depth, part in enumerate(parts[:-1]):
        child = node.get(part)
        if child is None:
            # New teeth are allowed (a user's own bite point); other new tables are typos.
            if depth == 0 and part == "teeth":
                child = node[part] = {}
            else:
                raise ParameterError(f"{'.'.join(parts[: depth + 1])}: unknown key")
        if not isinstance(child, dict):
            raise ParameterError(f"{'.'.join(parts[: depth + 1])}: is a value, not a table")
        node = child
    leaf = parts[-1]
    if leaf not in node and parts[0] != "teeth":
        raise ParameterError(f"{'.'.join(parts)}: unknown key")
    node[leaf] = value


def _number(value: Any, key: str, positive: bool) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{key}: expected a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(f"{key}: must be finite, got {value!r}")
    if positive and value <= 0:
        raise ParameterError(f"{key}: must be positive, got {value!r}")
    if not positive and value < 0 and key.endswith("damping"):
        raise ParameterError(f"{key}: must not be negative, got {value!r}")
    return value


def _vector(value: Any, key: str, positive: bool = False) -> list[float]:
    if not isinstance(value, list) or len(value) != 3:
        raise ParameterError(f"{key}: expected a list of three numbers, got {value!r}")
    return [_number(v, f"{key}[{i}]", positive) for i, v in enumerate(value)]


#: What takes a joint model other than the spring so far (commands, with their method
#: where it matters); the others' analyses built on the 256 patterns still assume each
#: pattern has an equilibrium.  The tooth sweep and the sensitivity analyses (the global
#: ones with the compiled kernel) take it, their peaks over the patterns that have one,
#: those that have none counted; so do the optimisers, to which an activation without
#: an equilibrium is infeasible; the muscle contributions, whose regressions are over
#: the patterns that have one; and the stiffness demonstration, a sweep per scaled model.
JOINT_MODEL_COMMANDS = ("params", "export-mjcf", "peaks", "equilibria", "sweep", "contributions",
                        "stiffness",
                        "sensitivity oat", "sensitivity morris", "sensitivity sobol",
                        "optimize maxforce", "optimize recruit", "optimize bites",
                        "optimize oat")


def check_joint_model(params: JawParams, what: str) -> None:
    """Refuse (ParameterError) a joint model other than the spring for ``what``, an
    analysis that does not yet take one: with a one-sided joint some patterns have no
    equilibrium, and its results store, regressions and searches need every pattern's."""
    model = params.tmj_model
    if model != "spring":
        raise ParameterError(
            f"tmj.model: {model!r} is not yet supported by {what} (so far only "
            f"{', '.join(JOINT_MODEL_COMMANDS)} take it); use the default \"spring\" here")


def _tmj_model(value: Any) -> str:
    """``tmj.model``: one of :data:`TMJ_MODELS` (``"eminence"`` is declared, not yet built)."""
    if value in _TMJ_MODELS_LATER:
        raise ParameterError(f"tmj.model: {value!r} is not yet available "
                             f"(choices: {', '.join(TMJ_MODELS)})")
    if not isinstance(value, str) or value not in TMJ_MODELS:
        raise ParameterError(f"tmj.model: expected one of {', '.join(TMJ_MODELS)}, "
                             f"got {value!r}")
    return value


def _unit_vector(value: Any, key: str) -> list[float]:
    """A direction: three finite numbers, not all zero, scaled to unit length."""
    v = _vector(value, key)
    norm = math.sqrt(sum(x * x for x in v))
    if not norm > 1e-12:
        raise ParameterError(f"{key}: must be a non-zero direction, got {value!r}")
    if not math.isfinite(norm):
        raise ParameterError(f"{key}: too large to normalise, got {value!r}")
    return v if norm == 1.0 else [x / norm for x in v]


def get_dotted(doc: Mapping[str, Any], dotted: str) -> Any:
    """The value at ``dotted`` (``"muscles.masseter.origin"``) in a parameter document;
    :class:`ParameterError` naming the first missing part otherwise."""
    node: Any = doc
    for i, part in enumerate(dotted.split(".")):
        if not isinstance(node, Mapping) or part not in node:
            raise ParameterError(f"{'.'.join(dotted.split('.')[: i + 1])}: missing")
        node = node[part]
    return node


def _check_keys(table: Any, allowed: Iterable[str], where: str) -> None:
    if not isinstance(table, Mapping):
        raise ParameterError(f"{where}: expected a table")
    for key in table:
        if key not in allowed:
            raise ParameterError(f"{where + '.' if where else ''}{key}: unknown key")


def validate(doc: Mapping[str, Any]) -> JawParams:
    """Check a parameter document (paper units) and return :class:`JawParams`.

    Raises :class:`ParameterError` naming the first offending dotted key.
    """
    _check_keys(doc, {"gravity", "mandible", "tmj", "food", "muscles", "teeth"}, "")
    _check_keys(doc.get("mandible", {}), {"mass", "inertia", "centre_of_mass"}, "mandible")
    _check_keys(doc.get("tmj", {}), {"position", "stiffness", "damping", "model", "normal"},
                "tmj")
    _check_keys(doc.get("food", {}), {"stiffness", "damping"}, "food")
    clean: dict[str, Any] = {}
    for key, (positive,) in _SCALARS.items():
        set_dotted(clean, key, _number(get_dotted(doc, key), key, positive))
    for key, positive in _VECTORS.items():
        set_dotted(clean, key, _vector(get_dotted(doc, key), key, positive))

    tmj = doc.get("tmj", {})
    set_dotted(clean, "tmj.model", _tmj_model(tmj.get("model", "spring")))
    set_dotted(clean, "tmj.normal", _unit_vector(tmj.get("normal", [0.0, 1.0, 0.0]),
                                                 "tmj.normal"))

    muscles = get_dotted(doc, "muscles")
    _check_keys(muscles, MUSCLE_NAMES, "muscles")
    for name in MUSCLE_NAMES:
        where = f"muscles.{name}"
        table = get_dotted(doc, where)
        _check_keys(table, _MUSCLE_KEYS, where)
        force = _number(get_dotted(doc, f"{where}.max_force"), f"{where}.max_force", True)
        origin = _vector(get_dotted(doc, f"{where}.origin"), f"{where}.origin")
        insertion = _vector(get_dotted(doc, f"{where}.insertion"), f"{where}.insertion")
        if np.allclose(origin, insertion, rtol=0, atol=1e-9):
            raise ParameterError(f"{where}.insertion: coincides with the origin")
        set_dotted(clean, f"{where}.max_force", force)
        set_dotted(clean, f"{where}.origin", origin)
        set_dotted(clean, f"{where}.insertion", insertion)

    teeth = get_dotted(doc, "teeth")
    if not isinstance(teeth, Mapping) or not teeth:
        raise ParameterError("teeth: expected a table with at least one bite point")
    for name, pos in teeth.items():
        if not name.isidentifier():
            raise ParameterError(f"teeth.{name}: tooth names must be identifiers")
        set_dotted(clean, f"teeth.{name}", _vector(pos, f"teeth.{name}"))
    return JawParams(clean)


def set_dotted(doc: dict[str, Any], dotted: str, value: Any) -> None:
    """Set ``dotted`` in a parameter document, creating the tables on the way."""
    *parents, leaf = dotted.split(".")
    for part in parents:
        doc = doc.setdefault(part, {})
    doc[leaf] = value


def _too_deep(value: Any, where: str, depth: int = 1) -> str | None:
    """The dotted key of the first table or list nested deeper than the schema, if any."""
    if not isinstance(value, (dict, list)):
        return None
    if depth > MAX_PARAMS_DEPTH:
        return where or "(top)"
    items = value.items() if isinstance(value, dict) else enumerate(value)
    for key, child in items:
        name = f"{where}.{key}" if isinstance(value, dict) else f"{where}[{key}]"
        found = _too_deep(child, name.lstrip("."), depth + 1)
        if found:
            return found
    return None


def _loads(text: str, what: str) -> dict[str, Any]:
    """TOML ``text`` parsed and checked for depth; ``what`` names it in the messages."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{what}: not valid TOML ({exc})") from None
    except RecursionError:
        raise ParameterError(f"{what}: nested too deep (the schema nests at most "
                             f"{MAX_PARAMS_DEPTH} tables and lists)") from None
    deep = _too_deep(doc, "")
    if deep:
        raise ParameterError(f"{what}: {deep} is nested too deep (the schema nests at most "
                             f"{MAX_PARAMS_DEPTH} tables and lists)")
    return doc


def read_toml_file(path: str | Path, option: str, hint: str) -> dict[str, Any]:
    """An input file's TOML document (a parameter or a ranges file); :class:`ParameterError`
    naming ``option`` and the file if it cannot be read, is larger than
    :data:`MAX_PARAMS_BYTES` (read no further, so a device never hangs the run), is not
    UTF-8 TOML, or nests deeper than the schema (:data:`MAX_PARAMS_DEPTH`); ``hint``
    ends the size refusal (where to find a file of the kind)."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_PARAMS_BYTES + 1)
    except OSError as exc:
        raise ParameterError(f"{option} {path}: cannot read ({exc.strerror})") from None
    if len(raw) > MAX_PARAMS_BYTES:
        raise ParameterError(f"{option} {path}: larger than {MAX_PARAMS_BYTES >> 20} MiB; "
                             f"{hint}")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ParameterError(f"{option} {path}: not a text file (expected TOML, UTF-8)") from None
    return _loads(text, f"{option} {path}")


def read_params_file(path: str | Path) -> dict[str, Any]:
    """A parameter file's document (:func:`read_toml_file`)."""
    return read_toml_file(path, "--params",
                          "not a parameter file (see `jawlab params` for one)")


def load_params(
    path: str | Path | None = None, overrides: Iterable[str] = (), *, replace: bool = False
) -> JawParams:
    """Defaults, merged with the file at ``path`` (if any), then ``--set`` overrides.

    With ``replace=True`` the file is the whole parameter set, not merged on the defaults.
    """
    doc = _default_doc()
    if path is not None:
        user = read_params_file(path)
        doc = user if replace else _merge(doc, user)
    for text in overrides:
        parts, value = parse_override(text)
        _apply_override(doc, parts, value)
    return validate(doc)


def default_params() -> JawParams:
    return validate(_default_doc())


def _toml_value(value: Any) -> str:
    if isinstance(value, str):
        return json.dumps(value)  # a TOML basic string
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return repr(float(value))


def to_toml(doc: Mapping[str, Any], _prefix: str = "") -> str:
    """Serialise a parameter document (plain values and tables) as TOML."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in doc.items() if not isinstance(v, Mapping)]
    for key, value in doc.items():
        if isinstance(value, Mapping):
            name = f"{_prefix}{key}"
            plain = {k: v for k, v in value.items() if not isinstance(v, Mapping)}
            if plain or not value:
                lines += ["", f"[{name}]"]
                lines += [f"{k} = {_toml_value(v)}" for k, v in plain.items()]
            nested = {k: v for k, v in value.items() if isinstance(v, Mapping)}
            if nested:
                lines.append(to_toml(nested, f"{name}.").rstrip("\n"))
    return "\n".join(lines).lstrip("\n") + "\n"


@dataclass(frozen=True, eq=False)
class JawParams:
    """Validated parameters.  ``doc`` is in paper units; the properties are SI."""

    doc: dict[str, Any]

    # --- identity -------------------------------------------------------------
    def canonical_json(self) -> str:
        """A byte-stable text of the parameters, used to key cached results."""
        return json.dumps(self.doc, sort_keys=True, separators=(",", ":"))

    def to_toml(self) -> str:
        return to_toml(self.doc)

    def replace(self, **dotted: Any) -> JawParams:
        """A copy with values replaced by dotted key, paper units: ``replace(**{"tmj.stiffness": 5e4})``."""
        doc = copy.deepcopy(self.doc)
        for key, value in dotted.items():
            _apply_override(doc, key.split("."), value)
        return validate(doc)

    def get(self, dotted: str) -> Any:
        """The value at a dotted key, in paper units (cm for landmarks)."""
        return copy.deepcopy(get_dotted(self.doc, dotted))

    def vector_cm(self, dotted: str) -> np.ndarray:
        """A landmark (three numbers at a dotted key) in centimetres, the paper's units."""
        return np.asarray(get_dotted(self.doc, dotted), dtype=float)

    # --- SI accessors ---------------------------------------------------------
    @property
    def gravity(self) -> float:
        """m/s^2, acting along -y."""
        return self.doc["gravity"]

    @property
    def mass(self) -> float:
        """kg."""
        return self.doc["mandible"]["mass"]

    @property
    def inertia(self) -> np.ndarray:
        """kg m^2, principal moments about x, y, z at the centre of mass."""
        return np.array(self.doc["mandible"]["inertia"])

    @property
    def centre_of_mass(self) -> np.ndarray:
        """m."""
        return np.array(self.doc["mandible"]["centre_of_mass"]) * CM

    @property
    def tmj_left(self) -> np.ndarray:
        """m, left condyle (the right one is its mirror image)."""
        return np.array(self.doc["tmj"]["position"]) * CM

    @property
    def tmj_stiffness(self) -> float:
        """N/m."""
        return self.doc["tmj"]["stiffness"]

    @property
    def tmj_damping(self) -> float:
        """N s/m."""
        return self.doc["tmj"]["damping"]

    @property
    def tmj_model(self) -> str:
        """The joint model: ``"spring"`` (the paper's isotropic spring) or ``"unilateral"``
        (the same spring while the condyle presses into the fossa, no force otherwise)."""
        return self.doc["tmj"]["model"]

    @property
    def tmj_normal(self) -> np.ndarray:
        """Unit vector, the fossa's normal of the left joint, pointing from the condyle into
        the skull (the way a condyle pressed into its fossa moves); the right joint's is its
        mirror image.  Default +y."""
        return np.array(self.doc["tmj"]["normal"])

    @property
    def food_stiffness(self) -> float:
        """N/m."""
        return self.doc["food"]["stiffness"]

    @property
    def food_damping(self) -> float:
        """N s/m."""
        return self.doc["food"]["damping"]

    def max_force(self, muscle: str) -> float:
        """N."""
        return self.doc["muscles"][muscle]["max_force"]

    def origin(self, muscle: str) -> np.ndarray:
        """m, left side."""
        return np.array(self.doc["muscles"][muscle]["origin"]) * CM

    def insertion(self, muscle: str) -> np.ndarray:
        """m, left side."""
        return np.array(self.doc["muscles"][muscle]["insertion"]) * CM

    @property
    def teeth(self) -> tuple[str, ...]:
        return tuple(self.doc["teeth"])

    def tooth(self, name: str) -> np.ndarray:
        """m, the bite point of a left lower tooth (for the places that need the position:
        the MJCF, the balance of forces, the kernel's packed vector)."""
        try:
            return np.array(self.doc["teeth"][name]) * CM
        except KeyError:
            raise ParameterError(
                f"teeth.{name}: unknown tooth (known: {', '.join(self.teeth)})"
            ) from None

    def bite_point(self, name: str | Tooth) -> Tooth:
        """The tooth ``name`` checked once against these parameters (:class:`ParameterError`
        naming it if unknown), as the :class:`Tooth` value that is passed on; a
        :class:`Tooth` is returned as it is (it was checked where it was made).

        >>> m1 = default_params().bite_point("M1")
        >>> m1, m1.position  # the name, and the bite point in m
        ('M1', (0.0212, -0.0432, 0.0506))
        >>> default_params().bite_point("M9")
        Traceback (most recent call last):
        ...
        jawlab.errors.ParameterError: teeth.M9: unknown tooth (known: I1, I2, C1, P3, P4, M1, M2, M3)
        """
        if isinstance(name, Tooth):
            return name
        return Tooth(name, tuple(float(v) for v in self.tooth(name)))

    def bite_points(self) -> tuple[Tooth, ...]:
        """Every tooth of these parameters, in their order, as :class:`Tooth` values."""
        return tuple(self.bite_point(name) for name in self.teeth)


class Tooth(str):
    """A tooth name checked against a parameter set (made by :meth:`JawParams.bite_point`
    at the door: the command line, the Python API, an experiment called directly), passed
    down instead of checking the name again at every layer.

    It *is* the name (a ``str``), so tables, messages and the results store's keys see
    exactly the text they saw before; ``position`` is the bite point (m, the paper's axes)
    in the parameter set that checked it.  A set derived from that one (a sample row, an
    override) may move the bite point: what needs the position asks the set it solves
    (:meth:`JawParams.tooth`).  Immutable, like the ``str`` it is.
    """

    position: tuple[float, float, float]

    def __new__(cls, name: str, position: Sequence[float]) -> Tooth:
        self = super().__new__(cls, name)
        object.__setattr__(self, "position", tuple(float(v) for v in position))
        return self

    @property
    def name(self) -> str:
        return str(self)

    def __setattr__(self, key: str, value: Any) -> None:
        raise AttributeError(f"Tooth is immutable (cannot set {key!r})")

    def __delattr__(self, key: str) -> None:
        raise AttributeError(f"Tooth is immutable (cannot delete {key!r})")

    def __reduce__(self):  # pickled to worker processes and dask workers as it is
        return (Tooth, (str(self), self.position))


def mirror(point: np.ndarray) -> np.ndarray:
    """The right-side counterpart of a left-side landmark (x -> -x)."""
    return np.asarray(point) * np.array([-1.0, 1.0, 1.0])
