"""Figures of a learning run, drawn from its run directory alone (no learning, no aerodynamics).

The figures follow the intent of Lampton, Valasek & Kumar (2011):

- Fig. 5 (a), :func:`plot_success_history`: the greedy success rate at every pause (Monte Carlo
  or exact, with its 95 % interval) against the episodes used, level after level, with the
  success threshold; :func:`plot_policy_change` draws the other stopping test, delta_pi.
- Fig. 5 (b), :func:`plot_nodes`: the final distribution of nodes over the state space coloured
  by level, each level's region and pseudogoals, and the goal contour c = g.
- Fig. 6, :func:`plot_value_function` and :func:`plot_policy`: V = max_a Q(s, a) (eq. (7)) and the
  greedy policy pi(s) = argmax_a Q(s, a) (eq. (6)) at the nodes, coloured by the direction of the
  move as in the paper's Fig. 6 (b) (the angle between the x1 axis and the line from s to the
  greedy neighbour s', in coordinates normalised by the domain's extents).
- :func:`plot_coefficient`: contours of the goal's coefficient over the domain, interpolated
  linearly between the nodes' stored values, with the goal band of the first and last levels.

Every function takes a :class:`~morphq.experiment.rundir.RunData` (``load_run(path)``) and an optional
Matplotlib ``ax``, and returns the Figure; nothing calls ``pyplot``, so figures are built
without a display and without global state. Two-dimensional states get the paper's planar
figures; a one-dimensional state gets curves against its axis; three or more state axes get
pairwise projections (scatter plots, since contours and arrows need a plane).

Notes
-----
Pseudogoals are terminal: the target of an update into them is the reward alone (METHOD.md
section 5), so their value is V = 0 and they have no greedy action; the figures draw them as
markers rather than with the Q rows stored for them.

References
----------
Lampton, Valasek & Kumar, J. Control Theory Appl. 9(3):431-439, 2011, Figs. 5 and 6.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle
from matplotlib.ticker import MaxNLocator
from matplotlib.tri import Triangulation
from numpy.typing import NDArray

from morphq.experiment.runload import LevelData, RunData

__all__ = [
    "AXIS_LABELS",
    "FIGURES",
    "axis_label",
    "figure_coefficient",
    "figure_history",
    "figure_levels",
    "figure_nodes",
    "figure_policy_value",
    "learning_figures",
    "move_angles",
    "plot_coefficient",
    "plot_nodes",
    "plot_policy",
    "plot_policy_change",
    "plot_success_history",
    "plot_value_function",
]

#: Axis label, with its unit, of each state parameter.
AXIS_LABELS: dict[str, str] = {
    "thickness": "thickness t (% chord)",
    "camber": "maximum camber m (% chord)",
    "camber_pos": "location of maximum camber p (% chord)",
    "incidence": "angle of attack $\\alpha$ (deg)",
}
_SHORT = {"thickness": "t", "camber": "m", "camber_pos": "p", "incidence": "$\\alpha$"}
_COEFFICIENT = {"cl": "lift coefficient $c_l$", "cm": "pitching moment coefficient $c_{m,c/4}$"}
_COEF_SYMBOL = {"cl": "$c_l$", "cm": "$c_m$"}

#: Figure file stems written by :func:`learning_figures`, with what each shows.
FIGURES: dict[str, str] = {
    "fig5_learning": "Fig. 5: (a) success vs episode per level, (b) nodes by level, pseudogoals",
    "fig6_policy_value": "Fig. 6: (a) value function V = max Q, (b) greedy policy, all levels",
    "levels_policy_value": "V and the greedy policy of each level, in its own region",
    "coefficient": "the goal's coefficient over the domain from the nodes' values",
    "convergence": "policy change delta_pi and success per pause",
}


def axis_label(name: str) -> str:
    """Axis label with unit of a state parameter (e.g. ``thickness t (% chord)``)."""
    return AXIS_LABELS.get(name, name)


def _color(level: int) -> str:
    return f"C{(level - 1) % 10}"


def _axes(ax: Axes | None, figsize: tuple[float, float] = (6.4, 4.8)) -> tuple[Figure, Axes]:
    if ax is not None:
        return ax.get_figure(root=True), ax  # type: ignore[return-value]
    fig = Figure(figsize=figsize, layout="constrained")
    return fig, fig.add_subplot()


def _coef(run: RunData) -> tuple[str, str, float]:
    if run.config.problem.kind == "objective":  # a user's objective, not an airfoil coefficient
        return "objective value $c$", "$c$", float(run.config.goal.target)
    c = run.config.goal.coefficient
    return _COEFFICIENT.get(c, c), _COEF_SYMBOL.get(c, c), float(run.config.goal.target)


def _values_at(level: LevelData) -> NDArray[np.float64]:
    """V at the level's nodes, 0 at pseudogoals (terminal)."""
    return np.where(level.goal, 0.0, level.value_function())


