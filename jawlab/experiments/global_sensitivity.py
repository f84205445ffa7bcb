"""Global sensitivity analysis (Morris screening, Sobol indices) with SALib.

The multifactorial design the paper called for: all 29 inputs vary at once.

Pipeline, as SALib lays it out, in separate steps:

1. **problem** - :func:`problem`: 27 landmark offsets ``<landmark>_x|_y|_z`` (cm,
   uniform over +/- the Table 3 half-range, both sides moved as mirror images)
   and ``tmj_stiffness``/``food_stiffness`` as log10(N/m), uniform in the log, i.e.
   log-uniform over the paper's ranges;
2. **sample** - :func:`sample` (Morris trajectories or Saltelli/Sobol' points,
   seeded);
3. **evaluate** - :func:`evaluate`: each row becomes a parameter set whose 15
   peak forces (tooth, left and right TMJ x 5 directions) are the maximum over all
   256 patterns, computed by the compiled kernel (:mod:`jawlab.solvers.kernel`) in chunks
   through the executor and results store of the experiments;
4. **analyze** - :func:`analyze`: SALib per output, results as tidy DataFrames.

SALib's traps are guarded: a non-finite output is refused (SALib would quietly
return zero indices), rows keep their order, and Sobol' N must be a power of two.

:func:`sobol_by_rule` chooses N by the chapters' rule (:data:`ST_CONF_LIMIT`) at one tooth,
doubling N and solving only the rows each doubling adds; :func:`sobol_by_rule_teeth` does so
at every tooth.
"""

from __future__ import annotations

import copy
import functools
import io
import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from jawlab.errors import NotSettledError
from jawlab.experiments import progress
from jawlab.experiments.sobol_bootstrap import first_and_total
from jawlab.experiments.store import (
    Field,
    RunStore,
    default_root,
    inputs_digest,
    spring_force_bound,
)
from jawlab.model.directions import DIRECTIONS, HEADLINE, LOCATIONS, ST_CONF_LIMIT
from jawlab.model.inputs import Factor, is_power_of_two, select_factors
from jawlab.model.params import CM, JawParams, validate
from jawlab.model.patterns import activations

if TYPE_CHECKING:
    from jawlab.experiments.execute import Executor

METHODS = ("morris", "sobol")
#: Confidence level of every interval SALib reports here (bootstrap) ...
CONF_LEVEL = 0.95
#: ... and the bootstrap resamples behind it, per method (see :func:`analyze`).
RESAMPLES = {"morris": 1000, "sobol": 100}


def _analysis_tag(method: str) -> str:
    """How a stored table of indices was analysed (part of its name in the store).  The
    Sobol' tag changed when seed 0 became a seed (SALib had left it unseeded), so that no
    store returns an interval drawn from an unseeded bootstrap."""
    return f"conf{CONF_LEVEL}-resamples{RESAMPLES[method]}" + ("-seeded" if method == "sobol" else "")
OUTPUTS = tuple((loc, d) for loc in LOCATIONS for d in DIRECTIONS)
#: Rows per evaluation chunk: 512 x 256 = 131,072 equilibria, ~0.1-0.3 s of kernel time.
CHUNK_ROWS = 512


# ------------------------------------------------------------------ 1. problem
def factors_for(inputs: str | Sequence[Factor] = "paper",
                ranges: Mapping[str, Any] | None = None) -> list[Factor]:
    """The inputs varied: ``paper`` (the paper's 29), ``all`` (with muscle strength, 33),
    a comma-separated list of names, or factors already chosen."""
    if isinstance(inputs, str):
        return select_factors(inputs, ranges)
    return list(inputs)


def problem(factors: Sequence[Factor] | None = None) -> dict:
    """The SALib problem spec (bounds in sampled units: log10 N/m for a stiffness)."""
    factors = factors_for() if factors is None else list(factors)
    return {"num_vars": len(factors), "names": [f.name for f in factors],
            "bounds": [list(f.bounds) for f in factors]}


# ------------------------------------------------------------------ 2. sample
def sample(method: str, spec: dict, *, n: int, seed: int, second_order: bool = False,
           num_levels: int = 4) -> np.ndarray:
    """Morris: ``n`` trajectories; Sobol: ``n`` base points (a power of two)."""
    if method == "morris":
        from SALib.sample import morris

        if n < 2:
            raise ValueError("Morris needs at least 2 trajectories (--r)")
        return morris.sample(spec, n, num_levels=num_levels, seed=seed)
    if method == "sobol":
        if not is_power_of_two(n):
            raise ValueError(f"Sobol' N must be a power of two, got {n}")
        # A copy: the cached rows stay as drawn whatever the caller does with its array.
        return _saltelli(json.dumps(spec, sort_keys=True), n, second_order, seed).copy()
    raise ValueError(f"unknown method {method!r} (choose from {', '.join(METHODS)})")


@functools.lru_cache(maxsize=8)
def _saltelli(spec_json: str, n: int, second_order: bool, seed: int) -> np.ndarray:
    """SALib's Saltelli/Sobol' rows, drawn once per problem, N and seed in a process: the
    rule at every tooth asks for the same rows at each N for each tooth (SALib takes
    about a second for N = 4096 and 33 inputs)."""
    from SALib.sample import sobol

    X = sobol.sample(json.loads(spec_json), n, calc_second_order=second_order, scramble=True,
                     seed=seed)
    X.flags.writeable = False
    return X


