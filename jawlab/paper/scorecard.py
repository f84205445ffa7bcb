"""The reproduction, judged: the paper's tables, figures and statements as computed tests.

The scorecard, contributions and discussion chapters call these.  Each test is a
plain rule, stated in words next to its result (:attr:`Check.rule`), applied to
jawlab's numbers; the thresholds are the constants below, so the book can print
them.  Published values come from ``jawlab/data`` (Tables 1-4 as printed) and
are only compared against, never computed with.

Conventions: left is the working side (the food is on a left tooth) and right
the balancing side; a muscle's "contribution" is the stepwise-regression
estimate of :func:`jawlab.experiments.cases.contributions` (N, positive when the
muscle pushes the force in the stated direction).

Every check has a basis (:attr:`Check.basis`): *numbers*, when it compares jawlab's
values with values the paper prints, within a stated tolerance; *statement*, when it
tests a sentence of the paper over the range the sentence covers.  An item (a table or
figure) gets a mark on each basis (:func:`basis_mark`: :data:`NOT_APPLICABLE` when the
paper gives it nothing of that kind, so that a figure the paper prints no numbers for
gets no pass for them) and an overall mark (:func:`overall_mark`).  A mark
(:func:`mark`): *reproduced* if every check it covers holds, *not reproduced* if none
does, *partly* otherwise.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd

from jawlab.model.drawing import JawDrawing
from jawlab.model.inputs import Group
from jawlab.model.names import (
    DIRECTION_LABELS,
    LOCATION_SHORT,
    in_sentence,
    muscle_label,
    parameter_label,
    side_label,
)
from jawlab.model.params import MUSCLE_NAMES, SIDES, JawParams
from jawlab.model.patterns import ACTUATORS
from jawlab.paper.compare import FLAG_PERCENT, compare_table4
from jawlab.paper.published import published_table1, published_table2, published_table3
from jawlab.paper.readings import (
    COMPRESSIVE,
    balancing_larger_cases,
    peak_pivot,
    peak_value,
    tmj_sides,
)

# ---------------------------------------------------------------- the rules' thresholds
BEST_TOLERANCE_N = 1.0  # Table 4 best estimate: |ours rounded - printed| at most this
CELL_TOLERANCE_N = 5.0  # other Table 4 cells
CELL_CLOSE_N = 2.0  # ... and how many are this close
LANDMARK_TOLERANCE_CM = 0.005  # half the printed precision of Table 2 (0.01 cm)
DRAWING_TOLERANCE_M = 1e-9  # Fig. 1's compiled geometry against the parameters
SHEAR_RATIO_BAND = (2.5, 3.5)  # "approximately three times": rounds to three
ALMOST_ALL = 0.9  # "in almost all cases": at least this fraction
MAJORITY = 0.5  # "dominated by", "mainly": more than this share
HALF_BAND = (0.4, 0.6)  # "approximately half": within a fifth of one half
ABOUT_AS_MUCH = (0.5, 2.0)  # "about as much as" (the page's words): within a factor of two
SMITH_RATIO = (0.7, 0.8)  # Smith (1978), working over balancing side, as the paper quotes it
DISTAL_TEETH = ("M1", "M2", "M3")  # "the distal teeth": the molars
INCISORS = ("I1", "I2")
LARGER_MUSCLES = 2  # "the larger muscles": the two with the largest maximum force
MARKS = ("reproduced", "partly", "not reproduced")
#: What a check is tested against: the paper's printed values, or one of its sentences.
BASES = ("numbers", "statement")
#: The mark on a basis an item has no check of (e.g. numbers for a figure the paper
#: prints no numbers for).
NOT_APPLICABLE = "n/a"
#: Force directions of Figs 5-6 (the paper's panels), and the axes its statements name.
FIGURE_DIRECTIONS = ("left", "occlusion", "protrusion")
AXES = {"vertical": ("occlusion",), "lateral": ("left", "right"),
        "antero-posterior": ("protrusion", "retraction")}
OPPOSITE = {"right": "left", "retraction": "protrusion"}


@dataclass(frozen=True)
class Check:
    """One computed test of something the paper prints or states."""

    item: str  # "Table 4", "Fig. 5", ...
    claim: str  # what the paper prints or says (short quotations in quotation marks)
    rule: str  # the test, in words, with its thresholds
    holds: bool
    evidence: str  # the numbers behind the answer
    short: str = ""  # a few words naming the check (the scorecard lists failed ones so)
    #: "numbers": our values against printed ones within a tolerance; "statement": a
    #: sentence of the paper tested over its range (the default: the Results' sentences).
    basis: str = "statement"

    def __post_init__(self) -> None:
        if self.basis not in BASES:
            raise ValueError(f"basis must be one of {BASES}, not {self.basis!r}")

    @property
    def answer(self) -> str:
        return "yes" if self.holds else "no"


def checks_frame(checks: Iterable[Check], *, with_basis: bool = False) -> pd.DataFrame:
    """Checks as a table: item, claim, rule, holds, answer (yes/no), evidence, short (and
    basis, with ``with_basis``)."""
    rows = [{**asdict(c), "answer": c.answer} for c in checks]
    columns = ["item", "claim", "rule", "holds", "answer", "evidence", "short"]
    return pd.DataFrame(rows, columns=columns + (["basis"] if with_basis else []))


def mark(holds: Sequence[bool]) -> str:
    """*reproduced* if every check holds, *not reproduced* if none does, else *partly*."""
    if not len(holds):
        raise ValueError("an item needs at least one check")
    if all(holds):
        return MARKS[0]
    return MARKS[2] if not any(holds) else MARKS[1]


def basis_mark(holds: Sequence[bool]) -> str:
    """:func:`mark` of an item's checks on one basis, :data:`NOT_APPLICABLE` if it has none."""
    return mark(holds) if len(holds) else NOT_APPLICABLE