def move_angles(run: RunData, level: LevelData) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Nodes with a greedy move and the move's direction angle, degrees in [0, 360).

    The angle is that of the line from node s to its greedy neighbour s' against the first
    state axis, in coordinates normalised by the domain's extents (the paper's Fig. 6 (b)
    colouring). Pseudogoals, nodes whose moves are all noted, and nodes whose greedy move has
    no neighbour (:meth:`~morphq.experiment.rundir.LevelData.greedy_into_boundary`) are left out.

    Returns
    -------
    index : (k,) int64 array
        The nodes whose greedy move leads to a neighbour.
    angle : (k,) float64 array
        The move's angle, degrees, counter-clockwise from the first axis (needs N >= 2).
    """
    action = level.greedy_action()
    index = np.flatnonzero((action >= 0) & ~level.goal)
    target = level.neighbors[index, action[index]]
    index, target = index[target >= 0], target[target >= 0]
    extent = run.domain[1] - run.domain[0]
    d = (level.nodes[target] - level.nodes[index]) / extent
    angle = np.degrees(np.arctan2(d[:, 1], d[:, 0])) % 360.0 if d.shape[1] >= 2 else d[:, 0]
    return index.astype(np.int64), angle


def _inside(points: NDArray[np.float64], region: NDArray[np.float64]) -> NDArray[np.bool_]:
    return np.all((points >= region[0]) & (points <= region[1]), axis=1)


def _finest_mask(run: RunData, j: int) -> NDArray[np.bool_]:
    """Nodes of level index j (0-based) not covered by the region of the next level."""
    level = run.levels[j]
    if j + 1 < len(run.levels):
        return ~_inside(level.nodes, run.levels[j + 1].region)
    return np.ones(level.nodes.shape[0], dtype=bool)


def _label_axes(ax: Axes, run: RunData, pair: tuple[int, int]) -> None:
    ax.set_xlabel(axis_label(run.state[pair[0]]))
    ax.set_ylabel(axis_label(run.state[pair[1]]))


def _domain_limits(ax: Axes, run: RunData, pair: tuple[int, int]) -> None:
    lo, hi = run.domain
    pad = 0.02 * (hi - lo)
    ax.set_xlim(lo[pair[0]] - pad[pair[0]], hi[pair[0]] + pad[pair[0]])
    ax.set_ylim(lo[pair[1]] - pad[pair[1]], hi[pair[1]] + pad[pair[1]])


def _pairs(n: int) -> list[tuple[int, int]]:
    return list(itertools.combinations(range(n), 2))


# --------------------------------------------------------------------------------------------
# Fig. 5 (a): the stopping tests against episodes


def _level_starts(run: RunData) -> list[int]:
    starts, total = [], 0
    for level in run.levels:
        starts.append(total)
        total += int(level.info.get("episodes", 0))
    return starts


def plot_success_history(run: RunData, ax: Axes | None = None) -> Figure:
    """Fig. 5 (a): greedy success rate at every pause against episodes, level after level.

    Each level is a line in its colour with its 95 % interval shaded; the x axis counts episodes
    over all levels (a dotted line where each level starts); a star marks the first pause of
    each level whose success reached the threshold (dashed line).
    """
    fig, ax = _axes(ax)
    h = run.history
    starts = _level_starts(run)
    threshold = 100 * run.config.stopping.success
    for level, start in zip(run.levels, starts, strict=True):
        j = level.level
        m = h["level"] == j
        x = h["total_episode"][m] if "total_episode" in h else start + h["episode"][m]
        c = _color(j)
        method = level.info.get("success_method", "monte_carlo")
        ax.fill_between(
            x, 100 * h["success_low"][m], 100 * h["success_high"][m], color=c, alpha=0.2
        )
        ax.plot(
            x,
            100 * h["success"][m],
            "o-",
            color=c,
            ms=3,
            lw=1.2,
            label=f"level {j}: {level.nodes.shape[0]} nodes, gr ±{level.goal_range:g}"
            + (" (exact)" if method == "exact" else ""),
        )
        first = level.info.get("first_success_episode")
        if first is not None:
            k = np.flatnonzero(h["episode"][m] == first)
            if k.size:
                ax.plot(x[k[0]], 100 * h["success"][m][k[0]], "*", color=c, ms=12, mec="k", mew=0.6)
        if start > 0:
            ax.axvline(start, color="0.5", ls=":", lw=1)
    ax.axhline(threshold, color="k", ls="--", lw=0.9, label=f"threshold {threshold:g} %")
    ax.plot([], [], "*", color="0.6", mec="k", ms=10, label="first pause at threshold")
    ax.set_xlabel("episodes (cumulative over levels)")
    methods = {lv.info.get("success_method", "monte_carlo") for lv in run.levels}
    how = "exact over all non-goal nodes" if methods == {"exact"} else "Monte Carlo rollouts"
    ax.set_ylabel(f"greedy success rate (%), {how}")
    ax.set_ylim(-2, 103)
    ax.set_xlim(left=0)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right", fontsize="small")
    ax.set_title("(a) success of the greedy policy at each pause")
    return fig


def plot_policy_change(run: RunData, ax: Axes | None = None) -> Figure:
    """The direct policy comparison delta_pi (% of non-goal nodes changed) at every pause."""
    fig, ax = _axes(ax)
    h = run.history
    starts = _level_starts(run)
    limit = 100 * run.config.stopping.policy_change
    change = 100 * h["policy_change"]
    positive = change[np.isfinite(change) & (change > 0)]
    floor = 0.5 * min(limit / 10, float(positive.min()) if positive.size else limit / 10)
    for level, start in zip(run.levels, starts, strict=True):
        m = h["level"] == level.level
        x = h["total_episode"][m] if "total_episode" in h else start + h["episode"][m]
        y = change[m]
        ok = np.isfinite(y)
        c = _color(level.level)
        # a change of 0 cannot be drawn on a log axis: drawn at the floor as a triangle
        ax.plot(x[ok], np.maximum(y[ok], floor), "-", color=c, lw=1.2, label=f"level {level.level}")
        ax.plot(x[ok & (y > 0)], y[ok & (y > 0)], "o", color=c, ms=3)
        ax.plot(x[ok & (y == 0)], np.full(int((ok & (y == 0)).sum()), floor), "v", color=c, ms=5)
        if start > 0:
            ax.axvline(start, color="0.5", ls=":", lw=1)
    ax.axhline(limit, color="k", ls="--", lw=0.9, label=f"threshold {limit:g} %")
    ax.plot([], [], "v", color="0.5", label="no change (0 %)")
    ax.set_yscale("log")
    ax.set_ylim(bottom=0.8 * floor)
    ax.set_xlim(left=0)
    ax.set_xlabel("episodes (cumulative over levels)")
    ax.set_ylabel("policy change δπ (% of non-goal nodes)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")
    ax.set_title("direct policy comparison at each pause")
    return fig


# --------------------------------------------------------------------------------------------
# Fig. 5 (b): nodes by level


def plot_nodes(
    run: RunData, ax: Axes | None = None, pair: tuple[int, int] = (0, 1), legend: bool = True
) -> Figure:
    """Fig. 5 (b): every level's nodes coloured by level, its region, and its pseudogoals.

    With two or more state axes, the projection on the axes ``pair``; a black line is the goal
    contour c = g interpolated between all nodes' values (two axes only). With one state axis,
    the nodes of each level on a row of their own. ``legend`` False leaves the legend out (a
    figure of several projections draws one for all).
    """
    fig, ax = _axes(ax)
    _, symbol, target = _coef(run)
    ndim = len(run.state)
    sizes = [28.0, 10.0, 3.0, 1.5]
    if ndim == 1:
        for level in run.levels:
            j = level.level
            x = level.nodes[:, 0]
            ax.plot(x, np.full_like(x, j), "|", color=_color(j), ms=12, label=f"level {j}")
            ax.plot(x[level.goal], np.full(level.goal.sum(), j), "o", mfc="none", mec="k", ms=8)
        ax.set_yticks([lv.level for lv in run.levels])
        ax.set_ylabel("level")
        ax.set_xlabel(axis_label(run.state[0]))
        ax.set_ylim(0.5, len(run.levels) + 0.5)
        ax.invert_yaxis()
        ax.set_title("(b) nodes by level; circles: pseudogoals")
        return fig
    a, b = pair
    handles = []
    for level in run.levels:
        j = level.level
        c = _color(j)
        s = sizes[min(j - 1, len(sizes) - 1)]
        p = level.nodes
        ax.scatter(p[:, a], p[:, b], s=s, color=c, lw=0, zorder=2 + j)
        g = level.goal
        ax.scatter(p[g, a], p[g, b], s=3 * s + 6, color=c, edgecolors="k", lw=0.6, zorder=10 + j)
        lo, hi = level.region
        ax.add_patch(
            Rectangle((lo[a], lo[b]), hi[a] - lo[a], hi[b] - lo[b], fill=False, ec=c, ls="--", lw=1)
        )
        handles.append(
            Line2D([], [], ls="", marker="o", color=c, ms=5,
                   label=f"level {j}: {p.shape[0]} nodes, {int(g.sum())} pseudogoals "
                         f"(|{symbol} - {target:g}| ≤ {level.goal_range:g})")
        )  # fmt: skip
    handles.append(
        Line2D([], [], ls="", marker="o", mfc="0.7", mec="k", ms=6, label="pseudogoals (ringed)")
    )
    handles.append(Line2D([], [], ls="--", color="0.3", label="level regions"))
    if ndim == 2:
        pts, vals = _all_nodes(run)
        if len(pts) >= 3 and vals.min() < target < vals.max():
            ax.tricontour(Triangulation(pts[:, 0], pts[:, 1]), vals, levels=[target],
                          colors="k", linewidths=1.0, zorder=1)  # fmt: skip
            handles.append(Line2D([], [], color="k", lw=1, label=f"{symbol} = {target:g}"))
    _domain_limits(ax, run, pair)
    _label_axes(ax, run, pair)
    if legend:
        ax.legend(handles=handles, fontsize="small", loc="upper center",
                  bbox_to_anchor=(0.5, -0.11), ncols=2)  # fmt: skip
    total = sum(lv.nodes.shape[0] for lv in run.levels)
    ax.set_title(f"(b) final distribution of nodes ({total} in all)")
    ax._morphq_handles = handles  # type: ignore[attr-defined]  # for a shared figure legend
    return fig


def _all_nodes(run: RunData) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """All levels' nodes and coefficient values, duplicates (same coordinates) dropped."""
    pts = np.concatenate([lv.nodes for lv in run.levels])
    vals = np.concatenate([lv.values for lv in run.levels])
    _, keep = np.unique(pts, axis=0, return_index=True)
    keep = np.sort(keep)
    return pts[keep], vals[keep]