# ------------------------------------------------------------------ 3. evaluate
def _check_rows(X: np.ndarray, factors: Sequence[Factor]) -> np.ndarray:
    X = np.asarray(X, dtype=float)
    if X.ndim != 2 or X.shape[1] != len(factors):
        raise ValueError(f"samples must have shape (n, {len(factors)}), got {X.shape}")
    return X


def apply_row(base: JawParams, row: np.ndarray, factors: Sequence[Factor] | None = None
              ) -> JawParams:
    """The parameter set of one sample row, as :class:`JawParams` (the slow, checked path;
    :func:`pack_samples` is the fast one and is tested against this)."""
    factors = factors_for() if factors is None else list(factors)
    row = _check_rows(np.atleast_2d(row), factors)[0]
    doc = copy.deepcopy(base.doc)
    for f, x in zip(factors, row, strict=True):
        f.apply_doc(doc, float(x))
    return validate(doc)


def pack_samples(base: JawParams, tooth: str, X: np.ndarray,
                 factors: Sequence[Factor] | None = None) -> np.ndarray:
    """Kernel parameter vectors (rows, N_PACKED) for sample rows ``X`` (rows, inputs)."""
    from jawlab.solvers.kernel import LAYOUT, pack_params

    factors = factors_for() if factors is None else list(factors)
    X = _check_rows(X, factors)
    packed = np.tile(pack_params(base, tooth), (X.shape[0], 1))
    for j, f in enumerate(factors):
        f.apply_packed(packed, LAYOUT[f.key], X[:, j], CM if f.how == "offset" else 1.0)
    return packed


@dataclass(frozen=True)
class PeakChunk:
    """A task: peak forces for a block of packed parameter sets."""

    packed: np.ndarray
    threads: int | None  # numba threads in the worker (None: all it has)
    #: Also return each row's patterns with no equilibrium and with several (a joint
    #: model other than the paper's spring, which always has one).
    counted: bool = False


def peak_chunk(task: PeakChunk) -> dict[str, np.ndarray]:
    """Run in a worker: ``peaks`` (rows, 3, 5) over the 256 patterns and ``outside``
    (rows,) the validity-domain limit each row crosses
    (:func:`jawlab.solvers.registry.kernel_peaks_counted`: 0 inside, its peaks 0
    otherwise); if ``counted``, ``no_equilibrium`` and ``several`` (rows,): its patterns
    without an equilibrium (left out of its peaks) and with several."""
    import numba

    from jawlab.solvers.registry import kernel_peaks_counted

    if task.threads:
        numba.set_num_threads(min(task.threads, numba.config.NUMBA_NUM_THREADS))
    peaks, outside, counts = kernel_peaks_counted(task.packed, activations())
    out = {"peaks": peaks, "outside": outside.astype(np.float64)}
    if task.counted:
        out["no_equilibrium"], out["several"] = counts[:, 0], counts[:, 1]
        # A row none of whose patterns has an equilibrium has no peaks (-inf here), and
        # the analysis refuses it, naming how many rows, once every chunk is in: a finite
        # placeholder keeps the chunk storable until then.
        peaks[counts[:, 0] >= len(activations())] = 0.0
    return out


#: Rows out of the domain re-solved with each input in turn at its best estimate, to
#: name the inputs whose ranges take them out (bounds that work: rows x inputs sets).
_BLAME_ROWS = 64


def _at_best(base: JawParams, factor: Factor) -> float:
    """A factor's sample (sampled units) at the best estimate: 0 cm, the value, x 1."""
    value = factor.best_estimate(base)
    return float(np.log10(value)) if factor.log10 else value


def _blame(base: JawParams, tooth: str, X: np.ndarray, factors: Sequence[Factor],
           bad: np.ndarray, outside: Callable[[np.ndarray], np.ndarray]) -> list[tuple[str, int]]:
    """(input, rows) for each input that, set alone to its best estimate, brings some of
    the ``bad`` rows (up to :data:`_BLAME_ROWS` of them) back inside; ``outside(packed)``
    -> codes."""
    rows = X[bad[:_BLAME_ROWS]]
    trial = np.repeat(rows[None], len(factors), axis=0)
    for j, f in enumerate(factors):
        trial[j, :, j] = _at_best(base, f)
    codes = outside(pack_samples(base, tooth, trial.reshape(-1, len(factors)), factors))
    rescued = (codes.reshape(len(factors), len(rows)) == 0).sum(axis=1)
    order = np.argsort(-rescued, kind="stable")
    return [(factors[j].name, int(rescued[j])) for j in order if rescued[j]]


