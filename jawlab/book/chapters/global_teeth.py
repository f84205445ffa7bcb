"""The numbers and verdict words of the global chapter's section "At every tooth": the
Sobol' analysis at each tooth, N chosen per tooth by the chapters' rule, against the
analysis at the chapter's tooth (tables: :mod:`jawlab.book.teeth_tables`).
"""

from __future__ import annotations

from typing import Any

from jawlab.book import teeth_tables as tt
from jawlab.book.chapters.global_sensitivity import RHO_SIMILAR
from jawlab.book.prose import and_list, teeth_phrase, tooth_runs
from jawlab.book.sensitivity_inputs import STIFFNESSES, strength_inputs
from jawlab.model.directions import HEADLINE
from jawlab.model.names import DIRECTION_ADJECTIVES, in_sentence


def teeth_numbers(*, paper, with_strength, reference, sobol_n, n_start, n_max, seconds,
                  shown_paper, shown_all) -> dict[str, Any]:
    """Every number and phrase of the global chapter's "At every tooth" section.

    ``paper``/``with_strength``: the rule's per-tooth results for the paper's inputs and
    for all inputs (objects with the ``teeth`` and ``indices`` tables of
    :func:`jawlab.experiments.global_sensitivity.sobol_by_rule_teeth`); ``reference``: the
    chapter's tooth and ``sobol_n`` its fixed N; ``n_start``/``n_max``: the rule's first
    and largest N; ``seconds``: what the section took; ``shown_*``: the inputs drawn in
    each heat map.
    """
    out: dict[str, Any] = {}
    teeth = list(paper.teeth.tooth)
    out["teeth_count"] = len(teeth)
    out["teeth_n_start"] = n_start
    out["teeth_n_max"] = n_max
    out["teeth_seconds"] = float(seconds)
    out["teeth_rows"] = int(paper.teeth.rows_solved.sum() + with_strength.teeth.rows_solved.sum())
    out["teeth_reference"] = reference
    out["teeth_shown_paper"] = shown_paper
    out["teeth_shown_all"] = shown_all
    for key, rule in (("paper", paper), ("all", with_strength)):
        out.update(_input_set_numbers(f"teeth_{key}", rule, teeth, reference,
                                      with_strength=key == "all"))
    n_ref = out["teeth_paper_n_reference"]
    out["teeth_reference_clause"] = (
        f"the N = {sobol_n:,d} of the sections above" if n_ref == sobol_n else
        f"{'smaller' if n_ref < sobol_n else 'larger'} than the N = {sobol_n:,d} of the "
        f"sections above, so the heat maps show the indices at N = {n_ref:,d} there")
    lead_strength = out["teeth_all_occlusion_strength_first"]
    other = out["teeth_all_retraction_strength_first"] + out["teeth_all_protrusion_strength_first"]
    out["teeth_all_strength_elsewhere"] = f"{other:d} of them" if other else "none"
    out["teeth_strength_verdict"] = (
        "true at every tooth" if lead_strength == len(teeth) and other == 0 else
        "true at no tooth" if lead_strength == 0 else "true only at some teeth")
    # Does the ranking at the reference tooth carry along the row?
    moves_little = out["teeth_paper_rho_min"] >= RHO_SIMILAR
    out["teeth_rank_verdict"] = ("The ranking as a whole moves little" if moves_little
                                 else "The ranking as a whole moves")
    changes = sum(out[f"teeth_paper_{d}_changes"] for _, d in HEADLINE)
    out["teeth_conclusion"] = (
        f"So the analysis at {reference} names the inputs that matter at every tooth"
        + (", but not always their order." if changes or out["teeth_paper_unclear"]
           else ", and their order.")
        if moves_little else
        f"So the analysis at {reference} does not speak for every tooth: the inputs that "
        "matter change along the row.")
    return out


