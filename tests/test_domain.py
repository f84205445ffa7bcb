"""The validity domain (jawlab.solvers.domain): every solver refuses a case outside it
with one line naming the limit crossed, solves a case inside it that it supports, and
the solvers agree there.  The fuzz test draws parameter sets from a box far wider than
the paper's ranges."""

from __future__ import annotations

import re

import numpy as np
import pytest

from jawlab import cli
from jawlab.errors import NotSettledError, ParameterError
from jawlab.model.compiled import rotvec_to_quat
from jawlab.model.params import MUSCLE_NAMES
from jawlab.model.patterns import activations
from jawlab.solvers import domain, solve_cases_now
from jawlab.solvers.balance import net_wrench

#: A few patterns (idle, single muscles, pairs, all): the fuzz test's activation rows.
ROWS = activations()[[0, 3, 48, 129, 200, 255]]
SOLVERS = ("static", "kernel", "dynamic")
_REASON = re.compile(r"\((" + "|".join(domain.LIMITS) + r") in jawlab\.solvers\.domain\)")
AGREE = 0.05  # N


def limit_of(exc: NotSettledError) -> str:
    """The domain limit a refusal names (the test fails if it names none)."""
    text = str(exc)
    assert "\n" not in text, text
    found = _REASON.search(text)
    assert found, f"refusal names no domain limit: {text}"
    return found.group(1)


def refusal(params, solver: str, tooth: str = "M1", rows=ROWS) -> str:
    with pytest.raises(NotSettledError) as info:
        solve_cases_now([(params, tooth)], rows, solver=solver)
    return limit_of(info.value)


# ------------------------------------------------------------ the listed bad cases
@pytest.mark.parametrize("solver", SOLVERS)
def test_soft_joints_are_refused(params, solver):
    """10 N/m joints cannot hold the muscles: the jaw would swing far off the skull."""
    expected = {"DYNAMIC_MAX_STIFFNESS_RATIO"} if solver == "dynamic" else {
        "MAX_ROTATION", "MAX_DISPLACEMENT"}
    assert refusal(params.replace(**{"tmj.stiffness": 10.0}), solver) in expected


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("override", [{"tmj.position": [0.0, 0.02, 0.76]},
                                      {"teeth.M1": [4.81, 0.02, 0.76]},
                                      {"teeth.M1": [0.0, 0.02, 0.76]}])
def test_degenerate_geometry_is_refused_before_solving(params, solver, override):
    """Condyles at one point, the tooth at a condyle or on the intercondylar axis."""
    assert refusal(params.replace(**override), solver) == "MIN_SEPARATION"


@pytest.mark.parametrize("solver", SOLVERS)
def test_a_tooth_five_metres_away_is_refused(params, solver):
    assert refusal(params.replace(**{"teeth.M1": [2.12, -4.32, 500.0]}), solver) == "MAX_REACH"


def test_a_muscle_of_zero_length_is_refused(params):
    origin = params.get("muscles.masseter.origin")
    near = [origin[0], origin[1], origin[2] + 0.01]  # 0.1 mm: passes validation
    assert refusal(params.replace(**{"muscles.masseter.insertion": near}), "kernel") == \
        "MIN_SEPARATION"


@pytest.mark.parametrize("key", ["tmj.stiffness", "food.stiffness"])
def test_stiff_springs_are_solved_statically_and_refused_dynamically(params, key):
    """A 1e12 N/m spring is a rigid joint: static and kernel agree on it; the dynamic
    solver's explicit spring step cannot settle it and says so."""
    stiff = params.replace(**{key: 1e12})
    static, = solve_cases_now([(stiff, "M1")], ROWS, solver="static")
    compiled, = solve_cases_now([(stiff, "M1")], ROWS, solver="kernel")
    for loc in ("tooth", "tmj_left", "tmj_right"):
        np.testing.assert_allclose(static.force(loc), compiled.force(loc), rtol=0, atol=AGREE)
    force, _ = net_wrench(stiff, "M1", static.qpos, ROWS)
    assert np.abs(force).max() < domain.MAX_RESIDUAL_FORCE
    assert refusal(stiff, "dynamic") == "DYNAMIC_MAX_STIFFNESS_RATIO"


@pytest.mark.parametrize("override", [{"muscles.masseter.max_force": 1e12},
                                      {"mandible.mass": 1e12}])