def overall_mark(numbers_mark: str, statement_mark: str) -> str:
    """The item's mark from its two: *reproduced* if every mark that applies is
    *reproduced*, *not reproduced* if every one that applies is *not reproduced*, else
    *partly* (the same as :func:`mark` of all its checks together)."""
    marks = [m for m in (numbers_mark, statement_mark) if m != NOT_APPLICABLE]
    for m in marks:
        if m not in MARKS:
            raise ValueError(f"unknown mark {m!r}")
    if not marks:
        raise ValueError("an item needs a mark on at least one basis")
    if all(m == MARKS[0] for m in marks):
        return MARKS[0]
    return MARKS[2] if all(m == MARKS[2] for m in marks) else MARKS[1]


def _n(value: float, digits: int = 0) -> str:
    return f"{value:,.{digits}f}"


def whole_newtons(values) -> np.ndarray:
    """Round half away from zero to whole newtons, as the paper prints its forces."""
    v = np.asarray(values, dtype=float)
    return np.sign(v) * np.floor(np.abs(v) + 0.5)


def teeth_front_to_back(params: JawParams) -> list[str]:
    """The bite points from the most anterior (largest z) to the most posterior."""
    return sorted(params.teeth, key=lambda t: -float(params.tooth(t)[2]))


# ---------------------------------------------------------------- Tables 1-3: the inputs
def table1_checks(params: JawParams) -> list[Check]:
    """Table 1: each muscle's maximum force in jawlab's input equals the printed one."""
    pub = published_table1()["muscles"]
    out = []
    for muscle in MUSCLE_NAMES:
        ours, printed = params.max_force(muscle), float(pub[muscle]["max_force"])
        out.append(Check("Table 1", f"{muscle_label(muscle)}: maximum force {printed:g} N",
                         "jawlab's input force equals the printed value", ours == printed,
                         f"jawlab {ours:g} N", basis="numbers"))
    return out


def table2_checks(params: JawParams, printed: pd.DataFrame | None = None) -> list[Check]:
    """Table 2: every printed landmark (both sides) equals jawlab's, to half the printed
    precision; right-side landmarks are jawlab's left ones mirrored (x -> -x)."""
    printed = published_table2() if printed is None else printed
    out = []
    for row in printed.itertuples():
        ours = params.vector_cm(row.key) * (np.array([-1.0, 1, 1]) if row.side == "RHS" else 1)
        diff = float(np.abs(ours - np.array([row.x_cm, row.y_cm, row.z_cm])).max())
        out.append(Check(
            "Table 2", f"{row.landmark} ({row.function}), {row.side}: "
            f"({row.x_cm:.2f}, {row.y_cm:.2f}, {row.z_cm:.2f}) cm",
            f"jawlab's landmark within {LANDMARK_TOLERANCE_CM:g} cm in x, y and z",
            diff <= LANDMARK_TOLERANCE_CM, f"largest difference {diff:.3f} cm",
            basis="numbers"))
    return out


def table3_checks(groups: Sequence[Group], printed: Mapping | None = None, *,
                  patterns: int = 256) -> list[Check]:
    """Table 3 and the stiffness ranges: jawlab's one-at-a-time design (``groups``, the
    paper's rows of :mod:`jawlab.model.inputs`) uses the printed half-ranges and ranges,
    and has the printed number of runs."""
    printed = published_table3() if printed is None else printed
    by_name = {g.name: g for g in groups}
    out = []
    for name, spec in printed["landmarks"].items():
        g = by_name.get(name)
        ours = tuple(g.entry["half_range"]) if g is not None else None
        ok = ours is not None and np.allclose(ours, spec["half_range"], rtol=0, atol=1e-12)
        out.append(Check("Table 3", f"{spec['printed']}: ± {tuple(spec['half_range'])} cm",
                         "jawlab's design uses the same half-ranges", bool(ok),
                         f"jawlab ± {ours if ours is not None else 'missing'} cm",
                         basis="numbers"))
    for name, spec in printed["stiffness"].items():
        g = by_name.get(name)
        ours = tuple(g.entry["bounds"]) if g is not None else None
        levels = g.levels if g is not None else ()
        ok = (ours is not None and np.allclose(ours, spec["range"], rtol=1e-12)
              and len(levels) == printed["stiffness_levels"]
              and np.isclose(min(levels), spec["range"][0]) and np.isclose(max(levels),
                                                                           spec["range"][1]))
        out.append(Check(
            "Table 3", f"{spec['printed']} stiffness from {_n(spec['range'][0])} to "
            f"{_n(spec['range'][1])} N/m, at {printed['stiffness_levels']} points",
            "jawlab's design spans the same range with as many levels", bool(ok),
            "jawlab levels " + ", ".join(_n(v) for v in levels) + " N/m", basis="numbers"))
    # The design: the best estimate, then every level of every row (jawlab.experiments.designs).
    sets = 1 + sum(len(g.levels) for g in groups)
    runs = sets * patterns
    grid = {n: len(by_name[n].levels) for n in printed["landmarks"] if n in by_name}
    ok = runs > printed["simulations_over"] and set(grid.values()) == {
        printed["positions_per_landmark"]}
    out.append(Check(
        "Table 3", f"{printed['positions_per_landmark']} positions per landmark; "
        f"over {_n(printed['simulations_over'])} simulations in all",
        "jawlab's one-at-a-time design has as many positions and more runs", bool(ok),
        f"{sets} parameter sets × {patterns} patterns = {_n(runs)} runs", basis="numbers"))
    return out


