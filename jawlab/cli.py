"""Command line: ``jawlab params | export-mjcf | peaks | ...``.

The contract, for every command: bad input exits with status 2 and one line naming the
input; a case that cannot be solved (or work that cannot be completed) exits 1 with one
line saying why and what to try; an interrupted run (Ctrl-C, SIGTERM) exits 130 with one
line.  Never a traceback and never a flood of library warnings (``JAWLAB_DEBUG=1`` shows
both, for developers).  Output folders are created only when something is written.
"""

from __future__ import annotations

import argparse
import copy
import errno
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from jawlab import __version__
from jawlab.errors import ExecutionError, NotSettledError, ParameterError, UsageError
from jawlab.model.params import (
    JOINT_MODEL_COMMANDS,
    JawParams,
    Tooth,
    check_joint_model,
    default_params_text,
    load_params,
)
from jawlab.outputs import USER_PATH_ERRNOS, OutputSet, check_out_file, write_file

if TYPE_CHECKING:
    from jawlab.experiments.execute import Executor

DEBUG_ENV = "JAWLAB_DEBUG"


class _HelpFormatter(argparse.HelpFormatter):
    """argparse's help without the old spellings of an option (:func:`_option`)."""

    def _format_action_invocation(self, action: argparse.Action) -> str:
        old = getattr(action, "old_spellings", ())
        if old:
            action = copy.copy(action)
            action.option_strings = [s for s in action.option_strings if s not in old]
        return super()._format_action_invocation(action)


class _Parser(argparse.ArgumentParser):
    """argparse, with its usage errors as one line (not the usage text and a line)."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", _HelpFormatter)  # subcommands' parsers too
        super().__init__(*args, **kwargs)

    def error(self, message: str):  # noqa: D401 - argparse's signature
        print(f"{self.prog}: error: {message} (see {self.prog} --help)", file=sys.stderr)
        raise SystemExit(2)


def _add_params_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", metavar="FILE",
                   help="TOML parameter file merged onto the defaults (default: none, the "
                   "paper's parameters; see `jawlab params`)")
    p.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
        help="override one parameter, VALUE in TOML syntax (repeatable), "
        "e.g. --set tmj.stiffness=5e4 --set muscles.masseter.origin=[6,0.3,4.4]",
    )


def _params(args: argparse.Namespace) -> JawParams:
    params = load_params(args.params, args.overrides)
    command = " ".join(filter(None, (args.command, getattr(args, "method", None),
                                     getattr(args, "problem", None))))
    if args.command not in JOINT_MODEL_COMMANDS and command not in JOINT_MODEL_COMMANDS:
        check_joint_model(params, f"jawlab {command}")
    return params


# ------------------------------------------------------------------ options
# One spelling per meaning: ``--tooth`` for the bite point (one, a list or all),
# ``-o``/``--output FILE`` for a command's one output file (``-`` or none: standard
# output), ``-o``/``--out DIR`` for an output folder (a set of files).  The name says
# which it takes, a file or a folder.  Earlier spellings (``--teeth``, ``--output DIR``)
# are still accepted, hidden from --help.
class _Spelled(argparse.Action):
    """Store the value, and the spelling given (``args.spelled[dest]``), so that a message
    names the option as the user wrote it."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        setattr(namespace, self.dest, values)
        namespace.spelled = {**getattr(namespace, "spelled", {}), self.dest: option_string}


def _option(p: argparse.ArgumentParser, *spellings: str, old: Sequence[str] = (),
            **kwargs) -> argparse.Action:
    """An option under its spellings (``-o``, ``--out``); ``old``: earlier spellings still
    accepted, not shown by --help."""
    action = p.add_argument(*spellings, *old, action=_Spelled, **kwargs)
    action.old_spellings = tuple(old)
    return action


def _spelling(args: argparse.Namespace, dest: str, default: str) -> str:
    """The option ``dest`` as the command line spelled it (``default`` if not given)."""
    return getattr(args, "spelled", {}).get(dest) or default


def _add_tooth_option(p: argparse.ArgumentParser, help: str, default: str = "M1",
                      old: Sequence[str] = ()) -> None:
    _option(p, "--tooth", old=old, default=default, metavar="TOOTH", help=help)


def _add_out_file_option(p: argparse.ArgumentParser) -> None:
    _option(p, "-o", "--output", metavar="FILE", help="write to FILE (default: standard output)")


def _add_out_dir_option(p: argparse.ArgumentParser, files: str, default: str | None = None,
                        old: Sequence[str] = ()) -> None:
    _option(p, "-o", "--out", old=old, dest="out", metavar="DIR", default=default,
            required=default is None,
            help=f"output folder ({files})" if default is None else
            f"output folder for {files} (default {default})")


def _known_tooth(params: JawParams, name: str, flag: str) -> Tooth:
    """``name`` checked against the parameters' teeth; unknown, a one-line error naming
    the option as given (``--tooth XX: unknown tooth (known: ...)``), not the parameter
    file's table (``teeth.XX``), which the user did not write."""
    name = name.strip()  # as in a list (M1, P3): " M1 " is M1
    if not name:
        raise UsageError(f"{flag}: give a tooth, one of {', '.join(params.teeth)}")
    if name not in params.teeth:
        raise UsageError(f"{flag} {name}: unknown tooth (known: {', '.join(params.teeth)})")
    return params.bite_point(name)


def _one_tooth(params: JawParams, args: argparse.Namespace) -> Tooth:
    """``--tooth``: one tooth, checked once here."""
    return _known_tooth(params, args.tooth, _spelling(args, "tooth", "--tooth"))


