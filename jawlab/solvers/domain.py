"""The validity domain: which equilibria of this model mean something, written once.

The jaw model is a rigid mandible held by three zero-rest-length springs (the two
temporomandibular joints and the food at the bite point) and pulled by eight muscles
of constant force.  That is a *small-displacement* model of a joint: it is a fair
stand-in for a condyle pressed into its fossa, and no stand-in at all for a condyle
that has left it.  Every solver (static, dynamic, kernel) applies the limits below,
and outside them refuses the case with :class:`~jawlab.errors.NotSettledError`
whose message is one line naming the limit crossed and what to try.  Inside them
every solver that supports the case returns it, and the solvers agree.

Before solving (the parameters alone)
-------------------------------------
``MIN_SEPARATION``
    The two condyles, the bite point and the line between the condyles, and each
    muscle's origin and insertion, must be at least this far apart.  Three springs
    hold all six degrees of freedom only if their points are not on one line: with
    the condyles at one point, or the tooth on the axis through the condyles, the
    jaw can spin about that line held by nothing but the muscles, and the equations
    have no unique answer.  A muscle whose ends (nearly) meet has no direction.
    Basis: geometry (a unique equilibrium needs the three springs off one line, a
    muscle a length).  Over the paper's ranges (every row of the Sobol' design at
    N = 1024, all 33 inputs, every tooth) the closest approach is the lateral
    pterygoid's 1.7 cm length; the bite point stays at least 3.7 cm off the condylar
    axis and the condyles 8.6 cm apart.  5 mm is a third of the smallest, so the paper's
    designs never touch it, and a geometry below it is a typo or a degenerate jaw.
``MAX_REACH``
    Every landmark (condyles, bite point, centre of mass, muscle ends) within this
    distance of the point midway between the condyles.  A human mandible is about
    ten centimetres long; a landmark a metre away describes no jaw.  Basis: anatomy
    (30 cm is three mandibles; over the paper's ranges, as above, the farthest landmark
    is 12.6 cm from the condyles), and it catches a landmark given in millimetres.
``MAX_STIFFNESS``
    Each spring (TMJ, food) at most this stiff.  Basis: conditioning.  A spring's force
    is ``K`` times a displacement computed from positions up to ``MAX_REACH`` apart, so
    its rounding is about ``K * MAX_REACH * 2.2e-16``: 7e-5 N at 1e12 N/m, well below
    ``MAX_RESIDUAL_FORCE``, but near it a decade or two stiffer, where MuJoCo's residual
    (positions through its kinematic chain, a few ulps each) stops steering Newton's
    method and the static solver fails while the kernel, which converges on its own
    rounding, still answers (measured: food 1e13 N/m at the incisors, TMJ 1e14 N/m at
    every tooth).  A limit the parameters decide lets every solver refuse alike, before
    solving.  Physically 1e12 N/m is rigid: 1 nm under 1 kN, six decades above the
    paper's stiffest food (4e6 N/m) and seven above its stiffest joint (4e5 N/m).

At the returned equilibrium
---------------------------
``FINITE``
    Every force and pose component finite.  Basis: arithmetic (an overflow is no answer).
``MAX_ROTATION``
    The mandible rotated no further than this from its unloaded orientation: a
    further root of the equations is the mandible turned over, not an equilibrium
    of the jaw.  Basis: the largest value seen over the paper's ranges, doubled: 0.50 rad
    (measured at every equilibrium of the paper's Sobol' design at N = 64, 1,984 rows,
    at I1, M1 and M3; "the measurement" below), so designs somewhat wider than the paper's still pass, while a
    turned-over root (near pi) is far beyond; the limit itself is
    :data:`jawlab.solvers.checks.MAX_ROTATION` (1 rad), which the kernel also applies.
``MAX_DISPLACEMENT``
    Each condyle and the bite point no further than this from its rest position.
    Over the paper's ranges (the sensitivity analyses included) the largest
    displacement is about 2.5 cm (2.1 cm in the measurement above), as soft joints let
    the condyles slide under full load; the real condyle translates about 1-2 cm in
    wide opening.  Beyond twice that, a joint spring is asked to stand in for a
    dislocation.  Basis: the largest value seen over the paper's ranges (2.5 cm) times
    two, which is also the physical edge (a condyle 5 cm from its fossa has left the
    joint the spring models).
``MAX_RESIDUAL_FORCE`` / ``MAX_RESIDUAL_MOMENT``
    The net force and moment on the mandible at the returned pose, recomputed in
    plain numpy (:mod:`jawlab.solvers.balance`, not MuJoCo and not the kernel),
    below these (plus rounding: ``RESIDUAL_ROUNDING`` times the largest force
    acting).  They are ten times the dynamic solver's settling tolerance and a
    fifth of the agreement the solvers are held to.  Basis: accuracy (a pose that is
    not an equilibrium to a hundredth of a newton reports forces no better than that).
``MIN_CONDITIONING``
    The tangent stiffness at the equilibrium (the derivative of the net force and
    moment with respect to the pose, written out analytically in the same numpy
    balance and checked against its finite differences, rotations and moments scaled
    by a 5 cm lever arm so every entry is in N/m) has its smallest singular value no smaller than this fraction of its
    largest.  A (nearly) singular stiffness means the pose is not determined by
    the forces: a direction the springs do not hold, or muscles whose turning
    pull cancels the springs.  Displacements and forces there are rounding noise.
    Basis: conditioning (float64 carries 16 digits; at 1e-10 a solve keeps about six,
    enough for forces to 0.01 N; the measurement above finds no equilibrium of the
    paper's designs below 3e-3, seven decades clear).

The global analyses' fast path (:func:`jawlab.solvers.registry.kernel_peaks`, peaks
fused with the solve, millions of equilibria) applies the same limits through the same
functions: the parameter checks of every sample row (:func:`parameter_violations`)
before solving, then ``CONVERGENCE``, ``FINITE``, ``MAX_ROTATION`` and
``MAX_DISPLACEMENT`` at every equilibrium, inside the compiled loop that forms the peaks.
It does not recompute the numpy residual and conditioning: in numpy, on one core, they
cost ten times the solve (about 0.16 ms a parameter set; the all-teeth section has a
million sets).  Their bases above are what stands in for them there: the kernel stops
only once its own residual is below ``FORCE_TOL``/``MOMENT_TOL`` (1e-9 N, 1e-10 N m),
and its wrench is held to this numpy balance by the cross-validation tests; the
conditioning fails where the springs are far stiffer than anything else
(``MAX_STIFFNESS`` refuses those rows from their parameters) or the muscles' ends
meet (``MIN_SEPARATION``), and over the paper's designs it stays seven decades clear.

What each solver supports (inside the domain)
---------------------------------------------
The static solver (MuJoCo residual, analytic Newton) and the kernel (numba
Newton) support the whole domain.  The dynamic solver integrates the motion with
an explicit spring step, which is stable only while the step times the jaw's
fastest natural frequency stays small, and settles in a number of steps that
grows with the ratio of its fastest to slowest mode; so it supports a jaw whose
mass-normalised stiffness (at rest, springs alone) has eigenvalues within
``DYNAMIC_MAX_STIFFNESS_RATIO`` of each other (``settling_schedule`` finds no
stable schedule from a few thousand), and whose ramp and settling need at most
``DYNAMIC_MAX_STEPS`` time steps.  For anything else it says so and suggests
``--solver static``.

MuJoCo's own warnings (it prints "Nan, Inf or huge value in QACC" and resets the
state) are captured while a solver runs (:func:`quiet_mujoco`): they never reach
the terminal, and a case that provoked one is refused, never reported.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable, Iterator, Sequence

import numpy as np

from jawlab.errors import NotSettledError, ParameterError
from jawlab.model.compiled import integrate_free, quat_to_mat, quat_to_rotvec
from jawlab.model.params import MUSCLE_NAMES, JawParams, mirror
from jawlab.solvers import checks as _checks
from jawlab.solvers.balance import geometry, net_wrench, wrench_and_stiffness
from jawlab.solvers.checks import MAX_ROTATION

__all__ = [
    "DYNAMIC_MAX_STEPS", "DYNAMIC_MAX_STIFFNESS_RATIO", "LIMITS", "LEVER_ARM",
    "MAX_DISPLACEMENT", "MAX_REACH", "MAX_RESIDUAL_FORCE", "MAX_STIFFNESS", "MAX_RESIDUAL_MOMENT",
    "MAX_ROTATION", "MIN_CONDITIONING", "MIN_SEPARATION", "RESIDUAL_ROUNDING",
    "check_equilibria", "check_parameters", "diagnose", "quiet_mujoco", "refuse",
]

#: m; condyles apart, bite point off the intercondylar axis, muscle ends apart.
MIN_SEPARATION = 0.005
#: m; every landmark within this of the midpoint between the condyles.
MAX_REACH = 0.3
#: N/m; stiffest TMJ or food spring (conditioning: see the module docstring).
MAX_STIFFNESS = 1e12
#: m; largest displacement of a condyle or the bite point from its rest position
#: (:data:`jawlab.solvers.checks.MAX_DISPLACEMENT`, one copy).
MAX_DISPLACEMENT = _checks.MAX_DISPLACEMENT
#: N and N m; largest net force and moment at a returned pose (numpy balance).
MAX_RESIDUAL_FORCE = 1e-2
MAX_RESIDUAL_MOMENT = 5e-4
#: Relative rounding allowance of the residual, times the largest force that acts or that
#: a spring would exert stretched by MAX_REACH (a pose rounded by one part in 1e16
#: moves a 1e12 N/m spring's force by about 1e-5 N).
RESIDUAL_ROUNDING = 1e-14
#: Smallest ratio of the tangent stiffness's smallest to largest singular value.
MIN_CONDITIONING = 1e-10
#: m; scales rotations (rad) and moments (N m) to the jaw's size for the conditioning.
LEVER_ARM = 0.05
#: Largest ratio of the largest to smallest eigenvalue of M^-1/2 K M^-1/2 (springs
#: alone, at rest) the dynamic solver's explicit spring step settles.
DYNAMIC_MAX_STIFFNESS_RATIO = 1e3
#: Most time steps the dynamic solver may need (ramp plus predicted settling).
DYNAMIC_MAX_STEPS = 2e5

#: Every limit's name; each refusal names one of them.
LIMITS = ("MIN_SEPARATION", "MAX_REACH", "MAX_STIFFNESS", "FINITE", "MAX_ROTATION", "MAX_DISPLACEMENT",
          "MAX_RESIDUAL_FORCE", "MAX_RESIDUAL_MOMENT", "MIN_CONDITIONING",
          "DYNAMIC_MAX_STIFFNESS_RATIO", "DYNAMIC_MAX_STEPS", "CONVERGENCE")

#: What to try, per limit.
_ADVICE = {
    "MIN_SEPARATION": "move the landmarks apart",
    "MAX_REACH": "check the landmarks' units (cm) and positions",
    "MAX_STIFFNESS": f"use stiffnesses of at most {MAX_STIFFNESS:g} N/m (already rigid)",
    "FINITE": "use smaller forces or stiffnesses",
    "MAX_ROTATION": "use stiffer joints or food, or weaker muscles",
    "MAX_DISPLACEMENT": "use stiffer joints or food, or weaker muscles",
    "MAX_RESIDUAL_FORCE": "try --solver static",
    "MAX_RESIDUAL_MOMENT": "try --solver static",
    "MIN_CONDITIONING": "use comparable joint and food stiffnesses, or move the landmarks",
    "DYNAMIC_MAX_STIFFNESS_RATIO": "try --solver static",
    "DYNAMIC_MAX_STEPS": "try --solver static",
    "CONVERGENCE": "try --solver static, or parameters nearer the paper's",
}


def _cm(x: float) -> str:
    return f"{x * 100:.3g} cm"


def refuse(solver: str, tooth: str, limit: str, detail: str) -> NotSettledError:
    """The one-line refusal: solver, tooth, the limit crossed and what to try."""
    assert limit in LIMITS, limit
    advice = _ADVICE[limit]
    if solver == "static":
        advice = advice.replace("--solver static", "--solver kernel")
    return NotSettledError(
        f"{solver} solver: outside the validity domain at tooth {tooth}: {detail} "
        f"({limit} in jawlab.solvers.domain); {advice}", limit=limit)


# ------------------------------------------------------------------ before solving
def _landmarks(params: JawParams, tooth: str) -> dict[str, np.ndarray]:
    points = {"tmj.position": params.tmj_left, f"teeth.{tooth}": params.tooth(tooth),
              "mandible.centre_of_mass": params.centre_of_mass}
    for name in MUSCLE_NAMES:
        points[f"muscles.{name}.origin"] = params.origin(name)
        points[f"muscles.{name}.insertion"] = params.insertion(name)
    return points


def check_rigid_body(params: JawParams) -> None:
    """:class:`~jawlab.errors.ParameterError` unless the principal moments of inertia
    are those of a rigid body (each at most the sum of the other two), which MuJoCo
    also requires."""
    a, b, c = sorted(params.inertia)
    if a + b < c * (1 - 1e-12):
        raise ParameterError(
            f"mandible.inertia: no rigid body has these principal moments (each must be at "
            f"most the sum of the other two), got {params.inertia.tolist()}")


def parameter_violations(points: dict[str, np.ndarray], scalars: np.ndarray,
                         stiffness: np.ndarray, tooth: str
                         ) -> list[tuple[str, np.ndarray, np.ndarray, Callable[[float], str]]]:
    """The parameter checks of m cases at once, in order: (limit, crossed (m,), the measure
    (m,), how to word a crossing of it) per check.  ``points``: every landmark of
    :func:`_landmarks` (m, 3) each, m; ``scalars`` (m, k) every other parameter (finite
    check); ``stiffness`` (m, 2) TMJ and food, N/m.  :func:`check_parameters` (one case,
    every solver) and the global analyses' sample rows
    (:func:`jawlab.solvers.registry.packed_parameter_violations`) both use it."""
    m = len(scalars)
    finite = np.all(np.isfinite(scalars), axis=1) & np.all(np.isfinite(stiffness), axis=1)
    for p in points.values():
        finite &= np.all(np.isfinite(p), axis=1)
    out: list = [("FINITE", ~finite, finite.astype(float),
                  lambda v: "a parameter is not finite")]

    def safe(x):
        return np.where(finite[:, None], x, 0.0) if x.ndim == 2 else np.where(finite, x, 0.0)

    for j, key in enumerate(("tmj.stiffness", "food.stiffness")):
        k = safe(stiffness[:, j])
        out.append(("MAX_STIFFNESS", k > MAX_STIFFNESS, k,
                    lambda v, key=key: f"{key} is {v:.3g} N/m (at most {MAX_STIFFNESS:g} "
                    "N/m)"))
    left = safe(points["tmj.position"])
    right = mirror(left)
    apart = np.linalg.norm(left - right, axis=1)
    out.append(("MIN_SEPARATION", finite & (apart < MIN_SEPARATION), apart,
                lambda v: f"the condyles are {_cm(v)} apart (at least {_cm(MIN_SEPARATION)})"))
    mid = 0.5 * (left + right)
    for key, point in points.items():
        reach = np.linalg.norm(safe(point) - mid, axis=1)
        out.append(("MAX_REACH", finite & (reach > MAX_REACH), reach,
                    lambda v, key=key: f"{key} is {_cm(v)} from the condyles (at most "
                    f"{_cm(MAX_REACH)})"))
    with np.errstate(invalid="ignore", divide="ignore"):
        axis = (left - right) / np.where(apart > 0, apart, 1.0)[:, None]
    off = safe(points[f"teeth.{tooth}"]) - mid
    off_axis = np.linalg.norm(off - axis * np.sum(off * axis, axis=1)[:, None], axis=1)
    held = finite & (apart >= MIN_SEPARATION)
    out.append(("MIN_SEPARATION", held & (off_axis < MIN_SEPARATION), off_axis,
                lambda v: f"the bite point is {_cm(v)} from the line through the condyles "
                f"(at least {_cm(MIN_SEPARATION)}), so nothing holds the jaw's turn about it"))
    for name in MUSCLE_NAMES:
        length = np.linalg.norm(safe(points[f"muscles.{name}.origin"])
                                - safe(points[f"muscles.{name}.insertion"]), axis=1)
        out.append(("MIN_SEPARATION", finite & (length < MIN_SEPARATION), length,
                    lambda v, name=name: f"muscles.{name} is {_cm(v)} long (at least "
                    f"{_cm(MIN_SEPARATION)})"))
    assert all(len(c) == m for _, c, _, _ in out)
    return out


def check_parameters(params: JawParams, tooth: str, solver: str) -> None:
    """Refuse a case whose parameters alone put it outside the domain (no solve)."""
    scalars = np.array([[params.mass, params.gravity, *params.inertia,
                         *(params.max_force(m) for m in MUSCLE_NAMES)]], dtype=float)
    stiffness = np.array([[params.tmj_stiffness, params.food_stiffness]], dtype=float)
    points = {k: np.asarray(v, dtype=float)[None] for k, v in _landmarks(params, tooth).items()}
    for limit, crossed, measure, words in parameter_violations(points, scalars, stiffness,
                                                              tooth):
        if crossed[0]:
            raise refuse(solver, tooth, limit, words(float(measure[0])))


# ------------------------------------------------------------- at the equilibrium
_SCALE = np.diag([1.0, 1.0, 1.0, 1 / LEVER_ARM, 1 / LEVER_ARM, 1 / LEVER_ARM])
#: Cases checked together (bounds the temporary arrays: cases x rows x 11 points x 3 x 3).
_CHUNK = 32


def _scaled_wrench(params, tooth, qpos, activation) -> np.ndarray:
    force, moment = net_wrench(params, tooth, qpos, activation)
    return np.concatenate([force, moment / LEVER_ARM], axis=1)


def tangent_stiffness(params: JawParams, tooth: str, qpos: np.ndarray,
                      activation: np.ndarray) -> np.ndarray:
    """``-d(force, moment / L)/d(translation, L rotation)`` (n, 6, 6) in N/m at poses
    ``qpos`` (n, 7), analytic (:func:`jawlab.solvers.balance.wrench_and_stiffness`;
    rotations in the world frame, ``L`` = :data:`LEVER_ARM`)."""
    _, _, jac = wrench_and_stiffness(geometry([(params, tooth)]), qpos[None], activation)
    return -(_SCALE @ jac[0] @ _SCALE)


def tangent_stiffness_fd(params: JawParams, tooth: str, qpos: np.ndarray,
                         activation: np.ndarray) -> np.ndarray:
    """The same by central differences of :func:`jawlab.solvers.balance.net_wrench`, with
    rotations in the body frame (MuJoCo's): a check of the analytic one (the two differ by
    an orthogonal change of the rotation coordinates, which keeps the singular values)."""
    n = qpos.shape[0]
    eps = 1e-7  # m, and m of arc at the lever arm
    jac = np.empty((n, 6, 6))
    for i in range(6):
        dq = np.zeros((n, 6))
        dq[:, i] = eps if i < 3 else eps / LEVER_ARM
        plus = _scaled_wrench(params, tooth, integrate_free(qpos, dq), activation)
        minus = _scaled_wrench(params, tooth, integrate_free(qpos, -dq), activation)
        jac[:, :, i] = -(plus - minus) / (2 * eps)
    return jac


def conditioning(stiffness: np.ndarray) -> np.ndarray:
    """Smallest over largest singular value of each (…, 6, 6) stiffness (0 if not finite)."""
    good = np.all(np.isfinite(stiffness), axis=(-2, -1))
    s = np.linalg.svd(np.where(good[..., None, None], stiffness, 0.0), compute_uv=False)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = s[..., -1] / s[..., 0]
    return np.where(good & (s[..., 0] > 0), ratio, 0.0)


def _load_scale(geom: dict[str, np.ndarray], activation: np.ndarray) -> np.ndarray:
    """The largest force (N) in each case and row (m, n): a muscle, the weight, or a spring
    stretched by :data:`MAX_REACH`."""
    pull = (activation[None] * geom["fmax"][:, None]).max(axis=2, initial=0.0)
    floor = np.maximum(geom["weight"], geom["stiffness"].max(axis=1) * MAX_REACH)
    return np.maximum(pull, floor[:, None])


_POINTS = {"left condyle": 8, "right condyle": 9, "bite point": 10}


def _masks(geom, activation, qpos, forces, rotation) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """For cases (m) x rows (n): per limit, (crossed (m, n), the measure (m, n))."""
    finite = np.all(np.isfinite(qpos), axis=-1)
    for f in forces:
        finite &= np.all(np.isfinite(f), axis=-1)
    out = {"FINITE": (~finite, finite.astype(float))}
    safe = np.where(finite[..., None], qpos, np.r_[0.0, 0, 0, 1, 0, 0, 0])
    if rotation is None:
        rotation = quat_to_rotvec(safe[..., 3:7])
    angle = np.linalg.norm(np.where(finite[..., None], rotation, 0.0), axis=-1)
    out["MAX_ROTATION"] = (angle > MAX_ROTATION, angle)
    force, moment, jac = wrench_and_stiffness(geom, safe, activation)
    rot = quat_to_mat(safe[..., 3:7])
    c0 = geom["c0"][:, None]
    for key, j in _POINTS.items():
        r0 = geom["r0"][:, j]
        moved = safe[..., :3] + np.einsum("mnij,mj->mni", rot, r0)
        d = np.linalg.norm(moved - (c0 + r0[:, None]), axis=-1)
        out[f"MAX_DISPLACEMENT:{key}"] = (d > MAX_DISPLACEMENT, d)
    rounding = RESIDUAL_ROUNDING * _load_scale(geom, activation)
    fres = np.abs(force).max(axis=-1)
    mres = np.abs(moment).max(axis=-1)
    out["MAX_RESIDUAL_FORCE"] = (fres > MAX_RESIDUAL_FORCE + rounding, fres)
    out["MAX_RESIDUAL_MOMENT"] = (mres > MAX_RESIDUAL_MOMENT + rounding * LEVER_ARM, mres)
    ratio = conditioning(-(_SCALE @ jac @ _SCALE))
    out["MIN_CONDITIONING"] = (ratio < MIN_CONDITIONING, ratio)
    return out


def _detail(limit: str, value: float, activation_row: np.ndarray) -> tuple[str, str]:
    row = f"activation {np.round(activation_row, 3).tolist()}"
    if limit == "FINITE":
        return limit, f"a non-finite force or pose for {row}"
    if limit == "MAX_ROTATION":
        return limit, (f"implausible equilibrium: mandible rotated {value:.2f} rad (at most "
                       f"{MAX_ROTATION}) for {row}")
    if limit.startswith("MAX_DISPLACEMENT:"):
        key = limit.split(":", 1)[1]
        return "MAX_DISPLACEMENT", (f"{key} displaced {_cm(value)} (at most "
                                    f"{_cm(MAX_DISPLACEMENT)}) for {row}")
    if limit == "MAX_RESIDUAL_FORCE":
        return limit, (f"net force {value:.3g} N at the returned pose (at most "
                       f"{MAX_RESIDUAL_FORCE} N) for {row}")
    if limit == "MAX_RESIDUAL_MOMENT":
        return limit, (f"net moment {value:.3g} N m at the returned pose (at most "
                       f"{MAX_RESIDUAL_MOMENT} N m) for {row}")
    return limit, (f"tangent stiffness nearly singular (smallest/largest singular value "
                   f"{value:.2g}, at least {MIN_CONDITIONING:g}) for {row}")


def violations(cases: Sequence[tuple[JawParams, str]], activation: np.ndarray,
               qpos: np.ndarray, forces: Sequence[np.ndarray] = (),
               rotation: np.ndarray | None = None) -> tuple[int, str, str] | None:
    """The first case (in order) whose equilibria cross a limit, as (case index, limit,
    detail), or None: ``qpos`` (m, n, 7) poses of the m cases for the n activation rows,
    ``forces`` reported forces (m, n, 3) each, ``rotation`` (m, n, 3) rotation vectors.
    For each case the limits are tried in the order of the module's docstring; all the
    cases are checked together, in chunks."""
    activation = np.asarray(activation, dtype=float)
    for start in range(0, len(cases), _CHUNK):
        sl = slice(start, min(start + _CHUNK, len(cases)))
        geom = geometry(cases[sl])
        masks = _masks(geom, activation, qpos[sl], [f[sl] for f in forces],
                       None if rotation is None else rotation[sl])
        for i in range(sl.stop - sl.start):
            for limit, (crossed, measure) in masks.items():
                if crossed[i].any():
                    k = int(np.argmax(crossed[i]))
                    return (start + i, *_detail(limit, float(measure[i, k]), activation[k]))
    return None


def violation(params: JawParams, tooth: str, activation: np.ndarray, qpos: np.ndarray,
              forces: Sequence[np.ndarray] = (), rotation: np.ndarray | None = None,
              ) -> tuple[str, str] | None:
    """The first limit the equilibria of one case (poses ``qpos`` (n, 7), reported
    ``forces``) cross, as (limit, detail), or None if every row is inside the domain."""
    found = violations([(params, tooth)], activation, qpos[None], [f[None] for f in forces],
                       None if rotation is None else rotation[None])
    return None if found is None else found[1:]


def check_equilibria(params: JawParams, tooth: str, solver: str, activation: np.ndarray,
                     qpos: np.ndarray, forces: Sequence[np.ndarray] = (),
                     rotation: np.ndarray | None = None) -> None:
    """Refuse (raise) unless every returned equilibrium is inside the domain."""
    found = violation(params, tooth, activation, qpos, forces, rotation)
    if found is not None:
        raise refuse(solver, tooth, *found)


def check_equilibria_many(cases: Sequence[tuple[JawParams, str]], solver: str,
                          activation: np.ndarray, qpos: np.ndarray,
                          forces: Sequence[np.ndarray] = (),
                          rotation: np.ndarray | None = None) -> None:
    """:func:`check_equilibria` for many cases at once (arrays (m, n, ...))."""
    found = violations(cases, activation, qpos, forces, rotation)
    if found is not None:
        i, limit, detail = found
        raise refuse(solver, cases[i][1], limit, detail)


# ------------------------------------------------------------ when a solve fails
def rest_pose(params: JawParams, n: int) -> np.ndarray:
    return np.tile(np.r_[params.centre_of_mass, 1.0, 0.0, 0.0, 0.0], (n, 1))


def diagnose(params: JawParams, tooth: str, solver: str, activation: np.ndarray,
             detail: str) -> NotSettledError:
    """The refusal for a case a solver could not bring to equilibrium.

    Newton's method fails near a singular stiffness or towards a root far outside the
    domain; the linear estimate at the unloaded pose (one Newton step with the
    stiffness there, from the numpy balance) tells which.  If it crosses no limit, the
    refusal is the solver's own non-convergence (``CONVERGENCE``) with ``detail``.
    """
    check_parameters(params, tooth, solver)
    n = activation.shape[0]
    q0 = rest_pose(params, n)
    stiffness = tangent_stiffness(params, tooth, q0, activation)
    ratio = conditioning(stiffness)
    if ratio.size and ratio.min() < MIN_CONDITIONING:
        k = int(np.argmin(ratio))
        return refuse(solver, tooth, "MIN_CONDITIONING",
                      f"tangent stiffness at rest nearly singular (smallest/largest singular "
                      f"value {ratio[k]:.2g}, at least {MIN_CONDITIONING:g}) for activation "
                      f"{np.round(activation[k], 3).tolist()}")
    wrench = _scaled_wrench(params, tooth, q0, activation)
    with np.errstate(all="ignore"):
        step = np.linalg.solve(stiffness, wrench[..., None])[..., 0]
    step[:, 3:] /= LEVER_ARM
    estimate = integrate_free(q0, step)
    found = violation(params, tooth, activation, estimate, rotation=step[:, 3:])
    if found is not None and found[0] in ("FINITE", "MAX_ROTATION", "MAX_DISPLACEMENT"):
        limit, what = found
        what = what.replace("implausible equilibrium: ", "")
        return refuse(solver, tooth, limit, f"{detail}; linear estimate at rest: {what}")
    return refuse(solver, tooth, "CONVERGENCE", detail)


# ---------------------------------------------------------------- MuJoCo's warnings
_quiet_lock = threading.RLock()


class WarningLog:
    """MuJoCo warnings captured while :func:`quiet_mujoco` is active."""

    def __init__(self) -> None:
        self.messages: list[str] = []

    def __bool__(self) -> bool:
        return bool(self.messages)

    def first(self) -> str:
        return self.messages[0].strip().splitlines()[0] if self.messages else ""


@contextlib.contextmanager
def quiet_mujoco() -> Iterator[WarningLog]:
    """Route MuJoCo's warnings (``mju_user_warning``) into a :class:`WarningLog`
    instead of the terminal, for the duration of the block."""
    import mujoco

    log = WarningLog()
    with _quiet_lock:
        previous = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(log.messages.append)
        try:
            yield log
        finally:
            mujoco.set_mju_user_warning(previous)


def mujoco_refusal(solver: str, tooth: str, log: WarningLog) -> NotSettledError:
    """The refusal for a case during which MuJoCo warned (and reset its state)."""
    return refuse(solver, tooth, "FINITE", f"MuJoCo reported {log.first()!r}")


def failure(params: JawParams, tooth: str, solver: str, activation: np.ndarray, detail: str,
            log: WarningLog) -> NotSettledError:
    """:func:`diagnose`; if that finds no limit but MuJoCo warned, the warning (FINITE)."""
    found = diagnose(params, tooth, solver, activation, detail)
    if log and "(CONVERGENCE in" in str(found):
        return mujoco_refusal(solver, tooth, log)
    return found
