"""The compiled equilibrium kernel against the MuJoCo static solver and the paper."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from jawlab.errors import NotSettledError
from jawlab.model.compiled import CompiledJaw, rotvec_to_quat
from jawlab.model.directions import DIRECTIONS, LOCATIONS, directional
from jawlab.model.params import DEFAULT_TEETH, MUSCLE_NAMES, ParameterError, default_params
from jawlab.model.patterns import activations
from jawlab.solvers import kernel
from jawlab.solvers.balance import net_wrench
from jawlab.solvers.kernel import batch, block, fast, forces, layout  # white-box parts
from jawlab.solvers.static import solve_static_many

FORCES = ("food", "tmj_left", "tmj_right")
#: Sellers & Crompton (2004) Table 4, best estimate at M1 (whole newtons).
PUBLISHED_M1 = {
    "tooth": {"left": 293, "occlusion": 1079, "protrusion": 222, "right": 425,
              "retraction": 99},
    "tmj_left": {"left": 121, "occlusion": 311, "protrusion": 236, "right": 72,
                 "retraction": 157},
}


def _perturbed(rng: np.random.Generator, base):
    """A random parameter set around the defaults and a random tooth.

    Landmarks move by up to +-1 cm per coordinate (paper units), stiffnesses are
    log-uniform over the ranges the sensitivity analysis spans, and forces and the
    mass vary too, so every packed field is exercised.
    """
    tooth = str(rng.choice(DEFAULT_TEETH))
    doc = base.doc

    def moved(point):
        return (np.asarray(point) + rng.uniform(-1.0, 1.0, 3)).tolist()

    changes = {
        "tmj.position": moved(doc["tmj"]["position"]),
        "mandible.centre_of_mass": moved(doc["mandible"]["centre_of_mass"]),
        f"teeth.{tooth}": moved(doc["teeth"][tooth]),
        "tmj.stiffness": float(np.exp(rng.uniform(np.log(25e3), np.log(400e3)))),
        "food.stiffness": float(np.exp(rng.uniform(np.log(250e3), np.log(4e6)))),
        "mandible.mass": float(rng.uniform(0.2, 0.5)),
    }
    for name in MUSCLE_NAMES:
        muscle = doc["muscles"][name]
        changes[f"muscles.{name}.origin"] = moved(muscle["origin"])
        changes[f"muscles.{name}.insertion"] = moved(muscle["insertion"])
        changes[f"muscles.{name}.max_force"] = float(muscle["max_force"] * rng.uniform(0.7, 1.3))
    return base.replace(**changes), tooth


@pytest.fixture(scope="module")
def random_cases():
    """12 random parameter sets x (256 on/off patterns + 64 graded activations)."""
    rng = np.random.default_rng(20040501)
    base = default_params()
    cases = [_perturbed(rng, base) for _ in range(12)]
    activation = np.vstack([activations(), rng.uniform(0.0, 1.0, (64, 8))])
    packed = np.stack([kernel.pack_params(p, tooth) for p, tooth in cases])
    return cases, packed, activation


def test_pack_params_layout(params):
    packed = kernel.pack_params(params, "M2")
    assert packed.shape == (kernel.N_PACKED,)
    np.testing.assert_array_equal(packed[kernel.LAYOUT["tooth"]], params.tooth("M2"))
    np.testing.assert_array_equal(packed[kernel.LAYOUT["muscles.masseter.origin"]],
                                  params.origin("masseter"))
    assert packed[kernel.LAYOUT["tmj.stiffness"]][0] == params.tmj_stiffness
    covered = np.zeros(kernel.N_PACKED, dtype=int)
    for field in kernel.LAYOUT.values():
        covered[field] += 1
    assert (covered == 1).all()  # the fields tile the vector exactly
    with pytest.raises(ParameterError, match="unknown tooth"):
        kernel.pack_params(params, "M9")


def test_jacobian_matches_finite_differences(params):
    """The analytic Jacobian against central differences in (t, world-frame dtheta)."""
    rng = np.random.default_rng(3)
    p = kernel.pack_params(params, "P4")
    act = rng.uniform(0.2, 1.0, 8)
    t = rng.uniform(-2e-3, 2e-3, 3)
    q = rotvec_to_quat(rng.uniform(-0.08, 0.08, 3)[None])[0]
    _, jac = forces._wrench_at(p, act, t, q)
    fd = np.empty((6, 6))
    for j in range(6):
        delta = np.zeros(6)
        delta[j] = 1e-7

        def at(sign, delta=delta):
            dq = rotvec_to_quat(sign * delta[None, 3:])[0]
            w1, v1, w2, v2 = dq[0], dq[1:], q[0], q[1:]
            moved = np.concatenate([[w1 * w2 - v1 @ v2], w1 * v2 + w2 * v1 + np.cross(v1, v2)])
            return forces._wrench_at(p, act, t + sign * delta[:3], moved)[0]

        fd[:, j] = (at(1.0) - at(-1.0)) / 2e-7
    scale = np.abs(jac).max(axis=1, keepdims=True)
    np.testing.assert_array_less(np.abs(jac - fd), np.broadcast_to(1e-6 * scale, jac.shape))


def test_matches_mujoco_static_solver(random_cases):
    """3840 cases with random parameters, teeth and activations: within 0.01 N."""
    cases, packed, activation = random_cases
    ours = kernel.solve_equilibria(packed, activation)
    # One jaw per call: solve_static_many starts every jaw of a batch from the first
    # jaw's centre of mass, which is wrong when the centres of mass differ.
    reference = [solve_static_many([CompiledJaw(p, tooth)], activation)[0] for p, tooth in cases]
    worst = {k: 0.0 for k in (*FORCES, "translation", "rotation")}
    for i, eq in enumerate(reference):
        for key in worst:
            worst[key] = max(worst[key], float(np.abs(ours[key][i] - getattr(eq, key)).max()))
    assert max(worst[k] for k in FORCES) <= 0.01, worst
    assert worst["translation"] < 1e-8 and worst["rotation"] < 1e-7, worst  # m, rad
    # The forces are not trivially small: the comparison has teeth.
    assert np.abs(ours["food"]).max() > 500


def test_equilibria_balance_in_plain_numpy(random_cases):
    """Net force and moment recomputed by jawlab.solvers.balance at the returned pose vanish."""
    cases, packed, activation = random_cases
    ours = kernel.solve_equilibria(packed[:4], activation)
    for i, (p, tooth) in enumerate(cases[:4]):
        qpos = np.hstack([p.centre_of_mass + ours["translation"][i],
                          rotvec_to_quat(ours["rotation"][i])])
        force, moment = net_wrench(p, tooth, qpos, activation)
        assert np.abs(force).max() < 1e-6  # N
        assert np.abs(moment).max() < 1e-7  # N m


def test_peak_forces_equal_max_over_solve(random_cases):
    _, packed, activation = random_cases
    peaks = kernel.peak_forces(packed, activation)
    solved = kernel.solve_equilibria(packed, activation)
    assert peaks.shape == (packed.shape[0], len(LOCATIONS), len(DIRECTIONS))
    for loc, key in enumerate(FORCES):
        for d, direction in enumerate(DIRECTIONS):
            expected = directional(solved[key], direction).max(axis=1)
            np.testing.assert_allclose(peaks[:, loc, d], expected, rtol=0, atol=1e-9)


def test_checked_peaks_carry_the_equilibrium_limits_of_every_row(random_cases):
    """The global analyses' fast path checks rotation and displacement at every equilibrium
    inside the compiled loop: its extremes are those of the full solve, and its peaks are
    peak_forces' to the bit."""
    _, packed, activation = random_cases
    peaks, extremes, failures = kernel.peak_forces_checked(packed, activation)
    np.testing.assert_array_equal(peaks, kernel.peak_forces(packed, activation))
    assert not failures.any() and not extremes[:, 2].any()
    solved = kernel.solve_equilibria(packed, activation)
    angle = np.linalg.norm(solved["rotation"], axis=-1).max(axis=1)
    stiffness = {"food": packed[:, kernel.LAYOUT["food.stiffness"]][:, 0],
                 "tmj_left": packed[:, kernel.LAYOUT["tmj.stiffness"]][:, 0],
                 "tmj_right": packed[:, kernel.LAYOUT["tmj.stiffness"]][:, 0]}
    moved = np.max([np.linalg.norm(solved[f], axis=-1).max(axis=1) / stiffness[f]
                    for f in FORCES], axis=0)
    np.testing.assert_allclose(extremes[:, 0], angle, rtol=1e-12)
    np.testing.assert_allclose(extremes[:, 1], moved, rtol=1e-12)
    soft = packed.copy()
    soft[0, kernel.LAYOUT["tmj.stiffness"]] = 10.0  # N/m: the jaw is not held
    _, extremes, failures = kernel.peak_forces_checked(soft[:2], activation)
    assert failures[0] > 0 or extremes[0, 1] > 0.05, "a joint too soft shows as a limit"
    assert failures[1] == 0


