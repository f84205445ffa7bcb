"""Physics checks: paper's best-estimate row, balance, solver agreement, symmetry."""

import numpy as np
import pytest

from jawlab.model.compiled import CompiledJaw
from jawlab.model.patterns import ACTUATORS, activations, mirror_pattern
from jawlab.paper import published
from jawlab.solvers.balance import net_wrench, spring_forces
from jawlab.solvers.dynamic import DynamicOptions, solve_dynamic
from jawlab.solvers.peaks import peak_table
from jawlab.solvers.result import NotSettledError
from jawlab.solvers.static import StaticOptions, solve_static


def _published_best(location):
    t = published.best_estimate().query("location == @location")
    return dict(zip(t.direction, t.force_N, strict=True))


@pytest.mark.parametrize("location", ["tooth", "tmj_left"])
def test_best_estimate_row_at_m1(static_all, location):
    """The paper prints whole newtons; ours, rounded the same way, lie within 1 N of each
    (protrusion at the tooth: ours 220.85 N, printed 222 N - the largest gap)."""
    published = _published_best(location)
    m1 = [eq for eq in static_all if eq.tooth == "M1"]
    table = peak_table(m1).query("location == @location").set_index("direction").force_N
    assert set(table.index) == set(published)
    for direction, value in published.items():
        assert abs(round(table[direction]) - value) <= 1, (direction, table[direction], value)


def test_static_and_dynamic_agree_within_0_05_N(static_all, dynamic_all):
    worst = 0.0
    for s, d in zip(static_all, dynamic_all, strict=True):
        assert s.tooth == d.tooth
        for loc in ("food", "tmj_left", "tmj_right"):
            worst = max(worst, np.abs(getattr(s, loc) - getattr(d, loc)).max())
    assert worst < 0.05


@pytest.mark.parametrize("which", ["static_all", "dynamic_all"])
def test_force_and_moment_balance_at_the_returned_pose(request, params, which):
    """Muscles + springs + gravity sum to zero, recomputed in numpy without MuJoCo."""
    for eq in request.getfixturevalue(which):
        force, moment = net_wrench(params, eq.tooth, eq.qpos, eq.activation)
        tol = 1e-6 if which == "static_all" else 2e-3  # N; the dynamic one stops at 1e-3 N
        assert np.abs(force).max() < tol
        assert np.abs(moment).max() < tol * 0.1  # N m (lever arms ~ 5 cm)
        # The reported forces are the springs' K * displacement at that pose.
        recomputed = spring_forces(params, eq.tooth, eq.qpos)
        for loc in ("food", "tmj_left", "tmj_right"):
            np.testing.assert_allclose(getattr(eq, loc), recomputed[loc], atol=1e-8)


def test_balance_check_can_fail(params, static_all):
    """The independent check is sensitive: a 1 micrometre error shows up as ~1 N."""
    eq = static_all[5]
    qpos = eq.qpos.copy()
    qpos[:, 1] += 1e-6
    force, _ = net_wrench(params, eq.tooth, qpos, eq.activation)
    assert np.abs(force).max() > 0.5


def test_idle_jaw_carries_its_weight(static_all, params):
    eq = static_all[0]
    idle = eq.patterns == 0
    total = eq.food[idle] + eq.tmj_left[idle] + eq.tmj_right[idle]
    np.testing.assert_allclose(total, [[0, -params.mass * params.gravity, 0]], atol=1e-8)


@pytest.fixture(scope="module")
def midline():
    from jawlab.model.params import load_params

    params = load_params(overrides=["teeth.MID=[0.0, -4.89, 7.55]"])
    return solve_static(CompiledJaw(params, "MID"), activations())


def test_mirrored_patterns_give_mirrored_forces(midline):
    flip = np.array([-1.0, 1.0, 1.0])
    order = np.array([mirror_pattern(p) for p in midline.patterns])
    np.testing.assert_allclose(midline.food[order], midline.food * flip, atol=1e-6)
    np.testing.assert_allclose(midline.tmj_left[order], midline.tmj_right * flip, atol=1e-6)


def test_symmetric_pattern_at_midline_has_no_lateral_force(midline):
    symmetric = np.array([mirror_pattern(p) == p for p in midline.patterns])
    assert symmetric.sum() == 16
    assert np.abs(midline.food[symmetric, 0]).max() < 1e-6
    assert np.abs(midline.food[~symmetric, 0]).max() > 10  # and asymmetric ones do have it


def test_solvers_are_deterministic(params):
    jaw = CompiledJaw(params, "C1")
    a, b = solve_static(jaw, activations()), solve_static(CompiledJaw(params, "C1"), activations())
    assert a.food.tobytes() == b.food.tobytes() and a.qpos.tobytes() == b.qpos.tobytes()
    rows = activations()[::17]
    c, d = solve_dynamic(jaw, rows), solve_dynamic(jaw, rows)
    assert c.tmj_right.tobytes() == d.tmj_right.tobytes()


