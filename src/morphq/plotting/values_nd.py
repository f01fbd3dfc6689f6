"""The greedy policy of Fig. 6 for states of one axis or of three and more (no plane for arrows
and contours); :func:`morphq.plotting.values.figure_values` lays it out.

One axis: the greedy action (left / right) of each node against its axis, a row per level.
Three or more: each node coloured by its greedy action (one colour per axis and sign) in a
pairwise projection of the state.
"""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.lines import Line2D

from morphq.plotting._common import (
    action_names,
    axis_label,
    box_limits,
    finest_mask,
    label_axes,
)
from morphq.plotting.source import Run

__all__ = ["policy_other_dims"]


def _squares(ax: Axes, x: np.ndarray, y: np.ndarray) -> None:
    if x.size:
        ax.scatter(x, y, s=30, marker="s", facecolors="none", edgecolors="r", lw=0.9, zorder=21)


def _policy_1d(run: Run, indices: list[int], ax: Axes) -> int:
    boundary = 0
    for i in indices:
        lv = run.levels[i]
        act = lv.greedy_action()
        ok = (act >= 0) & ~lv.goal
        x = lv.nodes[ok, 0]
        right = act[ok] % 2 == 1
        y = np.full(x.shape, float(lv.level))
        ax.scatter(x[right], y[right], marker=">", color="C3", s=30, lw=0)
        ax.scatter(x[~right], y[~right], marker="<", color="C0", s=30, lw=0)
        ax.plot(lv.nodes[lv.goal, 0], np.full(lv.goal.sum(), lv.level), "x", color="k")
        bad = lv.greedy_into_boundary()
        _squares(ax, lv.nodes[bad, 0], np.full(int(bad.sum()), float(lv.level)))
        boundary += int(bad.sum())
    ax.set_yticks([run.levels[i].level for i in indices])
    ax.set_ylim(min(indices) + 0.5, max(indices) + 1.5)
    ax.invert_yaxis()
    ax.set_ylabel("level")
    ax.set_xlabel(axis_label(run.state[0]))
    names = action_names(run.state)
    ax.legend(handles=[Line2D([], [], ls="", marker="<", color="C0", label=f"move {names[0]}"),
                       Line2D([], [], ls="", marker=">", color="C3", label=f"move {names[1]}"),
                       Line2D([], [], ls="", marker="x", color="k", label="pseudogoals")],
              fontsize="small")  # fmt: skip
    return boundary


def _policy_projection(run: Run, level: int | None, indices: list[int], ax: Axes,
                       pair: tuple[int, int]) -> None:  # fmt: skip
    a, b = pair
    ndim = len(run.state)
    colors = [f"C{k}" for k in range(2 * ndim)]
    for i in indices:
        lv = run.levels[i]
        act = lv.greedy_action()
        ok = (act >= 0) & ~lv.goal
        if level is None:
            ok &= finest_mask(run, i)
        for k in range(2 * ndim):
            sel = ok & (act == k)
            ax.scatter(lv.nodes[sel, a], lv.nodes[sel, b], s=8, color=colors[k], lw=0)
        ax.scatter(lv.nodes[lv.goal, a], lv.nodes[lv.goal, b], s=10, marker="x", color="k")
        bad = lv.greedy_into_boundary() & (finest_mask(run, i) if level is None else True)
        _squares(ax, lv.nodes[bad, a], lv.nodes[bad, b])
    label_axes(ax, run, pair)
    box = run.domain if level is None else run.levels[level - 1].region
    box_limits(ax, box, pair)
    names = action_names(run.state)
    handles = [Line2D([], [], ls="", marker="o", color=colors[k], label=f"move {names[k]}")
               for k in range(2 * ndim)]  # fmt: skip
    handles.append(Line2D([], [], ls="", marker="x", color="k", label="pseudogoals"))
    ax.legend(handles=handles, fontsize="x-small", ncols=2)


def policy_other_dims(run: Run, level: int | None, ax: Axes, pair: tuple[int, int]) -> None:
    """The greedy policy of a state of one axis, or of three or more (projection ``pair``)."""
    indices = list(range(len(run.levels))) if level is None else [level - 1]
    if len(run.state) == 1:
        _policy_1d(run, indices, ax)
    else:
        _policy_projection(run, level, indices, ax, pair)