def _teeth(params: JawParams, args: argparse.Namespace) -> list[Tooth]:
    """``--tooth``: ``all`` or a comma-separated list of teeth, each known and given once,
    checked once here."""
    text, flag = args.tooth, _spelling(args, "tooth", "--tooth")
    if text == "all":
        return list(params.bite_points())
    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:
        raise UsageError(f"{flag}: give 'all' or a comma-separated list such as M1,P3")
    teeth = [_known_tooth(params, t, flag) for t in names]
    twice = sorted({t for t in teeth if teeth.count(t) > 1})
    if twice:
        raise UsageError(f"{flag} {text}: {', '.join(twice)} given more than once")
    return teeth


def _out_file(args: argparse.Namespace) -> str | None:
    """``-o FILE``, checked before the work (writable, not a folder); None: standard
    output."""
    if args.output not in (None, "-"):
        check_out_file(args.output, "-o")
    return args.output


def _write(text: str, output: str | None) -> None:
    if output is None or output == "-":
        sys.stdout.write(text)
        return
    write_file(text, output, "-o")  # whole or not at all; a failure is one line


def _format_frame(frame, fmt: str) -> str:
    if fmt == "csv":
        return frame.to_csv(index=False, float_format="%.6f")
    if fmt == "json":
        return json.dumps(frame.to_dict(orient="records"), indent=1) + "\n"
    return frame.to_string(index=False, float_format=lambda v: f"{v:.2f}") + "\n"


# ------------------------------------------------------------------ commands
def cmd_params(args: argparse.Namespace) -> None:
    if args.params is None and not args.overrides:
        _write(default_params_text(), args.output)
    else:
        _write(_params(args).to_toml(), args.output)


def cmd_export_mjcf(args: argparse.Namespace) -> None:
    from jawlab.model.mjcf import export_xml

    params = _params(args)
    tooth = _one_tooth(params, args)
    _write(export_xml(params, tooth), _out_file(args))


def cmd_peaks(args: argparse.Namespace) -> None:
    from jawlab.solvers import peak_table, solve_teeth

    params = _params(args)
    teeth = _teeth(params, args)
    _check_threads(args)
    output = _out_file(args)
    table = peak_table(solve_teeth(params, teeth, solver=args.solver, threads=args.threads))
    _write(_format_frame(table, args.format), output)


def cmd_equilibria(args: argparse.Namespace) -> None:
    from jawlab.experiments.displacement import equilibria_table

    params = _params(args)
    tooth = _one_tooth(params, args)
    _check_threads(args)
    output = _out_file(args)
    table = equilibria_table(params, tooth, args.solver, threads=args.threads)
    _write(_format_frame(table, args.format), output)


def _check_threads(args: argparse.Namespace) -> None:
    if args.threads is not None and args.threads < 1:
        raise UsageError(f"--threads: must be at least 1, got {args.threads}")


def _solver_names() -> tuple[str, ...]:
    from jawlab.solvers.registry import SOLVERS

    return tuple(SOLVERS)


def _solver_help() -> str:
    from jawlab.solvers.registry import DEFAULT_SOLVER, SOLVERS

    return ("solver: " + "; ".join(f"{s.name}, {s.summary}" for s in SOLVERS.values())
            + f" (default {DEFAULT_SOLVER})")


def _add_table_output_options(p: argparse.ArgumentParser) -> None:
    """The options of a command that prints one table (peaks, equilibria)."""
    p.add_argument("--format", choices=("table", "csv", "json"), default="table",
                   help="output format (default table)")
    p.add_argument("--threads", type=int, default=None, help="MuJoCo threads (default: all cores)")
    _add_out_file_option(p)


def _add_solver_option(p: argparse.ArgumentParser, default: str | None = None) -> None:
    from jawlab.solvers.registry import DEFAULT_SOLVER

    p.add_argument("--solver", choices=_solver_names(), default=default or DEFAULT_SOLVER,
                   help=_solver_help() if default is None else
                   _solver_help().rsplit(" (default", 1)[0] + f" (default {default})")


def _add_execution_options(p: argparse.ArgumentParser, *, solver: str | None = None) -> None:
    _add_solver_option(p, solver)
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: one per core; the kernel runs in "
                   "this process on every core)")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run on a dask.distributed cluster, e.g. tcp://10.0.0.5:8786 "
                   "(default: $JAWLAB_SCHEDULER, else local processes)")
    p.add_argument("--worker-wait", metavar="SECONDS", type=float, default=None,
                   help="with --scheduler: fail if the cluster has no workers for this long "
                   "(default: $JAWLAB_WORKER_WAIT, else 60)")
    p.add_argument("--connect-timeout", metavar="SECONDS", type=float, default=None,
                   help="with --scheduler: fail if the scheduler does not answer (or, lost "
                   "mid-run, does not come back) within this long (default: "
                   "$JAWLAB_CONNECT_TIMEOUT, else 10)")
    p.add_argument("--cache", metavar="DIR", default=None,
                   help="results store (default: $JAWLAB_CACHE or .jawlab-cache)")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary line")


def _executor(args: argparse.Namespace) -> Executor:
    from jawlab.experiments.execute import executor_for

    return executor_for(args.solver, args.workers, args.scheduler, quiet=args.quiet,
                        worker_wait=getattr(args, "worker_wait", None),
                        connect_timeout=getattr(args, "connect_timeout", None))


_CLAIMED: list[OutputSet] = []  # output folders this command holds; released by main()


def _out_dir(args: argparse.Namespace) -> OutputSet:
    """Check the output folder (``--out``) and lock it for this run, before any work (a
    second run into it refuses); its files are written as one set in ``out.writing()``."""
    out = OutputSet(Path(args.out), _spelling(args, "out", "--out")).claim()
    _CLAIMED.append(out)
    return out


def _report(message: str, args: argparse.Namespace) -> None:
    if not getattr(args, "quiet", False):
        print(message, file=sys.stderr)


def _ranges(args: argparse.Namespace):
    from jawlab.model.inputs import read_ranges

    return read_ranges(getattr(args, "ranges", None))