# ---------------------------------------------------------------- Fig. 1: the drawing
def fig1_checks(params: JawParams, drawing: JawDrawing) -> list[Check]:
    """Fig. 1 is drawn from the compiled MJCF: its muscle lines and springs, read back
    from MuJoCo (``drawing``: :func:`jawlab.model.drawing.jaw_drawing`), start and end
    at the parameters' landmarks."""
    from jawlab.model.params import mirror

    tooth = drawing.tooth
    worst = 0.0
    for muscle, side, path, _ in drawing.muscles:
        origin, insertion = params.origin(muscle), params.insertion(muscle)
        if side == "right":
            origin, insertion = mirror(origin), mirror(insertion)
        worst = max(worst, float(np.abs(path[0] - origin).max()),
                    float(np.abs(path[-1] - insertion).max()))
    springs = {"tmj_left": params.tmj_left, "tmj_right": mirror(params.tmj_left),
               "food": params.tooth(tooth)}
    for name, point in springs.items():
        if name in drawing.springs:
            worst = max(worst, float(np.abs(drawing.springs[name][1] - point).max()))
    complete = len(drawing.muscles) == len(ACTUATORS) and set(springs) <= set(drawing.springs)
    return [Check(
        "Fig. 1", "a schematic view of the model: muscle attachments and the TMJ",
        "drawn from the compiled MuJoCo model, with all eight muscles and the three springs "
        f"where the parameters put them (within {DRAWING_TOLERANCE_M:g} m)",
        bool(complete and worst <= DRAWING_TOLERANCE_M),
        f"{len(drawing.muscles)} muscle lines, {len(drawing.springs)} springs; largest "
        f"distance from a landmark {worst:.1e} m", short='drawn from the model')]


# ---------------------------------------------------------------- Table 4
def table4_rows(ours: pd.DataFrame, printed: pd.DataFrame) -> pd.DataFrame:
    """Table 4 row by row: cells, cells within :data:`CELL_TOLERANCE_N` and
    :data:`CELL_CLOSE_N` (ours rounded to whole newtons, as printed) and the worst
    difference.  The best-estimate row is judged against :data:`BEST_TOLERANCE_N`.

    ``ours``: :meth:`jawlab.experiments.cases.OATResult.table4`; ``printed``:
    :func:`jawlab.paper.published.table4`.
    """
    best_ours = ours.drop_duplicates(["location", "direction"]).set_index(
        ["location", "direction"])["best_N"]
    best_pub = printed[printed.parameter == "best_estimate"].set_index(
        ["location", "direction"])["min_N"]
    diff = whole_newtons(best_ours.reindex(best_pub.index).to_numpy()) - best_pub.to_numpy()
    rows = [("best_estimate", len(diff), int((np.abs(diff) <= BEST_TOLERANCE_N).sum()),
             int((np.abs(diff) <= CELL_CLOSE_N).sum()), float(np.abs(diff).max()),
             BEST_TOLERANCE_N)]
    merged = compare_table4(ours, printed)
    for parameter, sub in merged.groupby("parameter", sort=False):
        d = np.abs(np.concatenate([whole_newtons(sub.min_N) - sub.published_min_N,
                                   whole_newtons(sub.max_N) - sub.published_max_N]))
        rows.append((parameter, len(d), int((d <= CELL_TOLERANCE_N).sum()),
                     int((d <= CELL_CLOSE_N).sum()), float(d.max()), CELL_TOLERANCE_N))
    out = pd.DataFrame(rows, columns=["parameter", "cells", "within_tolerance",
                                      "within_close", "worst_abs_diff_N", "tolerance_N"])
    out["holds"] = out.within_tolerance == out.cells
    return out


def table4_flags(ours: pd.DataFrame, printed: pd.DataFrame) -> dict[str, int]:
    """Cells marked *** (range over best estimate above :data:`FLAG_PERCENT`): ours, the
    paper's, both, and ours outside the food-stiffness row."""
    m = compare_table4(ours, printed)
    o, p = m.percent > FLAG_PERCENT, m.published_percent > FLAG_PERCENT
    return {"ours": int(o.sum()), "printed": int(p.sum()), "both": int((o & p).sum()),
            "ours_outside_food": int((o & (m.parameter != "food_stiffness")).sum())}


def table4_checks(ours: pd.DataFrame, printed: pd.DataFrame) -> list[Check]:
    """One check per row of Table 4 (see :func:`table4_rows`)."""
    out = []
    for r in table4_rows(ours, printed).itertuples():
        name = in_sentence(parameter_label(r.parameter))
        out.append(Check(
            "Table 4", f"{name}: the printed minima and maxima (tooth and left TMJ)",
            f"every cell, ours rounded to whole newtons, within {r.tolerance_N:g} N",
            bool(r.holds), f"{r.within_tolerance} of {r.cells} cells within "
            f"{r.tolerance_N:g} N ({r.within_close} within {CELL_CLOSE_N:g} N); worst "
            f"{r.worst_abs_diff_N:.0f} N", short=f"{name} row", basis="numbers"))
    return out


def table4_cells(ours: pd.DataFrame, printed: pd.DataFrame) -> pd.DataFrame:
    """Every cell of Table 4, ours beside the printed value: parameter (the best-estimate row
    first), location, direction, min_N, max_N, published_min_N, published_max_N."""
    best = ours.drop_duplicates(["location", "direction"])[["location", "direction", "best_N"]]
    pub = printed[printed.parameter == "best_estimate"][["location", "direction", "min_N"]]
    b = pub.merge(best, on=["location", "direction"])
    rows = pd.DataFrame({"parameter": "best_estimate", "location": b.location,
                         "direction": b.direction, "min_N": b.best_N, "max_N": b.best_N,
                         "published_min_N": b.min_N, "published_max_N": b.min_N})
    cells = compare_table4(ours, printed)[list(rows.columns)]
    return pd.concat([rows, cells], ignore_index=True)


# ---------------------------------------------------------------- Figs 2-4: the peaks
def m1_check(peaks: pd.DataFrame, location: str, printed: pd.DataFrame, item: str,
             solver: str = "static", tooth: str = "M1") -> Check:
    """The five peaks at ``location`` with the food at M1 against the printed best-estimate
    row of Table 4 (the only values of Figs 2-3 printed as numbers)."""
    pub = printed[(printed.parameter == "best_estimate") & (printed.location == location)]
    parts, worst = [], 0.0
    for r in pub.itertuples():
        ours = float(whole_newtons(peak_value(peaks, tooth, location, r.direction)))
        worst = max(worst, abs(ours - r.min_N))
        parts.append(f"{DIRECTION_LABELS[r.direction].lower()} {ours:.0f}/{r.min_N:.0f}")
    return Check(
        item, f"{LOCATION_SHORT[location]} at M1: Table 4's best-estimate row ({solver} solver)",
        f"each peak ({solver} solver), rounded to whole newtons, within "
        f"{BEST_TOLERANCE_N:g} N of the printed value", worst <= BEST_TOLERANCE_N,
        "ours/printed (N): " + ", ".join(parts), short=f"{in_sentence(LOCATION_SHORT[location])} M1 values "
        f"({solver})", basis="numbers")