@pytest.mark.parametrize("solver", ["static", "kernel"])
def test_overwhelming_loads_are_refused(params, override, solver):
    assert refusal(params.replace(**override), solver) in {"MAX_ROTATION", "MAX_DISPLACEMENT"}


def test_a_tiny_inertia_changes_no_static_equilibrium(params, capfd):
    """Statics does not depend on the inertia: MuJoCo's acceleration limit must not
    turn a 1e-12 kg m^2 mandible into a warning flood or a refusal."""
    light = params.replace(**{"mandible.inertia": [1e-12, 1e-12, 1e-12]})
    tiny, = solve_cases_now([(light, "M1")], ROWS, solver="static")
    usual, = solve_cases_now([(params, "M1")], ROWS, solver="static")
    np.testing.assert_allclose(tiny.food, usual.food, rtol=0, atol=1e-6)
    assert capfd.readouterr().err == ""
    assert refusal(light, "dynamic") == "DYNAMIC_MAX_STIFFNESS_RATIO"


def test_a_turned_over_root_names_the_rotation_limit(params, static_all):
    from jawlab.model.compiled import rotvec_to_quat

    eq = static_all[5]
    qpos = eq.qpos.copy()
    qpos[3, 3:] = rotvec_to_quat(np.array([[0.0, 0.0, 2.5]]))[0]
    found = domain.violation(params, eq.tooth, eq.activation, qpos)
    assert found is not None and found[0] == "MAX_ROTATION"
    assert domain.violation(params, eq.tooth, eq.activation, eq.qpos) is None


def test_each_limit_at_an_equilibrium_has_teeth(params, static_all):
    """Move a solved pose just past each limit and the check names that limit."""
    from jawlab.model.compiled import integrate_free

    eq = static_all[5]
    act, q = eq.activation[:4], eq.qpos[:4]
    shifted = q.copy()
    shifted[:, 0] += 1.2 * domain.MAX_DISPLACEMENT
    assert domain.violation(params, eq.tooth, act, shifted)[0] == "MAX_DISPLACEMENT"
    nudged = integrate_free(q, np.tile([1e-6, 0, 0, 0, 0, 0], (4, 1)))  # 1 um: ~1 N at K = 1e6
    assert domain.violation(params, eq.tooth, act, nudged)[0] == "MAX_RESIDUAL_FORCE"
    nan = q.copy()
    nan[1, 0] = np.nan
    assert domain.violation(params, eq.tooth, act, nan)[0] == "FINITE"


def test_a_singular_stiffness_is_refused(params):
    """With the bite point nearly on the intercondylar axis (just beyond
    MIN_SEPARATION) and very soft food, nothing but the stiff joints' tiny lever holds
    the turn about that axis: the conditioning limit."""
    near_axis = params.replace(**{"teeth.M1": [2.0, 0.02 + 0.6, 0.76],
                                  "food.stiffness": 1e1, "tmj.stiffness": 1e12})
    k = domain.tangent_stiffness(near_axis, "M1", domain.rest_pose(near_axis, 1), ROWS[:1])
    assert domain.conditioning(k)[0] < domain.MIN_CONDITIONING
    assert refusal(near_axis, "static") in {"MIN_CONDITIONING", "MAX_ROTATION",
                                            "MAX_DISPLACEMENT"}


def test_cli_prints_one_line_and_exits_1(capsys):
    status = cli.main(["peaks", "--teeth", "M1", "--set", "tmj.stiffness=10"])
    captured = capsys.readouterr()
    assert status == 1
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("jawlab: failed: static solver: outside the validity domain")
    limit_of(NotSettledError(lines[0]))
    assert captured.out == ""


def test_default_model_is_inside_the_domain(params, static_all):
    for eq in static_all:
        assert domain.violation(params, eq.tooth, eq.activation, eq.qpos) is None