def cmd_sweep(args: argparse.Namespace) -> None:
    from jawlab.experiments import sweep

    params = _params(args)
    out = _out_dir(args)
    table = sweep(params, solver=args.solver, executor=_executor(args), store_root=args.cache)
    with out.writing():
        table.to_csv(out.stage("sweep.csv"), index=False, float_format="%.6f")
    _report(f"wrote {out / 'sweep.csv'} ({len(table)} rows)", args)


def cmd_contributions(args: argparse.Namespace) -> None:
    from jawlab.experiments import contributions

    params = _params(args)
    tooth = _one_tooth(params, args)
    out = _out_dir(args)
    table, models = contributions(params, tooth=tooth, solver=args.solver,
                                  executor=_executor(args), store_root=args.cache)
    with out.writing():
        table.to_csv(out.stage("contributions.csv"), index=False, float_format="%.6f")
        models.to_csv(out.stage("contribution_models.csv"), index=False, float_format="%.6f")
    left_out = "" if "patterns" not in models else (
        f"; tmj.model {params.tmj_model!r}: the regressions are over the "
        f"{int(models.patterns.iloc[0])} of 256 patterns with a static equilibrium")
    _report(f"wrote {out / 'contributions.csv'} and {out / 'contribution_models.csv'}"
            f"{left_out}", args)


def cmd_stiffness(args: argparse.Namespace) -> None:
    from jawlab.experiments import stiffness_demo

    params = _params(args)
    tooth = _one_tooth(params, args)
    out = _out_dir(args)
    table = stiffness_demo(params, tooth, solver=args.solver, executor=_executor(args),
                           store_root=args.cache)
    with out.writing():
        table.to_csv(out.stage("stiffness.csv"), index=False, float_format="%.6f")
    left_out = ""
    if "patterns_without_equilibrium" in table:
        none = table.patterns_without_equilibrium
        left_out = (f"; tmj.model {params.tmj_model!r}: {none.min()} to {none.max()} of 256 "
                    "patterns without a static equilibrium per scaled model, left out of its "
                    "peaks")
    _report(f"wrote {out / 'stiffness.csv'} ({len(table)} rows){left_out}", args)


def cmd_sensitivity_oat(args: argparse.Namespace) -> None:
    from jawlab.experiments import oat
    from jawlab.experiments.oat import oat_size
    from jawlab.model.inputs import select_groups
    from jawlab.paper.compare import with_flags

    params = _params(args)
    tooth = _one_tooth(params, args)
    groups = select_groups(args.parameters, _ranges(args))  # ParameterError names the input
    sets, equilibria, memory = oat_size(groups)
    _check_size("--parameters/--ranges", sets, 0, 1, args.allow_large,
                equilibria=equilibria, memory=memory, what="parameter sets x 256 patterns",
                cap=MAX_EQUILIBRIA if args.solver == "kernel" else MAX_EQUILIBRIA_ONE_BY_ONE)
    out = _out_dir(args)
    result = oat(params, tooth=tooth, solver=args.solver, executor=_executor(args),
                 store_root=args.cache, parameters=groups)
    table4 = with_flags(result.table4())
    with out.writing():
        result.write(out.staging, table4)
    path = out / "table4.csv"
    stats = result.results.stats
    code = result.results.equilibrium
    none = "" if code is None else (
        f"; tmj.model {params.tmj_model!r}: patterns with no static equilibrium left out of "
        f"the peaks, {int((code == 1).sum(axis=1).min())}-{int((code == 1).sum(axis=1).max())} "
        "of 256 a set (peaks.csv counts them)")
    _report(f"wrote {path} and the raw results in {out} "
            f"({len(result.design)} parameter sets x 256 patterns; "
            f"{stats.computed} chunks computed, {stats.reused} reused{none})", args)


def _sobol_n(text: str, option: str) -> int | str:
    """``--n``: a power of two or ``auto`` (the chapters' rule); checked here, not by
    argparse, so that the one line names the option and the rule."""
    if option == "--n" and text == "auto":
        return "auto"
    from jawlab.model.inputs import is_power_of_two

    try:
        n = int(text)
    except ValueError:
        allowed = "a power of two or 'auto'" if option == "--n" else "a power of two"
        raise UsageError(f"{option} {text}: give {allowed}") from None
    if not is_power_of_two(n):
        raise UsageError(f"{option} {n}: Sobol' N must be a power of two")
    return n


#: Most equilibria one global analysis may solve without --allow-large: 2^30, about an
#: hour of the compiled kernel on a few cores (the book's largest, Sobol' N = 8192 at
#: the eight teeth, is about half of it).
MAX_EQUILIBRIA = 1 << 30
#: The same cap for work solved one equilibrium (or one parameter set) at a time - the
#: MuJoCo solvers, the optimisers' searches - about an hour at a few thousand a second.
MAX_EQUILIBRIA_ONE_BY_ONE = 1 << 24
#: Bytes per sample row at the peak of a global analysis: the row (inputs), its
#: packed parameter vector, its 15 outputs, and the sampler's copies (about three).
_ROW_BYTES_PER_INPUT = 3 * 8
_ROW_BYTES_FIXED = 8 * (41 + 2 * 15)
#: ... and, with a solver other than the kernel, what the case runner keeps of each row:
#: its 256 patterns' forces at the food and both joints, poses and equilibrium codes, and
#: the row's parameter set (its object and canonical JSON, about 16 KiB).
_ROW_BYTES_ONE_BY_ONE = 8 * 256 * (3 * 3 + 7 + 1) + 16 * 1024


_ALLOW_LARGE = (f"run more than the cap of equilibria ({MAX_EQUILIBRIA:.3g} on the kernel, "
                f"{MAX_EQUILIBRIA_ONE_BY_ONE:.3g} one by one; refused otherwise, before it "
                "starts; work that cannot fit in memory is refused regardless)")


