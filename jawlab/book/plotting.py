"""Figures of the book, drawn with matplotlib (and seaborn's heatmaps and histograms).

Fig. 1 is drawn from the compiled MuJoCo model itself: :mod:`jawlab.model.drawing`
reads the world positions of its sites, tendons and geoms after ``mj_forward``, and
:func:`jaw_figure` projects them onto three orthogonal planes.  What the figure shows is therefore what
MuJoCo simulates, not a second drawing of the parameters.

Axes are the paper's: x to the subject's left, y up, z anterior; figures show
centimetres.
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Ellipse, Patch, Polygon

from jawlab.book.tables import FREE_MARKS
from jawlab.model.drawing import JawDrawing
from jawlab.model.names import DIRECTION_ORDER, LOCATION_LABELS, muscle_label
from jawlab.model.params import JawParams

CM_PER_M = 100.0
SPRING_COLOUR = "#1a9850"

#: The paper's markers for the five directions (Figs 2-4): filled square occlusal,
#: filled circle protrusive, filled triangle retractive, filled diamond left, open square right.
DIRECTION_STYLE: dict[str, dict] = {
    "occlusion": {"marker": "s", "color": "#0072B2", "label": "Occlusal"},
    "protrusion": {"marker": "o", "color": "#D55E00", "label": "Protrusive"},
    "retraction": {"marker": "^", "color": "#009E73", "label": "Retractive"},
    "left": {"marker": "D", "color": "#CC79A7", "label": "To the left"},
    "right": {"marker": "s", "color": "#56B4E9", "label": "To the right", "mfc": "white"},
}

#: Views of Fig. 1: name -> (horizontal axis, vertical axis, title).  Axis 0 is x, 1 y, 2 z.
VIEWS: dict[str, tuple[int, int, str]] = {
    "lateral": (2, 1, "Lateral (sides superimposed)"),
    "frontal": (0, 1, "Frontal (from in front)"),
    "inferior": (0, 2, "Inferior (from below)"),
}
AXIS_LABELS = {
    0: "x (cm): subject's left →",
    1: "y (cm): superior →",
    2: "z (cm): anterior →",
}


#: seaborn's ``set_theme(context="notebook", style="whitegrid", font_scale=0.95)`` (seaborn
#: 0.13), the book's look since its first figure, as the matplotlib settings it makes.
#: Written out rather than called: importing seaborn imports scipy.stats, two seconds of
#: every page's start-up, for pages that draw no seaborn plot.  ``image.cmap`` is left at
#: matplotlib's: seaborn's "rocket" exists only once seaborn is imported, and every map
#: the book draws names its colours.  ``tests/test_plotting.py`` holds this to seaborn's.
SEABORN_THEME: dict[str, object] = {
    "axes.axisbelow": True, "axes.edgecolor": ".8", "axes.grid": True,
    "axes.labelcolor": ".15", "axes.labelsize": 12 * 0.95, "axes.linewidth": 1.25,
    "axes.titlesize": 12 * 0.95,
    "font.sans-serif": ["Arial", "DejaVu Sans", "Liberation Sans", "Bitstream Vera Sans",
                        "sans-serif"],
    "font.size": 12 * 0.95, "grid.color": ".8", "grid.linewidth": 1.0,
    "legend.fontsize": 11 * 0.95, "legend.title_fontsize": 12 * 0.95,
    "lines.solid_capstyle": "round", "patch.edgecolor": "w", "patch.force_edgecolor": True,
    "text.color": ".15", "xtick.bottom": False, "xtick.color": ".15",
    "xtick.labelsize": 11 * 0.95, "xtick.major.size": 6.0, "xtick.major.width": 1.25,
    "xtick.minor.size": 4.0, "xtick.minor.width": 1.0, "ytick.color": ".15",
    "ytick.labelsize": 11 * 0.95, "ytick.left": False, "ytick.major.size": 6.0,
    "ytick.major.width": 1.25, "ytick.minor.size": 4.0, "ytick.minor.width": 1.0,
}
#: seaborn's "deep" palette: the colour cycle, and the colours its ``color_codes`` give
#: matplotlib's one-letter names ("b", "g", "r", "m", "y", "c"; "k" a near black).
DEEP = ("#4C72B0", "#DD8452", "#55A868", "#C44E52", "#8172B3", "#937860", "#DA8BC3",
        "#8C8C8C", "#CCB974", "#64B5CD")
DEEP_CODES = {"b": DEEP[0], "g": DEEP[2], "r": DEEP[3], "m": DEEP[4], "y": DEEP[8],
              "c": DEEP[9], "k": (0.1, 0.1, 0.1)}


def set_style() -> None:
    """The book's figure style; inline figures as SVG (sharp at any zoom, no fonts needed)."""
    from cycler import cycler
    from matplotlib.colors import colorConverter, to_rgb

    plt.rcParams.update(SEABORN_THEME)
    plt.rcParams["axes.prop_cycle"] = cycler("color", [to_rgb(c) for c in DEEP])
    for code, colour in DEEP_CODES.items():
        colorConverter.colors[code] = to_rgb(colour)
    plt.rcParams.update({
        "figure.dpi": 100,
        "savefig.dpi": 150,
        "svg.fonttype": "path",
        # A fixed salt for the ids of clip paths and markers: without it they are random,
        # and the same figure drawn twice gives two different SVG files.
        "svg.hashsalt": "jawlab",
        "axes.titleweight": "bold",
        "axes.titlesize": 11,
        "legend.frameon": False,
    })
    try:  # inside a kernel: ask the inline backend for SVG
        from matplotlib_inline.backend_inline import set_matplotlib_formats

        # No date in the SVG's metadata either: a rerun's figures are the same bytes.
        set_matplotlib_formats("svg", metadata={"Date": None})
    except ImportError:  # pragma: no cover - matplotlib-inline comes with ipykernel
        pass