def test_default_m1_peaks_match_the_paper(params):
    """Rounded to whole newtons as printed, within 1 N (protrusion: ours 220.85, paper 222)."""
    peaks = kernel.peak_forces(kernel.pack_params(params, "M1")[None], activations())[0]
    for location, published in PUBLISHED_M1.items():
        row = peaks[LOCATIONS.index(location)]
        for d, direction in enumerate(DIRECTIONS):
            assert abs(round(row[d]) - published[direction]) <= 1, (location, direction, row[d])


def test_deterministic_and_independent_of_batch_and_threads(random_cases):
    _, packed, activation = random_cases
    first = kernel.solve_equilibria(packed, activation)
    again = kernel.solve_equilibria(packed, activation)
    # The same set alone, in reverse order, and on one thread: the same bits.
    alone = kernel.solve_equilibria(packed[3:4], activation[::-1])
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        serial = kernel.solve_equilibria(packed, activation)
        serial_peaks = kernel.peak_forces(packed, activation)
    finally:
        numba.set_num_threads(threads)
    for key in first:
        np.testing.assert_array_equal(first[key], again[key])
        np.testing.assert_array_equal(first[key], serial[key])
        np.testing.assert_array_equal(first[key][3], alone[key][0][::-1])
    np.testing.assert_array_equal(kernel.peak_forces(packed, activation), serial_peaks)