# --------------------------------------------------------------------------------------------
# Fig. 6: value function and greedy policy


def _value_norm(run: RunData, levels: Sequence[LevelData]) -> Normalize:
    vs = np.concatenate([_values_at(lv) for lv in levels])
    vs = vs[np.isfinite(vs)]
    lo, hi = (float(vs.min()), float(vs.max())) if vs.size else (0.0, 1.0)
    if hi <= lo:
        hi = lo + 1e-12
    return Normalize(lo, hi)


def _value_levels(norm: Normalize) -> NDArray[np.float64]:
    lo, hi = float(norm.vmin), float(norm.vmax)  # type: ignore[arg-type]
    return np.asarray(MaxNLocator(20).tick_values(lo, hi), dtype=np.float64)


def plot_value_function(
    run: RunData,
    level: int | None = None,
    ax: Axes | None = None,
    pair: tuple[int, int] = (0, 1),
    colorbar: bool = True,
) -> Figure:
    """Fig. 6 (a): the value function V(s) = max_a Q(s, a) at the nodes (0 at pseudogoals).

    Parameters
    ----------
    run : RunData
        The run.
    level : int or None
        Draw this level (1-based) in its own region; None layers every level over the domain,
        each finer level over the region it covers (the values the hierarchical controller uses).
    ax : Axes or None
        Where to draw; a new figure if None.
    pair : (int, int)
        The two state axes to draw, for states of three or more axes (a projection, drawn as
        coloured nodes since a projection has no surface).
    colorbar : bool
        Add a colour bar.
    """
    fig, ax = _axes(ax)
    chosen = list(run.levels) if level is None else [run.levels[level - 1]]
    norm = _value_norm(run, chosen)
    ndim = len(run.state)
    mappable: Any = None
    if ndim == 1:
        for lv in chosen:
            order = np.argsort(lv.nodes[:, 0])
            v = _values_at(lv)
            ax.plot(lv.nodes[order, 0], v[order], ".-", color=_color(lv.level), ms=4,
                    label=f"level {lv.level}")  # fmt: skip
        ax.set_xlabel(axis_label(run.state[0]))
        ax.set_ylabel("value V = max Q")
        ax.legend(fontsize="small")
    else:
        a, b = pair
        for lv in chosen:
            j = lv.nodes.shape[0]
            v = _values_at(lv)
            keep = np.isfinite(v)
            if ndim == 2 and keep.sum() >= 3 and j >= 3:
                tri = Triangulation(lv.nodes[keep, a], lv.nodes[keep, b])
                mappable = ax.tricontourf(tri, v[keep], levels=_value_levels(norm), cmap="viridis",
                                          norm=norm, zorder=lv.level)  # fmt: skip
                ax.scatter(lv.nodes[:, a], lv.nodes[:, b], s=1.5, color="w", alpha=0.5, lw=0,
                           zorder=lv.level)  # fmt: skip
            else:
                mappable = ax.scatter(lv.nodes[keep, a], lv.nodes[keep, b], c=v[keep], s=12,
                                      cmap="viridis", norm=norm, lw=0, zorder=lv.level)  # fmt: skip
            g = lv.goal
            ax.scatter(lv.nodes[g, a], lv.nodes[g, b], s=10, marker="x", color="r", lw=0.8,
                       zorder=20)  # fmt: skip
            if level is None:
                lo, hi = lv.region
                ax.add_patch(Rectangle((lo[a], lo[b]), hi[a] - lo[a], hi[b] - lo[b], fill=False,
                                       ec="w", ls="--", lw=0.8, zorder=19))  # fmt: skip
        _label_axes(ax, run, pair)
        if level is None:
            _domain_limits(ax, run, pair)
        else:
            _region_limits(ax, chosen[0], pair)
        if colorbar and mappable is not None:
            fig.colorbar(mappable, ax=ax, label="value V = max_a Q(s, a)")
        ax.plot([], [], "x", color="r", label="pseudogoals (terminal, V = 0)")
        ax.legend(fontsize="small", loc="upper right")
    which = "all levels" if level is None else _level_name(run, level)
    ax.set_title(f"(a) value function, {which}")
    return fig