def _rise(series: pd.Series) -> tuple[bool, int, int]:
    """(front < back, rising steps, falling steps) of a front-to-back series."""
    steps = np.diff(series.to_numpy())
    return bool(series.iloc[-1] > series.iloc[0]), int((steps > 0).sum()), int((steps < 0).sum())


def fig2_checks(peaks: pd.DataFrame, teeth: Sequence[str]) -> list[Check]:
    """The Results' statements about Fig. 2 (peak force at the tooth); ``teeth`` from front
    to back (:func:`teeth_front_to_back`)."""
    wide = peak_pivot(peaks, "tooth", teeth).set_index("tooth")
    shear = wide[["protrusion", "retraction", "left", "right"]]
    ratio = wide["occlusion"] / shear.max(axis=1)
    lo, hi = SHEAR_RATIO_BAND
    out = [Check(
        "Fig. 2", "occlusal forces \"approximately three times larger than the shearing forces "
        "at each tooth location\"",
        f"at every tooth, occlusal peak ÷ largest shearing peak between {lo:g} and {hi:g}",
        bool(((ratio >= lo) & (ratio < hi)).all()),
        f"{ratio.min():.2f} ({ratio.idxmin()}) to {ratio.max():.2f} ({ratio.idxmax()})",
        short='occlusal ≈ 3 × shearing')]

    parts, ok = [], True
    for d in ("occlusion", "protrusion", "left", "right"):
        up, rising, falling = _rise(wide[d])
        ok &= up and rising > falling
        parts.append(f"{DIRECTION_LABELS[d].lower()} {wide[d].iloc[0]:.0f}→"
                     f"{wide[d].iloc[-1]:.0f} N (falls at {falling} of {len(teeth) - 1} steps)")
    up, rising, falling = _rise(wide["retraction"])
    ok &= not up
    parts.append(f"retractive {wide['retraction'].iloc[0]:.0f}→{wide['retraction'].iloc[-1]:.0f}"
                 f" N (falls at {falling} of {len(teeth) - 1} steps)")
    out.append(Check(
        "Fig. 2", "\"All forces tend to increase proximally (posteriorly) with the exception of "
        "mandibular retraction\"",
        "occlusal, protrusive, leftward and rightward peaks larger at the back tooth than at "
        "the front one and rising at more steps than they fall; the retractive peak smaller "
        "at the back", bool(ok), "; ".join(parts), short='forces rise posteriorly'))

    distal = [t for t in DISTAL_TEETH if t in wide.index]
    out.append(_distal_check(
        wide, distal, "right", "left",
        "\"for the distal teeth\" the lateral force is larger contralaterally "
        "(to the right) than ipsilaterally (to the left)",
        f"peak to the right exceeds peak to the left at each molar ({', '.join(distal)})",
        "right/left", "distal teeth: right > left"))
    every = list(wide.index)
    out.append(_distal_check(
        wide, every, "protrusion", "retraction",
        "\"protrusion of the lower jaw is more forceful than retraction\" (the Results put "
        "it beside the distal-teeth statement, but the Discussion compares it with "
        "Hylander's incisal bite forces and with the muscles' anatomy, so it is read for "
        "every tooth)",
        f"protrusive peak exceeds retractive peak at every tooth ({', '.join(every)})",
        "protrusive/retractive", "protrusion > retraction at every tooth"))
    return out


def _relative_range(series: pd.Series) -> float:
    return float((series.max() - series.min()) / series.mean())


#: The two readings of "the joint reaction force" in the contralateral-joint statement:
#: name -> (the directions compared, in words, the check's short name).
CONTRALATERAL_READINGS = {
    "all directions": (None, "read in every direction at every tooth",
                       "contralateral joint higher (all directions)"),
    "compression": ((COMPRESSIVE,), "read as the joints' compressive (occlusal) component, "
                    "the condyle pressing up on the skull, at every tooth",
                    "contralateral joint higher (compression)"),
}


def contralateral_checks(peaks: pd.DataFrame) -> list[Check]:
    """"The joint reaction force is higher on the contralateral side in almost all cases"
    (Figs 3-4), tested on both readings of :data:`CONTRALATERAL_READINGS`: in every
    direction the figures plot, and on the compressive component alone."""
    sides = tmj_sides(peaks)
    out = []
    for directions, words, short in CONTRALATERAL_READINGS.values():
        n_larger, n = balancing_larger_cases(peaks, directions)
        sub = sides if directions is None else sides[sides.direction.isin(directions)]
        if directions is None:
            per_dir = sub.groupby("direction", sort=False)["balancing_larger"]
            detail = "; by direction " + ", ".join(
                f"{DIRECTION_LABELS[d].lower()} {int(v.sum())}/{len(v)}" for d, v in per_dir)
            cases = "tooth × direction cases"
        else:
            lower = sub[~sub.balancing_larger].tooth.tolist()
            detail = ("; working side larger at " + ", ".join(lower)) if lower else ""
            cases = "teeth"
        out.append(Check(
            "Figs 3–4", "\"The joint reaction force is higher on the contralateral side in "
            f"almost all cases\" (the two joints compared: {words})",
            f"right (balancing) peak above left peak in at least {ALMOST_ALL:.0%} of the "
            f"{cases}", n > 0 and n_larger >= ALMOST_ALL * n,
            f"{n_larger} of {n} ({n_larger / n:.0%}){detail}" if n else "no cases",
            short=short))
    return out