def test_unconverged_cases_raise(random_cases):
    _, packed, activation = random_cases
    with pytest.raises(NotSettledError, match=r"did not converge in 2 Newton iterations"):
        kernel.solve_equilibria(packed[:2], activation, _max_iter=2)
    with pytest.raises(NotSettledError, match=r"cases did not converge"):
        kernel.peak_forces(packed[:2], activation, _max_iter=2)
    # Springs 1e11 times too soft cannot balance the muscles anywhere near the skull
    # (and far away everything pulls the same way): no equilibrium, so Newton must fail.
    soft = packed[:1].copy()
    soft[:, kernel.LAYOUT["tmj.stiffness"]] = 1e-6
    soft[:, kernel.LAYOUT["food.stiffness"]] = 1e-6
    with pytest.raises(NotSettledError):
        kernel.solve_equilibria(soft, activation[-8:])


@pytest.mark.parametrize(
    ("packed_fn", "activation_fn", "message"),
    [
        (lambda p: p[0], lambda a: a, rf"packed must have shape \(m, {kernel.N_PACKED}\)"),
        (lambda p: p[:, :-1], lambda a: a, r"packed must have shape"),
        (lambda p: np.where(np.arange(p.shape[1]) == 5, np.nan, p), lambda a: a, "non-finite"),
        (lambda p: np.where(np.arange(p.shape[1]) == 6, -1.0, p), lambda a: a,
         "food.stiffness must be positive"),
        (lambda p: p, lambda a: a[:, :7], r"activation must have shape \(n, 8\)"),
        (lambda p: p, lambda a: a + 0.5, r"activations must lie in \[0, 1\]"),
        (lambda p: p, lambda a: np.where(a > 0.5, np.inf, a), "activations must be finite"),
    ],
)
def test_bad_inputs_raise(random_cases, packed_fn, activation_fn, message):
    _, packed, activation = random_cases
    for fn in (kernel.solve_equilibria, kernel.peak_forces):
        with pytest.raises(ValueError, match=message):
            fn(packed_fn(packed[:2]), activation_fn(activation[:4]))