# ------------------------------------------------------------------ Fig. 1: the model
def _stadium(a: np.ndarray, b: np.ndarray, r: float, n: int = 12) -> np.ndarray:
    """Outline of a capsule projected onto a plane: the 2-D segment a-b swept by radius r."""
    d = b - a
    theta = np.arctan2(d[1], d[0]) if np.hypot(*d) > 1e-12 else 0.0
    cap_b = theta + np.linspace(-np.pi / 2, np.pi / 2, n)
    cap_a = theta + np.linspace(np.pi / 2, 3 * np.pi / 2, n)
    return np.vstack([
        b + r * np.c_[np.cos(cap_b), np.sin(cap_b)],
        a + r * np.c_[np.cos(cap_a), np.sin(cap_a)],
    ])


def _convex_hull(points: np.ndarray) -> np.ndarray:
    """Vertices of the 2-D convex hull (monotone chain), counter-clockwise."""
    pts = sorted(map(tuple, np.round(points, 12)))
    if len(pts) <= 2:
        return np.array(pts)

    def half(seq):
        hull: list[tuple[float, float]] = []
        for p in seq:
            while len(hull) >= 2:
                (ox, oy), (ax, ay) = hull[-2], hull[-1]
                if (ax - ox) * (p[1] - oy) - (ay - oy) * (p[0] - ox) > 0:
                    break
                hull.pop()
            hull.append(p)
        return hull

    lower, upper = half(pts), half(reversed(pts))
    return np.array(lower[:-1] + upper[:-1])


def _darker(rgba: np.ndarray, factor: float = 0.6) -> tuple[float, float, float, float]:
    return (*(np.asarray(rgba[:3]) * factor), 1.0)


def _outward_labels(ax: Axes, points: np.ndarray, labels: Sequence[str]) -> None:
    """Label points of an arch (2-D, cm) just outside it, away from its centre."""
    centre = np.array([0.0, points[:, 1].min() - 0.3 * np.ptp(points[:, 1])])
    for label, xy in zip(labels, points, strict=True):
        d = xy - centre
        d = d / (np.hypot(*d) or 1.0)
        ax.annotate(label, xy, xytext=(11 * d[0], 11 * d[1]), textcoords="offset points",
                    fontsize=7.5, ha="center", va="center", color="0.2", zorder=8)


def view_extent(drawing: JawDrawing, view: str, pad: float = 0.4) -> tuple[tuple, tuple]:
    """(horizontal, vertical) limits in cm that hold everything of ``drawing`` in ``view``."""
    h, v, _ = VIEWS[view]
    pts = []
    for a, b, r, _, _ in drawing.capsules:
        for end in (a, b):
            pts.append(end[[h, v]] + r)
            pts.append(end[[h, v]] - r)
    for _, _, path, _ in drawing.muscles:
        pts.extend(path[:, [h, v]])
    for centre, _, size, _ in drawing.ellipsoids:
        pts.append(centre[[h, v]] + size.max())
        pts.append(centre[[h, v]] - size.max())
    pts = np.array(pts) * CM_PER_M
    lo, hi = pts.min(axis=0) - pad, pts.max(axis=0) + pad
    return (lo[0], hi[0]), (lo[1], hi[1])