def test_unsettled_dynamic_case_is_an_error_not_a_number(params):
    jaw = CompiledJaw(params, "M1")
    with pytest.raises(NotSettledError, match="had not settled"):
        solve_dynamic(jaw, activations()[-2:], options=DynamicOptions(first_check=0.002,
                                                                       chunk_time=0.002,
                                                                       max_time=0.004))


def test_unconverged_static_case_is_an_error(params):
    with pytest.raises(NotSettledError, match="did not converge"):
        solve_static(CompiledJaw(params, "M1"), activations()[-2:],
                     options=StaticOptions(max_iter=1))


@pytest.mark.parametrize("bad", [np.ones((3, 7)), np.full((2, 8), 1.5), np.full((2, 8), np.nan)])
def test_bad_activations_are_refused(params, bad):
    with pytest.raises(ValueError, match="activation"):
        solve_static(CompiledJaw(params, "M1"), bad)


def test_fractional_activation_is_between_on_and_off(params):
    """Forces are continuous in activation (and the idle jaw carries only its weight)."""
    jaw = CompiledJaw(params, "M1")
    a = np.zeros((3, len(ACTUATORS)))
    a[:, ACTUATORS.index("temporalis_left")] = [0.0, 0.5, 1.0]
    eq = solve_static(jaw, a)
    assert eq.food[0, 1] < eq.food[1, 1] < eq.food[2, 1]


def test_a_turned_over_root_is_refused(params, static_all):
    """A pose rotated by more than 1 rad solves the equations but is not the jaw's
    equilibrium; it must be an error, not a number."""
    from jawlab.model.compiled import rotvec_to_quat
    from jawlab.solvers.static import equilibria_from

    jaw = CompiledJaw(params, "M1")
    eq = static_all[5]
    qpos = eq.qpos.copy()
    qpos[3, 3:] = rotvec_to_quat(np.array([[0.0, 0.0, 2.5]]))[0]
    sensors = np.zeros((len(qpos), jaw.model.nsensordata))
    with pytest.raises(NotSettledError, match="implausible equilibrium"):
        equilibria_from(jaw, "static", eq.activation, qpos, sensors)


# ------------------------------------------------------------------ solver internals
def test_analytic_newton_step_matches_a_finite_difference_step(params, static_all):
    """The static solver's Newton step (analytic Jacobian, MuJoCo's body-frame moment
    turned to the world frame) and a step from a finite-difference Jacobian of the MuJoCo
    residual both undo a small displacement from the root, to second order.  (Treating the
    body-frame moment as a world-frame one would leave an error of about the rotation
    times the step, ~3e-7 here.)"""
    from jawlab.model.compiled import integrate_free
    from jawlab.solvers import kernel
    from jawlab.solvers.static import ResidualEvaluator, _fd_steps

    jaw = CompiledJaw(params, "P4")
    eq = next(e for e in static_all if e.tooth == "P4")
    rows = np.arange(0, 256, 15)
    rng = np.random.default_rng(7)
    delta = rng.uniform(-1e-5, 1e-5, (len(rows), 6))  # m and rad
    qpos = integrate_free(eq.qpos[rows], delta)
    act, which = eq.activation[rows], np.zeros(len(rows), dtype=int)
    with ResidualEvaluator([jaw]) as evaluate:
        g, _ = evaluate(qpos, act, which)
        analytic, _ = kernel.tangent_steps(evaluate.packed, which, act, qpos, g * jaw.mass_diag)
        numeric, _ = _fd_steps(evaluate, qpos, act, which, g, 1e-7)
    for stepped in (analytic, numeric):
        np.testing.assert_allclose(stepped, eq.qpos[rows], atol=2e-8)  # ~ 20 |delta|^2 / m
    np.testing.assert_allclose(analytic, numeric, atol=2e-8)
    assert np.abs(qpos - eq.qpos[rows]).max() > 5e-6  # the steps were real


def test_finite_difference_fallback_finds_the_same_equilibria(params, static_all):
    m1 = next(e for e in static_all if e.tooth == "M1")
    rows = activations()[::9]
    fd = solve_static(CompiledJaw(params, "M1"), rows, options=StaticOptions(fd_after=0))
    for loc in ("food", "tmj_left", "tmj_right"):
        np.testing.assert_allclose(getattr(fd, loc), getattr(m1, loc)[::9], atol=1e-5)