def _refuse_design(base: JawParams, tooth: str, X: np.ndarray, factors: Sequence[Factor],
                   code: np.ndarray, when: str,
                   outside: Callable[[np.ndarray], np.ndarray]) -> NotSettledError:
    """The one-line refusal of a design some of whose rows leave the validity domain: how
    many, by which limits, and which inputs' ranges take them out."""
    from jawlab.solvers.registry import limit_of_code

    bad = np.flatnonzero(code)
    limits = {}
    for c in code[bad]:
        name = limit_of_code(int(c))
        limits[name] = limits.get(name, 0) + 1
    counts = ", ".join(f"{k} {v:,}" for k, v in limits.items())
    blamed = _blame(base, tooth, X, factors, bad, outside)
    tried = min(len(bad), _BLAME_ROWS)
    if blamed:
        names = ", ".join(f"{n} ({k} of {tried})" for n, k in blamed[:6])
        more = f" and {len(blamed) - 6} more" if len(blamed) > 6 else ""
        why = (f"the ranges of {names}{more} take them out (that input alone at its best "
               "estimate brings those rows back inside); narrow them with --ranges")
    else:
        why = ("no one input's range does it alone (the inputs' ranges together take them "
               "out); narrow the ranges with --ranges")
    return NotSettledError(
        f"global sensitivity at tooth {tooth}: {len(bad):,} of {len(X):,} sample rows leave "
        f"the validity domain {when} ({counts}; see jawlab.solvers.domain); {why}",
        limit=next(iter(limits)))


def evaluate(base: JawParams, tooth: str, X: np.ndarray, *, factors: Sequence[Factor] | None = None,
             solver: str = "kernel", executor: Executor | None = None, store_root=None,
             identity: dict | None = None, chunk_rows: int = CHUNK_ROWS) -> np.ndarray:
    """Outputs Y (rows, 15) for samples X: peaks in :data:`OUTPUTS` order, N
    (:func:`evaluate_counted` without its counts)."""
    return evaluate_counted(base, tooth, X, factors=factors, solver=solver, executor=executor,
                            store_root=store_root, identity=identity, chunk_rows=chunk_rows)[0]


def _refuse_open_jaw(base: JawParams, tooth: str, counts: np.ndarray) -> NotSettledError:
    """The refusal of a design with rows none of whose patterns has an equilibrium (a
    one-sided joint's jaw that opens under every pattern): their peaks do not exist."""
    n_patterns = counts[:, 0].max()
    bad = np.flatnonzero(counts[:, 0] >= n_patterns)
    return NotSettledError(
        f"global sensitivity at tooth {tooth} with tmj.model {base.tmj_model!r}: "
        f"{len(bad):,} of {len(counts):,} sample rows have no pattern with a static "
        "equilibrium (both condyles leave their fossae), so their peaks do not exist; "
        "narrow the ranges with --ranges, or use the spring joint")


def evaluate_counted(base: JawParams, tooth: str, X: np.ndarray, *,
                     factors: Sequence[Factor] | None = None, solver: str = "kernel",
                     executor: Executor | None = None, store_root=None,
                     identity: dict | None = None, chunk_rows: int = CHUNK_ROWS
                     ) -> tuple[np.ndarray, np.ndarray | None]:
    """Outputs Y (rows, 15) for samples X: peaks in :data:`OUTPUTS` order, N; and, for a
    joint model other than the paper's spring, (rows, 2) each row's patterns with no
    equilibrium (left out of its peaks) and with several (None for the spring, which
    always has one).

    Work is chunked through ``executor`` and every chunk is kept in the results store,
    so an interrupted analysis resumes.  Rows keep their order.  ``solver``: the compiled
    kernel (default; peaks fused with the solve) or any other registered solver, which
    solves each row's parameter set over the 256 patterns through the experiments'
    case runner (cross-checks; far slower), its counts from that solver's own verdict on
    each pattern.  A row none of whose patterns has an equilibrium is refused
    (NotSettledError): it has no peaks.
    """
    from jawlab.experiments.execute import default_executor
    from jawlab.solvers import domain, registry
    from jawlab.solvers.registry import get_solver

    tooth = base.bite_point(tooth)
    factors = factors_for() if factors is None else list(factors)
    get_solver(solver)
    X = _check_rows(X, factors)
    domain.check_rigid_body(base)  # no input changes the inertia
    packed = pack_samples(base, tooth, X, factors)
    code = registry.packed_outside(packed, tooth)
    if code.any():  # known from the parameters alone: refused before any solving
        raise _refuse_design(base, tooth, X, factors, code, "before solving",
                             lambda p: registry.packed_outside(p, tooth))
    counted = base.tmj_model != "spring"
    if solver != "kernel":
        from jawlab.experiments.cases import solve_cases
        from jawlab.solvers.result import EQ_NONE, EQ_SEVERAL

        cases = [(apply_row(base, row, factors), tooth) for row in _check_rows(X, factors)]
        res = solve_cases(cases, solver=solver, executor=executor, store_root=store_root,
                          kind="global-cases", desc="global sensitivity")
        if not counted:
            return res.peaks().reshape(len(cases), len(OUTPUTS)), None
        # The counts the kernel returns with its peaks, from the solver's own verdict on
        # every pattern (its active sets: a pattern with none has no forces in its peaks).
        counts = np.column_stack([(res.equilibrium == code).sum(axis=1)
                                  for code in (EQ_NONE, EQ_SEVERAL)]).astype(np.float64)
        if (counts[:, 0] >= len(activations())).any():
            raise _refuse_open_jaw(base, tooth, counts)
        return res.peaks().reshape(len(cases), len(OUTPUTS)), counts
    executor = executor or default_executor(solver)  # the kernel: in this process
    threads = 1 if getattr(executor, "workers", 1) > 1 else None
    chunks = [packed[i : i + chunk_rows] for i in range(0, len(packed), chunk_rows)]
    from jawlab.solvers.kernel import LAYOUT

    springs = np.hstack([packed[:, LAYOUT[k]] for k in ("tmj.stiffness", "food.stiffness")])
    stiffest = float(springs.max(initial=0.0))
    fields = {"peaks": Field((3, 5), spring_force_bound(stiffest)),
              "outside": Field((), float(len(domain.LIMITS)))}
    if counted:  # the spring's store keeps the layout it had
        n_patterns = float(len(activations()))
        fields.update(no_equilibrium=Field((), n_patterns), several=Field((), n_patterns))
    store = _run_store(base, tooth, X, identity, store_root, chunk_rows, fields=fields,
                       rows=[len(c) for c in chunks])
    done = store.completed()
    todo = [i for i in range(len(chunks)) if i not in done]

    def on_result(k: int, result: dict[str, np.ndarray]) -> None:
        store.save(todo[k], result)

    if todo:
        executor.run(peak_chunk, [PeakChunk(chunks[i], threads, counted) for i in todo],
                     on_result, desc="global sensitivity")
    stored = [store.load(i) for i in range(len(chunks))]
    code = np.concatenate([c["outside"] for c in stored]).astype(np.int64)
    if code.any():  # the equilibrium limits, known only after solving
        raise _refuse_design(base, tooth, X, factors, code, "at their equilibria",
                             lambda p: registry.kernel_peaks(p, activations())[1])
    peaks = np.concatenate([c["peaks"] for c in stored]).reshape(len(packed), len(OUTPUTS))
    if not counted:
        return peaks, None
    counts = np.column_stack([np.concatenate([c[k] for c in stored])
                              for k in ("no_equilibrium", "several")])
    if (counts[:, 0] >= len(activations())).any():
        raise _refuse_open_jaw(base, tooth, counts)
    return peaks, counts