def _level_name(run: RunData, level: int) -> str:
    reason = run.levels[level - 1].info.get("stop_reason")
    unlearned = {"no_pseudogoals": "no pseudogoals, not learned", "all_goal": "all pseudogoals"}
    return f"level {level}" + (f" ({unlearned[reason]})" if reason in unlearned else "")


def _region_limits(ax: Axes, level: LevelData, pair: tuple[int, int]) -> None:
    lo, hi = level.region
    pad = 0.02 * (hi - lo)
    ax.set_xlim(lo[pair[0]] - pad[pair[0]], hi[pair[0]] + pad[pair[0]])
    ax.set_ylim(lo[pair[1]] - pad[pair[1]], hi[pair[1]] + pad[pair[1]])


_BOUNDARY_STYLE: dict[str, Any] = {
    "marker": "s",
    "facecolors": "none",
    "edgecolors": "r",
    "lw": 0.9,
}
_BOUNDARY_LABEL = "greedy move into a boundary (a greedy rollout fails)"


def _boundary_markers(
    ax: Axes, lv: LevelData, mask: NDArray[np.bool_], x: NDArray[np.float64], y: NDArray[np.float64]
) -> int:
    """Mark the nodes of ``mask`` whose greedy move has no neighbour; return how many."""
    bad = lv.greedy_into_boundary() & mask
    if bad.any():
        ax.scatter(x[bad], y[bad], s=30, zorder=21, **_BOUNDARY_STYLE)
    return int(bad.sum())


