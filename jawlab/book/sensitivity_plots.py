"""Figures of the two sensitivity chapters (one-at-a-time and global), matplotlib/seaborn.

Each function takes a table shaped by :mod:`jawlab.book.oat_tables`,
:mod:`jawlab.book.global_tables` or :mod:`jawlab.book.teeth_tables` and returns a
:class:`matplotlib.figure.Figure` sized for the page (7.2 in wide); nothing here computes
an index or solves the model.
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from jawlab.book.global_tables import ST_INFLUENTIAL
from jawlab.book.sensitivity_inputs import input_group, input_label
from jawlab.model.directions import ST_CONF_LIMIT
from jawlab.model.inputs import OAT_PARAMETERS
from jawlab.model.names import LOCATION_SHORT as LOCATION_NAMES
from jawlab.model.names import output_label, parameter_label
from jawlab.paper.compare import FLAG_PERCENT

WIDTH = 7.2  # in, the page width of the book's figures

#: One colour per Table 4 parameter: a muscle's origin dark, its insertion light.
_PAIRS = plt.get_cmap("tab20").colors
PARAMETER_COLOURS = {
    "temporalis_origin": _PAIRS[0], "temporalis_insertion": _PAIRS[1],
    "masseter_origin": _PAIRS[2], "masseter_insertion": _PAIRS[3],
    "medial_pterygoid_origin": _PAIRS[4], "medial_pterygoid_insertion": _PAIRS[5],
    "lateral_pterygoid_origin": _PAIRS[6], "lateral_pterygoid_insertion": _PAIRS[7],
    "tmj_position": _PAIRS[8], "tmj_stiffness": _PAIRS[10], "food_stiffness": (0.1, 0.1, 0.1),
    # Inputs beyond the paper: each muscle's strength (a factor on its Table 1 force).
    "temporalis_force_scale": _PAIRS[12], "masseter_force_scale": _PAIRS[14],
    "medial_pterygoid_force_scale": _PAIRS[16], "lateral_pterygoid_force_scale": _PAIRS[18],
}
LOCATION_MARKERS = {"tooth": "o", "tmj_left": "^", "tmj_right": "s"}
DIRECTION_SHORT = {"left": "Left", "occlusion": "Occl.", "protrusion": "Protr.",
                   "right": "Right", "retraction": "Retr."}


def parameter_handles(parameters: Sequence[str] = OAT_PARAMETERS, marker: str = "o") -> list:
    """Legend entries, one per Table 4 parameter, in its colour."""
    return [Line2D([], [], marker=marker, linestyle="none", markersize=7,
                   color=PARAMETER_COLOURS[p], label=parameter_label(p)) for p in parameters]


def _group_columns(ax, columns: Sequence[tuple[str, str]], *, top: bool = True) -> None:
    """Tick labels per direction, a title per location above, and a rule between them."""
    ax.set_xticks(np.arange(len(columns)) + 0.5, [DIRECTION_SHORT[d] for _, d in columns],
                  rotation=90)
    locations = list(dict.fromkeys(loc for loc, _ in columns))
    start = 0
    for loc in locations:
        n = sum(1 for c in columns if c[0] == loc)
        ax.text(start + n / 2, -0.25 if top else len(ax.get_yticks()) + 0.6,
                LOCATION_NAMES[loc], ha="center", va="bottom", fontsize=9.5, fontweight="bold",
                transform=ax.transData)
        start += n
        if start < len(columns):
            ax.axvline(start, color="white", linewidth=3)


# ------------------------------------------------------------------ Table 4
def table4_difference_heatmap(matrix: pd.DataFrame,
                              bands: Sequence[float] = (0.0, 1.0, 2.0, 5.0, 20.0, 50.0, 200.0)
                              ) -> Figure:
    """Heat map of the largest |jawlab - paper| (N) per published Table 4 cell
    (:func:`jawlab.book.oat_tables.difference_matrix`), coloured by ``bands`` (N)."""
    import seaborn as sns
    from matplotlib.colors import BoundaryNorm, ListedColormap

    values = matrix.to_numpy(dtype=float)
    edges = list(bands)
    if values.max() > edges[-1]:
        edges.append(float(np.ceil(values.max())))
    colours = sns.color_palette("YlOrRd", len(edges) - 1)
    cmap = ListedColormap(colours)
    norm = BoundaryNorm(edges, cmap.N)
    fig, ax = plt.subplots(figsize=(WIDTH, 5.0), layout="constrained")
    annot = np.vectorize(lambda v: f"{v:.0f}" if v >= 9.5 else f"{v:.1f}")(values)
    sns.heatmap(values, ax=ax, cmap=cmap, norm=norm, annot=annot, fmt="",
                annot_kws={"fontsize": 8}, linewidths=0.5, linecolor="white",
                cbar_kws={"label": "Largest |jawlab − paper| (N)", "pad": 0.02,
                          "ticks": edges, "spacing": "uniform"})
    ax.set_yticks(np.arange(len(matrix)) + 0.5, [parameter_label(p) for p in matrix.index],
                  rotation=0)
    _group_columns(ax, list(matrix.columns))
    ax.set_xlabel("Direction of the peak force")
    ax.set_ylabel("")
    return fig


def table4_percent_scatter(comparison: pd.DataFrame) -> Figure:
    """jawlab's Table 4 percentage against the paper's, per published cell, coloured by
    parameter, with y = x and the 90 % mark of both."""
    pub = comparison[comparison.published & (comparison.parameter != "best_estimate")]
    fig, ax = plt.subplots(figsize=(WIDTH, 4.6), layout="constrained")
    top = float(np.nanmax([pub.percent.max(), pub.published_percent.max()])) * 1.07
    ax.plot([0, top], [0, top], color="0.45", linewidth=1, zorder=1)
    ax.text(top * 0.97, top * 0.9, "y = x", ha="right", va="top", color="0.35", fontsize=9)
    for v in (FLAG_PERCENT,):
        ax.axvline(v, color="0.6", linestyle=":", linewidth=1)
        ax.axhline(v, color="0.6", linestyle=":", linewidth=1)
    for parameter in OAT_PARAMETERS:
        for loc, marker in LOCATION_MARKERS.items():
            sel = pub[(pub.parameter == parameter) & (pub.location == loc)]
            if len(sel):
                ax.scatter(sel.published_percent, sel.percent, marker=marker, s=34,
                           color=PARAMETER_COLOURS[parameter], edgecolor="white", linewidth=0.4,
                           zorder=3)
    ax.set_xlim(-4, top)
    ax.set_ylim(-4, top)
    ax.set_xlabel("Paper: range ÷ best estimate (%)")
    ax.set_ylabel("jawlab: range ÷ best estimate (%)")
    ax.set_aspect("equal")
    handles = parameter_handles()
    handles += [Line2D([], [], marker=m, linestyle="none", color="0.4", markersize=7,
                       label=f"{LOCATION_NAMES[loc]} force") for loc, m in LOCATION_MARKERS.items()
                if loc in set(pub.location)]
    handles.append(Line2D([], [], color="0.6", linestyle=":", label=f"{FLAG_PERCENT:.0f} % (***)"))
    ax.legend(handles=handles, loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=8.5)
    return fig


# ------------------------------------------------------------------ Morris
def _stagger_labels(ax, x: np.ndarray, y: np.ndarray, labels: Sequence[str], lim: float,
                    gap: float = 0.085) -> None:
    """Name points in the upper-left part of a square panel [0, lim]^2, the labels in a
    column spaced at least ``gap`` (fraction of the panel) apart, each with a leader line."""
    order = np.argsort(-y)
    slots: list[float] = []
    for i in order:
        ty = min(max(y[i] / lim + 0.12, 0.1), 0.95)
        for used in slots:
            if abs(ty - used) < gap:
                ty = used - gap
        slots.append(ty)
        ax.annotate(labels[i], (x[i], y[i]), xytext=(0.04, ty), textcoords="axes fraction",
                    fontsize=7, ha="left", va="center", color="0.15",
                    # Dark and dotted, drawn over the light grey intervals they cross.
                    arrowprops={"arrowstyle": "-", "color": "0.1", "linewidth": 0.7,
                                "linestyle": (0, (1, 1.5)), "shrinkA": 1, "shrinkB": 2},
                    zorder=5)



def morris_figure(indices: pd.DataFrame, outputs: Sequence[tuple[str, str]],
                  label: int = 3) -> Figure:
    """Morris screening: sigma against mu* (N) of every input for each of ``outputs``
    (one panel each, up to five), coloured by Table 4 parameter, with the 95 % interval
    of mu* and the ``label`` largest named."""
    n = len(outputs)
    cols = 3
    rows = int(np.ceil((n + 1) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(WIDTH, 2.75 * rows + 0.3), layout="constrained")
    axes = np.atleast_1d(axes).ravel()
    for ax, (loc, d) in zip(axes, outputs, strict=False):
        sub = indices[(indices.location == loc) & (indices.direction == d)]
        colours = [PARAMETER_COLOURS[input_group(p)] for p in sub.parameter]
        ax.errorbar(sub.mu_star, sub.sigma, xerr=sub.mu_star_conf, fmt="none", ecolor="0.8",
                    elinewidth=0.8, zorder=1)
        ax.scatter(sub.mu_star, sub.sigma, c=colours, s=22, edgecolor="white", linewidth=0.4,
                   zorder=3)
        lim = float(max((sub.mu_star + sub.mu_star_conf).max(), sub.sigma.max())) * 1.1
        ax.plot([0, lim], [0, lim], color="0.6", linewidth=0.8, linestyle="--", zorder=0)
        ax.set_xlim(0, lim)
        ax.set_ylim(0, lim)
        named = sub.sort_values("mu_star", ascending=False).head(label)
        _stagger_labels(ax, named.mu_star.to_numpy(), named.sigma.to_numpy(),
                        [input_label(p) for p in named.parameter], lim)
        ax.set_title(output_label(loc, d), fontsize=10)
        ax.set_xlabel("μ* (N)", fontsize=9)
        ax.set_ylabel("σ (N)", fontsize=9)
        ax.tick_params(labelsize=8)
    for ax in axes[n:]:
        ax.axis("off")
    key = axes[n] if n < len(axes) else axes[-1]
    handles = parameter_handles() + [
        Line2D([], [], color="0.6", linestyle="--", label="σ = μ*"),
        Line2D([], [], color="0.8", label="95 % interval of μ*")]
    key.legend(handles=handles, loc="center", fontsize=7.5, ncols=1, borderaxespad=0,
               handletextpad=0.3, labelspacing=0.35)
    return fig


# ------------------------------------------------------------------ Sobol
def sobol_bars(indices: pd.DataFrame, outputs: Sequence[tuple[str, str]], k: int = 8) -> Figure:
    """First-order (S1) and total (ST) Sobol' indices of the ``k`` inputs of largest ST for
    each of ``outputs``, with their 95 % intervals."""
    fig, axes = plt.subplots(len(outputs), 1, figsize=(WIDTH, 2.45 * len(outputs) + 0.4),
                             layout="constrained", sharex=True)
    axes = np.atleast_1d(axes)
    top = 0.0
    for ax, (loc, d) in zip(axes, outputs, strict=True):
        sub = indices[(indices.location == loc) & (indices.direction == d)]
        sub = sub.sort_values("ST", ascending=False).head(k)
        y = np.arange(len(sub))
        h = 0.38
        colours = [PARAMETER_COLOURS[input_group(p)] for p in sub.parameter]
        ax.barh(y - h / 2, sub.ST, height=h, xerr=sub.ST_conf, color=colours,
                error_kw={"elinewidth": 0.9, "ecolor": "0.25", "capsize": 2})
        ax.barh(y + h / 2, sub.S1, height=h, xerr=sub.S1_conf, color=colours, alpha=0.45,
                hatch="///", edgecolor="white",
                error_kw={"elinewidth": 0.9, "ecolor": "0.25", "capsize": 2})
        ax.set_yticks(y, [input_label(p) for p in sub.parameter], fontsize=8.5)
        ax.invert_yaxis()
        ax.set_title(output_label(loc, d), fontsize=10, loc="left")
        ax.grid(axis="y", visible=False)
        top = max(top, float((sub.ST + sub.ST_conf).max()))
    axes[-1].set_xlim(0, min(1.0, top * 1.08))
    axes[-1].set_xlabel("Sobol' index (share of the output's variance)")
    handles = [plt.Rectangle((0, 0), 1, 1, facecolor="0.35", label="ST, total"),
               plt.Rectangle((0, 0), 1, 1, facecolor="0.35", alpha=0.45, hatch="///",
                             edgecolor="white", label="S1, first order"),
               Line2D([], [], color="0.25", label="95 % interval")]
    axes[0].legend(handles=handles, loc="lower right", fontsize=8.5)
    return fig


#: Total indices at least this large are written into Fig. G3's cells (and make an input
#: "influential" in the page's count).
ST_ANNOTATE = ST_INFLUENTIAL


def index_heatmap(matrix: pd.DataFrame, *, label: str = "Total Sobol' index ST",
                  annotate_above: float = ST_ANNOTATE) -> Figure:
    """Heat map of an index (rows: inputs, columns: (location, direction) outputs), with
    the values of cells above ``annotate_above`` written in."""
    import seaborn as sns

    values = matrix.to_numpy(dtype=float)
    fig, ax = plt.subplots(figsize=(WIDTH, 0.24 * len(matrix) + 2.3), layout="constrained")
    annot = np.where(values >= annotate_above, np.vectorize(lambda v: f"{v:.2f}")(values), "")
    sns.heatmap(values, ax=ax, cmap="mako_r", vmin=0, vmax=max(0.1, float(np.nanmax(values))),
                annot=annot, fmt="", annot_kws={"fontsize": 7}, linewidths=0.4,
                linecolor="white", cbar_kws={"label": label, "pad": 0.02, "shrink": 0.6})
    ax.set_yticks(np.arange(len(matrix)) + 0.5, [input_label(p) for p in matrix.index],
                  rotation=0, fontsize=8)
    _group_columns(ax, list(matrix.columns))
    ax.tick_params(axis="x", labelsize=8.5)
    ax.set_xlabel("Peak force direction")
    return fig


#: Kept for callers: Fig. G4 now writes in every resolved pair and no other.
S2_ANNOTATE = 0.02
#: Fig. G4 draws at most this many inputs, so that its cells stay wide enough to read at
#: page width (three panels side by side).
S2_MAX_INPUTS = 8
#: A resolved S2 smaller than this in size is written "~0" in Fig. G4.
S2_TINY = 0.005
#: Colour of a pair whose interval spans zero (not told apart from no interaction).
S2_UNRESOLVED = "0.91"


def _s2_text(v: float) -> str:
    """``0.083`` -> ``.08``, ``-0.051`` -> ``−.05``, ``0.007`` -> ``.007``, below 0.005
    ``~0`` (cells a fifth of an inch wide; a resolved value is never written as 0)."""
    if abs(v) < S2_TINY:
        return "~0"
    text = f"{abs(v):.2f}" if abs(v) >= 0.01 else f"{abs(v):.3f}"
    text = text[1:] if text.startswith("0.") else text
    return ("\u2212" if v < 0 else "") + text


def s2_heatmaps(matrices: dict[tuple[str, str], pd.DataFrame],
                significant: dict[tuple[str, str], set] | None = None,
                annotate_above: float = S2_ANNOTATE) -> Figure:
    """Second-order Sobol' indices among a few inputs, one lower-triangle panel per output
    (inputs numbered; the key is the first panel's row labels).

    Only the pairs of ``significant`` (95 % interval excluding zero, on either side) are
    coloured, outlined and written in; every other pair is drawn in plain grey, since its
    estimate cannot be told from zero (negative estimates are the estimator's scatter).
    The colour scale is centred on zero and spans the significant values.
    ``annotate_above`` is kept for callers: a significant value smaller than it is still
    written in (its outline says it is resolved)."""
    import seaborn as sns
    from matplotlib.colors import ListedColormap

    del annotate_above  # every resolved pair is labelled, no other
    significant = significant or {}
    n = len(matrices)
    first = next(iter(matrices.values()))
    names = list(first.index)
    m = len(names)
    shown = []
    for (loc, d), mat in matrices.items():
        sig = np.zeros((m - 1, m - 1), dtype=bool)
        for a, b in significant.get((loc, d), set()):
            if a in names and b in names:
                r, c = sorted((names.index(a), names.index(b)), reverse=True)
                sig[r - 1, c] = True
        shown.append((sig, mat.loc[names[1:], names[:-1]].to_numpy(dtype=float)))
    resolved = [abs(v) for sig, values in shown for v in values[sig] if np.isfinite(v)]
    vmax = max(0.02, max(resolved, default=0.0))
    fig, axes = plt.subplots(1, n, figsize=(WIDTH, 0.3 * m + 2.1), layout="constrained",
                             sharey=True)
    axes = np.atleast_1d(axes)
    upper = np.triu(np.ones((m - 1, m - 1), dtype=bool), k=1)
    grey = ListedColormap([S2_UNRESOLVED])
    for i, (ax, (sig, values), (loc, d)) in enumerate(zip(axes, shown, matrices, strict=True)):
        sns.heatmap(np.zeros_like(values), mask=upper | sig, ax=ax, cmap=grey, cbar=False,
                    linewidths=0.4, linecolor="white")
        annot = np.where(sig, np.vectorize(_s2_text)(np.nan_to_num(values)), "")
        sns.heatmap(values, mask=upper | ~sig, ax=ax, cmap="vlag", vmin=-vmax, vmax=vmax,
                    annot=annot, fmt="", annot_kws={"fontsize": 7}, linewidths=0.4,
                    linecolor="white", cbar=i == n - 1,
                    cbar_kws={"label": "S2, interval excluding zero", "shrink": 0.9})
        for r, c in zip(*np.nonzero(sig), strict=True):
            ax.add_patch(plt.Rectangle((c, r), 1, 1, fill=False, edgecolor="#D55E00",
                                       linewidth=1.6))
        ax.set_xticks(np.arange(m - 1) + 0.5, [str(k + 1) for k in range(m - 1)], rotation=0,
                      fontsize=8)
        ax.set_yticks(np.arange(m - 1) + 0.5,
                      [f"{input_label(p)}  {k + 2}" for k, p in enumerate(names[1:])],
                      rotation=0, fontsize=8)
        total = len(significant.get((loc, d), set()))
        ax.set_title(output_label(loc, d) + f"\n{int(sig.sum())} of {total} resolved",
                     fontsize=8.5)
        ax.set_xlabel("input number", fontsize=8.5)
        ax.grid(False)
    axes[0].text(0.98, 0.98, f"1: {input_label(names[0])}", transform=axes[0].transAxes,
                 ha="right", va="top", fontsize=7.5, color="0.2")
    fig.legend(handles=[plt.Rectangle((0, 0), 1, 1, facecolor=S2_UNRESOLVED),
                        plt.Rectangle((0, 0), 1, 1, fill=False, edgecolor="#D55E00",
                                      linewidth=1.6)],
               labels=["interval spans zero", "interval excludes zero"], loc="outside lower center",
               ncol=2, fontsize=8, frameon=False)
    return fig


# ------------------------------------------------------------------ outputs
def output_spread_figure(Y: np.ndarray, outputs: Sequence[tuple[str, str]],
                         spread: pd.DataFrame, envelope: pd.DataFrame | None = None) -> Figure:
    """Each peak force over the Sobol' sample relative to its best estimate (%): box from
    the 25th to the 75th percentile, whiskers from the 5th to the 95th; with ``envelope``
    (location, direction, min_N, max_N), the whole range of the one-at-a-time design as a
    bar."""
    best = spread.set_index(["location", "direction"]).best_N
    order = list(zip(spread.location, spread.direction, strict=True))
    col = {o: j for j, o in enumerate(outputs)}
    data = [100.0 * (np.asarray(Y)[:, col[o]] / best[o] - 1.0) for o in order]
    fig, ax = plt.subplots(figsize=(WIDTH, 0.36 * len(order) + 1.5), layout="constrained")
    y = np.arange(len(order))
    ax.boxplot(data, positions=y, vert=False, whis=(5, 95), showfliers=False, widths=0.5,
               patch_artist=True, boxprops={"facecolor": "#9ecae1", "edgecolor": "0.3"},
               medianprops={"color": "0.1"}, whiskerprops={"color": "0.3"},
               capprops={"color": "0.3"})
    handles = [plt.Rectangle((0, 0), 1, 1, facecolor="#9ecae1", edgecolor="0.3",
                             label="global sample: 25–75 %, whiskers 5–95 %")]
    if envelope is not None:
        env = envelope.set_index(["location", "direction"])
        for yi, o in zip(y, order, strict=True):
            lo, hi = (100.0 * (env.loc[o, k] / best[o] - 1.0) for k in ("min_N", "max_N"))
            ax.plot([lo, hi], [yi + 0.38, yi + 0.38], color="#D55E00", linewidth=2.2,
                    solid_capstyle="butt")
        handles.append(Line2D([], [], color="#D55E00", linewidth=2.2,
                              label="one-at-a-time: whole range of the design"))
    ax.axvline(0, color="0.5", linewidth=0.8)
    ax.set_yticks(y, [output_label(*o) for o in order], fontsize=8.5)
    ax.invert_yaxis()
    ax.set_xlabel("Peak force relative to the best estimate (%)")
    ax.grid(axis="y", visible=False)
    fig.legend(handles=handles, loc="outside lower center", ncols=2, fontsize=8.5)
    return fig


def convergence_figure(table: pd.DataFrame, limit: float = ST_CONF_LIMIT) -> Figure:
    """Largest 95 % half-width of ST per output at the two sample sizes of a
    :func:`jawlab.book.global_tables.convergence_table`, with the limit the headline
    outputs must meet."""
    fig, ax = plt.subplots(figsize=(WIDTH, 0.3 * len(table) + 1.5), layout="constrained")
    y = np.arange(len(table))
    small, large = int(table.n_small.iloc[0]), int(table.n_large.iloc[0])
    ax.hlines(y, table.max_ST_conf_large, table.max_ST_conf_small, color="0.75", linewidth=1.5)
    ax.plot(table.max_ST_conf_small, y, "o", color="#56B4E9", label=f"N = {small}", markersize=6)
    ax.plot(table.max_ST_conf_large, y, "o", color="#0072B2", label=f"N = {large}", markersize=6)
    ax.axvline(limit, color="#D55E00", linestyle="--", linewidth=1.2,
               label=f"limit for the headline outputs ({limit:g})")
    ax.set_yticks(y, table.output, fontsize=8.5)
    for tick, head in zip(ax.get_yticklabels(), table.headline, strict=True):
        if head:
            tick.set_fontweight("bold")
    ax.invert_yaxis()
    ax.set_xlim(0, max(limit, float(table.max_ST_conf_small.max())) * 1.1)
    ax.set_xlabel("Largest 95 % half-width of ST over the 29 inputs")
    ax.grid(axis="y", visible=False)
    fig.legend(loc="outside lower center", ncols=3, fontsize=8.5)
    return fig


def oat_vs_global_figure(table: pd.DataFrame, agreement: pd.DataFrame,
                         outputs: Sequence[tuple[str, str]]) -> Figure:
    """Global ST (largest over a parameter's components) against jawlab's one-at-a-time
    percentage, one panel per output, a point per Table 4 parameter."""
    fig, axes = plt.subplots(1, len(outputs), figsize=(WIDTH, 3.3), layout="constrained")
    axes = np.atleast_1d(axes)
    rho = agreement.set_index(["location", "direction"]).rho_oat
    for ax, (loc, d) in zip(axes, outputs, strict=True):
        sub = table[(table.location == loc) & (table.direction == d)]
        ax.scatter(sub.percent, sub.max_ST, c=[PARAMETER_COLOURS[p] for p in sub.parameter],
                   s=36, edgecolor="white", linewidth=0.4, zorder=3)
        ax.set_title(f"{output_label(loc, d)}\nSpearman ρ = {rho[(loc, d)]:.2f}", fontsize=9.5)
        ax.set_xlabel("One-at-a-time range (%)", fontsize=9)
        ax.set_xlim(-0.04 * sub.percent.max(), 1.1 * sub.percent.max())
        ax.set_ylim(-0.04 * sub.max_ST.max(), 1.1 * sub.max_ST.max())
        ax.tick_params(labelsize=8)
    axes[0].set_ylabel("Largest ST of the input", fontsize=9)
    present = [p for p in OAT_PARAMETERS if p in set(table.parameter)]
    fig.legend(handles=parameter_handles(present), loc="outside lower center", ncols=4,
               fontsize=8, handletextpad=0.2, columnspacing=0.8)
    return fig



def _short_index(v: float, above: float) -> str:
    """``0.35`` -> ``.35`` (eight columns to a third of the page leave no room for the
    zero); below ``above`` nothing."""
    if not v >= above:
        return ""
    text = f"{v:.2f}"
    return text[1:] if text.startswith("0.") else text


def teeth_heatmaps(matrices: dict[tuple[str, str], pd.DataFrame],
                   n_by_tooth: dict[str, int] | None = None,
                   converged: dict[str, bool] | None = None, *,
                   label: str = "Total Sobol' index ST",
                   annotate_above: float = ST_CONF_LIMIT) -> Figure:
    """Input x tooth heat maps of an index, one panel per output (rows: inputs, shared;
    columns: teeth in the order given), on one colour scale, values of at least
    ``annotate_above`` written in.  ``n_by_tooth``: each tooth's base sample size, written
    under its name; ``converged``: a tooth whose sample did not meet the rule is starred."""
    import seaborn as sns

    first = next(iter(matrices.values()))
    inputs, teeth = list(first.index), list(first.columns)
    vmax = max(0.1, max(float(np.nanmax(m.to_numpy(dtype=float))) for m in matrices.values()))
    fig, axes = plt.subplots(1, len(matrices), figsize=(WIDTH, 0.25 * len(inputs) + 1.9),
                             layout="constrained", sharey=True)
    axes = np.atleast_1d(axes)
    ticks = [t + ("*" if converged is not None and not converged[t] else "") for t in teeth]
    if n_by_tooth is not None:
        ticks = [f"{t}\n{n_by_tooth[name] // 1024}k" if n_by_tooth[name] >= 1024
                 else f"{t}\n{n_by_tooth[name]}" for t, name in zip(ticks, teeth, strict=True)]
    for i, (ax, ((loc, d), mat)) in enumerate(zip(axes, matrices.items(), strict=True)):
        values = mat.loc[inputs, teeth].to_numpy(dtype=float)
        annot = np.vectorize(_short_index)(values, annotate_above)
        sns.heatmap(values, ax=ax, cmap="mako_r", vmin=0, vmax=vmax, annot=annot, fmt="",
                    annot_kws={"fontsize": 6.5}, linewidths=0.4, linecolor="white",
                    cbar=i == len(matrices) - 1,
                    cbar_kws={"label": label, "shrink": 0.8, "pad": 0.02})
        ax.set_xticks(np.arange(len(teeth)) + 0.5, ticks, rotation=0, fontsize=7.5)
        ax.set_title(output_label(loc, d), fontsize=9.5)
        ax.tick_params(axis="x", length=0)
    axes[0].set_yticks(np.arange(len(inputs)) + 0.5, [input_label(p) for p in inputs],
                       rotation=0, fontsize=8)
    axes[len(axes) // 2].set_xlabel("Tooth (incisor to molar)"
                                    + (" and base sample size N" if n_by_tooth else ""))
    return fig