# ---------------------------------------------------------------------- fuzzing
def draw(rng: np.random.Generator, base):
    """One parameter set from a wide box (paper units: cm for landmarks), each group of
    inputs changed with probability one half so that both sides of every limit occur.
    Returns (params, None) or (None, the ParameterError) for an invalid draw."""
    over: dict = {}

    def maybe() -> bool:
        return bool(rng.random() < 0.5)

    for key in ("tmj.stiffness", "food.stiffness"):
        if maybe():  # up to 1e16 N/m: both sides of MAX_STIFFNESS (1e12)
            over[key] = float(10 ** rng.uniform(1, 16))
    for name in MUSCLE_NAMES:
        if maybe():
            force = 0.0 if rng.random() < 0.05 else float(10 ** rng.uniform(-1, 6))
            over[f"muscles.{name}.max_force"] = force
        for end in ("origin", "insertion"):
            if rng.random() < 0.25:
                key = f"muscles.{name}.{end}"
                move = rng.uniform(-1, 1, 3) * 10 ** rng.uniform(-2, 1)  # up to 10 cm
                over[key] = (np.asarray(base.get(key)) + move).tolist()
    if maybe():
        over["mandible.mass"] = float(base.mass * 10 ** rng.uniform(-6, 6))
    if maybe():  # over 12 decades; mostly a rigid body's moments, sometimes not
        jitter = rng.uniform(-3, 3, 3) if rng.random() < 0.2 else rng.uniform(-0.1, 0.1, 3)
        over["mandible.inertia"] = (base.inertia * 10 ** (rng.uniform(-6, 6) + jitter)).tolist()
    for key in ("tmj.position", "mandible.centre_of_mass"):
        if rng.random() < 0.25:
            move = rng.uniform(-1, 1, 3) * 10 ** rng.uniform(-2, 1)
            over[key] = (np.asarray(base.get(key)) + move).tolist()
    if maybe():
        over["teeth.M1"] = rng.uniform(-20, 20, 3).tolist()  # anywhere within 20 cm
    try:
        return base.replace(**over), None
    except ParameterError as exc:
        return None, exc


def fuzz(params, n_sets: int, seed: int, dynamic_every: int):
    """Solve ``n_sets`` drawn sets with static and kernel, and every ``dynamic_every``-th
    with the (much slower) dynamic solver too.  Returns the tally and worst disagreement."""
    rng = np.random.default_rng(seed)
    tally: dict[str, dict[str, int]] = {s: {} for s in SOLVERS}
    invalid, worst = 0, 0.0
    mismatched: list = []
    for i in range(n_sets):
        p, error = draw(rng, params)
        if p is not None:
            try:
                domain.check_rigid_body(p)  # what every solver's prepare step checks
            except ParameterError as exc:
                p, error = None, exc
        if p is None:
            invalid += 1
            with pytest.raises(ParameterError):  # so a solver says so too
                raise error
            continue
        solved = {}
        chosen = SOLVERS if i % dynamic_every == 0 else SOLVERS[:2]
        for solver in chosen:
            try:
                eq, = solve_cases_now([(p, "M1")], ROWS, solver=solver)
            except NotSettledError as exc:
                reason = limit_of(exc)
            else:
                reason = "solved"
                solved[solver] = eq
                assert np.all(np.isfinite(eq.food))
                force, moment = net_wrench(p, "M1", eq.qpos, ROWS)  # independent of MuJoCo
                scale = 1 + 1e-14 * max(p.tmj_stiffness, p.food_stiffness)
                assert np.abs(force).max() < domain.MAX_RESIDUAL_FORCE * scale, (i, solver)
            tally[solver][reason] = tally[solver].get(reason, 0) + 1
        # Static and kernel support the whole domain: both solve a case or both refuse it.
        if ("static" in solved) != ("kernel" in solved):
            mismatched.append((i, sorted(solved)))
        names = list(solved)
        for a in range(len(names)):
            for b in range(a + 1, len(names)):
                for loc in ("tooth", "tmj_left", "tmj_right"):
                    gap = np.abs(solved[names[a]].force(loc) - solved[names[b]].force(loc)).max()
                    worst = max(worst, float(gap))
                    assert gap < AGREE, (i, names[a], names[b], loc, gap, p.to_toml())
    tally["mismatched"] = {"cases": len(mismatched)}
    assert not mismatched, mismatched
    return tally, invalid, worst


def _report(tally, invalid, worst) -> None:
    print(f"\ninvalid parameter sets: {invalid}; largest disagreement {worst:.3g} N")
    for solver, counts in tally.items():
        print(solver, dict(sorted(counts.items())))