def _available_memory() -> int | None:
    """Bytes of memory available to a new analysis (MemAvailable; None if unknown)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, AttributeError):
        return None


def _bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} PiB"  # pragma: no cover


def _check_size(option: str, rows: int, inputs: int, teeth: int, allow_large: bool, *,
                equilibria: int | None = None, memory: int | None = None,
                cap: int = MAX_EQUILIBRIA, what: str = "sample rows x 256 patterns") -> None:
    """Refuse, before anything runs, an analysis of ``rows`` sample rows per tooth that
    would not fit this machine's memory, or that solves more than ``cap`` equilibria
    (:data:`MAX_EQUILIBRIA`) without ``--allow-large``; ``equilibria``/``memory``: the
    estimates of other analyses (one-at-a-time, optimisers) where not those of rows."""
    from jawlab.model.patterns import activations

    if equilibria is None:
        equilibria = rows * len(activations()) * teeth
    if memory is None:
        memory = rows * (_ROW_BYTES_PER_INPUT * inputs + _ROW_BYTES_FIXED)
    available = _available_memory()
    if available is not None and memory > available:
        raise UsageError(f"{option}: needs about {_bytes(memory)} of memory for "
                         f"{rows:,} sample rows ({equilibria:.3g} equilibria), more than the "
                         f"{_bytes(available)} available "
                         "here; give a smaller value")
    if equilibria > cap and not allow_large:
        raise UsageError(f"{option}: {equilibria:.3g} equilibria ({rows:,} {what} x {teeth} "
                         f"teeth), more than the cap of {cap:.3g}; "
                         "give a smaller value, or --allow-large to run it anyway")


def _check_global_size(option: str, rows: int, inputs: int, teeth: int,
                       args: argparse.Namespace) -> None:
    """:func:`_check_size` of a global analysis with ``args.solver``: the compiled kernel
    keeps each row's peaks only; any other solver solves each row's parameter set through
    the case runner, which keeps every pattern's equilibrium (and has the one-by-one cap)."""
    if args.solver == "kernel":
        _check_size(option, rows, inputs, teeth, args.allow_large)
        return
    _check_size(option, rows, inputs, teeth, args.allow_large, cap=MAX_EQUILIBRIA_ONE_BY_ONE,
                memory=rows * (_ROW_BYTES_PER_INPUT * inputs + _ROW_BYTES_FIXED
                               + _ROW_BYTES_ONE_BY_ONE))


def _global_teeth(params: JawParams, args: argparse.Namespace) -> tuple[list[Tooth], bool]:
    """``--tooth``: the teeth checked, and whether several were asked for (``all`` or a
    list: each table has a tooth column first) rather than one."""
    if args.tooth != "all" and "," not in args.tooth:
        return [_one_tooth(params, args)], False
    return _teeth(params, args), True


def _save_samples(out: OutputSet, tooth: str | None, result) -> None:
    """``samples.npz`` (``samples-<tooth>.npz`` when several teeth are analysed): the
    sample rows X, their 15 peaks Y, the input and output names."""
    import numpy as np

    from jawlab.experiments.global_sensitivity import OUTPUTS

    counts = {} if result.counts is None else {
        "no_equilibrium": result.counts[:, 0].astype(np.int64),
        "several": result.counts[:, 1].astype(np.int64)}
    np.savez_compressed(out.stage("samples.npz" if tooth is None else f"samples-{tooth}.npz"),
                        X=result.X, Y=result.Y, names=np.array(result.spec["names"]),
                        outputs=np.array([f"{a}:{b}" for a, b in OUTPUTS]), **counts)


def _report_counts(args: argparse.Namespace, params: JawParams, tooth: str, result) -> None:
    """One line on the patterns a one-sided joint leaves without an equilibrium (left out
    of the peaks) or with several; nothing for the spring joint."""
    if result.counts is None:
        return
    none, several = result.counts[:, 0], result.counts[:, 1]
    _report(f"{tooth}, tmj.model {params.tmj_model!r}: patterns with no static equilibrium "
            f"(left out of the peaks) in {int((none > 0).sum()):,} of {len(none):,} sample "
            f"rows, {int(none.sum()):,} in all, at most {int(none.max())} of 256 in one row; "
            f"with several equilibria in {int((several > 0).sum()):,} rows "
            "(samples.npz: no_equilibrium, several)", args)


def _with_tooth(frame, tooth: str):
    return frame.assign(tooth=tooth)[["tooth", *frame.columns]]


def cmd_sensitivity_global(args: argparse.Namespace) -> None:
    import pandas as pd

    from jawlab.experiments import global_sensitivity as gsa

    params = _params(args)
    teeth, several = _global_teeth(params, args)
    factors = gsa.factors_for(args.inputs, _ranges(args))  # ParameterError names the input
    second = getattr(args, "second_order", False)
    d, count = len(factors), len(teeth)
    if args.method == "morris":
        n = args.r
        if n >= 2:
            _check_global_size(f"--r {n}", n * (d + 1), d, count, args)
    else:
        n = _sobol_n(args.n, "--n")
        if n == "auto":
            n_max = _sobol_n(args.n_max, "--n-max")
            _check_global_size(f"--n-max {n_max}", n_max * (d + 2), d, count, args)
            return _sobol_auto(args, params, teeth, several, factors)
        _check_global_size(f"--n {n}", n * (2 * d + 2 if second else d + 2), d, count, args)
    try:
        gsa.sample(args.method, gsa.problem(factors), n=n, seed=args.seed, second_order=second)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    executor = _executor(args)
    out = _out_dir(args)
    tables: dict[str, list] = {"indices": [], "conv": [], "s2": []}
    results = {}
    for tooth in teeth:
        result = gsa.run(args.method, params, tooth=tooth, n=n, seed=args.seed,
                         second_order=second, inputs=factors, solver=args.solver,
                         executor=executor, store_root=args.cache)
        frames = {"indices": result.indices, "s2": result.second_order}
        if getattr(args, "convergence", False):
            frames["conv"] = gsa.convergence(params, tooth=tooth, n=n // 2, seed=args.seed,
                                             inputs=factors, solver=args.solver,
                                             executor=executor, store_root=args.cache,
                                             large=result)
        for key, frame in frames.items():
            if frame is not None:
                tables[key].append(_with_tooth(frame, tooth) if several else frame)
        results[tooth] = result
        if several:
            _report(f"{tooth}: {len(result.X):,} parameter sets x 256 patterns", args)
        _report_counts(args, params, tooth, result)
    name = f"{args.method}.csv"
    with out.writing():  # the samples and tables of every tooth, as one set
        for tooth, r in results.items():
            _save_samples(out, tooth if several else None, r)
        for key, file in (("indices", name), ("conv", "convergence.csv"),
                          ("s2", "sobol_s2.csv")):
            if tables[key]:
                pd.concat(tables[key], ignore_index=True).to_csv(
                    out.stage(file), index=False, float_format="%.6g")
    where = f" at {len(teeth)} teeth" if several else ""
    _report(f"wrote {out / name} ({len(result.X)} parameter sets x 256 patterns{where}, "
            f"{len(factors)} inputs)", args)