def _boundary_handle() -> Line2D:
    return Line2D([], [], ls="", marker="s", mfc="none", mec="r", label=_BOUNDARY_LABEL)


def _action_names(run: RunData) -> list[str]:
    return [f"{s}{_SHORT.get(p, p)}" for p in run.state for s in ("-", "+")]


def plot_policy(
    run: RunData,
    level: int | None = None,
    ax: Axes | None = None,
    pair: tuple[int, int] = (0, 1),
    colorbar: bool = True,
) -> Figure:
    """Fig. 6 (b): the greedy policy, an arrow per node toward its greedy neighbour.

    Arrows have a common length (60 % of the level's mean node spacing) and are coloured by the
    move's direction (:func:`move_angles`), with a cyclic colour map as in the paper. ``level``
    None draws every level, each one only outside the region of the next finer level. For three
    or more state axes, the projection on ``pair`` shows each node coloured by its greedy action
    (one colour per axis and sign); for one state axis, the action (left/right) against the axis.
    Red squares mark nodes whose greedy move has no neighbour (never tried while learning, so
    not noted): a greedy rollout from there fails.
    """
    fig, ax = _axes(ax)
    indices = range(len(run.levels)) if level is None else [level - 1]
    ndim = len(run.state)
    names = _action_names(run)
    boundary = 0
    if ndim == 1:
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
            level_y = np.full(lv.nodes.shape[0], float(lv.level))
            boundary += _boundary_markers(ax, lv, ~lv.goal, lv.nodes[:, 0], level_y)
        ax.set_yticks([run.levels[i].level for i in indices])
        ax.set_ylim(min(indices) + 0.5, max(indices) + 1.5)
        ax.invert_yaxis()
        ax.set_ylabel("level")
        ax.set_xlabel(axis_label(run.state[0]))
        ax.legend(
            handles=[
                Line2D([], [], ls="", marker="<", color="C0", label=f"move {names[0]}"),
                Line2D([], [], ls="", marker=">", color="C3", label=f"move {names[1]}"),
                Line2D([], [], ls="", marker="x", color="k", label="pseudogoals"),
                *([_boundary_handle()] if boundary else []),
            ],
            fontsize="small",
        )
    elif ndim == 2:
        a, b = pair
        extent = run.domain[1] - run.domain[0]
        mappable: Any = None
        for i in indices:
            lv = run.levels[i]
            idx, angle = move_angles(run, lv)
            if level is None:
                keep = _finest_mask(run, i)[idx]
                idx, angle = idx[keep], angle[keep]
            reg = lv.region[1] - lv.region[0]
            spacing = math.sqrt(float(np.prod(reg / extent)) / max(lv.nodes.shape[0], 1))
            length = 0.6 * spacing * extent
            u = np.cos(np.radians(angle)) * length[a]
            w = np.sin(np.radians(angle)) * length[b]
            mappable = ax.quiver(lv.nodes[idx, a] - u / 2, lv.nodes[idx, b] - w / 2, u, w, angle,
                                 cmap="hsv", norm=Normalize(0, 360), angles="xy", scale_units="xy",
                                 scale=1, width=0.003, headwidth=4, headlength=4, zorder=lv.level,
                                 pivot="tail")  # fmt: skip
            g = lv.goal
            ax.scatter(lv.nodes[g, a], lv.nodes[g, b], s=8, color="k", zorder=20)
            shown = _finest_mask(run, i) if level is None else np.ones(g.shape, dtype=bool)
            boundary += _boundary_markers(ax, lv, shown, lv.nodes[:, a], lv.nodes[:, b])
            if level is None:
                lo, hi = lv.region
                ax.add_patch(Rectangle((lo[a], lo[b]), hi[a] - lo[a], hi[b] - lo[b], fill=False,
                                       ec="0.3", ls="--", lw=0.8, zorder=19))  # fmt: skip
        _label_axes(ax, run, pair)
        if level is None:
            _domain_limits(ax, run, pair)
        else:
            _region_limits(ax, run.levels[level - 1], pair)
        if colorbar and mappable is not None:
            cb = fig.colorbar(mappable, ax=ax, ticks=[0, 90, 180, 270, 360])
            cb.set_label("direction of the greedy move (deg from the first axis)")
            cb.ax.set_yticklabels([f"0 ({names[1]})", f"90 ({names[3]})", f"180 ({names[0]})",
                                   f"270 ({names[2]})", "360"])  # fmt: skip
        ax.plot([], [], "o", color="k", ms=3, label="pseudogoals")
        if boundary:
            ax.scatter([], [], s=30, label=_BOUNDARY_LABEL, **_BOUNDARY_STYLE)
        ax.legend(fontsize="small", loc="upper right")
    else:
        a, b = pair
        colors = [f"C{k}" for k in range(2 * ndim)]
        for i in indices:
            lv = run.levels[i]
            act = lv.greedy_action()
            ok = (act >= 0) & ~lv.goal
            if level is None:
                ok &= _finest_mask(run, i)
            for k in range(2 * ndim):
                sel = ok & (act == k)
                ax.scatter(lv.nodes[sel, a], lv.nodes[sel, b], s=8, color=colors[k], lw=0)
            ax.scatter(lv.nodes[lv.goal, a], lv.nodes[lv.goal, b], s=10, marker="x", color="k")
            shown = _finest_mask(run, i) if level is None else np.ones(lv.goal.shape, dtype=bool)
            boundary += _boundary_markers(ax, lv, shown, lv.nodes[:, a], lv.nodes[:, b])
        _label_axes(ax, run, pair)
        if level is None:
            _domain_limits(ax, run, pair)
        else:
            _region_limits(ax, run.levels[level - 1], pair)
        handles = [Line2D([], [], ls="", marker="o", color=colors[k], label=f"move {names[k]}")
                   for k in range(2 * ndim)]  # fmt: skip
        handles.append(Line2D([], [], ls="", marker="x", color="k", label="pseudogoals"))
        if boundary:
            handles.append(_boundary_handle())
        ax.legend(handles=handles, fontsize="x-small", ncols=2)
    which = "all levels" if level is None else _level_name(run, level)
    ax.set_title(f"(b) greedy policy, {which}")
    return fig