@pytest.mark.parametrize("key", ["tmj.stiffness", "food.stiffness"])
@pytest.mark.parametrize("decade", [12, 13, 14, 15, 16])
def test_static_and_kernel_agree_at_every_stiff_decade(params, key, decade):
    """Every decade from 1e12 to 1e16 N/m at every tooth: static and kernel both solve a
    case or both refuse it (before: TMJ 1e14-1e15 and food 1e13-1e15 were solved by the
    kernel and refused by static); beyond MAX_STIFFNESS both refuse naming it."""
    stiff = params.replace(**{key: 10.0 ** decade})
    for tooth in params.teeth:
        outcome = {}
        for solver in ("static", "kernel"):
            try:
                solve_cases_now([(stiff, tooth)], ROWS, solver=solver)
                outcome[solver] = "solved"
            except NotSettledError as exc:
                outcome[solver] = limit_of(exc)
        assert (outcome["static"] == "solved") == (outcome["kernel"] == "solved"), \
            (key, decade, tooth, outcome)
        if 10.0 ** decade > domain.MAX_STIFFNESS:
            assert outcome == {"static": "MAX_STIFFNESS", "kernel": "MAX_STIFFNESS"}


def test_fuzz_covers_the_stiff_decades(params):
    """The fuzz draws reach every decade up to 1e16 N/m, beyond MAX_STIFFNESS."""
    rng = np.random.default_rng(20040)
    seen = set()
    for _ in range(200):
        p, _ = draw(rng, params)
        if p is not None:
            seen |= {int(np.log10(p.tmj_stiffness)), int(np.log10(p.food_stiffness))}
    assert {12, 13, 14, 15} <= seen, sorted(seen)


def test_fuzz_small(params):
    """A quick sample: 40 sets, the dynamic solver on every fourth."""
    tally, invalid, worst = fuzz(params, 40, seed=20040, dynamic_every=4)
    _report(tally, invalid, worst)
    assert tally["static"].get("solved", 0) > 0
    assert sum(tally["static"].values()) - tally["static"].get("solved", 0) > 0


@pytest.mark.slow
def test_fuzz_wide(params):
    """At least 500 sets through static and kernel; the dynamic solver (about 0.5 s a
    set, most of it designing its settling schedule) on every tenth, i.e. 50 sets."""
    tally, invalid, worst = fuzz(params, 520, seed=2004, dynamic_every=10)
    _report(tally, invalid, worst)
    assert sum(tally["static"].values()) + invalid >= 500
    for solver in SOLVERS:
        assert tally[solver].get("solved", 0) > 0, tally
        assert len(tally[solver]) > 1, tally  # some refused, too


def test_batched_balance_equals_the_plain_one_and_its_jacobian_the_differences():
    """The analytic numpy balance the domain checks with (many cases at once) against the
    plain numpy balance and its central differences, off equilibrium and rotated."""
    from jawlab.model.compiled import quat_to_mat
    from jawlab.model.params import default_params
    from jawlab.solvers.balance import geometry, wrench_and_stiffness

    base = default_params()
    cases = [(base, "M1"), (base.replace(**{"tmj.stiffness": 3e4}), "I1")]
    rng = np.random.default_rng(7)
    qpos = np.stack([np.column_stack([
        p.centre_of_mass + rng.normal(0, 3e-3, (len(ROWS), 3)),
        rotvec_to_quat(rng.normal(0, 0.1, (len(ROWS), 3)))]) for p, _ in cases])
    force, moment, jac = wrench_and_stiffness(geometry(cases), qpos, ROWS)
    for i, (p, tooth) in enumerate(cases):
        f, m = net_wrench(p, tooth, qpos[i], ROWS)
        np.testing.assert_allclose(force[i], f, rtol=0, atol=1e-9)
        np.testing.assert_allclose(moment[i], m, rtol=0, atol=1e-10)
        # World-frame rotations here, body-frame in the differences: T maps one to the other.
        t = np.zeros((len(ROWS), 6, 6))
        t[:, :3, :3] = np.eye(3)
        t[:, 3:, 3:] = quat_to_mat(qpos[i, :, 3:7])
        scale = np.diag([1, 1, 1, 1 / domain.LEVER_ARM, 1 / domain.LEVER_ARM,
                         1 / domain.LEVER_ARM])
        analytic = -(scale @ (jac[i] @ t) @ scale)
        fd = domain.tangent_stiffness_fd(p, tooth, qpos[i], ROWS)
        assert np.abs(analytic - fd).max() <= 1e-6 * np.abs(fd).max()