def _sobol_auto(args: argparse.Namespace, params: JawParams, teeth: list[Tooth],
                several: bool, factors) -> None:
    """``--n auto``: N chosen per tooth by the chapters' rule (headline outputs only)."""

    from jawlab.experiments import global_sensitivity as gsa

    if args.second_order:
        raise UsageError("--second-order: not with --n auto (give a fixed --n)")
    if args.convergence:
        raise UsageError("--convergence: not with --n auto (the rule's steps are in "
                         "trail.csv)")
    n_start = _sobol_n(args.n_start, "--n-start")
    n_max = _sobol_n(args.n_max, "--n-max")
    if n_start > n_max:
        raise UsageError(f"--n-start {n_start} is larger than --n-max {n_max}")
    try:
        gsa.sample("sobol", gsa.problem(factors), n=n_start, seed=args.seed)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    executor = _executor(args)
    out = _out_dir(args)

    def progress(r) -> None:
        state = (f"rule met, worst headline ST half-width {r.worst_conf:.3f} <= {r.limit:g}"
                 if r.converged else
                 f"rule NOT met at --n-max: worst headline ST half-width {r.worst_conf:.3f} "
                 f"> {r.limit:g}")
        _report(f"{r.tooth}: N = {r.n} ({state}); {r.rows_solved:,} parameter sets solved "
                f"in {r.seconds:.1f} s", args)
        _report_counts(args, params, r.tooth, r)

    rule = gsa.sobol_by_rule_teeth(params, teeth=teeth, seed=args.seed,
                                   inputs=factors, n_start=n_start, n_max=n_max,
                                   solver=args.solver, executor=executor,
                                   store_root=args.cache, on_tooth=progress)
    with out.writing():
        rule.indices.to_csv(out.stage("sobol.csv"), index=False, float_format="%.6g")
        rule.teeth[["tooth", "n", "converged", "worst_ST_conf", "worst_location",
                    "worst_direction", "limit", "rows"]].to_csv(
            out.stage("teeth.csv"), index=False, float_format="%.6g")
        rule.trail.drop(columns="seconds").to_csv(out.stage("trail.csv"), index=False,
                                                  float_format="%.6g")
        for tooth, r in rule.results.items():
            _save_samples(out, tooth if several else None, r)
    missed = [t for t, r in rule.results.items() if not r.converged]
    _report(f"wrote {out / 'sobol.csv'} and {out / 'teeth.csv'} ({len(rule.results)} teeth, "
            f"{len(factors)} inputs, headline outputs)"
            + (f"; the rule was not met at --n-max {n_max} for {', '.join(missed)}"
               if missed else ""), args)


# ---- optimize: graded activation (maxforce) and muscle recruitment (recruit)
def _target_force(text: str) -> list[float]:
    import math

    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise UsageError(f"--force {text}: give three numbers FX,FY,FZ in N, e.g. 0,500,0")
    return values


def _fractions(text: str, flag: str = "--fractions", one: bool = False) -> list[float]:
    import math

    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if (not values or (one and len(values) != 1)
            or not all(math.isfinite(v) and 0 < v <= 1 for v in values)):
        raise UsageError(f"{flag} {text}: give " + ("one fraction in (0, 1], e.g. 0.5" if one
                         else "fractions in (0, 1], e.g. 0.25,0.5,0.75"))
    return values


def _free(text: str) -> str:
    from jawlab.model.directions import free_components

    try:
        return free_components(text)
    except ValueError:
        raise UsageError(f"--free {text}: give the components left free, some of x, y, z "
                         "but not all three, e.g. xz") from None


def cmd_optimize_maxforce(args: argparse.Namespace) -> None:
    from jawlab.experiments import max_forces, max_forces_teeth

    params = _params(args)
    out = _out_dir(args)
    if args.tooth == "all":
        table = max_forces_teeth(params, solver=args.solver)
    else:
        table = max_forces(params, _one_tooth(params, args), solver=args.solver)
    with out.writing():
        table.to_csv(out.stage("maxforce.csv"), index=False, float_format="%.6f")
    _report(f"wrote {out / 'maxforce.csv'} (largest vertex gap {table.gap_N.max():.3f} N)", args)


def cmd_optimize_recruit(args: argparse.Namespace) -> None:
    from jawlab.experiments import recruit

    params = _params(args)
    tooth = _one_tooth(params, args)
    target = _target_force(args.force)
    free = _free(args.free)
    out = _out_dir(args)
    table = recruit(params, tooth, target, criterion=args.criterion, solver=args.solver,
                    free=free)
    with out.writing():
        table.to_csv(out.stage("recruit.csv"), index=False, float_format="%.6f")
    _report(f"wrote {out / 'recruit.csv'} ({args.criterion} {table.objective[0]:.4f})", args)


