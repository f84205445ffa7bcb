"""The paper's published numbers, as data to compare against (never to tune to).

``table4_published.csv`` is the paper's Table 4 (Sellers & Crompton 2004): for each
varied input, the force location and direction, the published minimum and
maximum peak force (N) and percentage; the ``best_estimate`` rows hold the
unperturbed model.  Other values quoted in the paper's Discussion are below.
"""

from __future__ import annotations

import tomllib
from importlib import resources
from typing import Any

import pandas as pd


def table4() -> pd.DataFrame:
    """Published Table 4: parameter, location, direction, min_N, max_N, percent."""
    with resources.files("jawlab.data").joinpath("table4_published.csv").open("r") as fh:
        return pd.read_csv(fh)


def best_estimate() -> pd.DataFrame:
    """The published best-estimate peaks at M1: location, direction, force_N."""
    t = table4()
    t = t[t.parameter == "best_estimate"]
    return t[["location", "direction"]].assign(force_N=t.min_N.astype(float)).reset_index(drop=True)


#: Occlusal bite force at M1 quoted in the paper's Discussion for comparison (N).
OCCLUSAL_M1_COMPARISONS = {
    "this model, as published (Sellers & Crompton 2004)": 1080.0,
    "experiment (Pruim et al. 1978)": 730.0,
    "model (Koolstra et al. 1988)": 678.0,
    "model (Demes & Creel 1988; 70 kgf)": 697.0,
}

#: The paper's count of simulations in its one-at-a-time analysis ("over 64 000").
OAT_SIMULATIONS_QUOTED = 64000


def published_table1() -> dict[str, Any]:
    """The paper's Table 1 (``jawlab/data/table1_published.toml``)."""
    text = resources.files("jawlab.data").joinpath("table1_published.toml").read_text("utf-8")
    return tomllib.loads(text)


def published_table2() -> pd.DataFrame:
    """The paper's Table 2 as printed: bone, landmark, function, side (LHS/RHS), key
    (jawlab's parameter), x_cm, y_cm, z_cm."""
    with resources.files("jawlab.data").joinpath("table2_published.csv").open("r") as fh:
        return pd.read_csv(fh)


def published_table3() -> dict:
    """The paper's Table 3 and the size of its sensitivity design, as printed."""
    text = resources.files("jawlab.data").joinpath("table3_published.toml").read_text("utf-8")
    return tomllib.loads(text)


