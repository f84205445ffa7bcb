"""Figures of the graded-activation and recruitment chapter.  They draw the tables of
:mod:`jawlab.experiments.optimize` (passed in by the notebook); nothing here computes a
result.
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from jawlab.book.plotting import TOOTH_COLOURS
from jawlab.model.names import DIRECTION_LABELS, LOCATION_SHORT, parameter_label, side_label

#: Gaps below this (N) are drawn blank: rounding, not a better optimum.
GAP_SHOWN_N = 0.005
CRITERION_LABELS = {"sumsq": "Sum of squared activations", "minmax": "Largest activation"}
BITE_LABELS = {"straight": "Straight bite (no shear)", "free_shear": "Free-shear bite (occlusal component only)"}
#: The same, short enough for a table cell.
CRITERION_SHORT = {"sumsq": "Σ a²", "minmax": "max a"}
BITE_SHORT = {"straight": "Straight", "free_shear": "Free shear"}


def gap_heatmap(maxforce: pd.DataFrame, teeth: Sequence[str]) -> Figure:
    """Graded maximum minus the best on/off pattern (N) for every location and direction
    (rows) at every tooth (columns); ``maxforce`` is
    :func:`jawlab.experiments.optimize.max_forces_teeth`."""
    outputs = list(dict.fromkeys(zip(maxforce.location, maxforce.direction, strict=True)))
    gaps = (maxforce.set_index(["location", "direction", "tooth"]).gap_N
            .unstack("tooth").reindex(index=outputs, columns=list(teeth)))
    fig, ax = plt.subplots(figsize=(6.4, 5.6), layout="constrained")
    shown = gaps.where(gaps >= GAP_SHOWN_N)
    top = max(float(np.nanmax(gaps.to_numpy())), 10 * GAP_SHOWN_N)
    image = ax.imshow(shown.to_numpy(), cmap="Reds", vmin=0, vmax=top, aspect="auto")
    for (i, j), value in np.ndenumerate(gaps.to_numpy()):
        if value >= GAP_SHOWN_N:
            ax.text(j, i, f"{value:.2f}", ha="center", va="center", fontsize=8,
                    color="white" if value > 0.6 * top else "black")
    ax.set_xticks(range(len(teeth)), list(teeth))
    ax.set_yticks(range(len(outputs)),
                  [f"{LOCATION_SHORT[loc]}, {DIRECTION_LABELS[d].lower()}" for loc, d in outputs])
    for k in range(1, len(outputs)):
        if outputs[k][0] != outputs[k - 1][0]:
            ax.axhline(k - 0.5, color="0.3", linewidth=0.8)
    ax.set_xticks(np.arange(-0.5, len(teeth)), minor=True)
    ax.set_yticks(np.arange(-0.5, len(outputs)), minor=True)
    ax.grid(which="minor", color="0.9", linewidth=0.5)
    ax.grid(which="major", visible=False)
    ax.tick_params(which="minor", length=0)
    ax.set_xlabel("Tooth with the food")
    fig.colorbar(image, ax=ax, shrink=0.6, label="Graded maximum − on/off maximum (N)")
    return fig


def activation_figure(levels: pd.DataFrame, teeth: Sequence[str],
                      actuators: Sequence[str]) -> Figure:
    """The recruited activations (colour, 0-1) of each muscle (rows) for each tooth and
    bite force (columns), one panel per bite reading and criterion; a bite out of reach
    is hatched.  ``levels`` is :func:`jawlab.experiments.optimize.occlusal_recruitment`."""
    bites = list(dict.fromkeys(levels.bite))
    criteria = list(dict.fromkeys(levels.criterion))
    fractions = sorted(levels.fraction.unique())
    columns = [(t, f) for t in teeth for f in fractions]
    fig, axes = plt.subplots(len(bites), len(criteria), figsize=(7.4, 3.6 * len(bites) + 1.0),
                             layout="constrained", squeeze=False, sharex=True, sharey=True)
    for r, bite in enumerate(bites):
        for c, criterion in enumerate(criteria):
            ax = axes[r, c]
            sub = levels[(levels.bite == bite) & (levels.criterion == criterion)]
            sub = sub.set_index(["tooth", "fraction"]).reindex(columns)
            values = sub[[f"a_{a}" for a in actuators]].to_numpy(dtype=float).T
            image = ax.imshow(values, cmap="viridis", vmin=0, vmax=1, aspect="auto",
                              interpolation="nearest")
            for j, reached in enumerate(sub.reached.fillna(False).to_numpy()):
                if not reached:
                    ax.add_patch(plt.Rectangle((j - 0.5, -0.5), 1, len(actuators),
                                               facecolor="0.92", edgecolor="0.6",
                                               hatch="///", linewidth=0))
            for k in range(1, len(teeth)):
                ax.axvline(k * len(fractions) - 0.5, color="white", linewidth=2)
            ax.set_yticks(range(len(actuators)), [side_label(a) for a in actuators],
                          fontsize=10)
            ax.set_xticks([i * len(fractions) + (len(fractions) - 1) / 2
                           for i in range(len(teeth))], list(teeth), fontsize=10)
            ax.grid(visible=False)
            ax.set_title(f"{BITE_LABELS[bite].split(' (')[0]}:\n"
                         f"{CRITERION_LABELS[criterion].lower()}", fontsize=10.5)
    for ax in axes[-1]:
        ax.set_xlabel("Tooth (" + ", ".join(f"{f:.0%}" for f in fractions) + " of its largest)",
                      fontsize=9.5)
    fig.colorbar(image, ax=axes, shrink=0.6, label="Activation")
    handles = [Patch(facecolor="0.92", edgecolor="0.6", hatch="///",
                     label="out of reach (no activation gives that bite)")]
    fig.legend(handles=handles, loc="outside lower center", fontsize=9.5, frameon=False)
    return fig


def joint_ratio_figure(levels: pd.DataFrame, peaks_ratio: pd.Series, teeth: Sequence[str],
                       half_band: tuple[float, float], smith_band: tuple[float, float],
                       paper_tooth: str) -> Figure:
    """Working- over balancing-side joint load at each tooth (%): recruited (one line per
    bite force, a panel per bite reading and criterion) beside the ratio of the peak
    joint loads over the 256 on/off patterns (``peaks_ratio``, per tooth, grey), with the
    paper's "about half" and Smith's 70-80 % at ``paper_tooth``, where the paper compares
    them; below zero the working condyle is pulled from the skull (shaded)."""
    bites = list(dict.fromkeys(levels.bite))
    criteria = list(dict.fromkeys(levels.criterion))
    fractions = sorted(levels.fraction.unique())
    x = np.arange(len(teeth))
    fig, axes = plt.subplots(len(bites), len(criteria), figsize=(7.4, 2.6 * len(bites) + 1.2),
                             layout="constrained", sharex=True, sharey=True, squeeze=False)
    for ax, (bite, criterion) in zip(axes.ravel(), [(b, c) for b in bites for c in criteria],
                                     strict=True):
        i = list(teeth).index(paper_tooth)
        ax.fill_between([i - 0.35, i + 0.35], *(100 * v for v in smith_band), color="#E69F00",
                        alpha=0.35, linewidth=0)
        ax.fill_between([i - 0.35, i + 0.35], *(100 * v for v in half_band), color="#CC79A7",
                        alpha=0.35, linewidth=0)
        ax.axhspan(-1000, 0, color="0.9", linewidth=0, zorder=0)
        ax.plot(x, 100 * peaks_ratio.reindex(teeth).to_numpy(), color="0.45", linestyle=":",
                marker="s", markersize=4, label="peaks over the 256 patterns")
        sub = levels[(levels.bite == bite) & (levels.criterion == criterion)]
        styles = (("o", "-", 7), ("^", "--", 5.5), ("s", "-.", 4))
        for k, fraction in enumerate(fractions):
            row = sub[sub.fraction == fraction].set_index("tooth").reindex(teeth)
            marker, line, size = styles[k % len(styles)]
            ax.plot(x, 100 * row.working_over_balancing.to_numpy(dtype=float), marker=marker,
                    linestyle=line, markersize=size, markerfacecolor="none",
                    color=TOOTH_COLOURS[[4, 5, 2][k % 3]],
                    label=f"recruited, {fraction:.0%} of the largest force")
        ax.axhline(0, color="0.3", linewidth=0.7)
        low = np.nanmin(100 * sub.working_over_balancing.to_numpy(dtype=float))
        ax.set_ylim(min(-5.0, low - 8), 108)
        ax.set_xticks(x, list(teeth), fontsize=8)
        ax.set_title(f"{BITE_LABELS[bite]}:\n{CRITERION_LABELS[criterion].lower()}",
                     fontsize=9)
    fig.supylabel("Working / balancing joint load (%)", fontsize=9.5)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    handles += [Patch(color="#CC79A7", alpha=0.35), Patch(color="#E69F00", alpha=0.35),
                Patch(color="0.9")]
    labels += [f"\"about half\" at {paper_tooth} (the paper, read as "
               f"{100 * half_band[0]:.0f}–{100 * half_band[1]:.0f} %)",
               f"{100 * smith_band[0]:.0f}–{100 * smith_band[1]:.0f} % (Smith, as the paper "
               "quotes it)", "working condyle pulled from the skull"]
    fig.legend(handles, labels, loc="outside lower center", ncols=2, fontsize=8.5,
               frameon=False)
    return fig


def oat_recruitment_figure(comparison: pd.DataFrame) -> Figure:
    """Table 4's statistic (range over the input's levels / best estimate, %) of each
    joint load, for the peak over the 256 patterns and for the recruited bite, one panel
    per joint; ``comparison`` has ``parameter``, ``location``, ``percent_peak`` and
    ``percent_recruited``."""
    locations = list(dict.fromkeys(comparison.location))
    parameters = list(dict.fromkeys(comparison.parameter))
    y = np.arange(len(parameters))
    fig, axes = plt.subplots(1, len(locations), figsize=(7.4, 4.8), layout="constrained",
                             sharey=True, sharex=True, squeeze=False)
    for ax, location in zip(axes[0], locations, strict=True):
        sub = comparison[comparison.location == location].set_index("parameter").reindex(
            parameters)
        ax.barh(y - 0.2, sub.percent_peak, 0.4, color="0.6", label="peak over 256 patterns")
        ax.barh(y + 0.2, sub.percent_recruited, 0.4, color="#0072B2",
                label="recruited bite of a given force")
        side = "Working" if location == "tmj_left" else "Balancing"
        ax.set_title(f"{side} ({LOCATION_SHORT[location].split()[0].lower()}) joint",
                     fontsize=10)
    axes[0, 0].invert_yaxis()  # the axes share y: once, so the first input is on top
    axes[0, 0].set_yticks(y, [parameter_label(p) for p in parameters], fontsize=8.5)
    for ax in axes[0]:
        ax.set_xlabel("Range over the levels (% of best)", fontsize=9)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=2, fontsize=8.5,
               frameon=False)
    return fig


def _newtons(v: float) -> str:
    """One decimal, no "-0.0" for a shear that rounds to nothing, "–" where out of reach."""
    return "–" if v != v else f"{round(v, 1) + 0.0:.1f}"


def levels_display(levels: pd.DataFrame, *, with_tooth: bool = False,
                   with_reach: bool = False) -> pd.DataFrame:
    """Recruitments (:func:`jawlab.experiments.optimize.occlusal_recruitment`) laid out to fit
    the page: the bite force as its fraction and newtons in one column, the reading of the
    bite and the effort in one, the two shear components in one; numbers stay numbers in the
    load and ratio columns (the page's CSV keeps every column apart)."""
    out = pd.DataFrame({
        "force": [f"{100 * f:.0f}\u00a0% ({t:.0f}\u00a0N)" for f, t in
                  zip(levels.fraction, levels.target_y_N, strict=True)],
        # no line break inside "Σ a²" or "max a"
        "reading": [f"{BITE_SHORT[b]}, {CRITERION_SHORT[c].replace(' ', chr(0xa0))}"
                    for b, c in zip(levels.bite, levels.criterion, strict=True)],
        "objective": levels.objective.to_numpy(),
        "shear": [f"{_newtons(x)}\u202f/\u202f{_newtons(z)}" if x == x else "–"
                  for x, z in zip(levels.food_x_N, levels.food_z_N, strict=True)],
        "tmj_left_load_N": levels.tmj_left_load_N.to_numpy(),
        "tmj_right_load_N": levels.tmj_right_load_N.to_numpy(),
        "working_over_balancing": levels.working_over_balancing.to_numpy(),
    })
    if with_tooth:
        out.insert(0, "tooth", levels.tooth.to_numpy())
    if with_reach:
        out["reach_N"] = levels.reach_N.to_numpy()
    return out


#: Headers of :func:`levels_display` on the page.
LEVELS_DISPLAY_LABELS = {"tooth": "Tooth", "force": "Bite force", "reading": "Bite, effort",
                         "objective": "Effort value", "shear": "Shear x\u202f/\u202fz (N)",
                         "tmj_left_load_N": "Working (N)", "tmj_right_load_N": "Balancing (N)",
                         "working_over_balancing": "Ratio",
                         "reach_N": "Largest straight bite (N)"}
#: Their formats.
LEVELS_DISPLAY_FORMATS = {"objective": "{:.3f}", "tmj_left_load_N": _newtons,
                          "tmj_right_load_N": _newtons, "working_over_balancing": "{:.2f}",
                          "reach_N": _newtons}