def _run_store(base: JawParams, tooth: str, X: np.ndarray, identity: dict | None,
               store_root, chunk_rows: int = CHUNK_ROWS, **layout) -> RunStore:
    ident = {"tooth": tooth, "params": base.canonical_json(), "chunk_rows": chunk_rows,
             "samples_sha256": _sha(X), **(identity or {})}
    return RunStore(store_root or default_root(), "global", ident, **layout)


def _sha(X: np.ndarray) -> str:
    import hashlib

    return hashlib.sha256(np.ascontiguousarray(X, dtype=np.float64).tobytes()).hexdigest()


# ------------------------------------------------------------------ 4. analyze
def check_outputs(Y: np.ndarray, n_rows: int) -> np.ndarray:
    """Refuse outputs SALib would silently mis-analyse (non-finite, wrong length)."""
    Y = np.asarray(Y, dtype=float)
    if Y.ndim == 1:
        Y = Y[:, None]
    if Y.shape[0] != n_rows:
        raise ValueError(f"outputs have {Y.shape[0]} rows for {n_rows} samples")
    bad = ~np.isfinite(Y)
    if bad.any():
        rows = np.flatnonzero(bad.any(axis=1))
        raise ValueError(
            f"{bad.sum()} non-finite output value(s) in {rows.size} sample row(s), first row "
            f"{rows[0]}; SALib would return meaningless (all-zero) indices, so nothing was analysed"
        )
    return Y


def _labels(out) -> dict[str, str]:
    """An output's ``location`` and ``direction`` columns."""
    return dict(zip(("location", "direction"), out if isinstance(out, tuple) else (out, ""),
                    strict=True))


def analyze(method: str, spec: dict, X: np.ndarray, Y: np.ndarray, *, seed: int,
            second_order: bool = False, num_levels: int = 4,
            outputs: tuple = OUTPUTS, num_resamples: int | None = None
            ) -> tuple[pd.DataFrame, pd.DataFrame | None]:
    """Indices per input and output as tidy tables (second-order table or None).

    Confidence intervals (95 %) by bootstrap: ``num_resamples`` defaults to 1000 for
    Morris (cheap) and SALib's 100 for Sobol' (each resample costs a pass over all
    rows).  Sobol' S1 and ST are SALib's estimators and intervals to the last bit, computed
    by :func:`~jawlab.experiments.sobol_bootstrap.first_and_total` (about 20x faster than
    SALib's ``sobol.analyze`` at N = 2048); with ``second_order`` SALib computes them all.
    """
    if num_resamples is None:
        num_resamples = RESAMPLES[method]
    Y = check_outputs(Y, X.shape[0])
    if Y.shape[1] != len(outputs):
        raise ValueError(f"{Y.shape[1]} output columns for {len(outputs)} output names")
    first, second = [], []
    if method == "sobol":
        for j, out in enumerate(outputs):
            if np.ptp(Y[:, j]) == 0:
                raise ValueError(f"output {out} is constant; its Sobol' indices are undefined")
    if method == "sobol" and not second_order:
        # SALib's estimators and resamples, bit for bit, about 20x faster (its bootstrap
        # repeats per input what does not depend on the input): see sobol_bootstrap.
        est = first_and_total(Y, len(spec["names"]), num_resamples=num_resamples,
                              conf_level=CONF_LEVEL, seed=seed)
        for j, out in enumerate(outputs):
            first.append(pd.DataFrame({
                "parameter": spec["names"], **_labels(out), "S1": est["S1"][j],
                "S1_conf": est["S1_conf"][j], "ST": est["ST"][j], "ST_conf": est["ST_conf"][j]}))
        return pd.concat(first, ignore_index=True), None
    for j, out in enumerate(outputs):
        labels = _labels(out)
        y = Y[:, j]
        if method == "morris":
            from SALib.analyze import morris

            res = morris.analyze(spec, X, y, num_resamples=num_resamples, num_levels=num_levels,
                                 conf_level=CONF_LEVEL,
                                 seed=seed)
            first.append(pd.DataFrame({
                "parameter": spec["names"], **labels, "mu": res["mu"],
                "mu_star": res["mu_star"], "sigma": res["sigma"],
                "mu_star_conf": res["mu_star_conf"]}))
        elif method == "sobol":
            from SALib.analyze import sobol

            res = sobol.analyze(spec, y, calc_second_order=second_order,
                                num_resamples=num_resamples, conf_level=CONF_LEVEL,
                                seed=seed)
            first.append(pd.DataFrame({
                "parameter": spec["names"], **labels, "S1": res["S1"],
                "S1_conf": res["S1_conf"], "ST": res["ST"], "ST_conf": res["ST_conf"]}))
            if second_order:
                names = spec["names"]
                for a in range(len(names)):
                    for b in range(a + 1, len(names)):
                        second.append((names[a], names[b], *labels.values(),
                                       res["S2"][a, b], res["S2_conf"][a, b]))
        else:
            raise ValueError(f"unknown method {method!r}")
    table = pd.concat(first, ignore_index=True)
    s2 = (pd.DataFrame(second, columns=["parameter_1", "parameter_2", "location", "direction",
                                        "S2", "S2_conf"]) if second_order else None)
    return table, s2


