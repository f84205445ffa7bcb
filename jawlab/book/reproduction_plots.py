"""Figures of the reproduction chapters: Figs 5-6 (muscle contributions), Table 4 cell by
cell, and the stiffness demonstration.  They draw tables shaped by
:mod:`jawlab.paper.scorecard`; nothing here computes a result.
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from jawlab.book.pages import factor_text
from jawlab.book.plotting import DIRECTION_STYLE
from jawlab.model.names import (
    DIRECTION_LABELS,
    DIRECTION_ORDER,
    LOCATION_SHORT,
    STIFFNESS_CASES,
    muscle_label,
)
from jawlab.paper.scorecard import CELL_CLOSE_N, CELL_TOLERANCE_N, FIGURE_DIRECTIONS, whole_newtons

LOCATION_COLOURS = {"tooth": "#0072B2", "tmj_left": "#D55E00", "tmj_right": "#009E73"}


def contribution_figure(bars: pd.DataFrame, title: str,
                        directions: Sequence[str] = FIGURE_DIRECTIONS) -> Figure:
    """Figs 5-6: each muscle's contribution (N) in each direction, as grouped bars with
    ± one standard error; ``bars`` is :func:`jawlab.paper.scorecard.contribution_bars`."""
    muscles = list(dict.fromkeys(bars["muscle"]))
    fig, ax = plt.subplots(figsize=(7.4, 3.9), layout="constrained")
    # Pairs of bars (left, right side of one muscle) stand together, with a gap between muscles.
    x = np.array([i + 0.35 * (i // 2) for i in range(len(muscles))], dtype=float)
    width = 0.8 / len(directions)
    for k, d in enumerate(directions):
        sub = bars[bars["direction"] == d].set_index("muscle").reindex(muscles)
        ax.bar(x + (k - (len(directions) - 1) / 2) * width, sub["contribution_N"], width,
               yerr=sub["contribution_se_N"], capsize=2, error_kw={"linewidth": 0.9},
               color=DIRECTION_STYLE[d]["color"], label=DIRECTION_LABELS[d])
    ax.axhline(0, color="0.25", linewidth=0.8)
    ax.set_xticks(x, [m.rsplit("_", 1)[1].capitalize() for m in muscles], fontsize=8.5)
    for i in range(0, len(muscles), 2):
        ax.annotate(muscle_label(muscles[i].rsplit("_", 1)[0]), ((x[i] + x[i + 1]) / 2, 0),
                    xycoords=("data", "axes fraction"), xytext=(0, -26),
                    textcoords="offset points", ha="center", va="top", fontsize=9.5)
    ax.set_ylabel("Contribution (N)")
    ax.set_title(title)
    ax.grid(axis="x", visible=False)
    ax.legend(title="Force direction", loc="upper left", bbox_to_anchor=(1.01, 1.0),
              fontsize=9, title_fontsize=9)
    return fig


def table4_difference_figure(rows: pd.DataFrame) -> Figure:
    """Table 4 cell by cell: ours (rounded to whole newtons) minus the printed value, one line
    per row of the table, on an axis that is linear within ± the cell tolerance and
    logarithmic beyond.  ``rows`` holds ``parameter, location, direction, min_N, max_N,
    published_min_N, published_max_N`` (a :func:`jawlab.experiments.cases.compare_table4` frame,
    with the best-estimate row added as ``parameter="best_estimate"``)."""
    order = list(dict.fromkeys(rows["parameter"]))
    fig, ax = plt.subplots(figsize=(7.4, 0.36 * len(order) + 1.5), layout="constrained")
    ax.axvspan(-CELL_TOLERANCE_N, CELL_TOLERANCE_N, color="0.92", zorder=0)
    ax.axvspan(-CELL_CLOSE_N, CELL_CLOSE_N, color="0.84", zorder=0)
    ax.axvline(0, color="0.4", linewidth=0.8, zorder=1)
    for i, parameter in enumerate(order):
        sub = rows[rows["parameter"] == parameter]
        y = len(order) - 1 - i
        for j, location in enumerate(("tooth", "tmj_left")):
            cells = sub[sub["location"] == location]
            diff = np.concatenate([whole_newtons(cells["min_N"]) - cells["published_min_N"],
                                   whole_newtons(cells["max_N"]) - cells["published_max_N"]])
            # Equal differences are spread a little vertically so that every cell shows.
            offsets = (np.arange(len(diff)) % 5 - 2) * 0.05 + (0.13 if j == 0 else -0.13)
            ax.scatter(diff, y + offsets, s=16, color=LOCATION_COLOURS[location], alpha=0.85,
                       edgecolors="none", zorder=3, label=LOCATION_SHORT[location]
                       if i == 0 else None)
    ax.set_xscale("symlog", linthresh=CELL_TOLERANCE_N, linscale=1.5)
    lim = max(200.0, float(np.nanmax(np.abs(ax.get_xlim()))))
    ax.set_xlim(-lim, lim)
    ticks = [t for t in (-100, -CELL_TOLERANCE_N, 0, CELL_TOLERANCE_N, 100) if abs(t) <= lim]
    ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
    ax.set_yticks(range(len(order)), [p.replace("_", " ") for p in reversed(order)])
    ax.set_ylim(-0.6, len(order) - 0.4)
    ax.set_xlabel("Ours, rounded to whole newtons, minus the printed value (N)")
    ax.grid(axis="y", visible=False)
    handles, labels = ax.get_legend_handles_labels()
    handles += [Patch(color="0.84", label=f"within {CELL_CLOSE_N:g} N"),
                Patch(color="0.92", label=f"within {CELL_TOLERANCE_N:g} N")]
    fig.legend(handles=handles, loc="outside lower center", ncols=4, fontsize=8.5)
    return fig


def stiffness_figure(demo: pd.DataFrame, case_titles: dict[str, str] | None = None) -> Figure:
    """Change of each peak force (N) from the best estimate when the TMJ stiffness, the food
    stiffness or both are scaled by a factor (log axis): a row per location, a column per
    case, rows sharing their force axis.  ``demo`` is
    :func:`jawlab.paper.scorecard.stiffness_demo`."""
    cases = [c for c in STIFFNESS_CASES if c in set(demo["case"])]
    locations = [loc for loc in ("tooth", "tmj_left", "tmj_right") if loc in set(demo["location"])]
    titles = case_titles or STIFFNESS_CASES
    fig, axes = plt.subplots(len(locations), len(cases), figsize=(7.4, 2.25 * len(locations) + 0.9),
                             sharex=True, sharey="row", layout="constrained", squeeze=False)
    factors = sorted(set(demo["factor"]))
    for r, location in enumerate(locations):
        for c, case in enumerate(cases):
            ax = axes[r, c]
            sub = demo[(demo["case"] == case) & (demo["location"] == location)]
            ax.axhline(0, color="0.4", linewidth=0.8)
            for d in DIRECTION_ORDER:
                line = sub[sub["direction"] == d].sort_values("factor")
                style = dict(DIRECTION_STYLE[d])
                label = style.pop("label")
                mfc = style.pop("mfc", style["color"])
                ax.plot(line["factor"], line["change_N"], label=label if (r, c) == (0, 0) else None,
                        markerfacecolor=mfc, markersize=5, linewidth=1.4, **style)
            ax.set_xscale("log", base=2)
            ax.set_xticks(factors, [factor_text(f) for f in factors])
            ax.minorticks_off()
            ax.tick_params(labelsize=8.5)
            if r == 0:
                ax.set_title(titles[case], fontsize=10)
            if c == 0:
                ax.set_ylabel(f"{LOCATION_SHORT[location]}: change (N)",
                              fontsize=9.5)
            if r == len(locations) - 1:
                ax.set_xlabel("stiffness ÷ best estimate", fontsize=9.5)
    fig.legend(loc="outside lower center", ncols=len(DIRECTION_ORDER), fontsize=9,
               handletextpad=0.3, columnspacing=1.0)
    return fig
