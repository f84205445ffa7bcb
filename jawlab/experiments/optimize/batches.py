"""The recruitment chapter's batches: occlusal bites at every tooth and fraction
(:func:`occlusal_recruitment`), the one-at-a-time design of a recruited bite
(:func:`recruitment_oat`, :func:`recruitment_oat_table`) and what each muscle alone adds
(:func:`muscle_pulls`)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from jawlab.errors import NotSettledError
from jawlab.experiments.optimize.maxima import max_forces_teeth
from jawlab.experiments.optimize.recruitment import CRITERIA, recruit
from jawlab.experiments.optimize.search import _N, _reference
from jawlab.model.directions import DIRECTIONS
from jawlab.model.params import JawParams
from jawlab.model.patterns import ACTUATORS, REST
from jawlab.solvers.registry import DEFAULT_SOLVER

#: The bite forces of the recruitment chapter: fractions of each tooth's largest
#: occlusal force over graded activations.
LEVELS = (0.25, 0.5, 0.75)
#: The joints' forces the recruitment chapter compares, (location, direction): the
#: occlusal (upward) component of each condyle's force on the skull, the joint load.
JOINT_LOADS = (("tmj_left", "occlusion"), ("tmj_right", "occlusion"))
#: Two readings of "an occlusal bite of F newtons", by the components :func:`recruit`
#: leaves free: ``straight``, the force (0, F, 0) exactly, no shear on the food;
#: ``free_shear``, only its occlusal component F prescribed, the shear left to the least
#: effort.
BITES = {"straight": "", "free_shear": "xz"}


#: Most equilibria one local optimisation (one SLSQP or L-BFGS-B run) evaluates: its
#: iteration cap (200) times a solve and a sensitivity per iteration.  An upper bound:
#: runs usually stop far sooner.
EVALS_PER_RUN = 200 * 2


def work_estimate(teeth: int, recruitments: int, maxforce: bool = True) -> int:
    """Equilibria an optimiser batch evaluates at most, known before it runs: ``maxforce``
    the graded maxima at each of ``teeth`` teeth (the 256 vertices, then every location
    and direction from :data:`N_STARTS` starts), and ``recruitments`` least-effort
    recruitments (the linear start, the centre, the random starts and the min-max tie,
    each one run)."""
    from jawlab.experiments.optimize.search import N_STARTS, RANDOM_STARTS
    from jawlab.model.directions import DIRECTIONS, LOCATIONS

    per_tooth = 256 + len(LOCATIONS) * len(DIRECTIONS) * N_STARTS * EVALS_PER_RUN
    per_recruit = (2 + RANDOM_STARTS + 1) * EVALS_PER_RUN + 256
    return (teeth * per_tooth if maxforce else 0) + recruitments * per_recruit


def _shown(items: Sequence, progress: bool, desc: str, unit: str):
    """``items`` one by one, with the executors' progress bar (a terminal's stderr only)
    if ``progress``."""
    from jawlab.experiments.execute import _progress

    with _progress(len(items), desc, not progress, unit=unit) as bar:
        for item in items:
            yield item
            bar.update()


def _recruit_row(params: JawParams, tooth: str, target: np.ndarray, criterion: str,
                 solver: str, free: str = "") -> dict:
    """One recruitment as a flat row; a target out of reach gives ``reached`` False, the
    refusal's words in ``note`` and no forces (never a silent guess)."""
    try:
        row = recruit(params, tooth, target, criterion=criterion, solver=solver,
                      free=free).iloc[0]
    except NotSettledError as exc:
        return {**{f"target_{c}_N": float(v) if c not in free else np.nan
                   for c, v in zip("xyz", target, strict=True)},
                "reached": False, "reach_N": np.nan if exc.reach_N is None else exc.reach_N,
                "note": str(exc)}
    return {**row.to_dict(), "reached": True, "reach_N": np.nan, "note": ""}


def occlusal_recruitment(params: JawParams, teeth: Sequence[str] | None = None, *,
                         fractions: Sequence[float] = LEVELS,
                         criteria: Sequence[str] = CRITERIA, bites: Sequence[str] = tuple(BITES),
                         solver: str = DEFAULT_SOLVER, maxforce: pd.DataFrame | None = None,
                         progress: bool = False) -> pd.DataFrame:
    """Least-effort recruitment of an occlusal bite of F newtons at each tooth, F a
    fraction of that tooth's largest occlusal force over graded activations, read both
    ways of :data:`BITES`.

    One row per tooth, fraction, bite and criterion: ``tooth``, ``fraction``, ``bite``,
    ``criterion``,
    ``max_occlusal_N`` (from ``maxforce``, a :func:`max_forces_teeth` table, computed if
    not given), the columns of :func:`recruit`, ``reached``/``note`` (and ``reach_N``, the
    largest force along the target, where it is out of reach), and the joint loads
    of :data:`JOINT_LOADS` with ``working_over_balancing``, the left (working-side, the
    food is on the left) joint load over the right (balancing-side) one.  ``progress``: a
    progress bar on a terminal's stderr.
    """
    teeth = list(params.teeth if teeth is None else teeth)
    for f in fractions:
        if not 0 < f <= 1:
            raise ValueError(f"a fraction of the largest force must be in (0, 1], got {f}")
    if maxforce is None:
        maxforce = max_forces_teeth(params, teeth, solver=solver)
    top = maxforce.set_index(["tooth", "location", "direction"]).graded_N
    rows = []
    for tooth in _shown(teeth, progress, "recruited bites", "tooth"):
        largest = float(top[(tooth, "tooth", "occlusion")])
        for fraction in fractions:
            target = np.array([0.0, fraction * largest, 0.0])
            for bite in bites:
                for criterion in criteria:
                    rows.append({"tooth": tooth, "fraction": float(fraction), "bite": bite,
                                 "criterion": criterion, "max_occlusal_N": largest,
                                 **_recruit_row(params, tooth, target, criterion, solver,
                                                BITES[bite])})
    table = pd.DataFrame(rows)
    return _with_joint_loads(table)