# ------------------------------------------------------------------ all four
@dataclass
class GlobalResult:
    method: str
    spec: dict
    X: np.ndarray
    Y: np.ndarray
    indices: pd.DataFrame
    second_order: pd.DataFrame | None
    #: (rows, 2) each sample row's patterns with no equilibrium (left out of its peaks)
    #: and with several; None for the paper's spring joint, which always has one.
    counts: np.ndarray | None = None


def _identity(method: str, spec: dict, factors: Sequence[Factor], n: int, seed: int,
              second_order: bool, solver: str) -> dict:
    """What determines a global run's outputs besides the parameters and samples: the
    inputs' full declaration (how each applies), so that editing a range file or adding an
    input kind can never reuse stale results."""
    from dataclasses import asdict

    ident = {"method": method, "n": n, "seed": seed, "second_order": second_order,
             "problem": json.dumps(spec, sort_keys=True),
             "factors": json.dumps([asdict(f) for f in factors], sort_keys=True)}
    if solver != "kernel":
        ident["solver"] = solver
    return ident


def run(method: str, base: JawParams, *, tooth: str = "M1", n: int, seed: int,
        second_order: bool = False, inputs: str | Sequence[Factor] = "paper",
        ranges: Mapping[str, Any] | None = None, solver: str = "kernel",
        executor: Executor | None = None,
        store_root=None, evaluate_fn: Callable | None = None, X: np.ndarray | None = None,
        Y: np.ndarray | None = None) -> GlobalResult:
    """problem -> sample -> evaluate -> analyze, for the jaw at ``tooth``.

    ``inputs``: ``paper``, ``all`` or names (see :func:`factors_for`); ``ranges``: a
    ranges document (:func:`jawlab.model.inputs.read_ranges`).  ``X``/``Y``: samples and
    their outputs already computed (e.g. the first half of a larger Sobol' sequence),
    checked against the sample this run would draw."""
    factors = factors_for(inputs, ranges)
    spec = problem(factors)
    X_run = sample(method, spec, n=n, seed=seed, second_order=second_order)
    if X is not None:
        if not np.array_equal(X, X_run):
            raise ValueError("the samples given are not the ones this run draws")
        X_run = X
    X = X_run
    identity = _identity(method, spec, factors, n, seed, second_order, solver)
    if evaluate_fn is not None:
        Y = evaluate_fn(X)
        table, s2 = analyze(method, spec, X, Y, seed=seed, second_order=second_order)
        return GlobalResult(method, spec, X, Y, table, s2)
    counts = None
    if Y is None:
        Y, counts = evaluate_counted(base, tooth, X, factors=factors, solver=solver,
                                     executor=executor, store_root=store_root,
                                     identity=identity)
    # The indices are kept beside the outputs they came from: the bootstrap is seeded, so
    # a rerun would recompute the same numbers (seconds at N = 2048).
    store = _run_store(base, tooth, X, identity, store_root)
    analysis = _analysis_tag(method)
    names = {"indices": f"indices-{analysis}.csv", "s2": f"indices_s2-{analysis}.csv"}
    bound = inputs_digest(np.asarray(Y, dtype=np.float64))  # the tables are read back only for these outputs
    found = {key: store.read_file(names[key], inputs=bound)  # None if missing or damaged
             for key in (("indices", "s2") if second_order else ("indices",))}
    if all(data is not None for data in found.values()):
        table = pd.read_csv(io.BytesIO(found["indices"]))
        s2 = pd.read_csv(io.BytesIO(found["s2"])) if second_order else None
    else:
        table, s2 = analyze(method, spec, X, Y, seed=seed, second_order=second_order)
        for key, frame in (("s2", s2), ("indices", table)):
            if frame is not None:
                store.write_file(names[key], frame.to_csv(index=False, float_format="%.17g")
                                 .encode(), inputs=bound)
    return GlobalResult(method, spec, X, Y, table, s2, counts)