def cmd_optimize_bites(args: argparse.Namespace) -> None:
    from jawlab.experiments import occlusal_recruitment
    from jawlab.experiments.optimize import BITES, CRITERIA, EVALS_PER_RUN, work_estimate

    params = _params(args)
    teeth = _teeth(params, args)
    fractions = _fractions(args.fractions)
    runs = len(teeth) * len(fractions) * len(BITES) * len(CRITERIA)
    _check_size(f"--fractions ({len(fractions):,} given)", runs // len(teeth), 0, len(teeth),
                args.allow_large, memory=runs * 4096, cap=MAX_EQUILIBRIA_ONE_BY_ONE,
                equilibria=work_estimate(len(teeth), runs),
                what=f"recruitments of at most {EVALS_PER_RUN * 5 + 256} equilibria")
    out = _out_dir(args)
    table = occlusal_recruitment(params, teeth, fractions=fractions, solver=args.solver,
                                 progress=not args.quiet)
    with out.writing():
        table.to_csv(out.stage("bites.csv"), index=False, float_format="%.6f")
    missed = int((~table.reached).sum())
    _report(f"wrote {out / 'bites.csv'} ({len(table) - missed} of {len(table)} bites "
            "recruited" + (f"; {missed} out of reach, each with its reach_N)" if missed
                           else ")"), args)


def cmd_optimize_oat(args: argparse.Namespace) -> None:
    from jawlab.experiments import max_forces, recruitment_oat, recruitment_oat_table
    from jawlab.model.inputs import select_groups

    params = _params(args)
    tooth = _one_tooth(params, args)
    (fraction,) = _fractions(args.fraction, "--fraction", one=True)
    groups = select_groups(args.parameters, None)  # ParameterError names the input
    out = _out_dir(args)
    largest = max_forces(params, tooth, solver=args.solver).set_index(
        ["location", "direction"]).graded_N[("tooth", "occlusion")]
    rows = recruitment_oat(params, tooth, target_N=[0.0, fraction * largest, 0.0],
                           criterion=args.criterion, bite=args.bite, solver=args.solver,
                           parameters=groups, progress=not args.quiet)
    table4 = recruitment_oat_table(rows)
    with out.writing():
        rows.to_csv(out.stage("recruit_oat.csv"), index=False, float_format="%.6f")
        table4.to_csv(out.stage("recruit_table4.csv"), index=False, float_format="%.6f")
    _report(f"wrote {out / 'recruit_table4.csv'} ({len(rows)} parameter sets, "
            f"{int((~rows.reached).sum())} out of reach)", args)


def _register_optimize(sub) -> None:
    from jawlab.solvers.registry import DEFAULT_SOLVER

    opt = sub.add_parser("optimize", help="graded activations: the largest forces over "
                         "[0, 1]^8, and the least-effort muscle recruitment for a bite force")
    opt_sub = opt.add_subparsers(dest="problem", required=True, metavar="PROBLEM")
    solver_help = ("solver the optima are reported by (the search runs on the kernel): "
                   "static, MuJoCo Newton, the reference; kernel, the compiled numba Newton "
                   f"(default {DEFAULT_SOLVER})")
    for name, helptext, filename in (
            ("maxforce", "largest force at the tooth and each TMJ in each direction over "
             "graded activations, against the best of the 256 on/off patterns", "maxforce.csv"),
            ("recruit", "activations that put a given force on the food with the least "
             "effort", "recruit.csv"),
            ("bites", "least-effort occlusal bites at fractions of each tooth's largest "
             "occlusal force, straight (no shear) and with the shear free", "bites.csv"),
            ("oat", "the one-at-a-time design of the paper's Table 4 applied to the joint "
             "loads of a recruited occlusal bite", "recruit_oat.csv and recruit_table4.csv")):
        p = opt_sub.add_parser(name, help=helptext)
        _add_params_options(p)
        _add_tooth_option(p, {"maxforce": "bite point, or all (default M1)",
                              "bites": "bite points: all or a list such as M1,P3 (default M1)",
                              }.get(name, "bite point (default M1)"))
        if name == "bites":
            p.add_argument("--fractions", default="0.25,0.5,0.75",
                           help="bite forces as fractions of each tooth's largest occlusal "
                           "force (default 0.25,0.5,0.75)")
            p.add_argument("--allow-large", action="store_true", help=_ALLOW_LARGE)
        if name == "oat":
            p.add_argument("--fraction", default="0.5",
                           help="the bite's occlusal force as a fraction of the best "
                           "estimate's largest (default 0.5)")
            p.add_argument("--bite", choices=("free_shear", "straight"), default="free_shear",
                           help="free_shear: only the occlusal component prescribed, the shear "
                           "left to the least effort; straight: no shear (default free_shear)")
            p.add_argument("--parameters", default=None,
                           help="Table 4 rows to vary (default: the paper's), all, or names")
        if name == "recruit":
            p.add_argument("--force", required=True, metavar="FX,FY,FZ",
                           help="target force of the tooth on the food in N on the paper's "
                           "axes (x left, y up, z anterior), e.g. 0,500,0; write "
                           "--force=-50,400,0 when FX is negative")
            p.add_argument("--criterion", choices=("sumsq", "minmax"), default="sumsq",
                           help="effort minimised: sumsq, the sum of squared activations; "
                           "minmax, the largest activation (AnyBody's criterion) "
                           "(default sumsq)")
            p.add_argument("--free", default="", metavar="AXES",
                           help="components of the target left free, e.g. xz: only the "
                           "occlusal component is prescribed (default none)")
        if name == "oat":
            p.add_argument("--criterion", choices=("sumsq", "minmax"), default="sumsq",
                           help="effort minimised (default sumsq)")
        p.add_argument("--solver", choices=("static", "kernel"), default=DEFAULT_SOLVER,
                       help=solver_help)
        _add_out_dir_option(p, filename, "results/optimize")
        p.add_argument("--quiet", action="store_true", help="no summary line")
        p.set_defaults(func={"maxforce": cmd_optimize_maxforce,
                             "recruit": cmd_optimize_recruit, "bites": cmd_optimize_bites,
                             "oat": cmd_optimize_oat}[name])