def _with_joint_loads(table: pd.DataFrame) -> pd.DataFrame:
    out = table.copy()
    for location, direction in JOINT_LOADS:
        axis, sign = DIRECTIONS[direction]
        column = f"{location}_{'xyz'[axis]}_N"
        out[f"{location}_load_N"] = sign * out[column] if column in out else np.nan
    out["working_over_balancing"] = out.tmj_left_load_N / out.tmj_right_load_N
    return out


def recruitment_oat(params: JawParams, tooth: str = "M1", *, target_N: Sequence[float],
                    criterion: str = "sumsq", bite: str = "free_shear",
                    solver: str = DEFAULT_SOLVER, parameters=None, ranges=None,
                    progress: bool = False) -> pd.DataFrame:
    """The one-at-a-time design (the paper's Table 4 rows by default; ``parameters`` and
    ``ranges`` as for :func:`jawlab.experiments.oat`) with the same bite force
    ``target_N`` recruited in every parameter set (``bite`` one of :data:`BITES`): one
    row per set with ``set``,
    ``parameter``, ``label``, the :func:`recruit` columns, ``reached``/``note`` and the
    joint loads (as :func:`occlusal_recruitment`).  The question it answers is the
    paper's, asked of a bite of a given force instead of the largest one: how much do the
    joints' loads depend on each uncertain input?  ``progress``: a progress bar on a
    terminal's stderr."""
    from jawlab.experiments.designs import oat_design_for

    tooth = params.bite_point(tooth)
    if bite not in BITES:
        raise ValueError(f"unknown bite {bite!r} (choose from {', '.join(BITES)})")
    target = np.asarray(target_N, dtype=float)
    design = oat_design_for(params, parameters, ranges)
    rows = [{"set": i, "parameter": s.parameter, "label": s.label,
             **_recruit_row(s.apply(params), tooth, target, criterion, solver, BITES[bite])}
            for i, s in enumerate(_shown(design, progress, "recruited one-at-a-time", "set"))]
    return _with_joint_loads(pd.DataFrame(rows))


def recruitment_oat_table(rows: pd.DataFrame) -> pd.DataFrame:
    """Table 4's statistic of the recruited joint loads: per input and joint load, the
    range over the input's levels as a percentage of the best estimate (the paper's
    ``(max - min) / best``), in the columns of :func:`jawlab.experiments.oat.table4_from_peaks`.
    Sets whose target was out of reach are left out of the range and counted in
    ``unreached``."""
    from jawlab.experiments.oat import table4_from_peaks

    done = rows[rows.reached]
    long = pd.concat([done.assign(location=location, direction=direction,
                                  force_N=done[f"{location}_load_N"])
                      for location, direction in JOINT_LOADS], ignore_index=True)
    table = table4_from_peaks(long[["set", "parameter", "label", "location", "direction",
                                    "force_N"]])
    missed = (~rows.reached).groupby(rows.parameter).sum()
    return table.assign(unreached=table.parameter.map(missed).fillna(0).astype(int))


def muscle_pulls(params: JawParams, teeth: Sequence[str] | None = None, *,
                 solver: str = DEFAULT_SOLVER) -> pd.DataFrame:
    """What each muscle alone adds to the force on the food at each tooth: the force with
    that actuator fully on minus the force with none on (the jaw's weight), N, on the
    paper's axes.  One row per tooth and actuator: ``tooth``, ``actuator``,
    ``food_{x,y,z}_N``, and first, with ``actuator`` :data:`REST`, the force with no muscle
    on (the jaw's weight on the food).  Whether a straight bite is possible at a tooth can
    be read from it: with every muscle pushing the tooth forward (``food_z_N > 0``) only
    the jaw's weight is left to cancel the protrusive shear."""
    teeth = list(params.teeth if teeth is None else teeth)
    rows = np.vstack([np.zeros(_N), np.eye(_N)])
    out = []
    for tooth in teeth:
        food = _reference(params, tooth, rows, solver)[:, 0]
        out.append({"tooth": tooth, "actuator": REST,
                    **{f"food_{c}_N": float(v) for c, v in zip("xyz", food[0], strict=True)}})
        for name, pull in zip(ACTUATORS, food[1:] - food[0], strict=True):
            out.append({"tooth": tooth, "actuator": name,
                        **{f"food_{c}_N": float(v) for c, v in zip("xyz", pull, strict=True)}})
    return pd.DataFrame(out)