def fig34_checks(peaks: pd.DataFrame, teeth: Sequence[str]) -> list[Check]:
    """The Results' statements about Figs 3-4 (peak force at the two TMJs)."""
    out = contralateral_checks(peaks)
    tooth = peak_pivot(peaks, "tooth", teeth)
    for location, item in (("tmj_left", "Fig. 3"), ("tmj_right", "Fig. 4")):
        joint = peak_pivot(peaks, location, teeth)
        side = "left" if location == "tmj_left" else "right"
        # One test per direction: the statement covers the figure, which plots five.
        for d in ("occlusion", "protrusion", "retraction", "left", "right"):
            j, t = _relative_range(joint[d]), _relative_range(tooth[d])
            out.append(Check(
                item, f"{LOCATION_SHORT[location]}, {DIRECTION_LABELS[d].lower()} peak: the joint "
                "force \"varies relatively little with the location of the food particle\"",
                "(max − min) ÷ mean of the joint's peak over the teeth smaller than the same "
                "for the tooth's peak in that direction", bool(j < t),
                f"{j:.0%} at the joint against {t:.0%} at the tooth",
                short=f"{side} joint varies little ({DIRECTION_LABELS[d].lower()})"))
    return out


# ---------------------------------------------------------------- Figs 5-6: contributions
def contribution_matrix(table: pd.DataFrame, location: str) -> pd.DataFrame:
    """Contributions (N) at ``location``: a row per muscle (actuator order), a column per
    direction."""
    sub = table[table.location == location]
    wide = sub.pivot(index="muscle", columns="direction", values="contribution_N")
    return wide.reindex(index=list(ACTUATORS))


def contribution_wide(table: pd.DataFrame) -> pd.DataFrame:
    """All contributions, one row per location and muscle, one column per direction."""
    frames = []
    for location in table.location.unique():
        m = contribution_matrix(table, location)
        frames.append(m.reset_index().assign(location=location))
    out = pd.concat(frames, ignore_index=True)
    out.columns.name = None
    cols = ["location", "muscle", "occlusion", "protrusion", "retraction", "left", "right"]
    return out[[c for c in cols if c in out.columns]]


def mirror_difference(table: pd.DataFrame) -> float:
    """Largest |c(retraction) + c(protrusion)| and |c(right) + c(left)| (N): the opposite
    directions are the same regression with the force's sign reversed."""
    worst = 0.0
    for location in table.location.unique():
        m = contribution_matrix(table, location)
        for a, b in OPPOSITE.items():
            if a in m and b in m:
                worst = max(worst, float((m[a] + m[b]).abs().max()))
    return worst


def _drive(m: pd.DataFrame, directions: Sequence[str]) -> pd.Series:
    """Per muscle, its largest contribution over ``directions`` (for a whole axis this is
    its magnitude on the axis: it pushes one way or the other)."""
    return m[list(directions)].max(axis=1)


def _ranked(drive: pd.Series, k: int = 3) -> str:
    top = drive.sort_values(ascending=False).head(k)
    return ", ".join(f"{side_label(a)} {v:.1f} N" for a, v in top.items())


def _top(drive: pd.Series, group: Sequence[str]) -> bool:
    """The ``len(group)`` largest values of ``drive`` are exactly ``group``'s."""
    return set(drive.sort_values(ascending=False).index[: len(group)]) == set(group)


def _share(drive: pd.Series, group: Sequence[str]) -> float:
    """``group``'s share of the positive contributions."""
    pos = drive.clip(lower=0)
    return float(pos[list(group)].sum() / pos.sum())


def _pair(muscle: str) -> tuple[str, str]:
    return tuple(f"{muscle}_{s}" for s in SIDES)


def larger_muscles(params: JawParams) -> tuple[str, ...]:
    """The :data:`LARGER_MUSCLES` muscles with the largest maximum force."""
    return tuple(sorted(MUSCLE_NAMES, key=params.max_force, reverse=True)[:LARGER_MUSCLES])