def _add_ranges_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--ranges", metavar="FILE", default=None,
                   help="TOML file of input ranges merged onto jawlab's (the paper's Table 3, "
                   "its stiffness ranges, and muscle strength 0.7-1.3); same layout as "
                   "jawlab/data/sensitivity_ranges.toml (default: none, jawlab's own)")


def _register_global(sens_sub) -> None:
    from jawlab.model.directions import ST_CONF_LIMIT

    for method, helptext in (("morris", "Morris elementary-effects screening"),
                             ("sobol", "Sobol' first-order and total indices")):
        p = sens_sub.add_parser(method, help=helptext + " (the paper's 29 inputs, or more)")
        _add_params_options(p)
        _add_execution_options(p, solver="kernel")
        _add_tooth_option(p, "bite point, 'all' (every tooth of the parameter set) or a "
                          "comma-separated list; with more than one (or with --n auto), each "
                          "table has a tooth column first (default M1)")
        p.add_argument("--inputs", default="paper",
                       help="inputs varied: 'paper' (the paper's 29: landmarks and the two "
                       "stiffnesses), 'all' (adds the four muscle-strength factors, 33), or "
                       "a comma-separated list of input or group names (default paper)")
        _add_ranges_option(p)
        p.add_argument("--seed", type=int, default=20040101,
                       help="sampling and bootstrap seed (default 20040101)")
        if method == "morris":
            p.add_argument("--r", type=int, default=20, help="trajectories (default 20)")
        else:
            p.add_argument("--n", default="1024",
                           help="base sample size, a power of two, or 'auto': per tooth, "
                           "the first N from --n-start, doubling, at which every input's 95 %% "
                           f"ST half-width is at most {ST_CONF_LIMIT:g} for the headline tooth "
                           "forces "
                           "(retraction, protrusion, occlusion); then sobol.csv holds those "
                           "outputs only, teeth.csv each tooth's N and trail.csv every N "
                           "tried (default 1024)")
            p.add_argument("--n-start", default="256",
                           help="with --n auto: the first N tried, a power of two (default "
                           "256)")
            p.add_argument("--n-max", default="8192",
                           help="with --n auto: the largest N tried, a power of two; a tooth "
                           "that has not met the rule there is reported as not converged "
                           "(default 8192)")
            p.add_argument("--second-order", action="store_true",
                           help="also second-order indices (sobol_s2.csv)")
            p.add_argument("--convergence", action="store_true",
                           help="also the convergence check at N/2 (convergence.csv; its "
                           "samples are the first half of the N-point sequence, not solved "
                           "again)")
        p.add_argument("--allow-large", action="store_true",
                       help=f"run an analysis of more than {MAX_EQUILIBRIA:.3g} equilibria "
                       "(refused otherwise, before it starts; one that cannot fit in memory "
                       "is refused regardless)")
        _add_out_dir_option(p, "morris.csv or sobol.csv, samples.npz")
        p.set_defaults(func=cmd_sensitivity_global)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="jawlab",
        description="Bite and jaw-joint forces of the Sellers & Crompton (2004) jaw model.",
    )
    parser.add_argument("--version", action="version", version=f"jawlab {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("params", help="print the parameter TOML (defaults, or with overrides)")
    _add_params_options(p)
    _add_out_file_option(p)
    p.set_defaults(func=cmd_params)

    p = sub.add_parser("export-mjcf", help="write the model as MJCF XML for plain MuJoCo")
    _add_params_options(p)
    _add_tooth_option(p, "bite point (default M1)")
    _add_out_file_option(p)
    p.set_defaults(func=cmd_export_mjcf)

    p = sub.add_parser("peaks", help="peak forces over the 256 muscle patterns")
    _add_params_options(p)
    _add_tooth_option(p, "bite points: 'all' or a list such as M1,P3 (default all)",
                      default="all", old=("--teeth",))
    _add_solver_option(p)
    _add_table_output_options(p)
    p.set_defaults(func=cmd_peaks)

    p = sub.add_parser("equilibria",
                       help="every muscle pattern's equilibrium at one tooth: forces, the "
                       "displacements of the condyles and the bite point, the rotation")
    _add_params_options(p)
    _add_tooth_option(p, "bite point (default M1)")
    _add_solver_option(p)
    _add_table_output_options(p)
    p.set_defaults(func=cmd_equilibria)

    p = sub.add_parser("sweep", help="peaks at every tooth, tooth and both TMJs (Figs 2-4)")
    _add_params_options(p)
    _add_execution_options(p)
    _add_out_dir_option(p, "sweep.csv", "results/sweep", old=("--output",))
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("contributions",
                       help="muscle contributions by stepwise regression (Figs 5-6)")
    _add_params_options(p)
    _add_execution_options(p)
    _add_tooth_option(p, "bite point (default M1)")
    _add_out_dir_option(p, "contributions.csv and contribution_models.csv",
                        "results/contributions", old=("--output",))
    p.set_defaults(func=cmd_contributions)

    p = sub.add_parser("stiffness",
                       help="the stiffness demonstration: TMJ, food or both stiffnesses scaled "
                       "by the paper's factors (the discussion's table)")
    _add_params_options(p)
    _add_execution_options(p)
    _add_tooth_option(p, "bite point (default M1)")
    _add_out_dir_option(p, "stiffness.csv", "results/stiffness", old=("--output",))
    p.set_defaults(func=cmd_stiffness)

    sens = sub.add_parser("sensitivity", help="sensitivity analyses (one-at-a-time, global)")
    sens_sub = sens.add_subparsers(dest="method", required=True, metavar="METHOD")
    p = sens_sub.add_parser("oat", help="the paper's one-at-a-time design (Table 4)")
    _add_params_options(p)
    _add_execution_options(p)
    _add_tooth_option(p, "bite point (default M1)")
    p.add_argument("--parameters", default=None,
                   help="rows of the design: 'paper' (the paper's 11 Table 4 inputs), 'all' "
                   "(adds the muscle-strength rows beyond the paper's table) or a "
                   "comma-separated list of row names (default paper)")
    _add_ranges_option(p)
    p.add_argument("--allow-large", action="store_true", help=_ALLOW_LARGE)
    _add_out_dir_option(p, "table4.csv, peaks.csv, design.csv, raw.npz")
    p.set_defaults(func=cmd_sensitivity_oat)
    _register_global(sens_sub)
    _register_optimize(sub)

    from jawlab.book.notebook_rerun import add_notebook_command

    add_notebook_command(sub, _solver_names())
    return parser


def _one_line(text: object) -> str:
    """A message as one line (a library's multi-line message folded)."""
    return " ".join(str(text).split())


def _quiet_libraries() -> None:
    """Library warnings and log chatter are not the user's business; our own notes are
    printed, not warned.  ``JAWLAB_DEBUG=1`` leaves them on."""
    import logging
    import warnings

    warnings.simplefilter("ignore")
    for name in ("distributed", "numba", "tornado", "asyncio", "papermill", "traitlets"):
        logging.getLogger(name).setLevel(logging.CRITICAL)


def _named_paths(args: argparse.Namespace) -> list[tuple[str, str]]:
    """(option, path) of every path-like value on the command line."""
    named = []
    for dest, value in vars(args).items():
        if isinstance(value, str) and value and dest not in ("func", "command"):
            named.append((f"--{dest.replace('_', '-')}", value))
    return named


def _os_error(exc: OSError, args: argparse.Namespace) -> tuple[int, str]:
    """An OSError as (exit status, one line): 2 naming the option when a path the user
    gave explains it (a name too long, a missing folder, no permission there), else 1."""
    reason = exc.strerror or _one_line(exc)
    where = str(exc.filename) if exc.filename else ""
    if where and exc.errno in USER_PATH_ERRNOS:
        target = os.path.abspath(where)
        for option, value in _named_paths(args):
            given = os.path.abspath(value)
            if target == given or target.startswith(given.rstrip(os.sep) + os.sep):
                return 2, f"jawlab: error: {option} {value}: {reason}"
        if exc.errno == errno.ENAMETOOLONG:
            return 2, f"jawlab: error: {where}: {reason}; give a shorter path"
    hint = {errno.ENOSPC: "; free some space and run again",
            errno.EDQUOT: "; free some space and run again",
            errno.EMFILE: "; raise the open-file limit (ulimit -n) and run again",
            errno.ENOMEM: "; close other programs or run a smaller analysis"}
    return 1, (f"jawlab: failed: {where + ': ' if where else ''}{reason}"
               f"{hint.get(exc.errno, '')}")


def main(argv: Sequence[str] | None = None, *, handle_signals: bool = True) -> int:
    """The command line.  ``handle_signals``: install the Ctrl-C/SIGTERM handling of
    :mod:`jawlab.interrupts` for the call (the console script has done it already, before
    this module's imports) and restore the previous handlers after."""
    from jawlab import interrupts

    previous = None
    if handle_signals:
        previous = interrupts.install("jawlab", owned=False)
        interrupts.running()
    try:
        return _main(argv, interrupts)
    except KeyboardInterrupt:  # before the command ran (its imports, its arguments)
        return _interrupted(interrupts)
    finally:
        if previous is not None:
            interrupts.restore(previous)


def _interrupted(interrupts) -> int:
    """End the children, print the one line, and give the interrupt's status."""
    interrupts.kill_descendants()  # workers, kernels, the resource tracker
    interrupts.say_interrupted()
    return 130


def _main(argv: Sequence[str] | None, interrupts) -> int:
    debug = bool(os.environ.get(DEBUG_ENV))
    if not debug:
        _quiet_libraries()
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or a usage error already reported
        return int(exc.code or 0)
    interrupts.running()  # from here a signal unwinds the command (outputs unlocked)
    try:
        try:
            args.func(args)
        except Exception:
            # An error once a signal has arrived comes of the unwinding it began (a cleanup
            # failing on a half-done step): the command was interrupted, not broken.
            if interrupts.interrupted():
                raise KeyboardInterrupt from None
            raise
    except (ParameterError, UsageError) as exc:
        print(f"jawlab: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except (NotSettledError, ExecutionError) as exc:
        print(f"jawlab: failed: {_one_line(exc)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return _interrupted(interrupts)
    except BrokenPipeError:  # e.g. `jawlab peaks | head`: the reader has gone
        try:
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - nothing more is written
        except OSError:
            pass
        return 0
    except OSError as exc:  # the file system, the network: one line (not "internal error")
        if debug:
            raise
        code, line = _os_error(exc, args)
        print(line, file=sys.stderr)
        return code
    except Exception as exc:  # a bug: one line, not a traceback (JAWLAB_DEBUG=1 shows it)
        if debug:
            raise
        print(f"jawlab: internal error: {type(exc).__name__}: {_one_line(exc)} (please report "
              f"it; rerun with {DEBUG_ENV}=1 for the traceback)", file=sys.stderr)
        return 1
    finally:
        while _CLAIMED:  # unlock the output folders (and remove any left empty)
            _CLAIMED.pop().release()
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
