"""Whose parameters a page speaks of: the paper's or this build's.

The words below are verdicts on the numbers beside them: each page chooses them from its
parameters, so that a rerun with other parameters cannot keep the default build's words.
"""

from __future__ import annotations

from jawlab.model.params import default_params


def paper_parameters(params) -> bool:
    """Whether ``params`` are the paper's (jawlab's defaults), to the last digit."""
    return params.canonical_json() == default_params().canonical_json()


def scope_words(is_paper: bool) -> str:
    """Whose parameters a sentence speaks of: ``the paper's`` or ``this build's``."""
    return "the paper's" if is_paper else "this build's"
