"""The numbers and verdict words of the validation page (``notebooks/validation.ipynb``):
the solvers against each other and the first-molar force, and the compiled kernel
against MuJoCo.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from jawlab.book import tables as report
from jawlab.book.pages import plain_number, sci_text
from jawlab.model.names import LOCATION_SHORT, in_sentence, side_label
from jawlab.model.patterns import ACTUATORS


def validation_numbers(*, largest_force, max_diff, is_paper, comparison, summary
                       ) -> dict[str, Any]:
    """The validation page's verdicts on the solver comparison and the first-molar force.

    ``largest_force``: the largest force magnitude over all cases (N); ``max_diff``: the
    largest solver difference (N); ``comparison``: :func:`jawlab.book.tables.m1_occlusal_comparison`.
    """

    out: dict[str, Any] = {}
    # The tables show forces to 0.1 N: a difference under half of that cannot show.
    out["diff_visibility"] = (
        "far below anything a figure or table could show" if max_diff < 0.005 else
        "below what the tables show (0.1 N)" if max_diff < 0.05 else
        "large enough to show in the tables")
    out["params_at"] = "at the paper's parameters" if is_paper else "with this build's parameters"
    m1 = report.summarise_m1(comparison)
    ours = m1["ratio_experiment"] * m1["experiment"]

    def side(value: float, lo: float, hi: float) -> str:
        return "above" if value > hi else "below" if value < lo else "within the range of"

    ours_exp, ours_oth = (side(ours, m1["experiment"], m1["experiment"]),
                          side(ours, m1["others_min"], m1["others_max"]))
    paper_exp, paper_oth = (side(m1["paper"], m1["experiment"], m1["experiment"]),
                            side(m1["paper"], m1["others_min"], m1["others_max"]))
    out["m1_like"] = ("Like" if (ours_exp, ours_oth) == (paper_exp, paper_oth) else "Unlike")
    out["m1_exp_side"] = ours_exp
    out["m1_others_side"] = ours_oth
    out["largest_force_tooth"] = str(summary.loc[summary.largest_force_N.idxmax(), "tooth"])
    return out



def kernel_validation_numbers(*, agreement, n_sets, seed, n_inputs, tolerance, seconds
                              ) -> dict[str, Any]:
    """Every number and phrase the validation page's section on the compiled kernel
    cites, by glue name (``kv_...``): ``agreement`` is
    :func:`jawlab.experiments.validation.kernel_agreement`'s table (one row per reference
    solver, parameter set, tooth and pattern), ``n_sets``/``seed`` its sample,
    ``n_inputs`` the inputs varied, ``tolerance`` the kernel's stated agreement (N) and
    ``seconds`` what the section took to compute."""

    out: dict[str, Any] = {}
    out["kv_sets"] = n_sets
    out["kv_seed"] = seed
    out["kv_inputs"] = n_inputs
    out["kv_teeth"] = agreement.tooth.nunique()
    out["kv_tolerance"] = plain_number(tolerance)
    out["kv_seconds"] = float(seconds)
    static = agreement[agreement.reference == "static"]  # "the largest force static finds"
    out["kv_largest_force"] = float((static if len(static) else agreement).largest_force_N.max())
    out["kv_equilibria"] = len(agreement)
    for ref, rows in agreement.groupby("reference", sort=False):
        worst = rows.loc[rows.max_abs_diff_N.idxmax()]
        out[f"kv_{ref}_sets"] = rows.set.nunique()
        out[f"kv_{ref}_cases"] = len(rows)
        out[f"kv_{ref}_max"] = sci_text(worst.max_abs_diff_N)
        out[f"kv_{ref}_median"] = sci_text(rows.max_abs_diff_N.median())
        out[f"kv_{ref}_p95"] = sci_text(rows.max_abs_diff_N.quantile(0.95))
        out[f"kv_{ref}_above"] = int((rows.max_abs_diff_N > tolerance).sum())
        out[f"kv_{ref}_margin"] = sci_text(tolerance / worst.max_abs_diff_N, 1)
        out[f"kv_{ref}_relative"] = sci_text(worst.max_abs_diff_N / rows.largest_force_N.max(), 1)
        out[f"kv_{ref}_tooth"] = worst.tooth
        out[f"kv_{ref}_set"] = int(worst.set)
        out[f"kv_{ref}_pattern"] = int(worst.pattern)
        active = [a for k, a in enumerate(ACTUATORS) if (int(worst.pattern) >> k) & 1]
        out[f"kv_{ref}_muscles"] = (", ".join(in_sentence(side_label(a)) for a in active)
                                    or "no muscle")
        out[f"kv_{ref}_location"] = in_sentence(LOCATION_SHORT[worst.worst_location])
        out[f"kv_{ref}_force"] = float(worst.largest_force_N)
        out[f"kv_{ref}_verdict"] = (
            "no case exceeds it" if out[f"kv_{ref}_above"] == 0 else
            f"{out[f'kv_{ref}_above']:,} of the {len(rows):,} cases exceed it")
        out[f"kv_{ref}_worst_N"] = float(worst.max_abs_diff_N)
    out["kv_same_sentence"] = (
        "Over these parameter sets the kernel and MuJoCo static find the same equilibria."
        if out.get("kv_static_above", 1) == 0 else
        "Over these parameter sets the kernel and MuJoCo static do not always agree within "
        "that tolerance.")
    closer = out.get("kv_static_worst_N", np.inf) * 10 < out.get("kv_dynamic_worst_N", 0.0)
    out["kv_closer_clause"] = ("Since the kernel and MuJoCo static agree so much more closely, "
                               "this is in effect" if closer else
                               "The kernel and MuJoCo static agree hardly more closely, so "
                               "this is at least partly")
    return out