def test_degenerate_inputs_raise(random_cases):
    _, packed, activation = random_cases
    collapsed = packed[:1].copy()
    collapsed[:, kernel.LAYOUT["muscles.masseter.insertion"]] = collapsed[
        :, kernel.LAYOUT["muscles.masseter.origin"]
    ]
    with pytest.raises(ValueError, match="masseter insertion coincides"):
        kernel.solve_equilibria(collapsed, activation)
    with pytest.raises(ValueError, match="at least one activation row"):
        kernel.peak_forces(packed, activation[:0])
    with pytest.raises(ValueError, match="max_iter"):
        kernel.solve_equilibria(packed, activation, _max_iter=0)


def test_fast_path_matches_plain_newton(random_cases):
    """Linear first step + Newton + chord steps against plain Newton from the unloaded
    pose with the exact Jacobian at every step: the same roots to 1e-8 N."""
    _, packed, activation = random_cases
    fast = kernel.solve_equilibria(packed, activation)
    plain = kernel._solve_reference(packed, activation)
    for key in FORCES:
        np.testing.assert_allclose(fast[key], plain[key], rtol=0, atol=1e-8)
    np.testing.assert_allclose(fast["translation"], plain["translation"], rtol=0, atol=1e-13)
    np.testing.assert_allclose(fast["rotation"], plain["rotation"], rtol=0, atol=1e-12)


def _lanes_at(geom, acts, ts, qs):
    """A block scratch whose lanes hold the activations ``acts`` and poses ``(ts, qs)``."""
    W = block.W
    S = np.zeros(block.N_BLOCK)
    for v in range(W):
        S[block._B_ACT + v:block._B_ACT + 8 * W:W] = acts[v]
        S[block._B_FORCE + v:block._B_FORCE + 8 * W:W] = acts[v] * geom[
            layout._G_FORCE:layout._G_FORCE + 8]
        S[block._B_T + v:block._B_T + 3 * W:W] = ts[v]
        S[block._B_Q + v:block._B_Q + 4 * W:W] = qs[v]
    block._block_rot(S)
    return S


def test_fast_jacobian_equals_reference_jacobian(params):
    """The fast path's outer-product Jacobian and its wrench-only evaluation, every lane of
    a block at a pose of its own, equal the term-by-term ones of forces._wrench."""
    rng = np.random.default_rng(5)
    p = kernel.pack_params(params, "M1")
    geom = np.empty(layout._N_GEOM)
    layout._expand(p, geom)
    W = block.W
    acts = rng.uniform(0.0, 1.0, (W, 8)) * (rng.uniform(size=(W, 8)) < 0.7)
    ts = rng.uniform(-2e-3, 2e-3, (W, 3))
    qs = rotvec_to_quat(rng.uniform(-0.2, 0.2, (W, 3)))
    S = _lanes_at(geom, acts, ts, qs)
    block._block_wrench_jac(geom, S)
    block._block_wrench(geom, S, block._B_G)
    for v in range(W):
        g_ref, jac_ref = forces._wrench_at(p, acts[v], ts[v], qs[v])
        jac = S[block._B_JAC + v:block._B_JAC + 42 * W:W].reshape(6, 7)[:, :6]
        g = S[block._B_GJ + v:block._B_GJ + 6 * W:W]
        g_only = S[block._B_G + v:block._B_G + 6 * W:W]
        scale = np.abs(jac_ref).max()
        np.testing.assert_allclose(jac, jac_ref, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(g, g_ref, rtol=0, atol=1e-12 * np.abs(g_ref).max())
        np.testing.assert_allclose(g_only, g, rtol=0, atol=1e-12 * np.abs(g_ref).max())


def test_linear_parts_give_the_unloaded_jacobian(params):
    """The per-set linear parts weighted by an activation are J and g at the unloaded pose."""
    p = kernel.pack_params(params, "P3")
    geom = np.empty(layout._N_GEOM)
    layout._expand(p, geom)
    lin = np.empty((fast._N_LIN, 6, 7))
    fast._linearise(geom, lin)
    act = np.array([0.3, 1.0, 0.0, 0.7, 1.0, 0.2, 0.0, 0.9])
    combined = lin[0] + np.tensordot(act, lin[1:], axes=1)
    g, jac = forces._wrench_at(p, act, np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))
    np.testing.assert_allclose(combined[:, :6], jac, rtol=0, atol=1e-12 * np.abs(jac).max())
    np.testing.assert_allclose(combined[:, 6], g, rtol=0, atol=1e-12 * np.abs(g).max())