def draw_jaw(drawing: JawDrawing, ax: Axes, view: str, *,
             label_teeth: Sequence[tuple[str, np.ndarray]] = ()) -> None:
    """Project ``drawing`` onto one view (see :data:`VIEWS`) in centimetres."""
    h, v, title = VIEWS[view]

    def p2(point: np.ndarray) -> np.ndarray:
        return np.asarray(point)[..., [h, v]] * CM_PER_M

    for a, b, r, rgba, on_mandible in drawing.capsules:
        ax.add_patch(Polygon(
            _stadium(p2(a), p2(b), r * CM_PER_M), closed=True, facecolor=tuple(rgba),
            edgecolor=_darker(rgba) if on_mandible else "none", linewidth=0.4,
            zorder=2 if on_mandible else 1,
        ))
    for corners, rgba in drawing.boxes:
        ax.add_patch(Polygon(_convex_hull(p2(corners)), closed=True, facecolor=tuple(rgba),
                             edgecolor="0.35", linewidth=0.4, zorder=3))
    for centre, rot, size, rgba in drawing.ellipsoids:
        # Projected semi-axes of an axis-aligned ellipsoid (the skull's are world-aligned).
        axes2 = np.abs(rot)[[h, v]] @ size
        ax.add_patch(Ellipse(p2(centre), 2 * axes2[0] * CM_PER_M, 2 * axes2[1] * CM_PER_M,
                             facecolor=tuple(rgba), edgecolor="none", zorder=1))
    for _, side, path, rgba in drawing.muscles:
        xy = p2(path)
        colour = tuple(rgba[:3])
        ax.plot(xy[:, 0], xy[:, 1], color=colour, linewidth=1.8, zorder=5,
                linestyle="-" if side == "left" else (0, (3, 1.5)), solid_capstyle="round")
        ax.plot(*xy[0], marker="o", markersize=4.5, color=colour, markeredgecolor="k",
                markeredgewidth=0.5, zorder=6)  # origin on the skull
        ax.plot(*xy[-1], marker="s", markersize=4, color=colour, markeredgecolor="k",
                markeredgewidth=0.5, zorder=6)  # insertion on the mandible
    for name, (anchor, end) in drawing.springs.items():
        xy = p2(np.vstack([anchor, end]))
        style = {"marker": "*", "markersize": 12} if name == "food" else {
            "marker": "o", "markersize": 8, "markerfacecolor": "none", "markeredgewidth": 1.8}
        ax.plot(xy[:, 0], xy[:, 1], color=SPRING_COLOUR, linewidth=2, zorder=7, **style)
    if label_teeth:
        _outward_labels(ax, np.array([p2(p) for _, p in label_teeth]),
                        [t for t, _ in label_teeth])
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(title)


def jaw_legend_handles(drawing: JawDrawing) -> list:
    """Legend entries for Fig. 1: one per muscle, the springs, bone and markers."""
    handles = []
    seen = set()
    for muscle, _, _, rgba in drawing.muscles:
        if muscle not in seen:
            seen.add(muscle)
            handles.append(Line2D([], [], color=tuple(rgba[:3]), linewidth=2.5,
                                  label=muscle_label(muscle)))
    bone = next((c for c in drawing.capsules if c[4]), None)
    skull = next((c for c in drawing.capsules if not c[4]), None)
    handles += [
        Line2D([], [], color="0.3", linewidth=2, label="left muscle (solid)"),
        Line2D([], [], color="0.3", linewidth=2, linestyle=(0, (4, 1.5)),
               label="right muscle (dashed)"),
        Line2D([], [], color="0.5", marker="o", linestyle="none", markeredgecolor="k",
               label="origin (skull)"),
        Line2D([], [], color="0.5", marker="s", linestyle="none", markeredgecolor="k",
               label="insertion (mandible)"),
        Line2D([], [], color=SPRING_COLOUR, marker="o", markerfacecolor="none", markeredgewidth=2,
               markersize=9, linestyle="none", label="TMJ spring (zero rest length)"),
        Line2D([], [], color=SPRING_COLOUR, marker="*", markersize=13, linestyle="none",
               label=f"food spring at {drawing.tooth}"),
    ]
    if bone is not None:
        handles.append(Patch(facecolor=tuple(bone[3]), edgecolor=_darker(bone[3]),
                             label="mandible (drawn capsules)"))
    if skull is not None:
        handles.append(Patch(facecolor=tuple(skull[3]), label="skull struts"))
    if drawing.boxes:
        handles.append(Patch(facecolor="white", edgecolor="0.35", label="lower teeth"))
    return handles