# --------------------------------------------------------------------------------------------
# the coefficient over the domain


def plot_coefficient(
    run: RunData, ax: Axes | None = None, pair: tuple[int, int] = (0, 1)
) -> Figure:
    """Contours of the goal's coefficient over the domain, from every level's node values.

    The coefficient is interpolated linearly on a Delaunay triangulation of all nodes (no
    aerodynamic evaluation); the goal contour c = g is drawn thick, with the goal band
    g ± gr of the first and the last level. One state axis: the coefficient against the axis;
    three or more: the projection on ``pair`` as coloured nodes.
    """
    fig, ax = _axes(ax)
    name, symbol, target = _coef(run)
    gr1, grm = run.levels[0].goal_range, run.levels[-1].goal_range
    pts, vals = _all_nodes(run)
    ndim = len(run.state)
    if ndim == 1:
        order = np.argsort(pts[:, 0])
        ax.plot(pts[order, 0], vals[order], ".-", color="C0", ms=3, label=f"{symbol} at the nodes")
        ax.axhspan(target - gr1, target + gr1, color="C2", alpha=0.2, label=f"±{gr1:g} (level 1)")
        ax.axhline(target, color="k", lw=1.2, label=f"goal {symbol} = {target:g}")
        ax.set_xlabel(axis_label(run.state[0]))
        ax.set_ylabel(name)
        ax.legend(fontsize="small")
    elif ndim == 2:
        a, b = pair
        tri = Triangulation(pts[:, a], pts[:, b])
        cf = ax.tricontourf(tri, vals, levels=24, cmap="RdBu_r")
        cs = ax.tricontour(tri, vals, levels=12, colors="0.25", linewidths=0.4)
        ax.clabel(cs, fontsize="x-small", fmt="%.2f")
        fig.colorbar(cf, ax=ax, label=name)
        handles = []
        if vals.min() < target < vals.max():
            ax.tricontour(tri, vals, levels=[target], colors="k", linewidths=2)
            handles.append(Line2D([], [], color="k", lw=2, label=f"goal {symbol} = {target:g}"))
            for gr, ls in ((gr1, "--"), (grm, ":")):
                band = [v for v in (target - gr, target + gr) if vals.min() < v < vals.max()]
                if band:
                    ax.tricontour(tri, vals, levels=sorted(band), colors="k", linewidths=0.9,
                                  linestyles=ls)  # fmt: skip
            handles.append(Line2D([], [], color="k", ls="--", lw=0.9, label=f"±{gr1:g} (level 1)"))
            handles.append(Line2D([], [], color="k", ls=":", lw=0.9,
                                  label=f"±{grm:g} (level {len(run.levels)})"))  # fmt: skip
        ax.plot(pts[:, a], pts[:, b], ".", color="k", ms=0.8, alpha=0.4)
        handles.append(Line2D([], [], ls="", marker=".", color="k", ms=3, label="nodes"))
        ax.legend(handles=handles, fontsize="small", loc="upper right", framealpha=0.9)
        _domain_limits(ax, run, pair)
        _label_axes(ax, run, pair)
    else:
        a, b = pair
        sc = ax.scatter(pts[:, a], pts[:, b], c=vals, s=6, cmap="RdBu_r", lw=0)
        fig.colorbar(sc, ax=ax, label=name)
        _domain_limits(ax, run, pair)
        _label_axes(ax, run, pair)
    fixed = [p for p in ("thickness", "camber", "camber_pos", "incidence") if p not in run.state]
    if run.config.problem.kind == "objective":
        fixed = []  # no airfoil parameters are held constant
    where = ", ".join(
        f"{_SHORT[p]} = {getattr(run.config.problem, p):g}" for p in fixed
    )  # the parameters held constant
    ax.set_title(f"{name} from the nodes' values" + (f" ({where})" if where else ""))
    return fig


