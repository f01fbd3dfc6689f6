"""Fig. 5 of the paper from a run: the stopping tests per level, and the nodes by level.

- Fig. 5 (a), :func:`plot_level_success`: the greedy success rate at every pause of one level
  (Monte Carlo or exact, with its 95 % interval) against the level's own episodes, with the
  success threshold drawn over the data. :func:`figure_learning` puts one panel per level side
  by side, sharing the success axis.
- :func:`plot_level_policy_change`: the other stopping test, delta_pi, on a log axis.
- Fig. 5 (b), :func:`plot_nodes`: every level's nodes coloured by level, its region and its
  pseudogoals, and the goal contour c = g.

Why one panel per level (and not one cumulative episode axis): each level is a learning
problem of its own, with its own episode counter and budget, and the paper quotes episodes per
level ("the first discretization reaches > 98 % within 200 episodes"). On one cumulative axis a
300-episode level 1 is squeezed into the first 3 % of a 10,000-episode run; a log axis would
stretch level 1 but squeeze the later levels instead; per-level panels show every level at the
resolution of its own pauses, and the totals are in the report's tables.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import LogLocator
from matplotlib.transforms import ScaledTranslation
from matplotlib.tri import Triangulation
from numpy.typing import NDArray

from morphq.plotting._common import (
    REFERENCE,
    axis_label,
    box_limits,
    coefficient_names,
    label_axes,
    legend_below,
    letter_panels,
    level_color,
    new_axes,
    pairs,
    region_patch,
)
from morphq.plotting.source import Level, Run, RunLike, as_run, history

__all__ = [
    "all_nodes",
    "figure_convergence",
    "figure_learning",
    "level_lines",
    "plot_level_policy_change",
    "plot_level_success",
    "plot_nodes",
]


def _pauses(run: Run, level: Level) -> tuple[NDArray[np.bool_], NDArray[np.int64]]:
    h = history(run)
    mask = h["level"] == level.level
    return mask, h["episode"][mask]


def _method(run: Run) -> str:
    methods = {lv.success_method for lv in run.levels}
    return "exact, all non-goal nodes" if methods == {"exact"} else "Monte Carlo rollouts"


def plot_level_success(
    run: Run, level: Level, ax: Axes | None = None, legend: bool = True
) -> Figure:
    """Fig. 5 (a) for one level: greedy success (%) at each pause against the level's episodes.

    The 95 % interval is shaded; a star marks the first pause at the threshold, and the
    threshold (dashed red) is drawn above the data so markers never hide it. The legend is
    below the axis label; ``legend`` False keeps only the star's entry (the other panels of a
    row share the first's legend).
    """
    fig, ax = new_axes(ax, (4.0, 3.2 + _LEGEND_ROWS))
    h = history(run)
    m, x = _pauses(run, level)
    c = level_color(level.level)
    ax.fill_between(
        x,
        100 * h["success_low"][m],
        100 * h["success_high"][m],
        color=c,
        alpha=0.25,
        lw=0,
        label="95 % interval",
    )
    ax.plot(
        x, 100 * h["success"][m], "-", color=c, lw=1.4, marker="o", ms=2.5, label="greedy success"
    )
    first = level.first_success_episode
    k = np.flatnonzero(x == first) if first is not None else np.array([], dtype=int)
    star = None
    if k.size:
        (star,) = ax.plot(
            x[k[0]],
            100 * h["success"][m][k[0]],
            "*",
            color=c,
            ms=11,
            mec="k",
            mew=0.6,
            zorder=4,
            label=f"first at threshold ({first})",
        )
    threshold = 100 * run.config.stopping.success
    ax.axhline(
        threshold, color=REFERENCE, ls="--", lw=1.1, zorder=5, label=f"threshold {threshold:g} %"
    )
    used = int(level.episodes)
    ax.set_xlim(0, max(used, 1) * 1.04)
    ax.set_ylim(-2, 103)
    ax.set_xlabel("episodes of this level")
    ax.grid(True, alpha=0.3)
    stop = _STOPS.get(str(level.stop_reason), "")
    ax.set_title(
        f"level {level.level}: {level.nodes.shape[0]} nodes, "
        f"gr ±{level.goal_range:g}" + (f"\n{stop}" if stop else ""),
        fontsize="medium",
    )
    if legend:
        handles, _ = ax.get_legend_handles_labels()
        _legend_under_label(ax, handles, ncols=2)
    elif star is not None:
        _legend_under_label(ax, [star], ncols=1)
    return fig


#: Notes in a level's panel title on how the level stopped (none for "converged").
_STOPS = {
    "budget": "episode budget spent, not converged",
    "no_pseudogoals": "no pseudogoals: not learned",
    "all_goal": "every node a pseudogoal",
}


def plot_level_policy_change(
    run: Run, level: Level, ax: Axes | None = None, legend: bool = True
) -> Figure:
    """The direct policy comparison delta_pi (% of non-goal nodes changed) at each pause.

    Log axis; a change of 0 (not drawable on it) is a triangle at the bottom of the panel.
    """
    fig, ax = new_axes(ax, (4.0, 3.5))
    m, x = _pauses(run, level)
    limit = 100 * run.config.stopping.policy_change
    change = 100 * history(run)["policy_change"]
    positive = change[np.isfinite(change) & (change > 0)]
    floor = 0.5 * min(limit / 10, float(positive.min()) if positive.size else limit / 10)
    y = change[m]
    ok = np.isfinite(y)
    c = level_color(level.level)
    ax.plot(x[ok], np.maximum(y[ok], floor), "-", color=c, lw=1.2)
    ax.plot(x[ok & (y > 0)], y[ok & (y > 0)], "o", color=c, ms=2.5, label="δπ")
    zero = ok & (y == 0)
    ax.plot(x[zero], np.full(int(zero.sum()), floor), "v", color=c, ms=5, label="no change (0 %)")
    ax.axhline(limit, color=REFERENCE, ls="--", lw=1.1, zorder=5, label=f"threshold {limit:g} %")
    ax.set_yscale("log")
    ax.yaxis.set_minor_locator(LogLocator(subs=(2.0, 5.0)))
    ax.set_ylim(0.8 * floor, 150)
    used = int(level.episodes)
    ax.set_xlim(0, max(used, 1) * 1.04)
    ax.set_xlabel("episodes of this level")
    ax.grid(True, which="both", alpha=0.3)
    if legend:
        handles, _ = ax.get_legend_handles_labels()
        _legend_under_label(ax, handles, ncols=3)
    return fig


#: Height (inches) a figure grows by for the two lines of the success legend below its row.
_LEGEND_ROWS = 0.6

#: Gap (points) from a row panel's lower edge to the top of its legend: below the tick labels
#: and the axis label, whatever the panel's height.
_UNDER_LABEL = 34.0


def _legend_under_label(ax: Axes, handles: Sequence[Artist], ncols: int) -> None:
    """The legend of a stopping-test panel centred below its axis label: a curve may run
    through any corner inside (a level whose success stays low, a delta_pi that stays high)."""
    fig = ax.get_figure(root=True)
    assert fig is not None
    drop = ScaledTranslation(0.0, -_UNDER_LABEL / 72.0, fig.dpi_scale_trans)
    ax.legend(
        handles=handles,
        loc="upper center",
        bbox_to_anchor=(0.5, 0.0),
        bbox_transform=ax.transAxes + drop,
        ncols=ncols,
        fontsize="small",
        frameon=False,
    )


def _level_row(run: Run, fig: Any, draw: Any, ylabel: str) -> list[Axes]:
    axes = list(fig.subplots(1, len(run.levels), sharey=True, squeeze=False)[0])
    for k, (ax, lv) in enumerate(zip(axes, run.levels, strict=True)):
        draw(run, lv, ax=ax, legend=k == 0)
    axes[0].set_ylabel(ylabel)
    for ax in axes[1:]:
        ax.tick_params(labelleft=False)
    return axes


def plot_nodes(
    run: Run, ax: Axes | None = None, pair: tuple[int, int] = (0, 1), legend: bool = True
) -> Figure:
    """Fig. 5 (b): every level's nodes coloured by level, its region, and its pseudogoals.

    With two or more state axes, the projection on the axes ``pair``; a black line is the goal
    contour c = g interpolated between all nodes' values (two axes only). With one state axis,
    the nodes of each level on a row of their own. Collections, in order: per level its nodes,
    then its pseudogoals (ringed).
    """
    fig, ax = new_axes(ax)
    if len(run.state) == 1:
        return _nodes_1d(run, fig, ax)
    _, symbol, target = coefficient_names(run)
    a, b = pair
    handles = []
    for lv in run.levels:
        j, c, p, g = lv.level, level_color(lv.level), lv.nodes, lv.goal
        s = (24.0, 8.0, 2.5, 1.5)[min(j - 1, 3)]
        ax.scatter(p[:, a], p[:, b], s=s, color=c, lw=0, zorder=2 + j)
        ax.scatter(p[g, a], p[g, b], s=3 * s + 8, color=c, edgecolors="k", lw=0.6, zorder=10 + j)
        region_patch(ax, lv.region, (a, b), fill=False, ec=c, ls="--", lw=1)
        handles.append(
            Line2D(
                [],
                [],
                ls="",
                marker="o",
                color=c,
                ms=5,
                label=f"level {j}: {p.shape[0]} nodes, {int(g.sum())} pseudogoals "
                f"(|{symbol} - {target:g}| ≤ {lv.goal_range:g})",
            )
        )
    handles.append(Line2D([], [], ls="", marker="o", mfc="0.7", mec="k", ms=6, label="pseudogoals"))
    handles.append(Line2D([], [], ls="--", color="0.3", label="level regions"))
    if len(run.state) == 2:
        pts, vals = all_nodes(run)
        if len(pts) >= 3 and vals.min() < target < vals.max():
            ax.tricontour(
                Triangulation(pts[:, 0], pts[:, 1]),
                vals,
                levels=[target],
                colors="k",
                linewidths=1.0,
                zorder=1,
            )
            handles.append(Line2D([], [], color="k", lw=1, label=f"{symbol} = {target:g}"))
    box_limits(ax, run.domain, pair)
    label_axes(ax, run, pair)
    if legend:
        legend_below(ax, handles, ncols=2, y=-0.13, fontsize="small")
    total = sum(lv.nodes.shape[0] for lv in run.levels)
    ax.set_title(f"final distribution of nodes ({total} in all)")
    ax._morphq_handles = handles  # type: ignore[attr-defined]  # for a shared figure legend
    return fig


def _nodes_1d(run: Run, fig: Figure, ax: Axes) -> Figure:
    for lv in run.levels:
        j, x = lv.level, lv.nodes[:, 0]
        ax.plot(x, np.full_like(x, j), "|", color=level_color(j), ms=12, label=f"level {j}")
        ax.plot(x[lv.goal], np.full(lv.goal.sum(), j), "o", mfc="none", mec="k", ms=8)
    ax.set_yticks([lv.level for lv in run.levels])
    ax.set_ylabel("level")
    ax.set_xlabel(axis_label(run.state[0]))
    ax.set_ylim(0.5, len(run.levels) + 0.5)
    ax.invert_yaxis()
    ax.set_title("nodes by level; circles: pseudogoals")
    return fig


def all_nodes(run: Run) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """All levels' nodes and coefficient values, duplicates (same coordinates) dropped."""
    pts = np.concatenate([lv.nodes for lv in run.levels])
    vals = np.concatenate([lv.values for lv in run.levels])
    _, keep = np.unique(pts, axis=0, return_index=True)
    keep = np.sort(keep)
    return pts[keep], vals[keep]