def test_same_set_same_bits_in_any_batch(random_cases):
    """A set's results depend on its own inputs only, whatever else is in the batch."""
    _, packed, activation = random_cases
    full = kernel.solve_equilibria(packed, activation)
    shuffled = kernel.solve_equilibria(np.vstack([packed[7:], packed[:7]]), activation)
    pair = kernel.solve_equilibria(packed[[5, 5]], activation[::3])
    for key in full:
        np.testing.assert_array_equal(shuffled[key][-7:], full[key][:7])
        np.testing.assert_array_equal(pair[key][0], full[key][5][::3])
        np.testing.assert_array_equal(pair[key][1], full[key][5][::3])
    peaks = kernel.peak_forces(packed, activation)
    np.testing.assert_array_equal(kernel.peak_forces(packed[[2, 9]], activation), peaks[[2, 9]])


def test_turned_over_root_is_refused(params):
    """Newton's root for a mandible turned over (rotated past MAX_ROTATION) is refused.

    Food and TMJs 1e4 times too soft let the muscles rotate the jaw far past the
    paper's range; plain Newton and the fast path must both refuse such roots (or
    fail to converge), never return them."""
    p = kernel.pack_params(params, "M1")[None].copy()
    p[:, kernel.LAYOUT["tmj.stiffness"]] *= 1e-4
    p[:, kernel.LAYOUT["food.stiffness"]] *= 1e-4
    act = activations()
    geom = np.empty(layout._N_GEOM)
    layout._expand(p[0], geom)
    lin = batch._linear_parts(geom)
    refused = 0
    for reference in (False, True):
        scratch = batch._set_scratch(p[0])
        t, q, rot = scratch[2:5]
        for j in range(len(act)):
            status, _ = batch._solve_row(act, j, geom, lin, reference, kernel.MAX_ITER, *scratch[2:])
            angle = 2 * np.arccos(min(1.0, abs(q[0])))
            if status >= 0:
                assert angle <= kernel.MAX_ROTATION
            elif angle > kernel.MAX_ROTATION:
                refused += 1
    assert refused > 0  # the check has teeth: some roots are turned over
    with pytest.raises(NotSettledError):
        kernel.solve_equilibria(p, act)


def test_unpivoted_lu_solves_and_refuses_unfit_pivots():
    """The lanes' LU without row exchanges solves a negative definite system; it refuses
    a matrix whose pivot is positive or small, which the block then factorises with
    partial pivoting: every lane is solved, each by the factorisation it needs."""
    rng = np.random.default_rng(11)
    m = rng.normal(size=(6, 6))
    jac = -(m @ m.T + 6 * np.eye(6)) + 0.1 * rng.normal(size=(6, 6))
    bad = [np.roll(jac, 1, axis=0), jac - np.diag([0, 0, jac[2, 2], 0, 0, 0])]
    W = block.W
    mats = [jac + 0.01 * v * np.eye(6) for v in range(W)]
    mats[1], mats[W - 2] = bad
    g = rng.normal(size=(W, 6))
    S = np.zeros(block.N_BLOCK)
    P = np.zeros(block.N_BLOCK_INT, dtype=np.int64)
    for v in range(W):
        a = np.zeros((6, 7))
        a[:, :6] = mats[v]
        S[block._B_JAC + v:block._B_JAC + 42 * W:W] = a.ravel()
        S[block._B_G + v:block._B_G + 6 * W:W] = g[v]
        S[block._B_LIVE + v] = 1.0
    for i in range(6):
        P[block._P_PERM + i * W:block._P_PERM + (i + 1) * W] = i
    block._block_factorise(S, P, 0, np.empty((6, 7)), np.empty(6, dtype=np.int64))
    ok = S[block._B_OK:block._B_OK + W]
    assert list(ok == 0) == [v in (1, W - 2) for v in range(W)]
    assert P[block._P_PIVOTED] == 1
    block._block_lu_step(S, P)
    for v in range(W):
        dx = S[block._B_DX + v:block._B_DX + 6 * W:W]
        np.testing.assert_allclose(mats[v] @ dx, -g[v], rtol=0, atol=1e-10)
        assert S[block._B_NEW + v] == np.abs(dx).max()