# --------------------------------------------------------------------------------------------
# whole figures


def _grid(n_panels: int, size: float = 4.2) -> tuple[Figure, list[Axes]]:
    cols = min(n_panels, 3)
    rows = math.ceil(n_panels / cols)
    fig = Figure(figsize=(size * cols + 1, size * rows), layout="constrained")
    axes = [fig.add_subplot(rows, cols, k + 1) for k in range(n_panels)]
    return fig, axes


def figure_history(run: RunData) -> Figure:
    """The two stopping tests at every pause: success (top) and policy change (bottom)."""
    fig = Figure(figsize=(8, 7), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True)
    plot_success_history(run, ax=top)
    plot_policy_change(run, ax=bottom)
    top.set_xlabel("")
    return fig


def figure_nodes(run: RunData) -> Figure:
    """Fig. 5: (a) success per level, (b) the nodes by level (pairwise for N >= 3)."""
    ndim = len(run.state)
    if ndim <= 2:
        fig = Figure(figsize=(13, 6.4), layout="constrained")
        a, b = fig.subplots(1, 2)
        plot_success_history(run, ax=a)
        plot_nodes(run, ax=b)
        return fig
    pairs = _pairs(ndim)
    cols = min(len(pairs), 3)
    rows = math.ceil(len(pairs) / cols)
    fig = Figure(figsize=(4.6 * cols + 1, 4.4 * (rows + 1) + 0.8), layout="constrained")
    subfigures: Any = fig.subfigures(2, 1, height_ratios=[1, rows])
    top, bottom = subfigures
    plot_success_history(run, ax=top.add_subplot())
    axes = bottom.subplots(rows, cols, squeeze=False).ravel()
    for ax, pair in zip(axes, pairs, strict=False):
        plot_nodes(run, ax=ax, pair=pair, legend=False)
        ax.set_title("")
    for ax in axes[len(pairs) :]:
        ax.set_axis_off()
    total = sum(lv.nodes.shape[0] for lv in run.levels)
    bottom.suptitle(f"(b) final distribution of nodes ({total} in all), pairwise projections")
    bottom.legend(handles=axes[0]._morphq_handles, loc="outside lower center", ncols=3,
                  fontsize="small")  # fmt: skip
    return fig


