"""The model page's phrases (``notebooks/model.ipynb``) that compare this build's inputs
with the paper's Tables 1-2 and Methods.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from jawlab.book.chapters.scope import paper_parameters, scope_words
from jawlab.book.pages import Prose
from jawlab.book.prose import agrees, and_list, stiffer_word


def model_numbers(*, params, muscles, landmarks, paper_landmarks,
                  mechanics, paper_mechanics, strength) -> dict[str, Any]:
    """The model page's phrases that compare this build's inputs with the paper's.

    ``params``: this build's parameters; ``muscles``, ``landmarks``, ``mechanics``: the
    page's Tables M1-M3 (:mod:`jawlab.book.tables`) and ``paper_*`` the same tables with
    the paper's parameters; ``strength``: :func:`jawlab.book.tables.intrinsic_strength_check`
    of this build.
    """


    out: dict[str, Any] = {}
    differ = muscles[~np.isclose(muscles.max_force_N, muscles.published_max_force_N)]
    out["n_forces_differ"] = len(differ)
    if differ.empty:
        out["forces_clause"] = ("The forces of the paper's Table 1 are what the model uses, here "
                                "and in the paper")
    else:
        out["forces_clause"] = (
            "This build's forces differ from the paper's Table 1 for the "
            + and_list([m.lower() for m in differ.muscle])
            + " (Table M1); the paper's model used the forces of its Table 1")
    # What the paper's own Table 1 implies, whatever this build's forces are.
    implied_paper = float((muscles.published_max_force_N / muscles.published_pcsa_cm2).mean())
    out["strength_ratio_paper"] = strength["quoted_N_per_cm2"] / implied_paper
    out["food_vs_tmj"] = stiffer_word(params.food_stiffness, params.tmj_stiffness)
    xyz = ["x_cm", "y_cm", "z_cm"]
    moved = int((~np.isclose(landmarks[xyz].to_numpy(float),
                             paper_landmarks[xyz].to_numpy(float))).sum())
    out["n_landmark_coords_differ"] = moved
    out["landmarks_clause"] = ("the paper's Table 2" if not moved else
                               f"the paper's Table 2 with {moved} "
                               f"{agrees(moved, 'coordinate', 'coordinates')} changed "
                               "in this build")
    changed = mechanics[~np.isclose(mechanics.value.astype(float),
                                    paper_mechanics.value.astype(float))]
    out["n_mechanics_differ"] = len(changed)
    out["mechanics_clause"] = (
        "the paper's values, which it gives in its Methods" if changed.empty else
        f"this build's values: {len(changed)} of them differ from the paper's "
        f"({', '.join(p.lower() for p in changed.parameter)}), which it gives in its Methods")
    out["params_scope"] = scope_words(paper_parameters(params))
    return out


def joint_numbers(params) -> dict[str, Any]:
    """What the model page says of its joint model, by glue name (pasted as text,
    :class:`~jawlab.book.pages.Prose`): ``joint_qualifier`` ends the sentence that the
    springs resist displacement equally in every direction (nothing for the paper's
    spring), and ``mjcf_note`` says what the exported files carry of the joint and what
    MuJoCo alone makes of it (nothing for the spring)."""
    if params.tmj_model == "spring":
        return {"joint_qualifier": Prose(""), "mjcf_note": Prose("")}
    normal = ", ".join(f"{v:g}" for v in params.tmj_normal).replace("-", "\u2212")
    return {
        "joint_qualifier": Prose(
            ", the joint springs only while their condyle is pressed into its fossa: this "
            f"build's joints are one-sided (tmj.model {params.tmj_model}), and a condyle pulled "
            f"away from its fossa, against the fossa's normal, ({normal}) in the paper's axes "
            "on the left side and its mirror image on the right, carries no force"),
        "mjcf_note": Prose(
            f" The files of this build name its joint model (tmj.model {params.tmj_model}) and "
            "the fossa's normal in a custom text, `jawlab_tmj_model`; MuJoCo on its own treats "
            "the TMJ springs as two-sided, the paper's, and jawlab's solvers apply the "
            "one-sided law contact set by contact set."),
    }
