"""The goal's coefficient over the domain, from the nodes' stored values (no aerodynamics).

:func:`plot_coefficient` draws contours of c interpolated linearly between the nodes (a
Delaunay triangulation of every level's nodes) with the goal contour c = g and the goal bands
of the first and last levels; :func:`plot_potential` draws the reward's potential
-|g - c(s)| (the paper's "ridge", see :mod:`morphq.plotting.values`).
"""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.tri import Triangulation

from morphq.plotting._common import (
    SHORT,
    axis_label,
    box_limits,
    coefficient_names,
    label_axes,
    legend_below,
    letter_panels,
    new_axes,
    pairs,
)
from morphq.plotting.learning import all_nodes
from morphq.plotting.source import Run, RunLike, as_run

__all__ = ["figure_coefficient", "plot_coefficient", "plot_potential"]


def _fixed(run: Run) -> str:
    fixed = run.config.problem.fixed()  # none for a plain box
    return ", ".join(f"{SHORT.get(p, p)} = {v:g}" for p, v in fixed.items())


def _goal_lines(ax: Axes, run: Run, tri: Triangulation, vals: np.ndarray) -> list[Line2D]:
    _, symbol, target = coefficient_names(run)
    gr1, grm = run.levels[0].goal_range, run.levels[-1].goal_range
    if not vals.min() < target < vals.max():
        return []
    ax.tricontour(tri, vals, levels=[target], colors="k", linewidths=2)
    for gr, ls in ((gr1, "--"), (grm, ":")):
        band = [v for v in (target - gr, target + gr) if vals.min() < v < vals.max()]
        if band:
            ax.tricontour(tri, vals, levels=sorted(band), colors="k", linewidths=0.9, linestyles=ls)
    return [
        Line2D([], [], color="k", lw=2, label=f"goal {symbol} = {target:g}"),
        Line2D([], [], color="k", ls="--", lw=0.9, label=f"±{gr1:g} (level 1)"),
        Line2D([], [], color="k", ls=":", lw=0.9, label=f"±{grm:g} (level {len(run.levels)})"),
    ]


def plot_coefficient(run: Run, ax: Axes | None = None, pair: tuple[int, int] = (0, 1)) -> Figure:
    """Contours of the goal's coefficient over the domain, from every level's node values.

    One state axis: the coefficient against the axis; three or more: the projection ``pair``
    as coloured nodes.
    """
    fig, ax = new_axes(ax)
    name, symbol, target = coefficient_names(run)
    pts, vals = all_nodes(run)
    if len(run.state) == 1:
        gr1 = run.levels[0].goal_range
        order = np.argsort(pts[:, 0])
        drawn = [
            *ax.plot(
                pts[order, 0], vals[order], ".-", color="C0", ms=3, label=f"{symbol} at the nodes"
            ),
            ax.axhspan(
                target - gr1, target + gr1, color="C2", alpha=0.2, label=f"±{gr1:g} (level 1)"
            ),
            ax.axhline(target, color="k", lw=1.2, label=f"goal {symbol} = {target:g}"),
        ]
        ax.set_xlabel(axis_label(run.state[0]))
        ax.set_ylabel(name)
        legend_below(ax, drawn, ncols=3, y=-0.1, fontsize="small", frameon=False)
    elif len(run.state) == 2:
        tri = Triangulation(pts[:, 0], pts[:, 1])
        cf = ax.tricontourf(tri, vals, levels=24, cmap="RdBu_r")
        cs = ax.tricontour(tri, vals, levels=12, colors="0.25", linewidths=0.4)
        ax.clabel(cs, fontsize="x-small", fmt="%.2f")
        fig.colorbar(cf, ax=ax, label=name)
        handles = _goal_lines(ax, run, tri, vals)
        ax.plot(pts[:, 0], pts[:, 1], ".", color="k", ms=0.8, alpha=0.4)
        handles.append(Line2D([], [], ls="", marker=".", color="k", ms=3, label="nodes"))
        legend_below(ax, handles, ncols=len(handles), y=-0.1, fontsize="small", frameon=False)
        box_limits(ax, run.domain, pair)
        label_axes(ax, run, pair)
    else:
        sc = ax.scatter(pts[:, pair[0]], pts[:, pair[1]], c=vals, s=6, cmap="RdBu_r", lw=0)
        fig.colorbar(sc, ax=ax, label=name)
        box_limits(ax, run.domain, pair)
        label_axes(ax, run, pair)
    where = _fixed(run)
    ax.set_title(f"{name} from the nodes' values" + (f" ({where})" if where else ""))
    return fig


