"""Tables of the global chapter's section "At every tooth": the Sobol' analysis again at
each tooth, N chosen per tooth by the chapters' rule
(:func:`jawlab.experiments.global_sensitivity.sobol_by_rule_teeth`), shaped for the heat
maps, the page's table and its CSV downloads.
"""

from __future__ import annotations

from collections.abc import Sequence

import pandas as pd

from jawlab.book.global_tables import labelled
from jawlab.book.sensitivity_inputs import input_label
from jawlab.model.directions import HEADLINE, ST_CONF_LIMIT


def teeth_inputs(indices: pd.DataFrame, threshold: float = ST_CONF_LIMIT,
                 value: str = "ST") -> list[str]:
    """The inputs (problem order) whose index reaches ``threshold`` for some output at
    some tooth of a per-tooth table (``tooth`` column, as
    :func:`jawlab.experiments.global_sensitivity.sobol_by_rule_teeth` returns)."""
    names = list(dict.fromkeys(indices.parameter))
    reach = set(indices.parameter[indices[value] >= threshold])
    return [p for p in names if p in reach]


def teeth_matrix(indices: pd.DataFrame, output: tuple[str, str], teeth: Sequence[str],
                 inputs: Sequence[str], value: str = "ST") -> pd.DataFrame:
    """An index of one output as a matrix: a row per input of ``inputs``, a column per
    tooth of ``teeth`` (in that order), for the input x tooth heat map."""
    loc, d = output
    one = indices[(indices.location == loc) & (indices.direction == d)]
    wide = one.pivot_table(index="parameter", columns="tooth", values=value, sort=False)
    return wide.loc[list(inputs), list(teeth)]


def teeth_leaders(indices: pd.DataFrame, teeth: Sequence[str],
                  outputs: Sequence[tuple[str, str]] = HEADLINE) -> pd.DataFrame:
    """Per tooth (in ``teeth`` order) and output: the input of largest ST and its ST, the
    runner-up, and whether the two are apart by more than the larger of their 95 %
    half-widths (``clear``; if not, which of them leads is within sampling error)."""
    rows = []
    for t in teeth:
        at = indices[indices.tooth == t]
        for loc, d in outputs:
            grp = at[(at.location == loc) & (at.direction == d)].sort_values(
                "ST", ascending=False, kind="stable")
            top, second = grp.iloc[0], grp.iloc[1]
            rows.append({"tooth": t, "location": loc, "direction": d,
                         "parameter": str(top.parameter), "input": input_label(top.parameter),
                         "ST": float(top.ST), "second": str(second.parameter),
                         "second_ST": float(second.ST),
                         "clear": bool(top.ST - second.ST > max(top.ST_conf, second.ST_conf))})
    return pd.DataFrame(rows)


def teeth_table(runs: dict[str, tuple[pd.DataFrame, pd.DataFrame]],
                outputs: Sequence[tuple[str, str]] = HEADLINE) -> pd.DataFrame:
    """One row per input set and tooth: the N the rule chose, whether it was met, the
    worst headline ST half-width, and per output the input of largest ST and its ST.
    ``runs``: input-set label -> (per-tooth summary, per-tooth indices) as
    :func:`jawlab.experiments.global_sensitivity.sobol_by_rule_teeth` returns them."""
    rows = []
    for label, (teeth, indices) in runs.items():
        lead = teeth_leaders(indices, list(teeth.tooth), outputs).set_index(["tooth",
                                                                             "direction"])
        for r in teeth.itertuples():
            row = {"inputs": label, "tooth": r.tooth, "n": int(r.n),
                   "converged": bool(r.converged), "worst_ST_conf": float(r.worst_ST_conf)}
            for _, d in outputs:
                top = lead.loc[(r.tooth, d)]
                row[f"top_{d}"] = top.input
                row[f"top_{d}_ST"] = float(top.ST)
            rows.append(row)
    return pd.DataFrame(rows)


def teeth_rank_agreement(indices: pd.DataFrame, reference: str,
                         outputs: Sequence[tuple[str, str]] = HEADLINE) -> pd.DataFrame:
    """Per tooth and output: Spearman's rank correlation, over the inputs, between the
    tooth's ST and those at the ``reference`` tooth (does its ranking hold there?)."""
    from scipy.stats import spearmanr

    rows = []
    for loc, d in outputs:
        one = indices[(indices.location == loc) & (indices.direction == d)]
        wide = one.pivot_table(index="parameter", columns="tooth", values="ST", sort=False)
        for t in dict.fromkeys(one.tooth):
            rho = (1.0 if t == reference else
                   float(spearmanr(wide[reference], wide[t]).statistic))
            rows.append({"tooth": t, "location": loc, "direction": d, "rho": rho})
    return pd.DataFrame(rows)



def teeth_indices(runs: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Per-tooth index tables of several input sets as one, for download: an ``inputs``
    column (the set's label), then the tooth, readable names and the indices."""
    frames = [labelled(ind).assign(inputs=label) for label, ind in runs.items()]
    t = pd.concat(frames, ignore_index=True)
    return t[["inputs", "tooth", "location", "direction", "output", "parameter", "input", "S1",
              "S1_conf", "ST", "ST_conf"]]


def teeth_display(table: pd.DataFrame, outputs: Sequence[tuple[str, str]] = HEADLINE
                  ) -> pd.DataFrame:
    """:func:`teeth_table` as the page shows it: the input set named on its first row,
    whether the rule was met as yes/no, and each leading input with its ST."""
    first = ~table.inputs.duplicated()
    shown = table.assign(inputs=table.inputs.where(first, ""),
                         converged=table.converged.map({True: "yes", False: "no"}))
    for _, d in outputs:
        shown[f"top_{d}"] = [f"{name} ({st:.2f})" for name, st
                             in zip(table[f"top_{d}"], table[f"top_{d}_ST"], strict=True)]
    return shown[["inputs", "tooth", "n", "converged", "worst_ST_conf",
                  *[f"top_{d}" for _, d in outputs]]]