def test_force_read_off_the_motion_is_mujocos_residual(params):
    """The dynamic solver's settling check (force from one step's change of velocity)
    equals the MuJoCo residual at the same poses along a real ramp-and-settle trajectory."""
    import mujoco
    import mujoco.rollout

    from jawlab.solvers.dynamic import _ramp, _residual_from_step, dynamic_model
    from jawlab.solvers.static import ResidualEvaluator

    jaw = CompiledJaw(params, "M2")
    model = dynamic_model(jaw)
    act = activations()[::31]
    n, nstep, h = len(act), 40, model.opt.timestep
    ctrl = np.ascontiguousarray(_ramp(act, np.zeros(n), nstep, np.full(n, h), 0.01))
    states = np.empty((n, nstep, jaw.nstate))
    mujoco.rollout.rollout([model] * n, [mujoco.MjData(model)],
                           jaw.initial_states(np.tile(jaw.qpos0, (n, 1))), ctrl, state=states)
    ramp_end = int(np.ceil(0.01 / h))
    for k, atol in ((ramp_end + 2, None), (nstep - 2, 1e-7)):  # moving; nearly settled (N)
        read = _residual_from_step(states[:, k], states[:, k + 1], np.full(n, h),
                                   np.tile(jaw.mass_diag, (n, 1)),
                                   np.tile(model.dof_damping, (n, 1)), jaw.qvel_slice)
        with ResidualEvaluator([jaw]) as evaluate:
            g, _ = evaluate(states[:, k, jaw.qpos_slice], act, np.zeros(n, dtype=int))
        true = g * jaw.mass_diag
        if atol is None:
            assert np.abs(true).max() > 1.0  # still moving: not a trivial 0 = 0
            # The net force is exact; the moment misses only the gyroscopic term
            # w x I w, quadratic in the spin (negligible once settled).
            spin = np.linalg.norm(states[:, k, jaw.qvel_slice][:, 3:], axis=1)
            np.testing.assert_allclose(read[:, :3], true[:, :3], atol=1e-9, rtol=1e-6)
            gyro = spin**2 * jaw.mass_diag[3:].max()
            assert np.all(np.abs(read[:, 3:] - true[:, 3:]).max(axis=1) <= 2 * gyro + 1e-9)
            continue
        np.testing.assert_allclose(read, true, atol=atol)


def test_step_map_is_one_mujoco_step_of_the_linearised_jaw(params):
    """The settling schedule is designed on a linear model of MuJoCo's step; check that
    model against MuJoCo for a small displacement of the idle jaw (gravity removed)."""
    import mujoco
    import mujoco.rollout

    from jawlab.model.compiled import integrate_free
    from jawlab.solvers.dynamic import dynamic_model, step_map
    from jawlab.solvers.static import rest_stiffness

    jaw = CompiledJaw(params, "I2")
    model = dynamic_model(jaw)
    nograv = mujoco.MjModel.from_xml_string(jaw.xml)
    nograv.opt.gravity[:] = 0.0
    for attr in ("dof_damping", "tendon_damping"):
        getattr(nograv, attr)[:] = getattr(model, attr)
    nograv.opt.timestep, nograv.opt.integrator = model.opt.timestep, model.opt.integrator
    stiffness = rest_stiffness([jaw], np.zeros((1, 8)))[0, 0]
    x = np.array([[2e-7, -1e-7, 3e-7, 4e-6, -2e-6, 1e-6]])
    v = np.array([[1e-5, 2e-5, -1e-5, 3e-4, 1e-4, -2e-4]])
    state = jaw.initial_states(integrate_free(jaw.qpos0[None], x), v)
    out = np.empty((1, 1, jaw.nstate))
    mujoco.rollout.rollout(nograv, mujoco.MjData(nograv), state, np.zeros((1, 1, 8)), state=out)
    predicted = step_map(stiffness, jaw.mass_diag, model.dof_damping, model.opt.timestep) @ np.r_[
        x[0], v[0]]
    np.testing.assert_allclose(out[0, 0, jaw.qvel_slice], predicted[6:], rtol=1e-3,
                               atol=1e-3 * np.abs(predicted[6:]).max())


def test_settling_schedule_is_stable_under_every_pattern(params):
    """Designed on a sample of loads, the schedule must contract the linearised jaw under
    all 256 patterns at every tooth (an unstable pattern would never settle)."""
    from jawlab.solvers.dynamic import dynamic_model, steps_per_decade
    from jawlab.solvers.static import rest_stiffness

    jaws = [CompiledJaw(params, t) for t in params.teeth]
    stiffness = rest_stiffness(jaws, activations())
    for jaw, k in zip(jaws, stiffness, strict=True):
        model = dynamic_model(jaw)
        steps = steps_per_decade(k, jaw.mass_diag, model.dof_damping, model.opt.timestep)
        assert np.all(np.isfinite(steps)) and steps.max() < 20, (jaw.tooth, steps.max())


def test_stiffness_measured_on_mujoco_is_the_analytic_one(params):
    """The settling schedule's input: finite differences of the MuJoCo residual at the
    unloaded pose equal the analytic stiffness (springs, plus the muscles' follower-force
    terms when active), for the idle jaw and under load."""
    from jawlab.solvers import kernel
    from jawlab.solvers.kernel.forces import _wrench_at
    from jawlab.solvers.static import rest_stiffness

    jaw = CompiledJaw(params, "C1")
    rows = activations()[[0, 77, 255]]
    measured = rest_stiffness([jaw], rows)[0]
    packed = kernel.pack_params(params, "C1")
    for act, k in zip(rows, measured, strict=True):
        _, jac = _wrench_at(packed, act, np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))
        np.testing.assert_allclose(k, -jac, rtol=1e-4, atol=1e-4 * np.abs(jac).max())
    assert np.abs(measured[2] - measured[0]).max() > 1e-3 * np.abs(measured[0]).max()
