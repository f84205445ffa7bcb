"""How far the jaw moves: the displacement of each condyle and of the bite point, and the
mandible's rotation, at every equilibrium.

The springs of the model have zero rest length, so a joint can carry a force only by
moving: each point's displacement is its world position at equilibrium minus its rest
position, computed here from the pose (centre of mass and orientation).  For a spring
point it must equal the spring's force divided by its stiffness, which the tests check.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from jawlab.experiments.cases import CaseResults, solve_cases
from jawlab.experiments.sweep import sweep_forces
from jawlab.model.compiled import quat_to_mat, quat_to_rotvec
from jawlab.model.inputs import paper_groups
from jawlab.model.params import JawParams, mirror
from jawlab.model.patterns import N_PATTERNS, pattern_name
from jawlab.solvers.registry import DEFAULT_SOLVER, solve_teeth
from jawlab.solvers.result import EQUILIBRIUM_WORDS, Equilibria, free_condyles_mask

if TYPE_CHECKING:
    from jawlab.experiments.execute import Executor

#: The points whose displacement is reported, in column order.
POINTS = ("condyle_left", "condyle_right", "bite")
#: The pattern with every muscle on.
ALL_MUSCLES = N_PATTERNS - 1

EQUILIBRIA_COLUMNS = [
    "pattern", "muscles",
    "food_x_N", "food_y_N", "food_z_N",
    "tmj_left_x_N", "tmj_left_y_N", "tmj_left_z_N",
    "tmj_right_x_N", "tmj_right_y_N", "tmj_right_z_N",
    *[f"{p}_d{a}_mm" for p in POINTS for a in "xyz"],
    "rotation_deg",
]


def rest_points(params: JawParams, tooth: str) -> dict[str, np.ndarray]:
    """Rest positions (m) of the two condyles and the bite point at ``tooth``."""
    return {"condyle_left": params.tmj_left, "condyle_right": mirror(params.tmj_left),
            "bite": params.tooth(tooth)}


def point_displacements(params: JawParams, tooth: str, qpos: np.ndarray
                        ) -> dict[str, np.ndarray]:
    """Displacement (m, (n, 3)) of each point of :data:`POINTS` at poses ``qpos`` (n, 7:
    centre of mass and orientation quaternion): its world position minus its rest position."""
    qpos = np.atleast_2d(np.asarray(qpos, dtype=float))
    com0 = params.centre_of_mass
    rot = quat_to_mat(qpos[:, 3:7])
    return {name: qpos[:, :3] + np.einsum("nij,j->ni", rot, p0 - com0) - p0
            for name, p0 in rest_points(params, tooth).items()}


def rotation_angle(qpos: np.ndarray) -> np.ndarray:
    """The mandible's rotation angle (rad, (n,)) from its rest orientation."""
    qpos = np.atleast_2d(np.asarray(qpos, dtype=float))
    return np.linalg.norm(quat_to_rotvec(qpos[:, 3:7]), axis=1)


def equilibria_frame(params: JawParams, eq: Equilibria) -> pd.DataFrame:
    """One row per pattern of ``eq``: the forces (N), the displacements of the condyles and
    the bite point (mm) and the rotation angle (degrees); columns :data:`EQUILIBRIA_COLUMNS`."""
    patterns = eq.patterns
    data: dict[str, object] = {"pattern": patterns.astype(int),
                               "muscles": [pattern_name(p) for p in patterns]}
    for location in ("food", "tmj_left", "tmj_right"):
        force = getattr(eq, location)
        for k, axis in enumerate("xyz"):
            data[f"{location}_{axis}_N"] = force[:, k]
    for name, d in point_displacements(params, eq.tooth, eq.qpos).items():
        for k, axis in enumerate("xyz"):
            data[f"{name}_d{axis}_mm"] = 1e3 * d[:, k]
    data["rotation_deg"] = np.degrees(rotation_angle(eq.qpos))
    if eq.equilibrium is None:  # the paper's spring: one equilibrium every pattern
        return pd.DataFrame(data, columns=EQUILIBRIA_COLUMNS)
    data["equilibrium"] = [EQUILIBRIUM_WORDS[int(c)] for c in eq.equilibrium]
    return pd.DataFrame(data, columns=[*EQUILIBRIA_COLUMNS, "equilibrium"])