def convergence(base: JawParams, *, tooth: str = "M1", n: int, seed: int,
                inputs: str | Sequence[Factor] = "paper", ranges: Mapping[str, Any] | None = None,
                solver: str = "kernel", executor: Executor | None = None, store_root=None,
                headline=HEADLINE,
                large: GlobalResult | None = None) -> pd.DataFrame:
    """Sobol' at N and 2N: the largest confidence half-width of S1 and ST per output, and
    the largest change of ST between the two; ``headline`` marks the outputs the book's
    N must resolve (ST_conf <= 0.05).

    The N-point sample is solved only if it is not the first part of the 2N one: with a
    scrambled Sobol' sequence and the same seed, SALib's rows for N are the first rows
    for 2N (checked here, row for row), so their outputs are reused.  ``large``: the 2N
    run, if the caller has it already."""
    factors = factors_for(inputs, ranges)
    if large is None:
        large = run("sobol", base, tooth=tooth, n=2 * n, seed=seed, inputs=factors,
                    solver=solver, executor=executor, store_root=store_root)
    X_small = sample("sobol", problem(factors), n=n, seed=seed)
    prefix = len(X_small) <= len(large.X) and np.array_equal(X_small, large.X[:len(X_small)])
    small = run("sobol", base, tooth=tooth, n=n, seed=seed, inputs=factors, solver=solver,
                executor=executor, store_root=store_root, X=X_small,
                Y=large.Y[:len(X_small)] if prefix else None)
    rows = []
    for m, res in ((n, small.indices), (2 * n, large.indices)):
        for (loc, d), grp in res.groupby(["location", "direction"], sort=False):
            rows.append((m, loc, d, float(grp.S1_conf.max()), float(grp.ST_conf.max()),
                         (loc, d) in headline))
    table = pd.DataFrame(rows, columns=["n", "location", "direction", "max_S1_conf",
                                        "max_ST_conf", "headline"])
    a = small.indices.set_index(["location", "direction", "parameter"]).ST
    b = large.indices.set_index(["location", "direction", "parameter"]).ST
    change = (b - a).abs().groupby(level=[0, 1]).max().rename("max_ST_change_to_2N")
    out = table.merge(change.reset_index(), on=["location", "direction"])
    out.attrs["reused_half"] = bool(prefix)
    return out