def jaw_figure(drawing: JawDrawing, params: JawParams, *, width: float = 7.2) -> Figure:
    """Fig. 1: the model in three orthogonal views at one common scale, arranged as an
    engineering drawing (the frontal view shares its height with the lateral view and its
    width with the inferior view); ``drawing`` (:func:`jawlab.model.drawing.jaw_drawing`)
    is what MuJoCo compiled, with the food spring at its tooth."""
    (z_lo, z_hi), (y_lo, y_hi) = view_extent(drawing, "lateral")
    (x_lo, x_hi), (y2_lo, y2_hi) = view_extent(drawing, "frontal")
    (_, _), (z2_lo, z2_hi) = view_extent(drawing, "inferior")
    y_lo, y_hi = min(y_lo, y2_lo), max(y_hi, y2_hi)
    z_lo, z_hi = min(z_lo, z2_lo) - 0.6, max(z_hi, z2_hi) + 0.6  # room for the tooth labels
    wz, wx, hy, hz = z_hi - z_lo, x_hi - x_lo, y_hi - y_lo, z_hi - z_lo
    scale = 0.78 * width / (wz + wx)  # inches per cm, leaving room for labels
    fig = plt.figure(figsize=(width, scale * (hy + hz) / 0.78 + 0.3), layout="constrained")
    grid = fig.add_gridspec(2, 2, width_ratios=[wz, wx], height_ratios=[hy, hz])
    lateral = fig.add_subplot(grid[0, 0])
    frontal = fig.add_subplot(grid[0, 1], sharey=lateral)
    inferior = fig.add_subplot(grid[1, 1], sharex=frontal)
    key = fig.add_subplot(grid[1, 0])
    draw_jaw(drawing, lateral, "lateral")
    draw_jaw(drawing, frontal, "frontal")
    draw_jaw(drawing, inferior, "inferior",
             label_teeth=[(t, params.tooth(t)) for t in params.teeth])
    for ax, (lo, hi) in ((lateral, (z_lo, z_hi)), (frontal, (x_lo, x_hi))):
        ax.set_xlim(lo, hi)
    lateral.set_ylim(y_lo, y_hi)
    inferior.set_ylim(z_lo, z_hi)
    for ax in (lateral, frontal, inferior):
        ax.set_aspect("equal", adjustable="box")
        ax.tick_params(labelsize=8.5)
    lateral.set_xlabel(AXIS_LABELS[2])
    lateral.set_ylabel(AXIS_LABELS[1])
    frontal.set_xlabel(AXIS_LABELS[0])
    frontal.set_ylabel(AXIS_LABELS[1])
    inferior.set_xlabel(AXIS_LABELS[0])
    inferior.set_ylabel(AXIS_LABELS[2])
    key.axis("off")
    key.legend(handles=jaw_legend_handles(drawing), loc="center", fontsize=9,
               handlelength=2.2, borderaxespad=0)
    return fig


# ------------------------------------------------------------------ Figs 2-4: peak forces
#: How Figs 2-4 ring a peak whose equilibrium leaves a condyle free (one-sided joints).
FREE_RING = {"s": 190, "facecolors": "none", "edgecolors": "0.35", "linewidths": 1.0}