def figure_learning(run: RunLike) -> Figure:
    """Fig. 5: (a)-(c) success per level, one panel each; then the nodes by level.

    For three or more state axes, the nodes are drawn in every pairwise projection.
    """
    run = as_run(run)
    ndim = len(run.state)
    proj = pairs(ndim) if ndim >= 3 else [(0, 1)]
    cols = min(len(proj), 3)
    rows = -(-len(proj) // cols)
    width = max(11.0, 3.6 * cols)
    success = 3.6 + _LEGEND_ROWS  # the success panels and their legend below
    fig = Figure(
        figsize=(width, success + 5.2 * rows + (0.8 if ndim >= 2 else 0)), layout="constrained"
    )
    top, bottom = np.asarray(fig.subfigures(2, 1, height_ratios=[success, 5.2 * rows + 0.8]))
    axes = _level_row(run, top, plot_level_success, f"greedy success (%), {_method(run)}")
    top.suptitle("success of the greedy policy at each pause, per level")
    if ndim < 3:
        ax = bottom.add_subplot()
        plot_nodes(run, ax=ax)
        if ndim == 2:
            ax.set_aspect("auto")
        letter_panels([*axes, ax])
        return fig
    grid = bottom.subplots(rows, cols, squeeze=False).ravel()
    for ax, pair in zip(grid, proj, strict=False):
        plot_nodes(run, ax=ax, pair=pair, legend=False)
        ax.set_title("nodes by level")
    for ax in grid[len(proj) :]:
        ax.set_axis_off()
    bottom.legend(
        handles=grid[0]._morphq_handles, loc="outside lower center", ncols=2, fontsize="small"
    )
    letter_panels([*axes, *grid[: len(proj)]])
    return fig


def figure_convergence(run: RunLike) -> Figure:
    """Both stopping tests at every pause, per level: success (top row), delta_pi (bottom row)."""
    run = as_run(run)
    height = 6.8 + _LEGEND_ROWS + 0.3  # both rows' legends below (success two lines, delta_pi one)
    fig = Figure(figsize=(max(11.0, 3.6 * len(run.levels)), height), layout="constrained")
    top, bottom = np.asarray(fig.subfigures(2, 1, height_ratios=[3.4 + _LEGEND_ROWS, 3.7]))
    a = _level_row(run, top, plot_level_success, f"greedy success (%), {_method(run)}")
    b = _level_row(run, bottom, plot_level_policy_change, "policy change δπ (% of nodes)")
    for ax in b:
        ax.set_title(
            f"level {run.levels[b.index(ax)].level}: direct policy comparison", fontsize="medium"
        )
    letter_panels([*a, *b])
    return fig


def level_lines(ax: Axes) -> Sequence[Line2D]:
    """The success lines of a panel drawn by :func:`plot_level_success` (for tests)."""
    return [ln for ln in ax.get_lines() if ln.get_label() == "greedy success"]
