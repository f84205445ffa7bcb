"""Static solver: Newton's method on the MuJoCo model's generalised forces.

At rest the mandible is in equilibrium when the generalised force
``f(q) = qfrc_passive + qfrc_actuator - qfrc_bias`` vanishes (spring, muscle and
gravity forces; velocity terms are zero).  One explicit-Euler step of length
``h`` from rest gives ``qvel = h * M(q)^-1 f(q)``, so a single-step
``mujoco.rollout`` evaluates ``g(q) = M^-1 f(q)`` for thousands of poses, and of
different models, at once, in C, on a thread pool.  ``g`` and ``f`` have the
same roots.

The residual is always MuJoCo's.  The Newton step uses the analytic Jacobian of
the same physics written out in :mod:`jawlab.solvers.kernel`, so convergence is quadratic
(three or four evaluations per case); the residual at the unloaded pose, where
every case starts, is linear in the activations and comes from nine evaluations
per model.  A case that is still going after ``fd_after`` steps (a model the
analytic Jacobian does not describe) continues with finite-difference Jacobians
of the MuJoCo residual.  Convergence is declared when the step the measured
residual asks for is below ``step_tol``, which bounds the force error by the
spring stiffness times that step.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field

import mujoco
import mujoco.rollout
import numpy as np

from jawlab.model.compiled import (
    CompiledJaw,
    default_threads,
    integrate_free,
    per_case,
    quat_to_rotvec,
)
from jawlab.model.params import mirror
from jawlab.solvers import domain, kernel
from jawlab.solvers.balance import CONTACT_SETS
from jawlab.solvers.checks import MAX_DISPLACEMENT, MAX_ROTATION, check_activation
from jawlab.solvers.result import Equilibria, NotSettledError

_RESIDUAL_STEP = 1e-3  # s; only scales qvel, which is divided out again
# kg and m: the residual model's mass and radius of gyration (see residual_model); they
# scale qacc, which is divided out again, so that MuJoCo never sees a huge acceleration.
_RESIDUAL_MASS = 1e4
_FORCE_ERROR = 1e-3  # N; converged poses have a spring-force error below this
_RESIDUAL_RADIUS = 0.05


def _setting(default, meaning: str):
    """A solver setting with its meaning and unit (shown in the book's solver table)."""
    return field(default=default, metadata={"meaning": meaning})


@dataclass(frozen=True)
class StaticOptions:
    # Force error below about 1e-6 N at the default step tolerance.
    step_tol: float = _setting(1e-12, "converged when the largest Newton step is below this "
                                      "(m, rad)")
    max_iter: int = _setting(40, "Newton iterations before giving up")
    fd_step: float = _setting(1e-7, "finite-difference step for Jacobians (m, rad)")
    fd_after: int = _setting(8, "analytic Newton steps before a case falls back to finite "
                                "differences")


def residual_model(jaw: CompiledJaw, contact: int = 0) -> mujoco.MjModel:
    """A copy of the jaw's model whose one step from rest is ``qvel = h M^-1 f(q)``.

    ``contact``: the unilateral joint's contact set held (index into
    :data:`jawlab.solvers.balance.CONTACT_SETS`; a free joint's spring tendon has no
    stiffness); 0, both engaged, is the paper's spring.  Cached on the jaw: compiling
    costs about a millisecond.
    """
    key = "residual_model" if contact == 0 else f"residual_model_{contact}"
    cached = jaw.cache.get(key)
    if cached is not None:
        return cached
    m = jaw.solver_copy()
    for name, on in zip(jaw.layout.tmj_tendons, CONTACT_SETS[contact], strict=True):
        if not on:
            m.tendon_stiffness[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, name)] = 0.0
    # Plain explicit Euler with every velocity-dependent term off.
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    m.opt.timestep = _RESIDUAL_STEP
    m.dof_damping[:] = 0.0
    m.tendon_damping[:] = 0.0
    # At rest the generalised force f does not depend on the mass matrix except through
    # the weight, so the residual model carries a fixed mass and inertia (the weight kept
    # by scaling gravity) and ResidualEvaluator rescales M'^-1 f to the jaw's own M^-1 f.
    # MuJoCo refuses accelerations above 1e10 (it warns and resets the state): with the
    # jaw's own mass a 1e-12 kg m^2 inertia, or a heavy load on a light jaw, reaches it.
    body = int(m.jnt_bodyid[0])
    m.opt.gravity[:] = m.opt.gravity * (float(m.body_mass[body]) / _RESIDUAL_MASS)
    m.body_mass[body] = _RESIDUAL_MASS
    m.body_inertia[body] = _RESIDUAL_MASS * _RESIDUAL_RADIUS**2
    mujoco.mj_setConst(m, mujoco.MjData(m))  # the free body's cached mass matrix (dof_M0)
    jaw.cache[key] = m
    return m