def peak_force_axes(
    wide: pd.DataFrame, ax: Axes, *, title: str | None = None, ylim: tuple | None = None,
    free: pd.DataFrame | None = None
) -> Axes:
    """Peak force (N) against tooth for the five directions, one line each, in the paper's
    markers.  ``wide`` is a :func:`jawlab.book.tables.peak_pivot` table; ``free`` (its
    :func:`~jawlab.book.tables.free_pivot`, a one-sided joint's) rings the peaks whose
    equilibrium leaves a condyle free."""
    x = np.arange(len(wide))
    for direction in DIRECTION_ORDER:
        style = dict(DIRECTION_STYLE[direction])
        label = style.pop("label")
        mfc = style.pop("mfc", style["color"])
        ax.plot(x, wide[direction], label=label, markerfacecolor=mfc, markersize=7,
                linewidth=1.6, markeredgewidth=1.3, **style)
    if free is not None:
        ringed = [(i, wide[d].iloc[i]) for d in DIRECTION_ORDER for i in range(len(wide))
                  if FREE_MARKS.get(free[d].iloc[i])]  # the tables' marks, the same rule
        if ringed:
            xs, ys = zip(*ringed, strict=True)
            ax.scatter(xs, ys, label="A condyle free", zorder=3, **FREE_RING)
    ax.set_xticks(x, wide["tooth"])
    ax.set_xlabel("Food at the left lower tooth (anterior → posterior)")
    ax.set_ylabel("Peak force (N)")
    if ylim is not None:
        ax.set_ylim(*ylim)
    else:
        ax.set_ylim(0, None)
    if title:
        ax.set_title(title)
    return ax


def shared_ylim(*wides: pd.DataFrame, headroom: float = 1.06) -> tuple[float, float]:
    """One y range (N) for several :func:`jawlab.book.tables.peak_pivot` tables (Figs 3 and 4)."""
    top = max(float(w[list(DIRECTION_ORDER)].to_numpy().max()) for w in wides)
    return (0.0, top * headroom)


def peak_force_figure(wide: pd.DataFrame, location: str, *, ylim: tuple | None = None,
                      free: pd.DataFrame | None = None) -> Figure:
    """One of Figs 2-4: the peak forces at ``location`` for food at each tooth (``free``:
    as :func:`peak_force_axes`')."""
    fig, ax = plt.subplots(figsize=(7.2, 4.0), layout="constrained")
    peak_force_axes(wide, ax, title=LOCATION_LABELS[location], ylim=ylim, free=free)
    ax.legend(title="Direction", loc="center left", bbox_to_anchor=(1.01, 0.5))
    return fig


# ------------------------------------------------------------------ validation
#: Eight colours a reader can tell apart (Okabe-Ito, with black), one per tooth, front to back.
TOOTH_COLOURS = ("#E69F00", "#56B4E9", "#009E73", "#F0E442", "#0072B2", "#D55E00",
                 "#CC79A7", "#000000")


def solver_difference_figure(diffs: pd.DataFrame, teeth: Sequence[str],
                             reference: float | None = None,
                             reference_label: str = "") -> Figure:
    """Distribution of the per-case largest |static - dynamic| force difference (N):
    a histogram over all cases and the cumulative distribution at each tooth (a colour
    and a dash pattern each), on a log axis; the legend sits below the panels, clear of
    the data."""
    import seaborn as sns

    fig, (left, right) = plt.subplots(1, 2, figsize=(7.4, 4.0), layout="constrained",
                                      sharex=True)
    values = diffs["max_abs_diff_N"].clip(lower=np.finfo(float).tiny)
    sns.histplot(x=values, log_scale=True, bins=40, ax=left, color="0.45")
    left.set_title(f"All {len(diffs)} cases")
    left.set_ylabel("Number of cases")
    handles = []
    for i, tooth in enumerate(teeth):
        v = np.sort(values[diffs["tooth"] == tooth].to_numpy())
        if not v.size:
            continue
        (line,) = right.step(v, np.arange(1, v.size + 1) / v.size, where="post",
                             color=TOOTH_COLOURS[i % len(TOOTH_COLOURS)],
                             linestyle=("-", (0, (4, 1.5)))[i % 2], linewidth=1.4, label=tooth)
        handles.append(line)
    right.set_xscale("log")
    right.set_ylim(0, 1.02)
    right.set_title("Cumulative distribution by tooth")
    right.set_ylabel("Fraction of the 256 patterns")
    for ax in (left, right):
        ax.set_xlabel("Largest |static − dynamic| force component (N)")
        if reference is not None:
            ax.axvline(reference, color="0.2", linestyle=":", linewidth=1.2)
    if reference is not None and reference_label:
        handles.append(Line2D([], [], color="0.2", linestyle=":", linewidth=1.2,
                              label=reference_label))
    fig.legend(handles=handles, loc="outside lower center", ncols=5, fontsize=8,
               title="Food at", title_fontsize=8.5, handlelength=2.2, columnspacing=1.0)
    for ax in (left, right):
        ax.tick_params(labelsize=8.5)
        ax.xaxis.label.set_size(9.5)
        ax.yaxis.label.set_size(9.5)
    return fig