def _input_set_numbers(prefix: str, rule, teeth: list[str], reference: str, *,
                       with_strength: bool) -> dict[str, Any]:
    """One input set's rule at every tooth (``rule``: its ``teeth`` and ``indices``):
    where the rule was met and at which N, how clear the leaders are, and how far the
    ranking at the ``reference`` tooth holds along the row; glue names start ``prefix``."""
    out: dict[str, Any] = {}
    per = rule.teeth.set_index("tooth")
    out[f"{prefix}_converged"] = int(per.converged.sum())
    missed = [t for t in teeth if not per.converged[t]]
    out[f"{prefix}_missed"] = and_list(missed) if missed else "none"
    by_n = tooth_runs(teeth, [int(per.n[t]) for t in teeth])
    sizes = sorted({n for n, _ in by_n})
    out[f"{prefix}_sizes"] = and_list([
        f"{n:,d} " + and_list([teeth_phrase(g, teeth) for v, g in by_n if v == n])
        for n in sizes])
    out[f"{prefix}_n_reference"] = int(per.n[reference])
    out[f"{prefix}_worst_reference"] = float(per.worst_ST_conf[reference])
    out[f"{prefix}_worst_max"] = float(per.worst_ST_conf.max())
    lead = tt.teeth_leaders(rule.indices, teeth)
    out[f"{prefix}_pairs"] = len(lead)
    out[f"{prefix}_unclear"] = int((~lead.clear).sum())
    stiff = set(STIFFNESSES)
    out[f"{prefix}_unclear_stiffness"] = int(
        (~lead.clear & lead.parameter.isin(stiff) & lead.second.isin(stiff)).sum())
    rho = tt.teeth_rank_agreement(rule.indices, reference)
    low = rho.loc[rho[rho.tooth != reference].rho.idxmin()]
    out[f"{prefix}_rho_min"] = float(low.rho)
    out[f"{prefix}_rho_min_output"] = DIRECTION_ADJECTIVES[low.direction]
    out[f"{prefix}_rho_min_tooth"] = str(low.tooth)
    strength = strength_inputs()
    for loc, d in HEADLINE:
        one = lead[(lead.location == loc) & (lead.direction == d)].set_index("tooth")
        at = rule.indices[(rule.indices.location == loc) & (rule.indices.direction == d)]
        out.update(_leader_numbers(f"{prefix}_{d}", one, at.set_index(["tooth", "parameter"]),
                                   teeth, reference, strength))
        r = rho[(rho.location == loc) & (rho.direction == d) & (rho.tooth != reference)]
        low = r.loc[r.rho.idxmin()]
        out[f"{prefix}_{d}_rho_min"] = float(low.rho)
        out[f"{prefix}_{d}_rho_min_tooth"] = str(low.tooth)
    heads = list(HEADLINE)
    rows = rule.indices[[(a, b) in heads for a, b in zip(rule.indices.location,
                                                          rule.indices.direction, strict=True)]]
    out[f"{prefix}_strength_max_ST"] = (float(rows[rows.parameter.isin(strength)].ST.max())
                                        if with_strength else float("nan"))
    return out


def _leader_numbers(prefix: str, one, at, teeth: list[str], reference: str,
                    strength: set[str]) -> dict[str, Any]:
    """One output's leading input along the row (``one``: its
    :func:`~jawlab.book.teeth_tables.teeth_leaders` rows by tooth; ``at``: its indices by
    tooth and input): who leads where, and where the reference tooth's leader is beaten."""
    out: dict[str, Any] = {}
    runs = tooth_runs(teeth, [one.input[t] for t in teeth])
    out[f"{prefix}_leaders"] = and_list(
        [f"{in_sentence(v)} {teeth_phrase(g, teeth)}" for v, g in runs])
    out[f"{prefix}_n_leaders"] = len({v for v, _ in runs})
    ref_top = one.parameter[reference]
    out[f"{prefix}_reference_top"] = in_sentence(one.input[reference])
    out[f"{prefix}_same_top"] = int((one.parameter == ref_top).sum())
    # Where another input leads: is the reference tooth's leader clearly behind it there
    # (by more than the larger 95 % half-width of the two)?
    clear = [t for t in teeth if one.parameter[t] != ref_top
             and (at.ST[(t, one.parameter[t])] - at.ST[(t, ref_top)]
                  > max(at.ST_conf[(t, one.parameter[t])], at.ST_conf[(t, ref_top)]))]
    out[f"{prefix}_clear_changes"] = len(clear)
    out[f"{prefix}_changes"] = int((one.parameter != ref_top).sum())
    out[f"{prefix}_top_min"] = float(one.ST.min())
    out[f"{prefix}_top_max"] = float(one.ST.max())
    out[f"{prefix}_strength_first"] = int(one.parameter.isin(strength).sum())
    return out