def _residual_scale(jaw: CompiledJaw) -> np.ndarray:
    """``M' / M`` per degree of freedom: turns the residual model's ``M'^-1 f`` into ``M^-1 f``."""
    residual_mass = np.r_[np.full(3, _RESIDUAL_MASS), np.full(3, _RESIDUAL_MASS * _RESIDUAL_RADIUS**2)]
    return residual_mass / jaw.mass_diag


class ResidualEvaluator:
    """Batched ``g(q) = M(q)^-1 f(q)`` and sensor readings for a set of jaws."""

    def __init__(self, jaws: Sequence[CompiledJaw], threads: int | None = None,
                 contact: int = 0):
        self.jaws = list(jaws)
        #: the contact set held (:func:`residual_model`), for the analytic Jacobian too
        self.contact = contact
        self.models = [residual_model(j, contact) for j in self.jaws]
        self._scale = np.stack([_residual_scale(j) for j in self.jaws])
        self.threads = default_threads() if threads is None else threads
        self._pool = mujoco.rollout.Rollout(nthread=self.threads if self.threads > 1 else 0)
        self._data = [mujoco.MjData(self.models[0]) for _ in range(max(1, self.threads))]
        #: The jaws' parameters for the kernel's analytic Jacobian (one row per jaw).
        self.packed = np.stack([kernel.pack_params(j.params, j.tooth) for j in self.jaws])

    def close(self) -> None:
        self._pool.close()

    def __enter__(self) -> ResidualEvaluator:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __call__(
        self, qpos: np.ndarray, ctrl: np.ndarray, which: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(g (n, nv), sensordata (n, nsensordata)) at poses ``qpos`` of jaws ``which``, from rest."""
        jaw = self.jaws[0]
        state0 = jaw.initial_states(qpos)
        n = qpos.shape[0]
        models = per_case(self.models, which)
        state = np.empty((n, 1, jaw.nstate))
        sensordata = np.empty((n, 1, self.models[0].nsensordata))
        # Shapes are right by construction; the wrapper's checks cost a call per model.
        self._pool.rollout(
            models, self._data, state0,
            np.ascontiguousarray(ctrl[:, None, :]), nstep=1, skip_checks=True,
            state=state, sensordata=sensordata,
        )
        # Sensors are computed inside the step at the pre-step pose, i.e. at qpos.
        g = state[:, 0, jaw.qvel_slice] * (self._scale[which] / _RESIDUAL_STEP)
        return g, sensordata[:, 0, :]


def _fd_jacobian(evaluate, qpos, ctrl, which, g0, eps) -> np.ndarray:
    """Forward-difference Jacobian (n, nv, nv) of g at the poses ``qpos``."""
    n, nv = g0.shape
    eye = np.eye(nv) * eps
    perturbed = np.concatenate(
        [integrate_free(qpos, np.broadcast_to(eye[i], (n, nv))) for i in range(nv)]
    )
    g, _ = evaluate(perturbed, np.tile(ctrl, (nv, 1)), np.tile(which, nv))
    return np.stack([(g[i * n : (i + 1) * n] - g0) / eps for i in range(nv)], axis=-1)


def _basis(jaws: Sequence[CompiledJaw], nu: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The idle jaw and each muscle alone at the unloaded pose, for every jaw: the
    activations (njaw * (nu + 1), nu), each row's jaw, and the poses.

    At a fixed pose the generalised force is linear in the activations (each actuator
    adds ``max_force * ctrl`` along its tendon) and M does not depend on them, so
    ``v(a) = v(0) + sum_k a_k [v(e_k) - v(0)]`` for g and for its Jacobian: these
    nine rows per jaw serve any number of patterns.
    """
    basis = np.tile(np.vstack([np.zeros(nu), np.eye(nu)]), (len(jaws), 1))
    basis_model = np.repeat(np.arange(len(jaws)), nu + 1)
    q0 = np.repeat(np.stack([j.qpos0 for j in jaws]), nu + 1, axis=0)
    return basis, basis_model, q0


def _unloaded_residual(evaluate, activation, which) -> np.ndarray:
    """g at the unloaded pose for every case, by linearity from :func:`_basis`."""
    nmodel, nu = len(evaluate.jaws), activation.shape[1]
    basis, basis_model, q0 = _basis(evaluate.jaws, nu)
    g_b, _ = evaluate(q0, basis, basis_model)
    g_b = g_b.reshape(nmodel, nu + 1, -1)
    g_idle = g_b[which, 0]
    return g_idle + np.einsum("nk,nki->ni", activation, g_b[which, 1:] - g_idle[:, None])


def rest_stiffness(jaws: Sequence[CompiledJaw], activation: np.ndarray,
                   eps: float = StaticOptions.fd_step) -> np.ndarray:
    """Stiffness ``K = -df/dq`` (N/m, N/rad, N m/m, N m/rad) of each jaw at its unloaded
    pose under each activation row, measured on the MuJoCo model: (njaw, n, 6, 6).

    Forward differences of ``g = M^-1 f`` (seven evaluations each) for the rows of
    :func:`_basis`, which give every activation row's by linearity.  Coordinates are
    the free joint's (translation, body-frame rotation); at the unloaded pose the body
    frame is the world frame.
    """
    activation = check_activation(activation, jaws[0].model.nu)
    nmodel, nu = len(jaws), activation.shape[1]
    basis, basis_model, q0 = _basis(jaws, nu)
    with ResidualEvaluator(jaws, threads=1) as evaluate:
        g0, _ = evaluate(q0, basis, basis_model)
        jac = _fd_jacobian(evaluate, q0, basis, basis_model, g0, eps)
    mass = np.stack([j.mass_diag for j in jaws])
    jac = jac.reshape(nmodel, nu + 1, *jac.shape[1:])
    idle = jac[:, :1]
    pattern_jac = idle + np.einsum("nk,mkij->mnij", activation, jac[:, 1:] - idle)
    return -mass[:, None, :, None] * pattern_jac


def _fd_steps(evaluate, qpos, activation, which, g, eps) -> tuple[np.ndarray, np.ndarray]:
    """Newton steps with a finite-difference Jacobian: the fallback for a case the
    analytic Jacobian does not contract (a model the kernel does not describe).  A case
    whose Jacobian is singular gets an infinite step (the caller refuses it)."""
    jac = _fd_jacobian(evaluate, qpos, activation, which, g, eps)
    step = np.full_like(g, np.inf)
    with np.errstate(all="ignore"):
        good = np.all(np.isfinite(jac), axis=(1, 2)) & np.all(np.isfinite(g), axis=1)
        idx = np.flatnonzero(good)
        if idx.size:
            idx = idx[np.linalg.matrix_rank(jac[idx]) == jac.shape[-1]]
        if idx.size:
            step[idx] = -np.linalg.solve(jac[idx], g[idx][..., None])[..., 0]
    moved = qpos.copy()
    finite = np.all(np.isfinite(step), axis=1)
    moved[finite] = integrate_free(qpos[finite], step[finite])
    return moved, np.abs(step).max(axis=1)


class _Unsettled(Exception):
    """Newton's method failed for some cases: the first failing case and what happened."""

    def __init__(self, case: int, detail: str):
        super().__init__(detail)
        self.case, self.detail = case, detail


def _newton(evaluate, activation, which, options, start=None, tolerate=False):
    """Newton's method on MuJoCo's generalised force, per case from its unloaded pose
    (or from ``start``, poses (n, 7)).

    The residual is always MuJoCo's; the Jacobian is the analytic one of
    :mod:`jawlab.solvers.kernel` (the same physics written out by hand), so convergence is
    quadratic and a case needs three or four evaluations.  A case is done when the
    step its measured residual asks for is below ``step_tol``: the pose is then
    within about that distance of the root and its sensors are already read.
    Raises :class:`_Unsettled` naming the first case that fails; with ``tolerate`` (the
    active sets of the unilateral joint, where a contact set may have no root) returns
    ``(qpos, sensors, converged)`` instead, the cases that failed dropped.
    """
    n = activation.shape[0]
    mass = np.stack([j.mass_diag for j in evaluate.jaws])[which]
    stiffest = np.array([max(j.params.tmj_stiffness, j.params.food_stiffness)
                         for j in evaluate.jaws])
    sensors = np.zeros((n, evaluate.models[0].nsensordata))
    if start is None:
        # Each case starts from its own jaw's unloaded pose (centres of mass may differ).
        qpos = np.stack([j.qpos0 for j in evaluate.jaws])[which]
        g = _unloaded_residual(evaluate, activation, which)
        measured = np.zeros(n, dtype=bool)  # sensors read at the current pose
    else:
        qpos = np.array(start, dtype=np.float64)
        g, sensors[:] = evaluate(qpos, activation, which)
        measured = np.ones(n, dtype=bool)
    active = np.arange(n)
    failed = np.zeros(n, dtype=bool)
    contact = np.full(n, evaluate.contact, dtype=np.int64)
    for iteration in range(options.max_iter):
        if iteration < options.fd_after:
            with np.errstate(all="ignore"):
                wrench = g[active] * mass[active]
            moved, step = kernel.tangent_steps(evaluate.packed, which[active], activation[active],
                                               qpos[active], wrench, contact[active],
                                               exact=tolerate)
        else:
            # Newton with an exact Jacobian needs three or four steps; a case still
            # going after this many has a model the analytic Jacobian does not describe.
            moved, step = _fd_steps(evaluate, qpos[active], activation[active], which[active],
                                    g[active], options.fd_step)
        # A step below step_tol bounds the force error by the stiffest spring times the
        # step; for springs stiffer than about 1e9 N/m the step must also be small enough
        # for that bound to stay below _FORCE_ERROR.
        done = (measured[active] & (step < options.step_tol)
                & (step * stiffest[which[active]] < _FORCE_ERROR))
        active, moved, step = active[~done], moved[~done], step[~done]
        if active.size == 0:
            return (qpos, sensors, ~failed) if tolerate else (qpos, sensors)
        bad = ~np.isfinite(step) | ~np.all(np.isfinite(moved), axis=1)
        if bad.any() and tolerate:
            failed[active[bad]] = True
            active, moved, step = active[~bad], moved[~bad], step[~bad]
            if active.size == 0:
                return qpos, sensors, ~failed
        elif bad.any():
            raise _Unsettled(int(active[np.argmax(bad)]),
                             f"singular or non-finite Newton step in {int(bad.sum())} of {n} cases")
        g_new, sensors[active] = evaluate(moved, activation[active], which[active])
        qpos[active], measured[active], g[active] = moved, True, g_new
    if tolerate:
        failed[active] = True
        return qpos, sensors, ~failed
    raise _Unsettled(int(active[0]), f"{active.size} of {n} cases did not converge in "
                                     f"{options.max_iter} Newton iterations")


def equilibria_from(jaw: CompiledJaw, solver: str, activation, qpos, sensors) -> Equilibria:
    """The equilibria as :class:`Equilibria`, once :mod:`jawlab.solvers.domain` accepts them."""
    forces = jaw.spring_forces(sensors)
    translation, rotation = jaw.displacement(qpos)
    domain.check_equilibria(jaw.params, jaw.tooth, solver, activation, qpos,
                            tuple(forces.values()), rotation)
    return Equilibria(
        tooth=jaw.tooth, solver=solver, activation=activation, food=forces["food"],
        tmj_left=forces["tmj_left"], tmj_right=forces["tmj_right"], qpos=qpos,
        translation=translation, rotation=rotation,
    )


def solve_static_many(
    jaws: Sequence[CompiledJaw],
    activation: np.ndarray,
    *,
    options: StaticOptions = StaticOptions(),
    threads: int | None = None,
    start: np.ndarray | None = None,
) -> list[Equilibria]:
    """Equilibria of every jaw for every row of ``activation`` (n, 8), in one batch.

    Cases outside :mod:`jawlab.solvers.domain` are refused (one-line
    :class:`NotSettledError`); MuJoCo's warnings are captured, never printed.  ``start``:
    poses (jaws x n, 7) to start Newton from instead of the unloaded pose.
    """
    if not jaws:
        return []
    activation = check_activation(activation, jaws[0].model.nu)
    for jaw in jaws:
        domain.check_parameters(jaw.params, jaw.tooth, "static")
    if any(jaw.params.tmj_model == "unilateral" for jaw in jaws):
        return _solve_unilateral(jaws, activation, options, threads)
    n = activation.shape[0]
    which = np.repeat(np.arange(len(jaws)), n)
    with domain.quiet_mujoco() as warnings, ResidualEvaluator(jaws, threads) as evaluate:
        try:
            qpos, sensors = _newton(evaluate, np.tile(activation, (len(jaws), 1)), which,
                                    options, start)
        except _Unsettled as failed:
            jaw = jaws[which[failed.case]]
            raise domain.failure(jaw.params, jaw.tooth, "static", activation, failed.detail,
                                 warnings) from None
    try:
        return [
            equilibria_from(jaw, "static", activation, qpos[i * n : (i + 1) * n],
                            sensors[i * n : (i + 1) * n])
            for i, jaw in enumerate(jaws)
        ]
    except NotSettledError:
        if warnings:  # MuJoCo reset a state: say so rather than what it left behind
            raise domain.mujoco_refusal("static", jaws[0].tooth, warnings) from None
        raise


def _solve_unilateral(jaws: Sequence[CompiledJaw], activation: np.ndarray,
                      options: StaticOptions, threads: int | None) -> list[Equilibria]:
    """The unilateral joint by active sets on MuJoCo's residual, as the kernel does
    (:func:`jawlab.solvers.kernel.forces._spring_law` states the law): for each contact
    set, Newton from rest with the free joints' tendons slack (no stiffness); a set's
    root is kept where consistent (engaged condyles pressed into their fossae, free ones
    on the free side within MAX_DISPLACEMENT, the mandible turned at most MAX_ROTATION).
    No consistent set: no equilibrium (NaN, code 1); several: the first's (code 2)."""
    n = activation.shape[0]
    which = np.repeat(np.arange(len(jaws)), n)
    acts = np.tile(activation, (len(jaws), 1))
    # The kernel's path: analytic Newton steps only (exact for a held contact set; a set
    # with a free joint may have far roots, whose basins finite differences cross
    # differently), as many as the kernel takes.
    options = dataclasses.replace(options, max_iter=kernel.MAX_ITER, fd_after=kernel.MAX_ITER)
    per_set = []
    with domain.quiet_mujoco():
        for c in range(len(CONTACT_SETS)):
            with ResidualEvaluator(jaws, threads, contact=c) as evaluate:
                per_set.append(_newton(evaluate, acts, which, options, tolerate=True))
    return active_set_result(jaws, activation, per_set, "static")


def active_set_result(jaws: Sequence[CompiledJaw], activation: np.ndarray, per_set,
                      solver: str) -> list[Equilibria]:
    """The unilateral joint's equilibria from each contact set's solves ``per_set`` (in
    :data:`CONTACT_SETS` order, each (qpos, sensors, converged) over the jaws x rows):
    a set's root is kept where consistent - engaged condyles pressed into their fossae
    (``s . n >= 0``), free ones on the free side within MAX_DISPLACEMENT, the mandible
    turned at most MAX_ROTATION - as the kernel keeps them.  No consistent set: no
    equilibrium (NaN, code 1); several: the first's (code 2).  Checked by
    :mod:`jawlab.solvers.domain` where there is one."""
    n = activation.shape[0]
    which = np.repeat(np.arange(len(jaws)), n)
    anchors = np.stack([np.stack(j.tmj_anchors) for j in jaws])[which]  # (N, 2, 3)
    normals = np.stack([np.stack([j.params.tmj_normal, mirror(j.params.tmj_normal)])
                        for j in jaws])[which]
    consistent = np.zeros((len(which), len(CONTACT_SETS)), dtype=bool)
    for c, (engaged, (qpos, sensors, ok)) in enumerate(zip(CONTACT_SETS, per_set,
                                                           strict=True)):
        ok = ok.copy()
        condyles = np.stack([sensors[:, jaws[0].condyle_sensors[k]] for k in (0, 1)], 1)
        s = condyles - anchors
        press = np.einsum("nsi,nsi->ns", s, normals)
        moved = np.linalg.norm(s, axis=2)
        for k, on in enumerate(engaged):
            ok &= press[:, k] >= 0.0 if on else (press[:, k] <= 0.0) & (
                moved[:, k] <= MAX_DISPLACEMENT)
        with np.errstate(invalid="ignore"):
            ok &= np.linalg.norm(quat_to_rotvec(qpos[:, 3:7]), axis=1) <= MAX_ROTATION
        consistent[:, c] = ok
    count = consistent.sum(axis=1)
    chosen = np.where(count > 0, np.argmax(consistent, axis=1), 0)
    rows = np.arange(len(which))
    qpos = np.stack([p[0] for p in per_set])[chosen, rows]
    sensors = np.stack([p[1] for p in per_set])[chosen, rows]
    on = np.array(CONTACT_SETS, dtype=float)[chosen]  # (N, 2)
    code = np.where(count == 0, 1, np.where(count == 1, 0, 2))
    out = []
    for i, jaw in enumerate(jaws):
        sl = slice(i * n, (i + 1) * n)
        forces = jaw.spring_forces(sensors[sl])
        forces["tmj_left"] = forces["tmj_left"] * on[sl, :1]
        forces["tmj_right"] = forces["tmj_right"] * on[sl, 1:]
        q = qpos[sl].copy()
        has = code[sl] != 1
        for key in forces:
            forces[key][~has] = np.nan
        q[~has] = np.nan
        translation, rotation = jaw.displacement(q)
        if has.any():
            domain.check_equilibria(jaw.params, jaw.tooth, solver, activation[has], q[has],
                                    tuple(f[has] for f in forces.values()), rotation[has])
        out.append(Equilibria(
            tooth=jaw.tooth, solver=solver, activation=activation, food=forces["food"],
            tmj_left=forces["tmj_left"], tmj_right=forces["tmj_right"], qpos=q,
            translation=translation, rotation=rotation, equilibrium=code[sl]))
    return out


def solve_static(
    jaw: CompiledJaw,
    activation: np.ndarray,
    *,
    options: StaticOptions = StaticOptions(),
    threads: int | None = None,
) -> Equilibria:
    """Equilibrium pose and forces for each row of ``activation`` (n, 8)."""
    return solve_static_many([jaw], activation, options=options, threads=threads)[0]