def comparison_figure(table: pd.DataFrame) -> Figure:
    """Horizontal dot chart of a value per source, coloured by ``kind``
    (see :func:`jawlab.book.tables.m1_occlusal_comparison`)."""
    palette = {"this edition": "#D55E00", "paper's model": "#0072B2",
               "other model": "#56B4E9", "experiment": "#009E73"}
    fig, ax = plt.subplots(figsize=(7.2, 0.42 * len(table) + 1.6), layout="constrained")
    y = np.arange(len(table))[::-1]
    for kind, colour in palette.items():
        sel = (table["kind"] == kind).to_numpy()
        if sel.any():
            ax.hlines(y[sel], 0, table["force_N"][sel], color=colour, linewidth=2, alpha=0.5)
            ax.plot(table["force_N"][sel], y[sel], "o", color=colour, markersize=8, label=kind)
    ax.set_yticks(y, table["source"])
    ax.set_xlim(0, table["force_N"].max() * 1.12)
    ax.set_xlabel("Peak occlusal force at M1 (N)")
    ax.grid(axis="y", visible=False)
    fig.legend(loc="outside lower center", ncols=len(palette), fontsize=9, handletextpad=0.2)
    return fig


# ------------------------------------------------------------------ how far the jaw moves
DISPLACEMENT_STYLE: dict[str, dict] = {
    "condyle_left_mm": {"color": "#0072B2", "marker": "o", "label": "Left condyle (working)"},
    "condyle_right_mm": {"color": "#D55E00", "marker": "s", "label": "Right condyle (balancing)"},
    "bite_mm": {"color": "#009E73", "marker": "^", "label": "Bite point"},
}


def displacement_figure(by_tooth: pd.DataFrame, by_stiffness: pd.DataFrame, *,
                        reference_mm: float | None = None, reference_label: str = "",
                        over: str = "the 256 patterns") -> Figure:
    """How far the jaw moves: the displacement (mm) of each condyle and of the bite point,
    (a) with the food at each tooth, (b) against the TMJ stiffness and (c) the food
    stiffness (``by_stiffness``: at one tooth); the peak over the patterns (solid) and the all-muscles pattern
    (dashed).  ``reference_mm``: a measured condylar translation, drawn as a dotted line.
    ``over``: the patterns the peak is taken over, as the legend names them.
    The frames are those of :class:`jawlab.experiments.displacement.DisplacementSummary`."""
    fig, axes = plt.subplots(1, 3, figsize=(7.4, 3.5), sharey=True, layout="constrained",
                             gridspec_kw={"width_ratios": [1.5, 1, 1]})
    teeth = list(dict.fromkeys(by_tooth.tooth))
    panels = [
        (axes[0], by_tooth, None, "(a) Food at each tooth", "Food at (front → back)"),
        (axes[1], by_stiffness[by_stiffness.parameter == "tmj_stiffness"], "tmj_stiffness",
         "(b) TMJ stiffness", "TMJ stiffness (N/m)"),
        (axes[2], by_stiffness[by_stiffness.parameter == "food_stiffness"], "food_stiffness",
         "(c) Food stiffness", "Food stiffness (N/m)"),
    ]
    for ax, frame, xcol, title, xlabel in panels:
        for statistic, dash in (("peak", "-"), ("all_muscles", "--")):
            sub = frame[frame.statistic == statistic]
            x = np.arange(len(sub)) if xcol is None else sub[xcol].to_numpy()
            for column, style in DISPLACEMENT_STYLE.items():
                ax.plot(x, sub[column], linestyle=dash, marker=style["marker"],
                        color=style["color"], markersize=5 if dash == "-" else 3.5,
                        linewidth=1.5 if dash == "-" else 1.0,
                        markerfacecolor=style["color"] if dash == "-" else "white")
        if reference_mm is not None:
            ax.axhline(reference_mm, color="0.35", linestyle=":", linewidth=1.4)
        if xcol is None:
            ax.set_xticks(np.arange(len(teeth)), teeth, fontsize=8)
        else:
            ax.set_xscale("log")
            levels = sorted(frame[xcol].unique())
            ax.set_xticks(levels, [f"{v / 1e3:g}k" if v < 1e6 else f"{v / 1e6:g}M"
                                   for v in levels], fontsize=8)
            ax.minorticks_off()
        ax.set_title(title, fontsize=9.5)
        ax.set_xlabel(xlabel, fontsize=9)
        ax.tick_params(axis="y", labelsize=8.5)
    axes[0].set_ylabel("Displacement at equilibrium (mm)", fontsize=9)
    axes[0].set_ylim(0, None)
    handles = [Line2D([], [], color=s["color"], marker=s["marker"], label=s["label"])
               for s in DISPLACEMENT_STYLE.values()]
    handles += [Line2D([], [], color="0.2", linestyle="-", label=f"peak over {over}"),
                Line2D([], [], color="0.2", linestyle="--", label="all eight muscles")]
    if reference_mm is not None:
        handles.append(Line2D([], [], color="0.35", linestyle=":", label=reference_label))
    fig.legend(handles=handles, loc="outside lower center", ncols=3, fontsize=8,
               handlelength=2.2, columnspacing=1.0)
    return fig