def equilibria_table(params: JawParams, tooth: str, solver: str = DEFAULT_SOLVER, *,
                     threads: int | None = None) -> pd.DataFrame:
    """Every one of the 256 patterns at ``tooth`` solved now: forces, displacements and the
    rotation (:func:`equilibria_frame`), in pattern order."""
    tooth = params.bite_point(tooth)
    (eq,) = solve_teeth(params, [tooth], solver=solver, threads=threads)
    return equilibria_frame(params, eq).sort_values("pattern", ignore_index=True)


# ------------------------------------------------------------------ the book's summary
SUMMARY_COLUMNS = ["condyle_left_mm", "condyle_right_mm", "condyle_up_mm", "condyle_forward_mm",
                   "bite_mm", "rotation_deg"]


def displacement_magnitudes(params: JawParams, tooth: str, qpos: np.ndarray) -> pd.DataFrame:
    """Per pose: the length (mm) of each point's displacement, the larger upward (+y) and
    forward (+z) component of the two condyles' (mm), and the rotation angle (degrees)."""
    d = point_displacements(params, tooth, qpos)
    out = {f"{name}_mm": 1e3 * np.linalg.norm(d[name], axis=1) for name in POINTS}
    both = np.stack([d["condyle_left"], d["condyle_right"]])
    out["condyle_up_mm"] = 1e3 * both[..., 1].max(axis=0)
    out["condyle_forward_mm"] = 1e3 * both[..., 2].max(axis=0)
    out["rotation_deg"] = np.degrees(rotation_angle(qpos))
    return pd.DataFrame(out, columns=SUMMARY_COLUMNS)


def free_condyles(params: JawParams, tmj_left: np.ndarray, tmj_right: np.ndarray
                  ) -> np.ndarray | None:
    """(n, 2) left and right: the condyles the one-sided joint leaves free in each
    equilibrium (:func:`~jawlab.solvers.result.free_condyles_mask`), None for the paper's
    spring, whose condyles always carry their stretch's force.  A free condyle's travel
    carries no joint force, and the mandible pivots about the other one, so the book's
    displacement summary counts only the equilibria with both condyles seated (the joint
    chapter shows how far the others go)."""
    if params.tmj_model == "spring":
        return None
    return free_condyles_mask(tmj_left, tmj_right)


def _summary_rows(results: CaseResults, labels: Sequence[dict]) -> list[dict]:
    rows = []
    for i, ((params, tooth), label) in enumerate(zip(results.cases, labels, strict=True)):
        mags = displacement_magnitudes(params, tooth, results.qpos[i])
        free = free_condyles(params, results.tmj_left[i], results.tmj_right[i])
        if free is not None:  # only the equilibria with both condyles seated
            mags[free.any(axis=1)] = np.nan
        # Row k of the stored arrays is pattern k (solve_cases solves activations() in order).
        peak = mags.max()
        rows.append({**label, "tooth": tooth, "statistic": "peak",
                     **{c: float(peak[c]) for c in SUMMARY_COLUMNS}})
        everything = mags.iloc[ALL_MUSCLES]
        rows.append({**label, "tooth": tooth, "statistic": "all_muscles",
                     **{c: float(everything[c]) for c in SUMMARY_COLUMNS}})
    return rows


def stiffness_levels() -> dict[str, tuple[float, ...]]:
    """The paper's one-at-a-time levels (N/m) of the TMJ and food stiffnesses."""
    return {g.name: tuple(float(v) for v in g.levels) for g in paper_groups()
            if g.kind == "stiffness"}