def test_the_compiled_cache_is_stamped_with_every_source_it_compiles(tmp_path):
    """numba holds a cached function fresh while its own file is unchanged, but the batch
    loops compile in the functions of the other modules: every kernel function is cached
    under a stamp of all the sources whose code or constants it compiles in, so an edit
    to any of them recompiles."""
    import ast

    from jawlab.solvers.kernel import _jit

    for dispatcher in (batch._solve_set, batch._solve_kernel, batch._peaks_kernel,
                       batch._tangent_steps, forces._wrench_at):
        locator = dispatcher._cache._impl.locator
        assert type(locator).__name__.startswith("KernelStamped"), type(locator)
        assert locator.get_source_stamp()[1] == _jit.SOURCES_STAMP
    stamped = {path.resolve() for path in _jit.SOURCES}
    package = _jit._HERE
    assert set(package.glob("*.py")) <= stamped
    outside = set()
    for path in package.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text("utf-8"))):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("jawlab"):
                if not node.module.startswith("jawlab.solvers.kernel"):
                    outside.add(node.module)
    assert outside == set(_jit.BAKED_IN) | set(_jit.PYTHON_ONLY), outside
    for name in _jit.BAKED_IN:
        assert package.parent.parent.joinpath(*name.split(".")[1:]).with_suffix(".py") in stamped
    # the stamp moves with any one source's contents: a copy with forces.py edited
    copies = []
    for path in _jit.SOURCES:
        copy = tmp_path / path.name
        copy.write_bytes(path.read_bytes())
        copies.append(copy)
    assert _jit._sources_stamp(tuple(copies)) == _jit.SOURCES_STAMP
    forces_copy = tmp_path / "forces.py"
    forces_copy.write_text(forces_copy.read_text("utf-8") + "\n# edited\n", "utf-8")
    assert _jit._sources_stamp(tuple(copies)) != _jit.SOURCES_STAMP


_BITS_SCRIPT = """
import sys, numpy as np
from jawlab.experiments import global_sensitivity as gsa
from jawlab.model.params import default_params
from jawlab.model.patterns import activations
from jawlab.solvers.kernel import batch
X = gsa.sample("sobol", gsa.problem(), n=2, seed=1)
out = []
for tooth in ("I1", "M1"):
    packed = gsa.pack_samples(default_params(), tooth, X)
    peaks, ext, failures = batch.peak_forces_checked(packed, activations())
    eq = batch.solve_equilibria(packed[:4], activations())
    out += [peaks.ravel(), ext.ravel(), failures.astype(float)]
    out += [np.asarray(eq[k], dtype=float).ravel() for k in sorted(eq)]
np.save(sys.argv[1], np.concatenate(out))
"""


#: What the analyses call, each with the arrays they pass (numba compiles again for
#: another type or layout): the registry's kernel and MuJoCo static (its tangent steps)
#: under both joints, a Sobol' run through the store, the optimisers' sensitivities.
_ANALYSES_SCRIPT = """
from jawlab.experiments import global_sensitivity as gsa
from jawlab.model.params import default_params, load_params
from jawlab.model.patterns import activations
from jawlab.solvers import kernel
from jawlab.solvers.registry import solve_teeth
for params in (default_params(), load_params(None, ['tmj.model="unilateral"'])):
    solve_teeth(params, ["I1", "M1"], solver="kernel")
    solve_teeth(params, ["M1"], solver="static")
    gsa.run("sobol", params, tooth="M1", n=2, seed=1, executor=gsa.global_executor())
kernel.ForceSensitivity(kernel.pack_params(default_params(), "M1"))(activations()[200])
"""

