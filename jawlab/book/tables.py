"""Tables and summaries the book shows, shaped from jawlab's parameters and results.

The book's notebooks call these and plot; nothing here solves or draws.  Every
function returns a tidy :class:`pandas.DataFrame` (or plain floats) so that the
same numbers feed a figure, a downloadable CSV and the glued prose.

Published values (what the paper quotes) come from :mod:`jawlab.paper.published` and
``jawlab/data/table1_published.toml`` and are only ever shown next to jawlab's own
numbers, never computed with.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from jawlab.model.directions import DIRECTIONS, LOCATIONS
from jawlab.model.names import (
    DIRECTION_LABELS,
    DIRECTION_ORDER,
    LANDMARK_NAMES,
    LOCATION_SHORT,
    SHEAR_DIRECTIONS,
    TOOTH_NAMES,
    muscle_label,
)
from jawlab.model.params import MUSCLE_NAMES, SIDES, JawParams, mirror
from jawlab.paper.published import published_table1
from jawlab.paper.readings import (  # noqa: F401  (peak_pivot: for the pages)
    balancing_larger_cases,
    peak_pivot,
    peak_value,
    tmj_sides,
)

KGF = 9.80665  # N per kilogram-force (standard gravity)


def in_page_order(frame: pd.DataFrame) -> pd.DataFrame:
    """Rows with ``location`` and ``direction`` in the book's order (tooth, left TMJ, right
    TMJ; occlusal, protrusive, retractive, left, right; any other pair last), ties kept in
    their order."""
    order = {(loc, d): i for i, (loc, d) in
             enumerate((loc, d) for loc in LOCATIONS for d in DIRECTION_ORDER)}
    key = [order.get((a, b), len(order))
           for a, b in zip(frame.location, frame.direction, strict=True)]
    return frame.iloc[np.argsort(key, kind="stable")]

def kgf_to_newton(kgf: float) -> float:
    """Kilogram-force to newtons (standard gravity)."""
    return kgf * KGF


# ---------------------------------------------------------------- model tables
def muscle_table(params: JawParams) -> pd.DataFrame:
    """Table 1: each muscle's maximum force (jawlab's input) next to the paper's Table 1.

    ``force_per_area`` is jawlab's force divided by the published cross-section, i.e. the
    intrinsic strength the two together imply (the paper quotes 37 N/cm^2).
    """
    pub = published_table1()["muscles"]
    rows = []
    for muscle in MUSCLE_NAMES:
        force = params.max_force(muscle)
        rows.append({
            "muscle": muscle_label(muscle),
            "max_force_N": force,
            "published_pcsa_cm2": pub[muscle]["pcsa"],
            "published_max_force_N": pub[muscle]["max_force"],
            "force_per_area_N_per_cm2": force / pub[muscle]["pcsa"],
        })
    return pd.DataFrame(rows)


def intrinsic_strength_check(params: JawParams) -> dict[str, float]:
    """jawlab's muscle forces over the paper's cross-sections (the strength they imply),
    against the intrinsic strength the paper's text quotes.

    ``implied_*_N_per_cm2``: range over the muscles; ``implied_N_per_m2``: their mean;
    ``quoted_*``: the paper's value in both units; ``quoted_over_implied``: their ratio.
    """
    table = muscle_table(params)
    implied = table["force_per_area_N_per_cm2"]
    quoted = float(published_table1()["intrinsic_strength"])  # N/m^2
    mean_si = float(implied.mean()) * 1e4  # N/cm^2 -> N/m^2
    return {
        "implied_min_N_per_cm2": float(implied.min()),
        "implied_max_N_per_cm2": float(implied.max()),
        "implied_N_per_m2": mean_si,
        "quoted_N_per_m2": quoted,
        "quoted_N_per_cm2": quoted * 1e-4,
        "quoted_over_implied": quoted / mean_si,
    }


def total_max_force(params: JawParams) -> float:
    """Sum of the maximum forces of all eight muscles (N)."""
    return float(sum(params.max_force(m) for m in MUSCLE_NAMES) * len(SIDES))


def landmark_table(params: JawParams) -> pd.DataFrame:
    """Table 2: the landmark coordinates (cm) the model is built from, both sides."""
    rows = []

    def add(bone: str, landmark: str, role: str, side: str, point_m: np.ndarray) -> None:
        x, y, z = (point_m * 100.0).tolist()
        rows.append({"bone": bone, "landmark": landmark, "function": role, "side": side,
                     "x_cm": x, "y_cm": y, "z_cm": z})

    def both(bone: str, landmark: str, role: str, point: np.ndarray) -> None:
        for side in SIDES:
            add(bone, landmark, role, side, point if side == "left" else mirror(point))

    for muscle in MUSCLE_NAMES:
        both("Skull", LANDMARK_NAMES[muscle][0], f"Origin of {muscle_label(muscle).lower()}",
             params.origin(muscle))
    for muscle in MUSCLE_NAMES:
        both("Mandible", LANDMARK_NAMES[muscle][1], f"Insertion of {muscle_label(muscle).lower()}",
             params.insertion(muscle))
    both("Mandible", "Condyle", "Temporomandibular joint", params.tmj_left)
    for tooth in params.teeth:
        add("Mandible", TOOTH_NAMES.get(tooth, tooth), f"Bite point {tooth}", "left",
            params.tooth(tooth))
    return pd.DataFrame(rows)


def mechanics_table(params: JawParams) -> pd.DataFrame:
    """The remaining inputs: mandible mass properties, springs and gravity, with units."""
    com = params.centre_of_mass * 100.0
    tmj = params.tmj_left * 100.0
    rows = [
        ("Mandible mass", params.mass, "kg"),
        ("Moment of inertia about x (buccolingual)", params.inertia[0], "kg m²"),
        ("Moment of inertia about y (vertical)", params.inertia[1], "kg m²"),
        ("Moment of inertia about z (antero-posterior)", params.inertia[2], "kg m²"),
        ("Centre of mass relative to the condyles, y (superior +)", com[1] - tmj[1], "cm"),
        ("Centre of mass relative to the condyles, z (anterior +)", com[2] - tmj[2], "cm"),
        ("TMJ spring stiffness (each side)", params.tmj_stiffness, "N/m"),
        ("TMJ spring damping", params.tmj_damping, "N s/m"),
        ("Food spring stiffness", params.food_stiffness, "N/m"),
        ("Food spring damping", params.food_damping, "N s/m"),
        ("Gravity (along −y)", params.gravity, "m/s²"),
    ]
    return pd.DataFrame(rows, columns=["parameter", "value", "unit"])


# ---------------------------------------------------------------- peak forces
def pattern_sides(pattern: str) -> dict[str, str]:
    """Which sides of each muscle a pattern switches on: ``{"temporalis": "L + R", ...}``
    (``–`` for neither)."""
    on = set() if pattern == "none" else set(pattern.split("+"))
    out = {}
    for muscle in MUSCLE_NAMES:
        sides = [side[0].upper() for side in SIDES if f"{muscle}_{side}" in on]
        out[muscle] = " + ".join(sides) if sides else "–"
    return out


def peaks_at(peaks: pd.DataFrame, tooth: str, poses: pd.DataFrame | None = None
             ) -> pd.DataFrame:
    """The fifteen peaks with the food at ``tooth``, and for each muscle the sides switched
    on in the pattern that gives the peak (``pattern``: jawlab's name of that pattern).
    ``poses`` (a joint model's :func:`~jawlab.experiments.joints.pose_table` at ``tooth``):
    adds ``free``, the condyle the peak's equilibrium leaves out of its fossa (``none``,
    ``left``, ``right`` or ``both``)."""
    sub = peaks[peaks["tooth"] == tooth].copy()
    if poses is not None:
        sub = sub.merge(poses[["location", "direction", "free"]], on=["location", "direction"],
                        how="left", validate="one_to_one")
    sub["location"] = pd.Categorical(sub["location"], ["tooth", "tmj_left", "tmj_right"])
    sub["direction"] = pd.Categorical(sub["direction"], list(DIRECTION_ORDER))
    sub = sub.sort_values(["location", "direction"])
    sides = pd.DataFrame([pattern_sides(p) for p in sub["pattern"]])
    return pd.concat([
        pd.DataFrame({"location": sub["location"].astype(str).map(LOCATION_SHORT).to_numpy(),
                      "direction": sub["direction"].astype(str).map(DIRECTION_LABELS).to_numpy(),
                      "force_N": sub["force_N"].to_numpy()}),
        sides,
        pd.DataFrame({"pattern": sub["pattern"].to_numpy(),
                      **({} if poses is None else {"free": sub["free"].to_numpy()})}),
    ], axis=1)


#: Table P2's mark of a peak whose equilibrium leaves a condyle free (the sides' letters,
#: as the muscle columns write them).
FREE_MARKS = {"none": "", "left": "L", "right": "R", "both": "L + R"}


def peak_force_marked(at: pd.DataFrame) -> list[str]:
    """Table P2's force column (:func:`peaks_at` with ``free``) as shown: each force to
    0.1 N, with the free condyle's side as a superscript (HTML) where there is one."""
    return ["–" if force != force else
            f"{force:.1f}" + (f"<sup>{FREE_MARKS[free]}</sup>" if FREE_MARKS.get(free) else "")
            for force, free in zip(at.force_N, at.free, strict=True)]


def free_pivot(poses: pd.DataFrame, location: str, teeth: Sequence[str]) -> pd.DataFrame:
    """Which condyle each peak's equilibrium leaves free at one location, laid out as
    :func:`peak_pivot` (``poses``: :func:`~jawlab.experiments.joints.pose_table` rows of
    every tooth, with a ``tooth`` column)."""
    renamed = poses.rename(columns={"free": "force_N"})
    return peak_pivot(renamed[["tooth", "location", "direction", "force_N"]], location, teeth)


def marked_pivot(wide: pd.DataFrame, free: pd.DataFrame) -> pd.DataFrame:
    """A :func:`peak_pivot` table as shown under a one-sided joint: each force to 0.1 N,
    with the free condyle's side as a superscript where ``free`` (:func:`free_pivot`)
    names one."""
    out = wide.copy()
    for d in DIRECTION_ORDER:
        out[d] = peak_force_marked(pd.DataFrame({"force_N": wide[d], "free": free[d]}))
    return out


def peaks_tidy(peaks: pd.DataFrame, location: str, teeth: Sequence[str],
               poses: pd.DataFrame | None = None) -> pd.DataFrame:
    """The peaks at one ``location`` as a download: one row per tooth and direction
    (``tooth, location, direction, peak_N``), teeth front to back, directions as the
    tables order them; the page shows the same numbers as :func:`peak_pivot`.  ``poses``
    (as :func:`free_pivot`'s): adds ``free``, the condyle each peak's equilibrium leaves
    free."""
    sub = peaks[peaks["location"] == location]
    if poses is not None:
        sub = sub.merge(poses[["tooth", "location", "direction", "free"]],
                        on=["tooth", "location", "direction"], how="left", validate="one_to_one")
    order = {t: i for i, t in enumerate(teeth)}
    rank = {d: i for i, d in enumerate(DIRECTION_ORDER)}
    sub = sub.assign(_t=sub["tooth"].map(order), _d=sub["direction"].map(rank))
    sub = sub.sort_values(["_t", "_d"])
    columns = ["tooth", "location", "direction", "force_N", *(["free"] if poses is not None
                                                              else [])]
    return sub[columns].rename(columns={"force_N": "peak_N"}).reset_index(drop=True)


def occlusal_to_shear(peaks: pd.DataFrame) -> pd.DataFrame:
    """Per tooth: peak occlusal force over the largest and the mean peak shearing force."""
    tooth = peaks[peaks["location"] == "tooth"].pivot(
        index="tooth", columns="direction", values="force_N")
    shear = tooth[list(SHEAR_DIRECTIONS)]
    out = pd.DataFrame({
        "occlusion_over_max_shear": tooth["occlusion"] / shear.max(axis=1),
        "occlusion_over_mean_shear": tooth["occlusion"] / shear.mean(axis=1),
    })
    return out.reset_index()


def count_greater(wide: pd.DataFrame, a: str, b: str) -> int:
    """Rows (teeth) of a :func:`peak_pivot` table where direction ``a`` exceeds ``b``."""
    return int((wide[a] > wide[b]).sum())


def balancing_larger(peaks: pd.DataFrame, direction: str | None = None) -> tuple[int, int]:
    """(cases where the right, balancing-side TMJ peak exceeds the left one, cases), over
    every tooth and direction, or every tooth for one ``direction``."""
    return balancing_larger_cases(peaks, None if direction is None else [direction])


def working_over_balancing(peaks: pd.DataFrame, tooth: str, direction: str = "occlusion"
                           ) -> float:
    """Left (working-side) over right (balancing-side) TMJ peak, food at ``tooth``."""
    return (peak_value(peaks, tooth, "tmj_left", direction)
            / peak_value(peaks, tooth, "tmj_right", direction))


# ---------------------------------------------------------------- solver comparison
def solver_differences(static: Sequence, dynamic: Sequence) -> pd.DataFrame:
    """One row per case (tooth x activation pattern): the largest absolute difference (N)
    between the two solvers over the nine force components (food, left and right TMJ),
    given two sequences of :class:`jawlab.solvers.Equilibria` (results, not a solver),
    and the same per location."""
    frames = []
    for a, b in zip(static, dynamic, strict=True):
        if a.tooth != b.tooth or len(a) != len(b) or not np.array_equal(a.activation, b.activation):
            raise ValueError("the two solvers' results are not for the same cases")
        per = {loc: np.abs(a.force(loc) - b.force(loc)).max(axis=1)
               for loc in ("tooth", "tmj_left", "tmj_right")}
        frames.append(pd.DataFrame({
            "tooth": a.tooth,
            "pattern": a.patterns,
            "max_abs_diff_N": np.max(np.stack(list(per.values())), axis=0),
            **{f"{loc}_max_abs_diff_N": v for loc, v in per.items()},
            "static_occlusal_N": a.force("tooth")[:, DIRECTIONS["occlusion"][0]],
        }))
    return pd.concat(frames, ignore_index=True)


def largest_force(equilibria: Sequence) -> float:
    """The largest force magnitude (N) at the tooth or either TMJ over all cases."""
    return float(max(np.linalg.norm(eq.force(loc), axis=1).max()
                     for eq in equilibria for loc in ("tooth", "tmj_left", "tmj_right")))


def contributions_tidy(wide: pd.DataFrame) -> pd.DataFrame:
    """:func:`jawlab.paper.scorecard.contribution_wide` as a download: one row per location,
    muscle and direction (``location, muscle, direction, contribution_N``), in the page's
    row order."""
    directions = [d for d in DIRECTION_ORDER if d in wide.columns]
    long = wide.reset_index(drop=True).reset_index(names="_row").melt(
        id_vars=["_row", "location", "muscle"], value_vars=directions, var_name="direction",
        value_name="contribution_N")
    rank = {d: i for i, d in enumerate(directions)}
    long = long.assign(_d=long["direction"].map(rank)).sort_values(["_row", "_d"])
    return long[["location", "muscle", "direction", "contribution_N"]].reset_index(drop=True)


def largest_force_by_tooth(equilibria: Sequence) -> pd.Series:
    """Per tooth (the food's): the largest force magnitude (N, the length of the force
    vector, not one of its components) at the tooth or either TMJ over the cases."""
    return pd.Series({eq.tooth: float(max(np.linalg.norm(eq.force(loc), axis=1).max()
                                          for loc in ("tooth", "tmj_left", "tmj_right")))
                      for eq in equilibria}, name="largest_force_N")


def difference_summary(diffs: pd.DataFrame, teeth: Sequence[str],
                       largest: pd.Series | None = None) -> pd.DataFrame:
    """Per tooth: median, 95th percentile and maximum of the per-case difference (N), and
    (given ``largest``, :func:`largest_force_by_tooth`) the largest force for scale."""
    g = diffs.groupby("tooth")["max_abs_diff_N"]
    out = pd.DataFrame({
        "cases": g.size(),
        "median_N": g.median(),
        "p95_N": g.quantile(0.95),
        "max_N": g.max(),
    })
    if largest is not None:
        out["largest_force_N"] = largest.reindex(out.index)
    out.index.name = "tooth"
    return out.reindex([t for t in teeth if t in out.index]).reset_index()


def m1_occlusal_comparison(ours: dict[str, float]) -> pd.DataFrame:
    """Peak occlusal force at M1: jawlab's values (``label -> N``) above the values the
    paper quotes in its Discussion (:data:`jawlab.paper.published.OCCLUSAL_M1_COMPARISONS`).

    ``edition_over_source``: jawlab's first value divided by each row's force.
    """
    from jawlab.paper.published import OCCLUSAL_M1_COMPARISONS

    rows = [{"source": f"{label} (this edition)", "kind": "this edition", "force_N": float(v)}
            for label, v in ours.items()]
    for label, force in OCCLUSAL_M1_COMPARISONS.items():
        low = label.lower()
        kind = ("experiment" if low.startswith("experiment")
                else "paper's model" if low.startswith("this model") else "other model")
        rows.append({"source": label, "kind": kind, "force_N": float(force)})
    table = pd.DataFrame(rows)
    table["edition_over_source"] = float(next(iter(ours.values()))) / table["force_N"]
    return table


def summarise_m1(table: pd.DataFrame) -> dict[str, float]:
    """Numbers the text quotes from :func:`m1_occlusal_comparison`: the paper's model, the
    experiment, the range of the other models, and jawlab's first value over each."""
    ours = float(table.loc[table["kind"] == "this edition", "force_N"].iloc[0])
    paper = float(table.loc[table["kind"] == "paper's model", "force_N"].iloc[0])
    experiment = float(table.loc[table["kind"] == "experiment", "force_N"].iloc[0])
    others = table.loc[table["kind"] == "other model", "force_N"]
    return {
        "paper": paper, "experiment": experiment,
        "others_min": float(others.min()), "others_max": float(others.max()),
        "ratio_paper": ours / paper, "ratio_experiment": ours / experiment,
        "diff_paper": ours - paper, "percent_paper": 100.0 * (ours - paper) / paper,
    }




def recruitment_comparison(recruited: pd.DataFrame, peaks: pd.DataFrame) -> pd.DataFrame:
    """Per input and joint load: Table 4's statistic of the recruited load (``recruited``,
    :func:`jawlab.experiments.optimize.recruitment_oat_table`) beside that of the peak
    (``peaks``, a Table 4 of the one-at-a-time analysis), as ``percent_recruited`` /
    ``percent_peak``, with each range and best estimate in newtons."""
    keys = ["parameter", "location", "direction"]

    def shaped(table: pd.DataFrame, which: str) -> pd.DataFrame:
        return table[keys].assign(**{
            f"percent_{which}": table.percent, f"best_{which}_N": table.best_N,
            f"range_{which}_N": table.max_N - table.min_N})

    out = shaped(recruited, "recruited").merge(shaped(peaks, "peak"), on=keys)
    return out.assign(unreached=recruited.set_index(keys).unreached.reindex(
        pd.MultiIndex.from_frame(out[keys])).to_numpy())
