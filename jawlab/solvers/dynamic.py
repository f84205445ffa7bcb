"""Dynamic solver: ramp the muscles up and let the mandible settle, as the paper did in ADAMS.

The activations rise linearly from zero over ``ramp_time`` and are then held;
MuJoCo integrates the motion until every case has settled: speed below
``speed_tol`` and the residual generalised force below ``force_tol``/``moment_tol``.
The residual is read off the motion (one step with implicit damping obeys
``(M + h D)(v+ - v)/h = f(q) - D v``), so checking costs no extra evaluation.  A
case that has not settled by ``max_time`` is an error, never a number.

Why the damping and step are the solver's own: MuJoCo's tendon damping acts only
along each tendon, so the sideways modes of the zero-rest-length springs would
ring for seconds.  The solver's copy of the model moves all damping onto the free
joint's six degrees of freedom.  Damping vanishes at rest and the time step is a
numerical choice, so neither moves the equilibrium; they are chosen together
(:func:`settling_schedule`) so that the linearised jaw, under loads from idle to
all muscles, shrinks its slowest mode the most per step.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import mujoco.rollout
import numpy as np

from jawlab.model.compiled import CompiledJaw, default_threads, per_case, quat_to_mat
from jawlab.model.params import MUSCLE_NAMES
from jawlab.model.patterns import activations
from jawlab.solvers import domain
from jawlab.solvers.balance import CONTACT_SETS
from jawlab.solvers.checks import MAX_DISPLACEMENT, check_activation
from jawlab.solvers.result import Equilibria, NotSettledError
from jawlab.solvers.static import (
    ResidualEvaluator,
    _setting,
    active_set_result,
    equilibria_from,
    rest_stiffness,
)

#: m; turns rotation speeds and moments into the scale of the jaw (its lever arms).
_LEVER_ARM = 0.05


@dataclass(frozen=True)
class DynamicOptions:
    ramp_time: float = _setting(0.01, "time over which the activations rise (s)")
    first_check: float = _setting(0.02, "time simulated before the first settling check (s)")
    chunk_time: float = _setting(0.002, "time simulated between later checks (s)")
    max_time: float = _setting(2.0, "unsettled after this simulated time is an error (s)")
    force_tol: float = _setting(1e-3, "settled: residual net force below this (N)")
    # force_tol x 5 cm, the jaw's lever arm
    moment_tol: float = _setting(5e-5, "settled: residual moment below this (N m)")
    # at the centre of mass, and rad/s x 5 cm for rotation
    speed_tol: float = _setting(1e-5, "settled: speed below this (m/s)")
    # bounds memory: batch x steps x state
    batch: int = _setting(4096, "cases per MuJoCo rollout call")


#: Patterns whose stiffness the settling schedule is designed on: every 64th of the
#: 256 (idle first) and all muscles at once, spanning light to full load.
SCHEDULE_PATTERNS = tuple(range(0, 256, 64)) + (255,)


def dynamic_model(jaw: CompiledJaw, contact: int = 0) -> mujoco.MjModel:
    """The jaw's model with its settling damping and time step (cached on the jaw).

    ``contact``: the unilateral joint's contact set held (index into
    :data:`jawlab.solvers.balance.CONTACT_SETS`): the same model, damping and step (those
    of both joints engaged, the paper's spring) with the free joints' tendons slack."""
    if contact:
        key = f"dynamic_model_{contact}"
        if key not in jaw.cache:
            base = dynamic_model(jaw)
            m = jaw.solver_copy()
            m.dof_damping[:] = base.dof_damping
            m.opt.timestep = base.opt.timestep
            m.tendon_damping[:] = 0.0
            m.opt.integrator = base.opt.integrator
            m.opt.disableflags = base.opt.disableflags
            for name, on in zip(jaw.layout.tmj_tendons, CONTACT_SETS[contact], strict=True):
                if not on:
                    m.tendon_stiffness[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON,
                                                         name)] = 0.0
            jaw.cache[key] = m
        return jaw.cache[key]
    if "dynamic_model" in jaw.cache:
        return jaw.cache["dynamic_model"]
    m = jaw.solver_copy()
    stiffness = rest_stiffness([jaw], activations()[list(SCHEDULE_PATTERNS)])[0]
    ratio = stiffness_ratio(stiffness[0], jaw.mass_diag)
    if not ratio <= domain.DYNAMIC_MAX_STIFFNESS_RATIO:
        raise domain.refuse(
            "dynamic", jaw.tooth, "DYNAMIC_MAX_STIFFNESS_RATIO",
            f"the jaw's fastest and slowest modes differ {ratio:.3g}-fold in stiffness per "
            f"unit mass (at most {domain.DYNAMIC_MAX_STIFFNESS_RATIO:g} for its explicit "
            "spring step)")
    try:
        damping, timestep = settling_schedule(stiffness, jaw.mass_diag)
    except NotSettledError:
        # Under load the muscles may undo the springs (a root far away): say so if so.
        found = domain.diagnose(jaw.params, jaw.tooth, "dynamic",
                                activations()[list(SCHEDULE_PATTERNS)],
                                "no stable settling schedule")
        if "(CONVERGENCE in" not in str(found):
            raise found from None
        raise domain.refuse("dynamic", jaw.tooth, "DYNAMIC_MAX_STIFFNESS_RATIO",
                            f"no stable settling schedule (mode stiffness ratio {ratio:.3g})"
                            ) from None
    m.dof_damping[:] = damping
    m.opt.timestep = timestep
    jaw.cache["dynamic_steps"] = float(steps_per_decade(stiffness, jaw.mass_diag, damping,
                                                        timestep).max())
    # The free-joint damping settles every direction; the springs' own damping (along
    # each tendon only) would only make the force read off the motion inexact.
    m.tendon_damping[:] = 0.0
    # With no tendon damping and constant-force actuators, Euler's implicit joint
    # damping is the whole of implicitfast's velocity derivative, at less cost.
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    # Spring-end sensors are read once, at the settled pose (see solve_dynamic_many).
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_SENSOR
    jaw.cache["dynamic_model"] = m
    return m


def stiffness_ratio(stiffness: np.ndarray, mass: np.ndarray) -> float:
    """Largest over smallest eigenvalue of ``M^-1/2 K M^-1/2`` (symmetric part of the
    springs-only rest stiffness ``K``): the square of the ratio of the jaw's fastest to
    slowest natural frequency (inf if a mode is not held)."""
    light = 0.5 * (stiffness + stiffness.T)
    scale = 1.0 / np.sqrt(np.outer(mass, mass))
    with np.errstate(all="ignore"):
        if not np.all(np.isfinite(light * scale)):
            return np.inf
        w = np.linalg.eigvalsh(light * scale)
    return float(w.max() / w.min()) if w.min() > 0 else np.inf


def _check_steps(jaw: CompiledJaw, model: mujoco.MjModel, activation: np.ndarray,
                 options: DynamicOptions) -> None:
    """Refuse a jaw the dynamic solver would need too many steps to settle:
    the ramp plus, per decade the residual must fall (from the largest load to
    ``force_tol``), the schedule's worst steps per decade."""
    h = float(model.opt.timestep)
    loads = np.array([jaw.params.max_force(m) for m in MUSCLE_NAMES for _ in (0, 1)])
    load = max(float((activation * loads).sum(axis=1).max(initial=0.0)),
               jaw.params.mass * jaw.params.gravity, options.force_tol)
    decades = max(1.0, np.log10(load / options.force_tol))
    steps = options.ramp_time / h + jaw.cache["dynamic_steps"] * decades
    if not steps <= domain.DYNAMIC_MAX_STEPS:
        raise domain.refuse(
            "dynamic", jaw.tooth, "DYNAMIC_MAX_STEPS",
            f"settling would take about {steps:.3g} steps of {h:.3g} s (at most "
            f"{domain.DYNAMIC_MAX_STEPS:g})")


def step_map(stiffness: np.ndarray, mass: np.ndarray, damping: np.ndarray,
             timestep: float) -> np.ndarray:
    """Matrices (..., 12, 12) that advance ``(x, v)`` by one MuJoCo step of the
    linearised jaw ``M x'' + D x' + K x = 0``, for a stack of stiffnesses (..., 6, 6).

    The step (Euler with implicit joint damping) is ``v+ = v + h (M + h D)^-1 (-K x - D v)``,
    ``x+ = x + h v+``: damping implicit, springs explicit; M and D are diagonal.
    """
    n = mass.size
    gain = 1.0 / (mass + timestep * damping)
    dv_dx = -timestep * gain[:, None] * stiffness
    dv_dv = np.broadcast_to(np.diag(1.0 - timestep * gain * damping), dv_dx.shape)
    eye = np.broadcast_to(np.eye(n), dv_dx.shape)
    top = np.concatenate([eye + timestep * dv_dx, timestep * dv_dv], axis=-1)
    return np.concatenate([top, np.concatenate([dv_dx, dv_dv], axis=-1)], axis=-2)


def steps_per_decade(stiffness, mass, damping, timestep) -> np.ndarray:
    """Steps for the slowest mode of :func:`step_map` to shrink tenfold, per stiffness
    (inf where the step is unstable)."""
    radius = np.abs(np.linalg.eigvals(step_map(stiffness, mass, damping, timestep))).max(axis=-1)
    with np.errstate(divide="ignore"):
        return np.where(radius < 1.0, np.log(10.0) / -np.log(np.minimum(radius, 1.0)), np.inf)


def settling_schedule(stiffness: np.ndarray, mass: np.ndarray) -> tuple[np.ndarray, float]:
    """Free-joint damping (N s/m, N m s/rad) and time step (s) that settle the jaw in
    few steps under every load in ``stiffness`` (k, 6, 6); the first is the lightest.

    Three numbers are chosen: the damping of the translations and of the rotations
    as fractions of each degree of freedom's critical damping ``2 sqrt(K_ii m_i)``
    (from the first stiffness), and the step as radians of its fastest natural
    frequency.  They minimise the worst :func:`steps_per_decade` over the loads, by
    Nelder-Mead from half-critical damping and two radians per step (deterministic).
    Designing on one load alone finds a sharp optimum whose neighbours, i.e. the
    other patterns and parameter sets, settle slowly or not at all; three numbers
    and a worst case over light-to-full loads keep it broad.
    """
    stiffness = np.asarray(stiffness, dtype=np.float64)
    mass = np.asarray(mass, dtype=np.float64)
    light = 0.5 * (stiffness[0] + stiffness[0].T)  # the springs alone: symmetric
    critical = 2.0 * np.sqrt(np.clip(np.diag(light), 0.0, None) * mass)
    omega_max = float(np.sqrt(np.linalg.eigvalsh(light / np.sqrt(np.outer(mass, mass))).max()))

    def schedule(x: np.ndarray) -> tuple[np.ndarray, float]:
        ratio = np.repeat(np.exp(x[:2]), 3)
        return critical * ratio, float(np.exp(x[2]) / omega_max)

    def cost(x: np.ndarray) -> float:
        return float(min(steps_per_decade(stiffness, mass, *schedule(x)).max(), 1e3))

    # Imported here, not at the top: scipy.optimize is 0.5 s of every process's start-up
    # (each notebook kernel, worker and CLI call imports this module), and only a
    # dynamic solve needs it.
    from scipy.optimize import minimize

    best = minimize(cost, np.log([0.5, 0.5, 2.0]), method="Nelder-Mead",
                    options={"maxiter": 600, "xatol": 1e-2, "fatol": 1e-2})
    if not best.fun < 1e3:
        raise NotSettledError("dynamic solver: no stable settling schedule for this jaw")
    return schedule(best.x)


def _ramp(activation: np.ndarray, t0: np.ndarray, nstep: int, dt, ramp: float) -> np.ndarray:
    """Controls (n, nstep, nu) for steps starting at times t0 + k dt (dt scalar or per case)."""
    t = t0[:, None] + np.reshape(dt, (-1, 1)) * np.arange(nstep)[None, :]
    return activation[:, None, :] * np.clip(t / ramp, 0.0, 1.0)[..., None]


def solve_dynamic_many(
    jaws: Sequence[CompiledJaw],
    activation: np.ndarray,
    *,
    options: DynamicOptions = DynamicOptions(),
    threads: int | None = None,
) -> list[Equilibria]:
    """Ramp-and-settle equilibria of every jaw for every row of ``activation`` (n, 8)."""
    if not jaws:
        return []
    activation = check_activation(activation, jaws[0].model.nu)
    threads = default_threads() if threads is None else threads
    for jaw in jaws:
        domain.check_parameters(jaw.params, jaw.tooth, "dynamic")
    with domain.quiet_mujoco() as warnings:
        models = [dynamic_model(j) for j in jaws]
        for jaw, model in zip(jaws, models, strict=True):
            _check_steps(jaw, model, activation, options)
        if any(jaw.params.tmj_model == "unilateral" for jaw in jaws):
            return _solve_unilateral(jaws, activation, options, threads)
        try:
            return _solve_dynamic(jaws, models, activation, options, threads)
        except _Unsettled as failed:
            jaw = jaws[failed.jaw]
            raise domain.failure(jaw.params, jaw.tooth, "dynamic", activation, failed.detail,
                                 warnings) from None


class _Unsettled(Exception):
    def __init__(self, jaw: int, detail: str):
        super().__init__(detail)
        self.jaw, self.detail = jaw, detail


def _solve_dynamic(jaws, models, activation, options, threads) -> list[Equilibria]:
    n = activation.shape[0]
    acts = np.tile(activation, (len(jaws), 1))
    which = np.repeat(np.arange(len(jaws)), n)
    qpos = np.empty((acts.shape[0], jaws[0].model.nq))
    pool = mujoco.rollout.Rollout(nthread=threads if threads > 1 else 0)
    data = [mujoco.MjData(models[0]) for _ in range(max(1, threads))]
    try:
        with ResidualEvaluator(jaws, threads) as residual:
            for start in range(0, acts.shape[0], options.batch):
                sl = slice(start, min(start + options.batch, acts.shape[0]))
                qpos[sl] = _settle(jaws, models, pool, data, acts[sl], which[sl], options)
            g, sensors = residual(qpos, acts, which)
    finally:
        pool.close()
    # The settling check read the force off the motion; MuJoCo's own residual at the
    # returned poses must agree (it is exact up to a Coriolis term ~1e-11 N m here).
    bad = ~_balanced(g * np.stack([j.mass_diag for j in jaws])[which], options, slack=1.01)
    if bad.any():
        k = int(np.argmax(bad))
        raise domain.refuse(
            "dynamic", jaws[which[k]].tooth, "MAX_RESIDUAL_FORCE",
            f"{int(bad.sum())} of {len(bad)} cases settled by their motion but not by "
            f"MuJoCo's residual (e.g. activation {acts[k].tolist()})")
    return [
        equilibria_from(jaw, "dynamic", activation, qpos[i * n : (i + 1) * n],
                        sensors[i * n : (i + 1) * n])
        for i, jaw in enumerate(jaws)
    ]


#: How much longer than ``max_time`` a contact set with a free joint may take to settle.
_FREE_JOINT_TIME = 10.0


def _solve_unilateral(jaws, activation, options, threads) -> list[Equilibria]:
    """The unilateral joint by active sets, as MuJoCo static and the kernel solve it
    (:func:`jawlab.solvers.static.active_set_result`): each contact set ramped and
    settled with the free joints' tendons slack; a case that does not settle by
    ``max_time`` (times :data:`_FREE_JOINT_TIME` in a set with a free joint: the damping
    is designed on both joints engaged, and a jaw held at one joint has softer modes), or
    whose condyle leaves twice MAX_DISPLACEMENT behind (the jaw opens), has no
    equilibrium in that set.  Settling finds the stable equilibria only."""
    n = activation.shape[0]
    acts = np.tile(activation, (len(jaws), 1))
    which = np.repeat(np.arange(len(jaws)), n)
    mass = np.stack([j.mass_diag for j in jaws])[which]
    rest = np.stack([j.qpos0 for j in jaws])[which]
    pool = mujoco.rollout.Rollout(nthread=threads if threads > 1 else 0)
    per_set = []
    try:
        for c in range(len(CONTACT_SETS)):
            models = [dynamic_model(j, c) for j in jaws]
            data = [mujoco.MjData(models[0]) for _ in range(max(1, threads))]
            held = options if c == 0 else dataclasses.replace(
                options, max_time=options.max_time * _FREE_JOINT_TIME)
            qpos = np.empty((acts.shape[0], jaws[0].model.nq))
            for start in range(0, acts.shape[0], options.batch):
                sl = slice(start, min(start + options.batch, acts.shape[0]))
                qpos[sl] = _settle(jaws, models, pool, data, acts[sl], which[sl], held,
                                   tolerate=True)
            ok = np.all(np.isfinite(qpos), axis=1)
            qpos = np.where(ok[:, None], qpos, rest)
            with ResidualEvaluator(jaws, threads, contact=c) as residual:
                g, sensors = residual(qpos, acts, which)
            ok &= _balanced(g * mass, options, slack=1.01)
            per_set.append((qpos, sensors, ok))
    finally:
        pool.close()
    return active_set_result(jaws, activation, per_set, "dynamic")


def _residual_from_step(before, after, dt, mass, damping, qvel_slice):
    """Net force and moment (N, N m) at the pose of ``before``, read off one step's change
    of velocity: MuJoCo's step with implicit damping is ``(M + h D)(v+ - v) / h = f(q) - D v``
    with ``f`` the spring, muscle and gravity forces, so ``f(q) = (M + h D) a + D v``.

    Exact for this model (M is constant in the centre-of-mass frame, the solver's copy
    has no tendon damping, the actuators no velocity terms) up to the Coriolis term,
    which is quadratic in the tiny settling speeds.  ``before``/``after``: (n, nstate).
    """
    v, v_next = before[:, qvel_slice], after[:, qvel_slice]
    h = dt[:, None]
    return (mass + h * damping) * (v_next - v) / h + damping * v


def _below(vectors: np.ndarray, tol: float) -> np.ndarray:
    return np.einsum("ni,ni->n", vectors, vectors) < tol * tol


def _balanced(wrench: np.ndarray, options: DynamicOptions, slack: float = 1.0) -> np.ndarray:
    """Net force and moment (n, 6) within the settling tolerances (times ``slack``)."""
    return (_below(wrench[:, :3], slack * options.force_tol)
            & _below(wrench[:, 3:], slack * options.moment_tol))


def _settle(jaws, models, pool, data, activation, which, options, tolerate=False
            ) -> np.ndarray:
    """Settled poses (n, 7); with ``tolerate`` (the unilateral joint's contact sets) a
    case that does not settle, or whose condyle moves further than twice
    MAX_DISPLACEMENT (the jaw opening), is NaN instead of an error."""
    jaw0 = jaws[0]
    n = activation.shape[0]
    state = jaw0.initial_states(np.stack([j.qpos0 for j in jaws])[which])
    dt = np.array([m.opt.timestep for m in models])[which]
    # Per case: jaws in one batch may differ in mass, inertia and damping.
    mass = np.stack([j.mass_diag for j in jaws])[which]
    damping = np.stack([m.dof_damping for m in models])[which]
    final = np.empty((n, jaw0.model.nq))
    active = np.arange(n)
    first = True
    while active.size:
        # All cases advance by the same number of steps; time is tracked per case.
        span = options.first_check if first else options.chunk_time
        nstep, first = max(2, int(np.ceil(span / dt.min()))), False
        t0 = state[active, 0]
        if tolerate:
            gone = (t0 > options.max_time) | _opened(jaws, which[active],
                                                     state[active][:, jaw0.qpos_slice])
            final[active[gone]] = np.nan
            active = active[~gone]
            if not active.size:
                break
            t0 = state[active, 0]
        if t0.max() > options.max_time:
            worst = active[0]
            raise _Unsettled(int(which[worst]),
                             f"{active.size} of {n} cases had not settled after "
                             f"{options.max_time} s simulated")
        ctrl = np.ascontiguousarray(
            _ramp(activation[active], t0, nstep, dt[active], options.ramp_time))
        out = np.empty((active.size, nstep, jaw0.nstate))
        pool.rollout(
            per_case(models, which[active]), data, np.ascontiguousarray(state[active]), ctrl,
            nstep=nstep, skip_checks=True, state=out,
        )
        # Settled at the chunk's last-but-one pose: ramp over, slow, net force and moment
        # small (the last step tells the force there).
        pose, last = out[:, -2], out[:, -1]
        f = _residual_from_step(pose, last, dt[active], mass[active], damping[active],
                                jaw0.qvel_slice)
        qvel = pose[:, jaw0.qvel_slice]
        settled = (
            (pose[:, 0] >= options.ramp_time)
            & _below(qvel[:, :3], options.speed_tol)
            & _below(qvel[:, 3:] * _LEVER_ARM, options.speed_tol)
            & _balanced(f, options)
        )
        final[active[settled]] = pose[settled][:, jaw0.qpos_slice]
        state[active] = last
        active = active[~settled]
    return final


def _opened(jaws, which, qpos) -> np.ndarray:
    """(n,) whether either condyle is further than twice MAX_DISPLACEMENT from rest (or the
    pose is not finite): a jaw that has opened and will not settle in this contact set."""
    with np.errstate(invalid="ignore"):
        rot = quat_to_mat(qpos[:, 3:7])
        com0 = np.stack([j.params.centre_of_mass for j in jaws])[which]
        far = ~np.all(np.isfinite(qpos), axis=1)
        for k in (0, 1):
            anchor = np.stack([j.tmj_anchors[k] for j in jaws])[which]
            s = qpos[:, :3] + np.einsum("nij,nj->ni", rot, anchor - com0) - anchor
            far |= ~(np.linalg.norm(s, axis=1) <= 2 * MAX_DISPLACEMENT)
    return far


def solve_dynamic(
    jaw: CompiledJaw,
    activation: np.ndarray,
    *,
    options: DynamicOptions = DynamicOptions(),
    threads: int | None = None,
) -> Equilibria:
    """Ramp-and-settle equilibrium for each row of ``activation`` (n, 8)."""
    return solve_dynamic_many([jaw], activation, options=options, threads=threads)[0]