#: Prints the kernel's entry points that this process compiled rather than loaded (written
#: here, not taken from jawlab.solvers.kernel.__main__.compiled_here: the test does not
#: trust the code it checks).
_COMPILED_HERE = """
import sys
from numba.core.registry import CPUDispatcher
compiled = sorted(f"{m}.{n}" for m in list(sys.modules) if m.startswith("jawlab.solvers.kernel")
                  for n, f in vars(sys.modules[m]).items()
                  if isinstance(f, CPUDispatcher) and sum(f.stats.cache_misses.values()))
print("compiled here:", " ".join(compiled))
"""


@pytest.mark.slow
def test_compiled_and_cached_kernels_give_the_same_bits(tmp_path):
    """The kernel compiled in this process and the kernel numba loads from its cache give
    the same bits.  They did not while the fast path allowed fused multiply-adds: with the
    muscles' sums restructured, the cached kernel rounded differently (1e-12 N) from the
    kernel compiled in the process that wrote the cache (jawlab.solvers.kernel._jit).
    A fresh cache folder: the first run is ``make venv``'s compile step
    (``python -m jawlab.solvers.kernel``), then the bits, in one process; the second
    loads the bits and every analysis's kernel from the cache, compiling none (else
    the compile step leaves an entry point for every notebook and worker to compile)."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
           "JAWLAB_CACHE": str(tmp_path / "store")}
    first = "from jawlab.solvers.kernel.__main__ import compile_kernels\ncompile_kernels()\n"
    scripts = {"compiled": first + _BITS_SCRIPT,
               "cached": _BITS_SCRIPT + _ANALYSES_SCRIPT + _COMPILED_HERE}
    runs, printed = [], ""
    for name, script in scripts.items():
        path = tmp_path / f"{name}.npy"
        run = subprocess.run([sys.executable, "-c", script, str(path)], env=env, timeout=600,
                             capture_output=True, text=True)
        assert run.returncode == 0, f"{name}: {run.stderr[-3000:]}"
        printed = run.stdout
        runs.append(np.load(path))
    assert any((tmp_path / "cache").rglob("*.nbc"))  # the second run had a cache to load
    assert np.array_equal(runs[0], runs[1], equal_nan=True)
    last = printed.strip().splitlines()[-1]
    assert last == "compiled here:", last



def test_the_compile_step_says_one_line_and_fails_in_one():
    """``python -m jawlab.solvers.kernel`` (``make venv``'s step): one line on success
    (here the cache is warm, or is filled now), exit 1 with one line, no traceback, when
    numba cannot compile, and exit 2 with one line naming a stray argument."""
    import subprocess
    import sys

    ok = subprocess.run([sys.executable, "-m", "jawlab.solvers.kernel"], capture_output=True,
                        text=True, timeout=600)
    assert ok.returncode == 0, ok.stderr
    assert len(ok.stdout.splitlines()) == 1 and ok.stdout.startswith("jawlab kernel: ")
    assert not ok.stderr
    broken = ("import sys\n"
              "import jawlab.solvers.kernel.__main__ as step\n"
              "def compile_kernels():\n"
              "    raise RuntimeError('LLVM ERROR: out of registers')\n"
              "step.compile_kernels = compile_kernels\n"
              "sys.exit(step.main())\n")
    failed = subprocess.run([sys.executable, "-c", broken], capture_output=True, text=True,
                            timeout=600)
    assert failed.returncode == 1 and not failed.stdout
    assert len(failed.stderr.splitlines()) == 1, failed.stderr
    assert "numba could not compile" in failed.stderr and "out of registers" in failed.stderr
    stray = subprocess.run([sys.executable, "-m", "jawlab.solvers.kernel", "--all"],
                           capture_output=True, text=True, timeout=600)
    assert stray.returncode == 2 and not stray.stdout
    assert len(stray.stderr.splitlines()) == 1 and "--all" in stray.stderr