def contribution_checks(table: pd.DataFrame, params: JawParams, tooth: str = "M1"
                        ) -> list[Check]:
    """The Results' statements about Figs 5 (force on the food) and 6 (left TMJ), each as a
    test on the contributions of :func:`jawlab.experiments.cases.contributions`.

    Readings: a statement about one direction (occlusion, protrusion, retraction) counts a
    muscle's signed contribution in that direction, so that a muscle pulling the other way
    does not count towards it; a statement about an axis ("lateral movements",
    "antero-posterior forces") counts the muscle's contribution in whichever of the two
    directions it pushes.  "Greatest"/"biggest"/"important" means the named muscles are
    the largest contributors; "dominated"/"mainly" means they give more than
    :data:`MAJORITY` of the positive contributions.
    """
    tooth_m = contribution_matrix(table, "tooth")
    tmj_m = contribution_matrix(table, "tmj_left")
    big = larger_muscles(params)
    big_act = [a for m in big for a in _pair(m)]
    big_names = " or ".join(muscle_label(m).lower() for m in big)
    out = []

    def larger_check(item: str, m: pd.DataFrame, where: str) -> Check:
        tops = {d: m[d].abs().idxmax() for d in FIGURE_DIRECTIONS}
        return Check(
            item, "\"the larger muscles dominate the force generation\"",
            f"in each panel ({', '.join(DIRECTION_LABELS[d].lower() for d in FIGURE_DIRECTIONS)})"
            f" the largest |contribution| is a {big_names} (the muscles with the largest maximum "
            "forces)",
            all(a in big_act for a in tops.values()),
            f"{where}: " + "; ".join(f"{DIRECTION_LABELS[d].lower()}: {side_label(a)} "
                                     f"{m.at[a, d]:.1f} N" for d, a in tops.items()),
            short=f"larger muscles dominate ({'joint' if item == 'Fig. 6' else 'tooth'})")

    # --- Fig. 5: the force on the food
    out.append(larger_check("Fig. 5", tooth_m, f"food at {tooth}"))
    drive = _drive(tooth_m, AXES["vertical"])
    group = _pair("temporalis")
    out.append(Check(
        "Fig. 5", "\"both temporalis muscles are important for occlusion\"",
        "the two temporalis muscles are the two largest contributors to the occlusal force",
        _top(drive, group), "largest: " + _ranked(drive), short='both temporalis for occlusion'))
    drive = _drive(tooth_m, AXES["lateral"])
    out.append(Check(
        "Fig. 5", "\"the contralateral temporalis muscle has the greatest contribution for "
        "lateral movements\"",
        "the right temporalis is the largest contributor on the lateral axis (either way)",
        _top(drive, ["temporalis_right"]), "largest: " + _ranked(drive),
        short='contralateral temporalis for lateral'))
    drive = _drive(tooth_m, ["protrusion"])
    share = _share(drive, _pair("masseter"))
    out.append(Check(
        "Fig. 5", "\"Protrusion is dominated by the masseters\"",
        f"the two masseters give more than {MAJORITY:.0%} of the positive protrusive "
        "contributions", share > MAJORITY, f"share {share:.0%}; largest: " + _ranked(drive),
        short='masseters for protrusion'))
    drive = _drive(tooth_m, ["retraction"])
    share = _share(drive, ["temporalis_left"])
    out.append(Check(
        "Fig. 5", "[retraction is dominated] \"by the ipsilateral temporalis\"",
        f"the left temporalis gives more than {MAJORITY:.0%} of the positive retractive "
        "contributions", share > MAJORITY, f"share {share:.0%}; largest: " + _ranked(drive),
        short='ipsilateral temporalis for retraction'))
    parts, ok = [], True
    for a in (*_pair("medial_pterygoid"), *_pair("lateral_pterygoid")):
        mag = {ax: float(tooth_m.loc[a, list(ds)].abs().max()) for ax, ds in AXES.items()}
        ok &= mag["lateral"] > mag["vertical"] and mag["lateral"] > mag["antero-posterior"]
        parts.append(f"{side_label(a)} {mag['lateral']:.1f}/{mag['vertical']:.1f}/"
                     f"{mag['antero-posterior']:.1f} N")
    out.append(Check(
        "Fig. 5", "\"The pterygoids are mainly involved in lateral movements\"",
        "each of the four pterygoids contributes more on the lateral axis than on the vertical "
        "or the antero-posterior one", bool(ok),
        "lateral/vertical/antero-posterior: " + "; ".join(parts), short='pterygoids for lateral'))

    # --- Fig. 6: the left TMJ
    out.append(larger_check("Fig. 6", tmj_m, "left TMJ"))
    drive = _drive(tmj_m, AXES["vertical"])
    out.append(Check(
        "Fig. 6", "\"the masseters have the biggest contribution to occlusive forces\" "
        "[at the TMJ]",
        "the two masseters are the two largest contributors to the left TMJ's occlusal force",
        _top(drive, _pair("masseter")),
        "largest: " + _ranked(drive) + f"; masseter R {tmj_m.at['masseter_right', 'occlusion']:.1f}"
        " N", short='masseters for joint compression'))
    drive = _drive(tmj_m, AXES["lateral"])
    group = [*_pair("temporalis"), *_pair("medial_pterygoid"), *_pair("lateral_pterygoid")]
    share = _share(drive, group)
    out.append(Check(
        "Fig. 6", "\"Lateral movements are again mainly caused by the temporalis and pterygoid "
        "muscles\"",
        f"temporalis and pterygoids give more than {MAJORITY:.0%} of the contributions on the "
        "lateral axis", share > MAJORITY,
        f"share {share:.0%} (masseters {_share(drive, _pair('masseter')):.0%}); largest: "
        + _ranked(drive), short='temporalis and pterygoids for joint lateral'))
    drive = _drive(tmj_m, AXES["antero-posterior"])
    share = _share(drive, _pair("masseter"))
    out.append(Check(
        "Fig. 6", "\"antero-posterior forces are dominated by the masseters\"",
        f"the two masseters give more than {MAJORITY:.0%} of the contributions on the "
        "antero-posterior axis", share > MAJORITY,
        f"share {share:.0%}; largest: " + _ranked(drive),
        short='masseters for joint antero-posterior'))
    return out


def contribution_bars(table: pd.DataFrame, location: str,
                      directions: Sequence[str] = FIGURE_DIRECTIONS) -> pd.DataFrame:
    """What a bar chart of Figs 5-6 draws: muscle, label, direction, contribution_N,
    contribution_se_N (0 for a muscle not retained), retained."""
    sub = table[(table.location == location) & table.direction.isin(directions)].copy()
    sub["label"] = sub.muscle.map(side_label)
    sub["contribution_se_N"] = sub.contribution_se_N.fillna(0.0)
    sub["muscle"] = pd.Categorical(sub.muscle, list(ACTUATORS))
    sub["direction"] = pd.Categorical(sub.direction, list(directions))
    sub = sub.sort_values(["muscle", "direction"])
    sub["muscle"] = sub.muscle.astype(str)
    sub["direction"] = sub.direction.astype(str)
    return sub[["muscle", "label", "direction", "contribution_N", "contribution_se_N",
                "retained"]].reset_index(drop=True)


# ---------------------------------------------------------------- the scorecard
#: What each item of the paper shows, and whether it is an input, a drawing or a result.
ITEMS: dict[str, tuple[str, str]] = {
    "Table 1": ("maximum muscle forces", "input"),
    "Table 2": ("landmark coordinates", "input"),
    "Table 3": ("sensitivity ranges and design", "input"),
    "Table 4": ("one-at-a-time sensitivity at M1", "result"),
    "Fig. 1": ("the model, drawn", "drawing"),
    "Fig. 2": ("peak forces at the tooth", "result"),
    "Fig. 3": ("peak forces at the left TMJ", "result"),
    "Fig. 4": ("peak forces at the right TMJ", "result"),
    "Figs 3–4": ("the two joints compared", "result"),
    "Fig. 5": ("muscle contributions at the tooth", "result"),
    "Fig. 6": ("muscle contributions at the left TMJ", "result"),
}