#: Colours of the kernel's reference solvers (Okabe-Ito), for :func:`kernel_agreement_figure`.
REFERENCE_COLOURS = {"static": "#0072B2", "dynamic": "#D55E00"}


def kernel_agreement_figure(agreement: pd.DataFrame, teeth: Sequence[str],
                            tolerance: float | None = None,
                            tolerance_label: str = "") -> Figure:
    """The compiled kernel against the MuJoCo solvers (the table of
    :func:`jawlab.experiments.validation.kernel_agreement`): left, the cumulative
    distribution of the per-case largest |kernel - reference| force component (N, log
    axis) for each reference solver; right, its median (open) and maximum (filled) at each
    tooth.  ``tolerance``: a vertical line (e.g. the kernel's stated agreement)."""
    import seaborn as sns

    fig, (left, right) = plt.subplots(1, 2, figsize=(7.4, 3.9), layout="constrained",
                                      sharex=True, width_ratios=(1.15, 1))
    values = agreement.assign(
        max_abs_diff_N=agreement["max_abs_diff_N"].clip(lower=np.finfo(float).tiny))
    references = list(dict.fromkeys(values["reference"]))
    colours = {r: REFERENCE_COLOURS.get(r, f"C{i}") for i, r in enumerate(references)}
    handles = []
    y = np.arange(len(teeth))[::-1]
    for k, ref in enumerate(references):
        sub = values[values.reference == ref]
        sns.ecdfplot(x=sub["max_abs_diff_N"], log_scale=True, ax=left, color=colours[ref])
        g = sub.groupby("tooth")["max_abs_diff_N"]
        med, top = g.median().reindex(teeth), g.max().reindex(teeth)
        off = y + 0.12 * (1 - 2 * k) if len(references) == 2 else y
        right.hlines(off, med, top, color=colours[ref], linewidth=1.2, alpha=0.6)
        right.plot(med, off, "o", mfc="white", color=colours[ref], markersize=5)
        right.plot(top, off, "o", color=colours[ref], markersize=5)
        handles.append(Line2D([], [], color=colours[ref], marker="o", markersize=5,
                              label=f"kernel − {ref} ({len(sub):,} cases)"))
    left.set_title("Cumulative distribution, all cases")
    left.set_ylabel("Fraction of cases")
    right.set_yticks(y, list(teeth))
    right.set_ylabel("Food at")
    right.set_title("Median (open), maximum (filled)")
    right.grid(axis="y", visible=False)
    for ax in (left, right):
        ax.set_xlabel("")
        if tolerance is not None:
            ax.axvline(tolerance, color="0.3", linestyle=":", linewidth=1.2)
        ax.tick_params(labelsize=8.5)
        ax.yaxis.label.set_size(9.5)
    if tolerance is not None and tolerance_label:
        handles.append(Line2D([], [], color="0.3", linestyle=":", linewidth=1.2,
                              label=tolerance_label))
    fig.supxlabel("Largest |kernel − reference| force component in a case (N)", fontsize=9.5)
    fig.legend(handles=handles, loc="outside upper center", ncols=len(handles), fontsize=8,
               handletextpad=0.4, columnspacing=1.2)
    return fig