def sobol_second_order(params: JawParams, *, tooth: str, n: int, seed: int,
                       outputs: Sequence[tuple[str, str]] = HEADLINE,
                       inputs: str | Sequence[Factor] = "paper", solver: str = "kernel",
                       executor: Executor | None = None, store_root=None
                       ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Second-order Sobol' indices for a few ``outputs`` only: the full second-order
    sample is evaluated (all 15 peaks, kept in the results store under the identity
    ``jawlab sensitivity sobol --second-order`` uses) but SALib's slow S2 bootstrap runs
    on the chosen columns.  Returns (S1/ST table, S2 table) of those outputs."""
    factors = factors_for(inputs)
    spec = problem(factors)
    X = sample("sobol", spec, n=n, seed=seed, second_order=True)
    identity = _identity("sobol", spec, factors, n, seed, True, solver)
    Y = evaluate(params, tooth, X, factors=factors, solver=solver, executor=executor,
                 store_root=store_root, identity=identity)
    cols = [OUTPUTS.index(tuple(o)) for o in outputs]
    return analyze("sobol", spec, X, Y[:, cols], seed=seed, second_order=True,
                   outputs=tuple(tuple(o) for o in outputs))


def global_executor(workers: int | None = None, scheduler: str | None = None) -> Executor:
    """The executor for the compiled kernel, as ``jawlab sensitivity sobol`` picks it:
    in this process (the kernel is parallel over all cores) unless ``workers`` or a
    scheduler (argument or ``$JAWLAB_SCHEDULER``) asks otherwise.  Always quiet."""
    from jawlab.experiments.execute import executor_for

    return executor_for("kernel", workers, scheduler, quiet=True)


# ------------------------------------------------------------------ N chosen by the rule
@dataclass
class RuleResult:
    """Sobol' indices at the first N that meets the sample-size rule (or at ``n_max``).

    ``indices``: S1/ST of the ``outputs`` analysed at ``n``; ``Y``: all 15 peaks (N) of
    the ``X`` rows (the kernel computes them together); ``trail``: one row per N tried
    (worst ST half-width of the analysed outputs, the output it belongs to, rows solved at
    that step, seconds); ``rows_solved``: rows not taken from ``known`` (evaluated, or
    read back from the results store where an earlier, interrupted run kept them)."""

    tooth: str
    n: int
    converged: bool
    limit: float
    spec: dict
    X: np.ndarray
    Y: np.ndarray
    indices: pd.DataFrame
    trail: pd.DataFrame
    outputs: tuple
    rows_solved: int
    seconds: float
    #: As :attr:`GlobalResult.counts`: (rows, 2) patterns with no equilibrium and with
    #: several per row of ``X``; None for the spring joint.
    counts: np.ndarray | None = None

    @property
    def worst_conf(self) -> float:
        """The largest 95 % half-width of ST over the inputs and analysed outputs at N."""
        return float(self.trail.worst_ST_conf.iloc[-1])

    @property
    def worst_output(self) -> tuple[str, str]:
        last = self.trail.iloc[-1]
        return (str(last.worst_location), str(last.worst_direction))


def _power_of_two(value: int, name: str) -> int:
    if isinstance(value, bool) or int(value) != value or not is_power_of_two(int(value)):
        raise ValueError(f"{name} must be a power of two (at least 2), got {value}")
    return int(value)


def _known_rows(known) -> tuple[np.ndarray, np.ndarray] | None:
    """(X, Y) of a :class:`GlobalResult`, :class:`RuleResult` or an (X, Y) pair."""
    if known is None:
        return None
    X, Y = (known.X, known.Y) if hasattr(known, "X") else known
    X, Y = np.asarray(X, dtype=float), np.asarray(Y, dtype=float)
    if Y.ndim != 2 or Y.shape != (len(X), len(OUTPUTS)):
        raise ValueError(f"known outputs must have shape ({len(X)}, {len(OUTPUTS)}), "
                         f"got {Y.shape}")
    return X, Y


def _analysed(base: JawParams, tooth: str, spec: dict, X: np.ndarray, Y: np.ndarray,
              outputs: tuple, seed: int, identity: dict, store_root, use_store: bool
              ) -> pd.DataFrame:
    """S1/ST of ``outputs`` at one N, kept in the results store beside the rows' identity
    (the bootstrap is seeded, so a rerun would recompute the same numbers)."""
    cols = [OUTPUTS.index(tuple(o)) for o in outputs]
    if not use_store:
        return analyze("sobol", spec, X, Y[:, cols], seed=seed, outputs=outputs)[0]
    ident = {**identity, "outputs": json.dumps(outputs),
             "analysis": _analysis_tag("sobol")}
    store = _run_store(base, tooth, X, ident, store_root)
    name = "indices.csv"
    bound = inputs_digest(Y[:, cols])  # read back only for these outputs
    found = store.read_file(name, inputs=bound)
    if found is not None:
        return pd.read_csv(io.BytesIO(found), keep_default_na=False,
                           dtype={"location": str, "direction": str})
    table = analyze("sobol", spec, X, Y[:, cols], seed=seed, outputs=outputs)[0]
    store.write_file(name, table.to_csv(index=False, float_format="%.17g").encode(),
                     inputs=bound)
    return table


def sobol_by_rule(base: JawParams, *, tooth: str = "M1", seed: int,
                  inputs: str | Sequence[Factor] = "paper",
                  ranges: Mapping[str, Any] | None = None, limit: float = ST_CONF_LIMIT,
                  n_start: int = 256, n_max: int = 8192, outputs: Sequence = HEADLINE,
                  solver: str = "kernel", executor: Executor | None = None, store_root=None,
                  known=None,
                  evaluate_fn: Callable | None = None) -> RuleResult:
    """Sobol' indices at the base sample size N the chapters' rule chooses at ``tooth``.

    N doubles from ``n_start``; at each N the ``outputs`` are analysed (seeded bootstrap)
    and the first N at which every input's 95 % ST half-width is at most ``limit`` for
    every one of them is chosen.  If ``n_max`` is reached without meeting the rule, that
    result is returned with ``converged=False``.

    Only the rows new at each doubling are solved: with a scrambled Sobol' sequence and
    the same seed, SALib's rows for N are the first rows for 2N (checked row for row; a
    sequence that broke it would be refused, not silently re-solved).  Each increment is
    kept in the results store, so an interrupted run resumes.  ``known``: outputs already
    computed for a prefix of the sequence (a :class:`GlobalResult` such as the chapter's
    fixed-N run, or an (X, Y) pair), reused after the same row-for-row check.
    ``evaluate_fn(X) -> Y`` (rows, 15) replaces the solver (tests, other models).
    """
    import time

    t_start = time.perf_counter()
    n_start = _power_of_two(n_start, "n_start")
    n_max = _power_of_two(n_max, "n_max")
    if n_start > n_max:
        raise ValueError(f"n_start ({n_start}) is larger than n_max ({n_max})")
    if not limit > 0:
        raise ValueError(f"limit must be positive, got {limit}")
    outputs = tuple(tuple(o) for o in outputs)
    for o in outputs:
        if o not in OUTPUTS:
            raise ValueError(f"unknown output {o!r}")
    if evaluate_fn is None:
        tooth = base.bite_point(tooth)
    factors = factors_for(inputs, ranges)
    spec = problem(factors)
    have = _known_rows(known)
    counted = evaluate_fn is None and base.tmj_model != "spring"
    known_counts = getattr(known, "counts", None)
    if counted and have is not None and known_counts is None:
        raise ValueError(f"known outputs for tmj.model {base.tmj_model!r} must come with "
                         "their counts of patterns without equilibrium (a GlobalResult)")
    X_prev = np.empty((0, len(factors)))
    Y_prev = np.empty((0, len(OUTPUTS)))
    C_prev = np.empty((0, 2)) if counted else None
    trail = []
    n = n_start
    solved_total = 0
    while True:
        t0 = time.perf_counter()
        X = sample("sobol", spec, n=n, seed=seed)
        start = len(X_prev)
        if not np.array_equal(X[:start], X_prev):
            raise ValueError(f"the Sobol' rows for N = {n // 2} are not the first rows for "
                             f"N = {n}; the sequence cannot be extended")
        new = X[start:]
        parts, counts = [Y_prev], [C_prev]
        reused = 0
        if have is not None and len(have[0]) > start:
            stop = min(len(have[0]), len(X))
            if not np.array_equal(have[0][start:stop], X[start:stop]):
                raise ValueError("the known outputs are not for this Sobol' sequence "
                                 "(inputs, seed or ranges differ)")
            parts.append(have[1][start:stop])
            if counted:
                counts.append(np.asarray(known_counts, dtype=float)[start:stop])
            reused = stop - start
        rest = new[reused:]
        at_n = _identity("sobol", spec, factors, n, seed, False, solver)
        identity = {**at_n, "rows": [start + reused, len(X)]}
        if len(rest):
            if evaluate_fn is not None:
                Y_new = np.asarray(evaluate_fn(rest), dtype=float)
            else:
                Y_new, C_new = evaluate_counted(base, tooth, rest, factors=factors,
                                                solver=solver, executor=executor,
                                                store_root=store_root, identity=identity)
                if counted:
                    counts.append(C_new)
            parts.append(check_outputs(Y_new, len(rest)))
        Y = np.concatenate(parts)
        C = np.concatenate(counts) if counted else None
        table = _analysed(base, tooth, spec, X, Y, outputs, seed, {**at_n, "rule": True},
                          store_root, evaluate_fn is None)
        worst = table.loc[table.ST_conf.idxmax()]
        trail.append({"n": n, "worst_ST_conf": float(worst.ST_conf),
                      "worst_location": str(worst.location),
                      "worst_direction": str(worst.direction),
                      "rows_solved": len(rest), "rows_reused": reused,
                      "seconds": time.perf_counter() - t0})
        solved_total += len(rest)
        met = bool((table.ST_conf <= limit).all())
        if met or n >= n_max:
            return RuleResult(tooth=tooth, n=n, converged=met, limit=float(limit), spec=spec,
                              X=X, Y=Y, indices=table, trail=pd.DataFrame(trail),
                              outputs=outputs, rows_solved=solved_total,
                              seconds=time.perf_counter() - t_start, counts=C)
        X_prev, Y_prev, C_prev = X, Y, C
        n *= 2


@dataclass
class TeethRule:
    """:func:`sobol_by_rule` at several teeth, as tidy tables with a ``tooth`` column.

    ``indices``: S1/ST per tooth, input and analysed output at that tooth's N;
    ``teeth``: one row per tooth (n, converged, worst ST half-width and its output, rows
    solved, seconds); ``trail``: every N tried at every tooth; ``results``: per tooth."""

    indices: pd.DataFrame
    teeth: pd.DataFrame
    trail: pd.DataFrame
    results: dict[str, RuleResult]


def rule_summary(results: Mapping[str, RuleResult]) -> tuple[pd.DataFrame, pd.DataFrame,
                                                             pd.DataFrame]:
    """(indices, teeth, trail) tables of per-tooth rule results, ``tooth`` first."""
    teeth = pd.DataFrame([{
        "tooth": t, "n": r.n, "converged": r.converged, "worst_ST_conf": r.worst_conf,
        "worst_location": r.worst_output[0], "worst_direction": r.worst_output[1],
        "limit": r.limit, "rows": len(r.X), "rows_solved": r.rows_solved,
        "seconds": r.seconds} for t, r in results.items()])
    indices = pd.concat([r.indices.assign(tooth=t) for t, r in results.items()],
                        ignore_index=True)
    trail = pd.concat([r.trail.assign(tooth=t) for t, r in results.items()], ignore_index=True)
    first = ["tooth"]
    return (indices[first + [c for c in indices.columns if c != "tooth"]], teeth,
            trail[first + [c for c in trail.columns if c != "tooth"]])


def sobol_by_rule_teeth(base: JawParams, *, teeth: Sequence[str] | None = None, seed: int,
                        known: Mapping[str, Any] | None = None,
                        on_tooth: Callable[[RuleResult], None] | None = None,
                        **kwargs) -> TeethRule:
    """:func:`sobol_by_rule` at every tooth of ``teeth`` (default: all of the parameter
    set's, in its order), ``known`` outputs per tooth (e.g. ``{"M1": chapter_run}``);
    ``on_tooth`` is called with each tooth's result as it is done (progress).  Other
    keyword arguments go to :func:`sobol_by_rule`."""
    teeth = list(base.teeth) if teeth is None else list(teeth)
    teeth = [base.bite_point(t) for t in teeth]
    known = dict(known or {})
    unknown = set(known) - set(teeth)
    if unknown:
        raise ValueError(f"known outputs for teeth not analysed: {', '.join(sorted(unknown))}")
    results = {}
    for i, t in enumerate(teeth):
        progress.report("Sobol' rule at every tooth (teeth)", i, len(teeth))
        results[t] = sobol_by_rule(base, tooth=t, seed=seed, known=known.get(t), **kwargs)
        if on_tooth is not None:
            on_tooth(results[t])
    progress.report("Sobol' rule at every tooth (teeth)", len(teeth), len(teeth))
    return TeethRule(*rule_summary(results), results)