def scorecard(checks: Iterable[Check]) -> pd.DataFrame:
    """One row per table and figure of the paper: what it shows, the checks and how many
    hold, the same on each basis (``numbers_checks``, ``numbers_hold``,
    ``statement_checks``, ``statement_hold``), the mark on each basis (``numbers_mark``,
    ``statement_mark``: :func:`basis_mark`), the overall ``mark`` (:func:`overall_mark`)
    and the failed checks' short names (or ``all hold``)."""
    by_item: dict[str, list[Check]] = {k: [] for k in ITEMS}
    for c in checks:  # every check belongs to one item, so the counts add up
        by_item.setdefault(c.item, []).append(c)
    rows = []
    for item, cs in by_item.items():
        if not cs:
            raise ValueError(f"no checks for {item}")
        holds = [c.holds for c in cs]
        failed = [c.short or c.claim for c in cs if not c.holds]
        what, kind = ITEMS.get(item, ("", ""))
        row = {"item": item, "shows": what, "kind": kind, "checks": len(cs),
               "hold": int(sum(holds))}
        for basis in BASES:
            on = [c.holds for c in cs if c.basis == basis]
            row[f"{basis}_checks"], row[f"{basis}_hold"] = len(on), int(sum(on))
            row[f"{basis}_mark"] = basis_mark(on)
        row["mark"] = overall_mark(row["numbers_mark"], row["statement_mark"])
        assert row["mark"] == mark(holds)  # the rule of overall_mark, stated twice
        row["not_holding"] = "; ".join(failed) if failed else "all hold"
        rows.append(row)
    return pd.DataFrame(rows)


def paper_checks(params: JawParams, *, peaks: pd.DataFrame, table4: pd.DataFrame,
                 printed: pd.DataFrame, contributions: pd.DataFrame, drawing: JawDrawing,
                 groups: Sequence[Group], tooth: str = "M1",
                 solver: str = "static", peaks_other: pd.DataFrame | None = None,
                 other_solver: str = "dynamic") -> list[Check]:
    """Every check of the scorecard, in the paper's order: Tables 1-4, Fig. 1, Figs 2-4
    (``peaks``: a :func:`jawlab.experiments.cases.sweep` at every tooth; ``peaks_other``: the
    same at M1 with the other solver, if given), Figs 5-6 (``contributions``)."""
    teeth = teeth_front_to_back(params)
    out = [*table1_checks(params), *table2_checks(params), *table3_checks(groups),
           *table4_checks(table4, printed), *fig1_checks(params, drawing)]
    for location, item in (("tooth", "Fig. 2"), ("tmj_left", "Fig. 3")):
        out.append(m1_check(peaks, location, printed, item, solver))
        if peaks_other is not None:
            out.append(m1_check(peaks_other, location, printed, item, other_solver))
    out += fig2_checks(peaks, teeth)
    out += fig34_checks(peaks, teeth)
    out += contribution_checks(contributions, params, tooth)
    order = {k: i for i, k in enumerate(ITEMS)}
    return sorted(out, key=lambda c: order.get(c.item, len(order)))


def mark_counts(card: pd.DataFrame, column: str = "mark") -> dict[str, int]:
    """How many items got each mark in ``column`` (``mark``, ``numbers_mark`` or
    ``statement_mark``); keys with underscores: reproduced, partly, not_reproduced, and
    ``n_a`` for :data:`NOT_APPLICABLE` when ``column`` is a basis's."""
    marks = MARKS if column == "mark" else (*MARKS, NOT_APPLICABLE)
    return {m.replace(" ", "_").replace("/", "_"): int((card[column] == m).sum())
            for m in marks}


def stiffness_rows(ours: pd.DataFrame, printed: pd.DataFrame) -> pd.DataFrame:
    """Table 4's two stiffness rows, ours beside the printed ones, cell by cell."""
    m = compare_table4(ours, printed)
    m = m[m.parameter.isin(["tmj_stiffness", "food_stiffness"])]
    return m[["parameter", "location", "direction", "min_N", "max_N", "percent",
              "published_min_N", "published_max_N", "published_percent",
              "worst_abs_diff_N"]].reset_index(drop=True)


def compared_words(value: float, other: float) -> str:
    """How ``value`` compares with ``other``, in words: "about as much as" within the factor
    :data:`ABOUT_AS_MUCH`, else "more than" or "less than"."""
    lo, hi = ABOUT_AS_MUCH
    if value == other:
        return "as much as"
    if other > 0 and lo <= value / other <= hi:
        return "about as much as"
    return "more than" if value > other else "less than"


def unchanged_printed_cells(printed: pd.DataFrame, parameter: str = "food_stiffness") -> int:
    """Cells of a printed Table 4 row whose minimum and maximum both equal the printed best
    estimate."""
    best = printed[printed.parameter == "best_estimate"].set_index(
        ["location", "direction"]).min_N
    row = printed[printed.parameter == parameter].set_index(["location", "direction"])
    same = (row.min_N == best.reindex(row.index)) & (row.max_N == best.reindex(row.index))
    return int(same.sum())


# ---------------------------------------------------------------- discussion: sensitivity
def robustness(ours: pd.DataFrame, printed: pd.DataFrame) -> pd.DataFrame:
    """Per output (location x direction): the input with the largest one-at-a-time effect
    and its percentage, ours and the paper's, and whether each is flagged (***)."""
    m = compare_table4(ours, printed)
    rows = []
    for (loc, d), sub in m.groupby(["location", "direction"], sort=False):
        o = sub.loc[sub.percent.idxmax()]
        p = sub.loc[sub.published_percent.idxmax()]
        rows.append({"location": loc, "direction": d,
                     "ours_parameter": o.parameter, "ours_percent": float(o.percent),
                     "printed_parameter": p.parameter,
                     "printed_percent": float(p.published_percent),
                     "ours_flagged": int((sub.percent > FLAG_PERCENT).sum()),
                     "printed_flagged": int((sub.published_percent > FLAG_PERCENT).sum())})
    return pd.DataFrame(rows)


def reliability_order(t4: pd.DataFrame, percent: str = "percent",
                      exclude: Sequence[str] = ()) -> dict[str, float]:
    """The largest one-at-a-time percentage at the tooth for the occlusal, the lateral (left
    or right) and the antero-posterior (protrusive or retractive) peak."""
    sub = t4[(t4.location == "tooth") & ~t4.parameter.isin(list(exclude))
             & (t4.parameter != "best_estimate")]
    return {axis: float(sub[sub.direction.isin(ds)][percent].max()) for axis, ds in AXES.items()}


