"""Fig. 3 of the paper from a run: one multiresolution refinement per level transition.

For the transition from level j to level j + 1, :func:`figure_refinement` draws
(a) level j's nodes in its region, its pseudogoals (the nodes with |c - g| <= gr_j), the goal
contour c = g and the band g +- gr_j, and the region of level j + 1 around the pseudogoals;
(b) that region: the new nodes of level j + 1, its pseudogoals (|c - g| <= gr_{j+1}) and the
coarse nodes of level j it contains (rings). Contours are interpolated linearly between the
nodes' stored coefficient values (no aerodynamics). Two state axes are drawn as a plane; a
single axis as c against it; three or more as the projection on the first two axes.
"""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.tri import Triangulation

from morphq.plotting._common import (
    axis_label,
    box_limits,
    coefficient_names,
    inside,
    label_axes,
    legend_below,
    letter_panels,
    level_color,
    region_patch,
)
from morphq.plotting.source import Level, Run, RunLike, as_run

__all__ = ["figure_refinement", "refinement_figures"]


def _contours(ax: Axes, run: Run, lv: Level) -> list[Line2D]:
    """Goal contour and band of ``lv``, from its own nodes' values (two state axes only)."""
    _, symbol, target = coefficient_names(run)
    p, v, gr = lv.nodes, lv.values, lv.goal_range
    if len(run.state) != 2 or p.shape[0] < 3 or not v.min() < target < v.max():
        return []
    tri = Triangulation(p[:, 0], p[:, 1])
    ax.tricontour(tri, v, levels=[target], colors="k", linewidths=1.3, zorder=2)
    band = sorted(x for x in (target - gr, target + gr) if v.min() < x < v.max())
    if band:
        ax.tricontour(tri, v, levels=band, colors="k", linewidths=0.8, linestyles="--", zorder=2)
    return [
        Line2D([], [], color="k", lw=1.3, label=f"{symbol} = {target:g}"),
        Line2D([], [], color="k", ls="--", lw=0.8, label=f"{symbol} = {target:g} ± {gr:g}"),
    ]


def _xy(run: Run, lv: Level) -> tuple[np.ndarray, np.ndarray]:
    if len(run.state) == 1:
        return lv.nodes[:, 0], lv.values
    return lv.nodes[:, 0], lv.nodes[:, 1]


def _coarse_panel(run: Run, ax: Axes, lv: Level, nxt: Level) -> None:
    c = level_color(lv.level)
    x, y = _xy(run, lv)
    g = lv.goal
    ax.scatter(x[~g], y[~g], s=14, color=c, lw=0, zorder=3)
    ax.scatter(x[g], y[g], s=46, color=c, edgecolors="k", lw=0.8, zorder=4)
    handles = [
        Line2D([], [], ls="", marker="o", color=c, ms=4, label=f"level {lv.level} nodes"),
        Line2D(
            [], [], ls="", marker="o", color=c, mec="k", ms=7, label=f"pseudogoals ({int(g.sum())})"
        ),
    ]
    handles += _contours(ax, run, lv)
    _region(run, ax, nxt, handles)
    _limits(run, ax, lv.region)
    legend_below(ax, handles, ncols=3, y=-0.13, fontsize="x-small")  # nodes fill the panel
    ax.set_title(
        f"level {lv.level}: {lv.nodes.shape[0]} nodes, pseudogoals |c - g| ≤ {lv.goal_range:g}",
        fontsize="medium",
    )


def _region(run: Run, ax: Axes, nxt: Level, handles: list[Line2D]) -> None:
    c = level_color(nxt.level)
    lo, hi = nxt.region
    if len(run.state) == 1:
        ax.axvspan(lo[0], hi[0], color=c, alpha=0.12, zorder=1)
    else:
        region_patch(ax, nxt.region, fc=c, alpha=0.12, ec=c, lw=1.5, ls="-", zorder=1)
    handles.append(Line2D([], [], color=c, lw=6, alpha=0.3, label=f"level {nxt.level} region"))


def _limits(run: Run, ax: Axes, box: np.ndarray) -> None:
    if len(run.state) == 1:
        pad = 0.02 * (box[1, 0] - box[0, 0])
        ax.set_xlim(box[0, 0] - pad, box[1, 0] + pad)
        ax.set_xlabel(axis_label(run.state[0]))
        ax.set_ylabel(coefficient_names(run)[0])
    else:
        box_limits(ax, box, (0, 1))
        label_axes(ax, run, (0, 1))


def _fine_panel(run: Run, ax: Axes, lv: Level, nxt: Level) -> None:
    c, cc = level_color(nxt.level), level_color(lv.level)
    x, y = _xy(run, nxt)
    g = nxt.goal
    ax.scatter(x[~g], y[~g], s=7, color=c, lw=0, zorder=3)
    ax.scatter(x[g], y[g], s=30, color=c, edgecolors="k", lw=0.7, zorder=4)
    old = inside(lv.nodes, nxt.region)
    ox, oy = _xy(run, lv)
    ax.scatter(ox[old], oy[old], s=70, facecolors="none", edgecolors=cc, lw=1.3, zorder=5)
    handles = [
        Line2D(
            [],
            [],
            ls="",
            marker="o",
            color=c,
            ms=3,
            label=f"level {nxt.level} nodes ({nxt.nodes.shape[0]})",
        ),
        Line2D(
            [], [], ls="", marker="o", color=c, mec="k", ms=6, label=f"pseudogoals ({int(g.sum())})"
        ),
        Line2D(
            [],
            [],
            ls="",
            marker="o",
            mfc="none",
            mec=cc,
            ms=8,
            mew=1.3,
            label=f"level {lv.level} nodes here ({int(old.sum())})",
        ),
    ]
    handles += _contours(ax, run, nxt)
    _limits(run, ax, nxt.region)
    legend_below(ax, handles, ncols=3, y=-0.13, fontsize="x-small")  # nodes fill the panel
    ax.set_title(
        f"level {nxt.level}: the region rediscretised, pseudogoals |c - g| ≤ {nxt.goal_range:g}",
        fontsize="medium",
    )


def figure_refinement(run: RunLike, level: int) -> Figure:
    """Fig. 3 for the refinement from ``level`` (1-based) to ``level + 1``.

    Raises
    ------
    ValueError
        If the run has no level ``level + 1``.
    """
    run = as_run(run)
    if not 1 <= level < len(run.levels):
        raise ValueError(
            f"no refinement after level {level}: the run has {len(run.levels)} level(s)"
        )
    lv, nxt = run.levels[level - 1], run.levels[level]
    fig = Figure(figsize=(12, 5.6), layout="constrained")
    a, b = fig.subplots(1, 2)
    _coarse_panel(run, a, lv, nxt)
    _fine_panel(run, b, lv, nxt)
    letter_panels([a, b])
    fig.suptitle(f"multiresolution refinement, level {level} to level {level + 1}")
    return fig


def refinement_figures(run: RunLike) -> dict[str, Figure]:
    """Fig. 3 for every level transition, keyed ``fig3_refinement_<j>to<j+1>``."""
    run = as_run(run)
    return {
        f"fig3_refinement_{j}to{j + 1}": figure_refinement(run, j)
        for j in range(1, len(run.levels))
    }