def plot_potential(run: Run, ax: Axes | None = None) -> Figure:
    """The reward's potential phi(s) = -|g - c(s)| at the nodes: a ridge, 0 at c = g.

    The reward of a move s -> s' (eq. (10)) is phi(s') - phi(s).
    """
    fig, ax = new_axes(ax)
    _, symbol, target = coefficient_names(run)
    pts, vals = all_nodes(run)
    phi = -np.abs(target - vals)
    label = f"potential -|g - {symbol}|  (reward = its increase)"
    ridge = f"ridge (white) at {symbol} = {target:g}"
    if len(run.state) == 2:
        tri = Triangulation(pts[:, 0], pts[:, 1])
        cf = ax.tricontourf(tri, phi, levels=24, cmap="viridis")
        fig.colorbar(cf, ax=ax, label=label)
        if vals.min() < target < vals.max():
            ax.tricontour(tri, vals, levels=[target], colors="w", linewidths=1.2)
        box_limits(ax, run.domain, (0, 1))
        label_axes(ax, run, (0, 1))
    elif len(run.state) == 1:
        sc = ax.scatter(pts[:, 0], phi, c=phi, s=6, lw=0)
        fig.colorbar(sc, ax=ax, label=label)
        ax.set_xlabel(axis_label(run.state[0]))
        ax.set_ylabel(f"-|g - {symbol}|")
        ridge = f"ridge (the peak, 0) at {symbol} = {target:g}"
    else:  # the ridge is a surface: its nodes ringed in the projection
        sc = ax.scatter(pts[:, 0], pts[:, 1], c=phi, s=6, lw=0)
        fig.colorbar(sc, ax=ax, label=label)
        label_axes(ax, run, (0, 1))
        gr = run.levels[-1].goal_range
        on = np.abs(target - vals) <= gr
        ax.scatter(pts[on, 0], pts[on, 1], s=30, facecolors="none", edgecolors="k", lw=0.9)
        ring = Line2D([], [], ls="", marker="o", mfc="none", mec="k", ms=6)
        ring.set_label(f"{int(on.sum())} nodes on the ridge: |g - {symbol}| ≤ {gr:g}")
        legend_below(ax, [ring], ncols=1, y=-0.12, fontsize="small", frameon=False)
        ridge = f"ridge (ringed) at {symbol} = {target:g}"
    ax.set_title(f"-|g - {symbol}| from the nodes' values; {ridge}")
    return fig


def figure_coefficient(run: RunLike) -> Figure:
    """The coefficient over the domain (pairwise projections for N >= 3)."""
    run = as_run(run)
    if len(run.state) <= 2:
        fig = Figure(figsize=(8.0, 5.8), layout="constrained")
        plot_coefficient(run, ax=fig.add_subplot())
        return fig
    proj = pairs(len(run.state))
    cols = min(len(proj), 3)
    rows = -(-len(proj) // cols)
    fig = Figure(figsize=(4.2 * cols + 1, 4.2 * rows), layout="constrained")
    axes = [fig.add_subplot(rows, cols, k + 1) for k in range(len(proj))]
    for ax, pair in zip(axes, proj, strict=True):
        plot_coefficient(run, ax=ax, pair=pair)
        names = ", ".join(SHORT.get(run.state[k], run.state[k]) for k in pair)
        ax.set_title(f"projection ({names})")  # the long title once, above: it fits there
    name = coefficient_names(run)[0]
    where = _fixed(run)
    fig.suptitle(f"{name} from the nodes' values" + (f" ({where})" if where else ""))
    letter_panels(axes)
    return fig
