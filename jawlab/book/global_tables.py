"""Tables of the global chapter (``notebooks/global.ipynb``: Morris and Sobol' over all the
uncertain inputs at once), shaped from :mod:`jawlab.experiments.global_sensitivity`'s results.

The inputs are the tidy index tables and output samples that module returns (and, for the
comparison with one at a time, the Table 4 comparison of
:func:`jawlab.paper.compare.table4_comparison`); the outputs are :class:`pandas.DataFrame`
or plain Python values, so that the same values feed a figure, a downloadable CSV and the
glued prose (:mod:`jawlab.book.chapters.global_sensitivity`).  The section "At every
tooth" has its own tables (:mod:`jawlab.book.teeth_tables`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from jawlab.book.sensitivity_inputs import input_group, input_label, strength_inputs
from jawlab.model.directions import HEADLINE, LOCATIONS, ST_CONF_LIMIT
from jawlab.model.inputs import Factor
from jawlab.model.names import (
    AXIS_NAMES,
    STIFFNESS_LABELS,
    TABLE4_DIRECTIONS,
    output_label,
    parameter_label,
)
from jawlab.model.params import JawParams

#: Percentiles bounding the "middle" of a sampled distribution (its central 90 %).
PERCENTILES = (5, 95)
#: An input is "influential" for an output where its total index ST reaches this (the
#: values Fig. G3 writes in).
ST_INFLUENTIAL = 0.05
#: An input whose Morris mu* stays below this share of the largest mu* of the same output
#: is "negligible" for it (and its sigma/mu* is left out of the median the page quotes).
MU_STAR_NEGLIGIBLE = 0.05


def _sort_outputs(frame: pd.DataFrame) -> pd.DataFrame:
    """``frame``'s rows in the book's order of outputs: location, then Table 4 direction."""
    key = {o: i for i, o in enumerate((loc, d) for loc in LOCATIONS for d in TABLE4_DIRECTIONS)}
    order = [key[(a, b)] for a, b in zip(frame.location, frame.direction, strict=True)]
    return frame.assign(_o=order).sort_values("_o").drop(columns="_o").reset_index(drop=True)


# ------------------------------------------------------------------ global: inputs
def global_inputs(params: JawParams, factors: Sequence[Factor], *, compact: bool = False
                  ) -> pd.DataFrame:
    """The inputs of a global analysis (:mod:`jawlab.model.inputs`), readable: the landmark,
    spring or muscle, the axis, the best estimate, the sampled range and its distribution.

    ``compact``: for a page, the landmark's name on its first row only and the axis as a
    single letter."""
    rows = []
    for f in factors:
        lo, hi = (f.value(b) for b in f.bounds)
        if f.how == "offset":
            axis = "xyz"[f.component]
            centre = float(params.vector_cm(f.key)[f.component])
            rows.append({"input": f.name, "parameter": parameter_label(f.group),
                         "axis": axis if compact else AXIS_NAMES[axis],
                         "best_estimate": centre, "lower": centre + lo, "upper": centre + hi,
                         "unit": "cm", "distribution": f.distribution})
        elif f.how == "scale":
            rows.append({"input": f.name, "parameter": f"{f.label} (× Table 1 force)",
                         "axis": "", "best_estimate": 1.0, "lower": lo, "upper": hi,
                         "unit": "factor", "distribution": f.distribution})
        else:
            rows.append({"input": f.name, "parameter": STIFFNESS_LABELS.get(f.group, f.label),
                         "axis": "", "best_estimate": float(params.get(f.key)), "lower": lo,
                         "upper": hi, "unit": f.unit, "distribution": f.distribution})
    out = pd.DataFrame(rows)
    if compact:
        out.loc[out.parameter.duplicated(), "parameter"] = ""
    return out


# ------------------------------------------------------------------ global: indices
def labelled(table: pd.DataFrame) -> pd.DataFrame:
    """``table`` with readable ``input`` and ``output`` columns added."""
    return table.assign(
        input=table.parameter.map(input_label),
        output=[output_label(a, b) for a, b in zip(table.location, table.direction, strict=True)])


def sobol_table(indices: pd.DataFrame) -> pd.DataFrame:
    """Sobol' indices with readable input and output names and the interaction part
    ``ST - S1`` of each input."""
    t = labelled(indices)
    return t.assign(interaction=t.ST - t.S1)[
        ["location", "direction", "output", "parameter", "input", "S1", "S1_conf", "ST",
         "ST_conf", "interaction"]]


def top_inputs(indices: pd.DataFrame, location: str, direction: str, k: int = 10,
               by: str = "ST") -> pd.DataFrame:
    """The ``k`` inputs with the largest ``by`` (``ST``, ``S1`` or ``mu_star``) for one output."""
    sub = indices[(indices.location == location) & (indices.direction == direction)]
    return labelled(sub.sort_values(by, ascending=False).head(k)).reset_index(drop=True)


def index_matrix(indices: pd.DataFrame, value: str = "ST",
                 outputs: Sequence[tuple[str, str]] | None = None) -> pd.DataFrame:
    """An index as a matrix: a row per input (problem order), a column per output
    (location, direction), for a heat map."""
    wide = indices.pivot_table(index="parameter", columns=["location", "direction"],
                               values=value, sort=False)
    names = list(dict.fromkeys(indices.parameter))
    if outputs is None:
        outputs = [(loc, d) for loc in LOCATIONS for d in TABLE4_DIRECTIONS]
    return wide.loc[names, [o for o in outputs if o in wide.columns]]


def output_summary(indices: pd.DataFrame, k: int = 3) -> pd.DataFrame:
    """Per output: the sum of the first-order indices, the share of variance left to
    interactions (1 - sum S1), the input with the largest ``ST - S1``, the largest
    ST confidence half-width, and the ``k`` inputs of largest ST."""
    rows = []
    for (loc, d), grp in indices.groupby(["location", "direction"], sort=False):
        grp = grp.assign(interaction=grp.ST - grp.S1).sort_values("ST", ascending=False)
        inter = grp.loc[grp.interaction.idxmax()]
        rows.append({
            "location": loc, "direction": d, "output": output_label(loc, d),
            "sum_S1": float(grp.S1.sum()), "interactions": float(1.0 - grp.S1.sum()),
            "max_interaction_input": input_label(inter.parameter),
            "max_interaction": float(inter.interaction),
            "max_ST_conf": float(grp.ST_conf.max()),
            "top_inputs": ", ".join(input_label(p) for p in grp.parameter.head(k)),
            **{f"top{i + 1}": input_label(p) for i, p in enumerate(grp.parameter.head(k))},
            **{f"top{i + 1}_ST": float(v) for i, v in enumerate(grp.ST.head(k))},
        })
    out = pd.DataFrame(rows)
    return _sort_outputs(out)


def strength_effect(paper: pd.DataFrame, with_strength: pd.DataFrame, spread_paper: pd.DataFrame,
                    spread_strength: pd.DataFrame, k: int = 3) -> pd.DataFrame:
    """What uncertain muscle strength changes, per output: the ``k`` inputs of largest ST
    over the paper's inputs and over all of them (muscle strength too), the muscle-strength
    input of largest ST, its ST and rank, the summed ST of the strength inputs, whether the
    first input changes, and the coefficient of variation of the peak force without and
    with muscle strength (``spread_*``: :func:`output_spread` of the two samples)."""
    strength = strength_inputs()
    rows = []
    for (loc, d), grp in with_strength.groupby(["location", "direction"], sort=False):
        grp = grp.sort_values("ST", ascending=False).reset_index(drop=True)
        base = paper[(paper.location == loc) & (paper.direction == d)].sort_values(
            "ST", ascending=False)
        is_strength = grp.parameter.isin(strength)
        top_s = grp[is_strength].iloc[0]
        cv0 = spread_paper[(spread_paper.location == loc) & (spread_paper.direction == d)].cv
        cv1 = spread_strength[(spread_strength.location == loc)
                              & (spread_strength.direction == d)].cv
        rows.append({
            "location": loc, "direction": d, "output": output_label(loc, d),
            "top_paper": ", ".join(input_label(p) for p in base.parameter.head(k)),
            "top_all": ", ".join(input_label(p) for p in grp.parameter.head(k)),
            "first_paper": input_label(base.parameter.iloc[0]),
            "first_all": input_label(grp.parameter.iloc[0]),
            "first_changes": bool(base.parameter.iloc[0] != grp.parameter.iloc[0]),
            "strength_input": input_label(top_s.parameter),
            "strength_ST": float(top_s.ST),
            "strength_rank": int(grp.index[grp.parameter == top_s.parameter][0]) + 1,
            "strength_sum_ST": float(grp[is_strength].ST.sum()),
            "cv_paper": float(cv0.iloc[0]), "cv_all": float(cv1.iloc[0]),
        })
    return _sort_outputs(pd.DataFrame(rows))


def _sort_outputs(frame: pd.DataFrame) -> pd.DataFrame:
    key = {o: i for i, o in enumerate((loc, d) for loc in LOCATIONS for d in TABLE4_DIRECTIONS)}
    order = [key[(a, b)] for a, b in zip(frame.location, frame.direction, strict=True)]
    return frame.assign(_o=order).sort_values("_o").drop(columns="_o").reset_index(drop=True)


def rank_of(indices: pd.DataFrame, location: str, direction: str, parameter: str,
            by: str = "ST") -> int:
    """1-based rank of ``parameter`` among the inputs for one output (1: largest ``by``)."""
    sub = indices[(indices.location == location) & (indices.direction == direction)]
    ordered = sub.sort_values(by, ascending=False).parameter.tolist()
    return ordered.index(parameter) + 1


def outputs_in_top(indices: pd.DataFrame, parameter: str, k: int = 3, by: str = "ST") -> int:
    """For how many outputs ``parameter`` is among the ``k`` inputs of largest ``by``."""
    return sum(rank_of(indices, loc, d, parameter, by) <= k
               for loc, d in indices[["location", "direction"]].drop_duplicates().itertuples(
                   index=False))


def group_indices(indices: pd.DataFrame, value: str = "ST") -> pd.DataFrame:
    """Per output and Table 4 parameter: the largest ``value`` over its x/y/z components
    (a stiffness is its own single component) and the component it belongs to."""
    t = indices.assign(group=indices.parameter.map(input_group))
    idx = t.groupby(["location", "direction", "group"], sort=False)[value].idxmax()
    top = t.loc[idx.to_numpy()]
    return top.rename(columns={value: f"max_{value}", "parameter": "component"})[
        ["location", "direction", "group", f"max_{value}", "component"]].reset_index(drop=True)


def negligible_inputs(morris: pd.DataFrame, outputs: Sequence[tuple[str, str]],
                      fraction: float = MU_STAR_NEGLIGIBLE) -> list[str]:
    """Inputs whose Morris mu* stays below ``fraction`` of the largest mu* of the same
    output, for every one of ``outputs`` (problem order)."""
    keep = None
    for loc, d in outputs:
        sub = morris[(morris.location == loc) & (morris.direction == d)]
        small = set(sub.parameter[sub.mu_star < fraction * sub.mu_star.max()])
        keep = small if keep is None else keep & small
    return [p for p in dict.fromkeys(morris.parameter) if p in (keep or set())]


def s2_table(s2: pd.DataFrame) -> pd.DataFrame:
    """Second-order indices with readable names of both inputs and of the output."""
    return s2.assign(
        input_1=s2.parameter_1.map(input_label), input_2=s2.parameter_2.map(input_label),
        output=[output_label(a, b) for a, b in zip(s2.location, s2.direction, strict=True)])


def sigma_over_mu_star(morris: pd.DataFrame, outputs: Sequence[tuple[str, str]],
                       fraction: float = MU_STAR_NEGLIGIBLE) -> pd.Series:
    """Morris sigma / mu* of every input that is not negligible (mu* at least ``fraction``
    of the output's largest), over ``outputs``."""
    parts = []
    for loc, d in outputs:
        sub = morris[(morris.location == loc) & (morris.direction == d)]
        sub = sub[sub.mu_star >= fraction * sub.mu_star.max()]
        parts.append(sub.sigma / sub.mu_star)
    return pd.concat(parts, ignore_index=True)


def design_rows(num_vars: int, *, morris_r: int, sobol_n: Sequence[int],
                second_order_n: Sequence[int] = ()) -> int:
    """Parameter sets of SALib's designs: Morris r (D + 1), Sobol' N (D + 2) without and
    N (2D + 2) with second-order indices, summed."""
    return (morris_r * (num_vars + 1) + sum(n * (num_vars + 2) for n in sobol_n)
            + sum(n * (2 * num_vars + 2) for n in second_order_n))


def significant_pairs(s2: pd.DataFrame) -> pd.DataFrame:
    """Second-order indices whose 95 % interval excludes zero on either side
    (``|S2| > S2_conf``: a negative estimate is an artefact of the estimator, but one whose
    interval is wholly below zero is as far from "no interaction" as one wholly above),
    largest |S2| first."""
    sig = s2[(s2.S2 - s2.S2_conf > 0) | (s2.S2 + s2.S2_conf < 0)]
    return sig.iloc[np.argsort(-sig.S2.abs().to_numpy(), kind="stable")].reset_index(drop=True)


def s2_inputs(indices: pd.DataFrame, significant: pd.DataFrame, k: int = 4,
              outputs: Sequence[tuple[str, str]] = HEADLINE, limit: int | None = None
              ) -> list[str]:
    """The inputs a second-order figure draws: the ``k`` largest-ST inputs of each of
    ``outputs`` and both inputs of every significant pair of those outputs (problem
    order), so that every significant pair is on the figure.

    ``limit``: at most this many inputs, for a figure that must stay legible: both inputs
    of the significant pairs in order of |S2| (``significant`` comes largest first) while
    they fit, then the largest-ST inputs; the pairs left out are in the page's CSV."""
    pairs = [(r.parameter_1, r.parameter_2) for r in significant.itertuples(index=False)
             if (r.location, r.direction) in set(outputs)]
    top = headline_inputs(indices, k, outputs)
    if limit is None:
        chosen = set(top).union(*pairs) if pairs else set(top)
    else:
        chosen: set[str] = set()
        for pair in pairs:
            if len(chosen | set(pair)) <= limit:
                chosen |= set(pair)
        by_st = indices[indices.parameter.isin(top)].groupby("parameter").ST.max()
        for p in by_st.sort_values(ascending=False, kind="stable").index:
            if len(chosen) < limit:
                chosen.add(p)
    return [p for p in dict.fromkeys(indices.parameter) if p in chosen]


def s2_matrix(s2: pd.DataFrame, location: str, direction: str,
              inputs: Sequence[str]) -> pd.DataFrame:
    """S2 of one output among ``inputs`` as a symmetric matrix (NaN on the diagonal)."""
    sub = s2[(s2.location == location) & (s2.direction == direction)]
    m = pd.DataFrame(np.nan, index=list(inputs), columns=list(inputs))
    for r in sub.itertuples(index=False):
        if r.parameter_1 in m.index and r.parameter_2 in m.index:
            m.loc[r.parameter_1, r.parameter_2] = r.S2
            m.loc[r.parameter_2, r.parameter_1] = r.S2
    return m


def headline_inputs(indices: pd.DataFrame, k: int = 4,
                    outputs: Sequence[tuple[str, str]] = HEADLINE) -> list[str]:
    """The union of the ``k`` largest-ST inputs of each of ``outputs`` (problem order)."""
    chosen = set()
    for loc, d in outputs:
        chosen.update(top_inputs(indices, loc, d, k).parameter)
    return [p for p in dict.fromkeys(indices.parameter) if p in chosen]


# ------------------------------------------------------------------ global: outputs
def output_spread(Y: np.ndarray, best: pd.DataFrame,
                  outputs: Sequence[tuple[str, str]]) -> pd.DataFrame:
    """How much each peak force varies over a sample of the inputs: mean, standard
    deviation, coefficient of variation, 5th-95th percentiles and the extremes (N),
    beside the best-estimate peak (``best``: location, direction, force_N)."""
    Y = np.asarray(Y, dtype=float)
    b = best.set_index(["location", "direction"]).force_N
    rows = []
    for j, (loc, d) in enumerate(outputs):
        y = Y[:, j]
        rows.append({
            "location": loc, "direction": d, "output": output_label(loc, d),
            "best_N": float(b[(loc, d)]), "mean_N": float(y.mean()), "sd_N": float(y.std(ddof=1)),
            "cv": float(y.std(ddof=1) / y.mean()), "p5_N": float(np.percentile(y, PERCENTILES[0])),
            "p95_N": float(np.percentile(y, PERCENTILES[1])), "min_N": float(y.min()),
            "max_N": float(y.max()),
            "p5_95_over_best": float((np.percentile(y, PERCENTILES[1])
                                      - np.percentile(y, PERCENTILES[0])) / b[(loc, d)]),
        })
    return _sort_outputs(pd.DataFrame(rows))


def oat_envelope(peak_rows: pd.DataFrame) -> pd.DataFrame:
    """The whole range of each peak over a one-at-a-time design: its smallest and largest
    value over every parameter set (``peak_rows``: :meth:`OATResult.peak_rows`)."""
    env = peak_rows.groupby(["location", "direction"], sort=False).force_N.agg(["min", "max"])
    return env.rename(columns={"min": "min_N", "max": "max_N"}).reset_index()


def best_peaks(table4: pd.DataFrame) -> pd.DataFrame:
    """The best-estimate peaks (location, direction, force_N) from an OAT Table 4."""
    t = table4.drop_duplicates(["location", "direction"])
    return t[["location", "direction"]].assign(force_N=t.best_N.to_numpy()).reset_index(drop=True)


def envelope_comparison(spread: pd.DataFrame, envelope: pd.DataFrame) -> pd.DataFrame:
    """Per output: the widest one-at-a-time range (``envelope``, :func:`oat_envelope`)
    beside the spread over the global sample (``spread``, :func:`output_spread`), all
    in N, with the ratios of the global 5-95 % range and of the global full range to
    the one-at-a-time range."""
    m = spread.merge(envelope.rename(columns={"min_N": "oat_min_N", "max_N": "oat_max_N"}),
                     on=["location", "direction"])
    m["oat_range_N"] = m.oat_max_N - m.oat_min_N
    m["global_p5_95_N"] = m.p95_N - m.p5_N
    m["global_range_N"] = m.max_N - m.min_N
    m["p5_95_over_oat"] = m.global_p5_95_N / m.oat_range_N
    m["range_over_oat"] = m.global_range_N / m.oat_range_N
    return m[["location", "direction", "output", "best_N", "oat_min_N", "oat_max_N",
              "oat_range_N", "p5_N", "p95_N", "global_p5_95_N", "min_N", "max_N",
              "global_range_N", "p5_95_over_oat", "range_over_oat"]]


# ------------------------------------------------------------------ convergence
def convergence_table(conv: pd.DataFrame) -> pd.DataFrame:
    """:func:`jawlab.experiments.global_sensitivity.convergence` widened: a row per output, the
    largest S1 and ST half-widths at each N, and the largest change of ST between them."""
    ns = sorted(conv.n.unique())
    if len(ns) != 2:
        raise ValueError(f"expected two sample sizes, got {ns}")
    small, large = ns
    a = conv[conv.n == small].set_index(["location", "direction"])
    b = conv[conv.n == large].set_index(["location", "direction"])
    out = pd.DataFrame({
        "max_S1_conf_small": a.max_S1_conf, "max_ST_conf_small": a.max_ST_conf,
        "max_S1_conf_large": b.max_S1_conf, "max_ST_conf_large": b.max_ST_conf,
        "max_ST_change": b.max_ST_change_to_2N, "headline": b.headline,
    }).reset_index()
    out.insert(2, "output", [output_label(x, y) for x, y in zip(out.location, out.direction,
                                                                strict=True)])
    out["n_small"], out["n_large"] = small, large
    return _sort_outputs(out)


def convergence_check(table: pd.DataFrame, limit: float = ST_CONF_LIMIT) -> dict[str, Any]:
    """Does the larger N of a :func:`convergence_table` meet the rule (ST half-width
    <= ``limit`` for every headline output)?  With the worst headline output and the
    halving of the half-widths from the smaller N."""
    head = table[table.headline]
    worst = head.loc[head.max_ST_conf_large.idxmax()]
    return {
        "n_small": int(table.n_small.iloc[0]), "n_large": int(table.n_large.iloc[0]),
        "holds": bool((head.max_ST_conf_large <= limit).all()),
        "holds_small": bool((head.max_ST_conf_small <= limit).all()),
        "worst_output": str(worst.output), "worst_conf": float(worst.max_ST_conf_large),
        "worst_conf_small": float(head.max_ST_conf_small.max()),
        "all_outputs_max_conf": float(table.max_ST_conf_large.max()),
        "all_outputs_worst": str(table.loc[table.max_ST_conf_large.idxmax()].output),
        "max_ST_change": float(head.max_ST_change.max()),
        "shrink_ratio": float((table.max_ST_conf_large / table.max_ST_conf_small).median()),
        "limit": limit,
    }


# ------------------------------------------------------------------ OAT against global
def oat_vs_global(oat_comparison: pd.DataFrame, indices: pd.DataFrame) -> pd.DataFrame:
    """Per output and Table 4 parameter: the one-at-a-time percentage (jawlab's and, where
    published, the paper's) beside the global total index (largest ST over the
    parameter's x/y/z components), with the ranks of each among the 11 parameters."""
    oat = oat_comparison[oat_comparison.parameter != "best_estimate"][
        ["parameter", "location", "direction", "percent", "published_percent"]]
    glob = group_indices(indices, "ST").rename(columns={"group": "parameter"})
    out = oat.merge(glob, on=["parameter", "location", "direction"], how="inner")
    grp = out.groupby(["location", "direction"], sort=False)
    out["rank_oat"] = grp.percent.rank(ascending=False, method="min")
    out["rank_published"] = grp.published_percent.rank(ascending=False, method="min")
    out["rank_global"] = grp.max_ST.rank(ascending=False, method="min")
    out["label"] = out.parameter.map(parameter_label)
    return out


def ranking_agreement(table: pd.DataFrame, exclude: Sequence[str] = ()) -> pd.DataFrame:
    """Per output of an :func:`oat_vs_global` table: Spearman's rank correlation between
    the global ST and jawlab's OAT percentage (and the paper's, where published), and the
    parameter each method ranks first; ``exclude``: Table 4 parameters left out."""
    from scipy.stats import spearmanr

    rows = []
    table = table[~table.parameter.isin(list(exclude))]
    for (loc, d), grp in table.groupby(["location", "direction"], sort=False):
        rho = float(spearmanr(grp.percent, grp.max_ST).statistic)
        pub = grp.published_percent
        rho_pub = (float(spearmanr(pub, grp.max_ST).statistic) if pub.notna().all()
                   and pub.nunique() > 1 else np.nan)
        rows.append({
            "location": loc, "direction": d, "output": output_label(loc, d),
            "rho_oat": rho, "rho_published": rho_pub,
            "top_oat": parameter_label(grp.loc[grp.percent.idxmax()].parameter),
            "top_global": parameter_label(grp.loc[grp.max_ST.idxmax()].parameter),
            "same_top": bool(grp.percent.idxmax() == grp.max_ST.idxmax()),
        })
    return _sort_outputs(pd.DataFrame(rows))