@dataclass
class DisplacementSummary:
    """How far the jaw moves at equilibrium.

    ``by_tooth``: per tooth, the peak over the 256 patterns (``statistic == "peak"``) and the
    all-muscles pattern (``"all_muscles"``) of :func:`displacement_magnitudes` (each peak
    over the patterns on its own: they need not come from one pattern).
    ``by_stiffness``: the same at one tooth for each of the paper's one-at-a-time levels of
    the TMJ stiffness and of the food stiffness (the other stiffness at the parameters'
    value), with ``parameter`` (``tmj_stiffness`` or ``food_stiffness``), ``tmj_stiffness``
    and ``food_stiffness`` (N/m).
    """

    tooth: str
    by_tooth: pd.DataFrame
    by_stiffness: pd.DataFrame
    #: Under a one-sided joint, at ``tooth``: how many of the 256 patterns have an
    #: equilibrium, how many of those leave a condyle free (left out of both frames), the
    #: largest travel of a free condyle (mm) and rotation with one (degrees), NaN if none;
    #: all None for the paper's spring.
    equilibria: int | None = None
    free_patterns: int | None = None
    free_travel_mm: float | None = None
    free_rotation_deg: float | None = None

    def value(self, column: str, *, statistic: str = "peak", tooth: str | None = None,
              parameter: str | None = None, level: float | None = None) -> float:
        """One number: ``column`` at a tooth (default the summary's) or, with ``parameter``
        and ``level``, at one stiffness level."""
        if parameter is None:
            frame = self.by_tooth[self.by_tooth.tooth == (tooth or self.tooth)]
        else:
            frame = self.by_stiffness[(self.by_stiffness.parameter == parameter)
                                      & np.isclose(self.by_stiffness[parameter], level)]
        row = frame[frame.statistic == statistic]
        if len(row) != 1:
            raise KeyError(f"no single row for {column} statistic={statistic} tooth={tooth} "
                           f"parameter={parameter} level={level}")
        return float(row[column].iloc[0])


def displacement_summary(params: JawParams, tooth: str = "M1", *, solver: str = DEFAULT_SOLVER,
                         executor: Executor | None = None, store_root=None) -> DisplacementSummary:
    """:class:`DisplacementSummary` of the model: every tooth (the sweep's cases, from the
    results store) and the stiffness levels at ``tooth`` (each level one sweep case at that
    tooth, the cases the stiffness demonstration also solves)."""
    tooth = params.bite_point(tooth)
    teeth = sweep_forces(params, solver=solver, executor=executor, store_root=store_root)
    by_tooth = pd.DataFrame(_summary_rows(teeth, [{} for _ in teeth.cases]))
    cases, labels = [], []
    for name, levels in stiffness_levels().items():
        key = {"tmj_stiffness": "tmj.stiffness", "food_stiffness": "food.stiffness"}[name]
        for level in levels:
            model = params.replace(**{key: level})
            cases.append(model)
            labels.append({"parameter": name, "tmj_stiffness": model.tmj_stiffness,
                           "food_stiffness": model.food_stiffness})
    rows = []
    for model, label in zip(cases, labels, strict=True):
        # One case per call, as jawlab.experiments.sweep.sweep(model, teeth=[tooth]) solves
        # it: the same entry of the results store.
        res = solve_cases([(model, tooth)], solver=solver, executor=executor,
                          store_root=store_root, kind="sweep", chunk_cases=1,
                          desc="tooth sweep")
        rows.extend(_summary_rows(res, [label]))
    by_stiffness = pd.DataFrame(rows)
    summary = DisplacementSummary(tooth=tooth, by_tooth=by_tooth, by_stiffness=by_stiffness)
    i = [t for _, t in teeth.cases].index(tooth)
    free = free_condyles(params, teeth.tmj_left[i], teeth.tmj_right[i])
    if free is not None:
        d = point_displacements(params, tooth, teeth.qpos[i])
        travel = np.stack([np.linalg.norm(d[name], axis=1)
                           for name in ("condyle_left", "condyle_right")], axis=1)
        loose = free.any(axis=1)
        summary.equilibria = int(np.isfinite(teeth.qpos[i]).all(axis=1).sum())
        summary.free_patterns = int(loose.sum())
        summary.free_travel_mm = float(1e3 * travel[free].max()) if loose.any() else np.nan
        summary.free_rotation_deg = (float(np.degrees(rotation_angle(teeth.qpos[i][loose])).max())
                                     if loose.any() else np.nan)
    return summary