def discussion_checks(peaks: pd.DataFrame, loads: pd.DataFrame, ours_t4: pd.DataFrame,
                      printed_t4: pd.DataFrame, stiffness_ranges: pd.DataFrame) -> list[Check]:
    """Claims of the paper's Discussion that jawlab's numbers can test: ``peaks`` a sweep
    over the teeth, ``loads`` :func:`total_tmj_load`, ``ours_t4`` our Table 4 (at the tooth
    the other chapters use), ``printed_t4`` the paper's, ``demo`` :func:`stiffness_demo`."""
    from jawlab.paper.published import OCCLUSAL_M1_COMPARISONS

    out = []
    paper_m1 = next(v for k, v in OCCLUSAL_M1_COMPARISONS.items() if k.startswith("this model"))
    ours_m1 = peak_value(peaks, "M1", "tooth", "occlusion")
    out.append(Check(
        "Discussion", "\"The value for peak surface-normal bite force at M1 for this model is "
        f"{paper_m1:.0f} N\"",
        f"ours, rounded to whole newtons, within {BEST_TOLERANCE_N:g} N",
        abs(float(whole_newtons(ours_m1)) - paper_m1) <= BEST_TOLERANCE_N,
        f"ours {ours_m1:.1f} N",
        short='M1 occlusal force', basis="numbers"))
    # The paper's claim is about M1, whatever tooth the other analyses use.
    ratio = peak_value(peaks, "M1", "tmj_left", "occlusion") / peak_value(
        peaks, "M1", "tmj_right", "occlusion")
    lo, hi = HALF_BAND
    out.append(Check(
        "Discussion", "\"At the M1 level, the working side TMJ load is approximately half "
        "that on the balancing side\"",
        f"left ÷ right occlusal TMJ peak between {lo:g} and {hi:g}", lo <= ratio <= hi,
        f"{ratio:.2f} (Smith's figure, as the paper quotes it: {SMITH_RATIO[0]:g} to "
        f"{SMITH_RATIO[1]:g})",
        short='working side about half'))
    claim = ("\"The total TMJ reaction force is certainly highest when the load is on the "
             "incisors\"")
    why = ("the paper does not say which total it means; its Figs 3–4 plot components, and "
           "Hylander's measurements, which it cites, are of joint compression, so both "
           "readings are tested")
    for column, reading, summed, word in (
            ("occlusal_sum_N", "the joints' compressive (occlusal) components",
             "occlusal components", "compression"),
            ("magnitude_sum_N", "the joints' force magnitudes", "force magnitudes",
             "magnitude")):
        top = loads.loc[loads[column].idxmax()]
        out.append(Check(
            "Discussion", f"{claim}, read as {reading}",
            f"the largest sum of the two joints' {summed} (same pattern) with the food on "
            f"{' or '.join(INCISORS)}; {why}", top.tooth in INCISORS,
            f"highest with the food on {top.tooth} ({top[column]:.0f} N)",
            short=f"total joint load highest at incisors ({word})"))
    row = ours_t4[(ours_t4.parameter == "tmj_stiffness") & (ours_t4.location == "tooth")
                  & (ours_t4.direction == "retraction")].iloc[0]
    out.append(Check(
        "Discussion", "\"The peak retractive force is also sensitive to the choice of stiffness "
        "coefficient in the TMJ\"",
        f"the TMJ-stiffness cell for the retractive peak is flagged (over {FLAG_PERCENT:g} %)",
        bool(row.percent > FLAG_PERCENT),
        f"{row.min_N:.0f} to {row.max_N:.0f} N, {row.percent:.0f} %",
        short='retraction sensitive to TMJ stiffness'))
    ranges = stiffness_ranges
    food = ranges[(ranges.case == "food") & (ranges.location == "tooth")].range_N.max()
    tmj = ranges[(ranges.case == "tmj") & (ranges.location == "tooth")].range_N.max()
    food_pct = ours_t4[ours_t4.parameter == "food_stiffness"].percent.max()
    out.append(Check(
        "Discussion", "\"the food constraint stiffness value has so little effect\"",
        f"no cell of our food-stiffness row of Table 4 above {CELL_TOLERANCE_N:g} N of range",
        bool((ours_t4[ours_t4.parameter == "food_stiffness"].eval("max_N - min_N")
              <= CELL_TOLERANCE_N).all()),
        f"largest range at the tooth {food:.0f} N (TMJ stiffness: {tmj:.0f} N); largest "
        f"percentage {food_pct:.0f} %",
        short='food stiffness harmless'))
    order = reliability_order(ours_t4)
    printed = reliability_order(printed_t4, percent="percent")
    out.append(Check(
        "Discussion", "\"peak occlusive forces are highly reliable; peak lateral forces somewhat "
        "less so; and peak AP forces on the food particle show large variability\"",
        "largest one-at-a-time percentage at the tooth: occlusal < lateral < antero-posterior",
        order["vertical"] < order["lateral"] < order["antero-posterior"],
        f"ours {order['vertical']:.0f} % < {order['lateral']:.0f} % < "
        f"{order['antero-posterior']:.0f} % (printed: {printed['vertical']:.0f}, "
        f"{printed['lateral']:.0f}, {printed['antero-posterior']:.0f} %)",
        short='reliability order'))
    return out


def _distal_check(wide: pd.DataFrame, distal: list[str], larger: str, smaller: str,
                  statement: str, rule: str, ratio_label: str, short: str) -> Check:
    """Fig. 2 statement: the ``larger`` peak exceeds the ``smaller`` one at every distal tooth."""
    more = wide[larger] > wide[smaller]
    evidence = (", ".join(f"{t} {wide.at[t, larger]:.0f}/{wide.at[t, smaller]:.0f} N"
                          for t in distal)
                + f" ({ratio_label}); at all teeth {int(more.sum())} of {len(wide)}")
    return Check("Fig. 2", statement, rule, bool(distal) and bool(more[distal].all()), evidence,
                 short=short)