def figure_policy_value(run: RunData) -> Figure:
    """Fig. 6: (a) V over all levels, (b) the greedy policy over all levels."""
    ndim = len(run.state)
    if ndim <= 2:
        fig = Figure(figsize=(14, 5.6), layout="constrained")
        a, b = fig.subplots(1, 2)
        plot_value_function(run, ax=a)
        plot_policy(run, ax=b)
        return fig
    pairs = _pairs(ndim)
    fig = Figure(figsize=(4.5 * len(pairs) + 1, 8.5), layout="constrained")
    axes = fig.subplots(2, len(pairs), squeeze=False)
    for k, pair in enumerate(pairs):
        plot_value_function(run, level=len(run.levels), ax=axes[0, k], pair=pair)
        plot_policy(run, level=len(run.levels), ax=axes[1, k], pair=pair)
    fig.suptitle(f"final level {len(run.levels)}: projections of the state space")
    return fig


def figure_levels(run: RunData) -> Figure:
    """V (top row) and the greedy policy (bottom row) of each level in its own region."""
    m = len(run.levels)
    fig = Figure(figsize=(5.2 * m + 1, 9), layout="constrained")
    axes = fig.subplots(2, m, squeeze=False)
    for k, lv in enumerate(run.levels):
        plot_value_function(run, level=lv.level, ax=axes[0, k])
        plot_policy(run, level=lv.level, ax=axes[1, k])
    return fig


def figure_coefficient(run: RunData) -> Figure:
    """The coefficient over the domain (pairwise projections for N >= 3)."""
    ndim = len(run.state)
    if ndim <= 2:
        fig = Figure(figsize=(7.5, 5.6), layout="constrained")
        plot_coefficient(run, ax=fig.add_subplot())
        return fig
    pairs = _pairs(ndim)
    fig, axes = _grid(len(pairs))
    for ax, pair in zip(axes, pairs, strict=True):
        plot_coefficient(run, ax=ax, pair=pair)
    return fig


def learning_figures(run: RunData) -> dict[str, Figure]:
    """Every figure of a run, keyed by the file stems of :data:`FIGURES`."""
    return {
        "fig5_learning": figure_nodes(run),
        "fig6_policy_value": figure_policy_value(run),
        "levels_policy_value": figure_levels(run),
        "coefficient": figure_coefficient(run),
        "convergence": figure_history(run),
    }
