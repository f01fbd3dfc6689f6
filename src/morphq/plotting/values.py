"""Fig. 6 of the paper from a run: the value function V and the greedy policy.

- Fig. 6 (a), :func:`plot_value_function`: V(s) = max_a Q(s, a) (eq. (7)) at the nodes, 0 at
  the pseudogoals (terminal).
- Fig. 6 (b), :func:`plot_policy`: the greedy policy pi(s) = argmax_a Q(s, a) (eq. (6)), an
  arrow per node toward its greedy neighbour, coloured by the move's direction as in the paper
  (the angle between the x1 axis and the line from s to s', in coordinates normalised by the
  domain's extents; :func:`move_angles`).
- :func:`figure_paper_view`: the paper's view of Fig. 6 (a), where the goal is a ridge.
- States of one axis or of three and more (no plane for arrows and contours),
  :func:`policy_other_dims`: the greedy action (left / right) of each node against its axis, a
  row per level; or each node coloured by its greedy action in a pairwise projection.

Trough or ridge
---------------
The reward (eq. (10)) is r = |g - c_{n-1}| - |g - c_n| = phi(s_n) - phi(s_{n-1}) with the
potential phi(s) = -|g - c(s)|: the increase of phi along a move. phi has a *ridge* at c = g
(its maximum, 0), which is what the paper describes ("the ridge ... is effectively the goal ...
where the reward function approaches 0"). V, the discounted sum of the rewards still to come,
is 0 at the goal (nothing left to gain) and grows with the distance to it: a *trough*; with no
discounting it would be exactly |g - c(s)|, i.e. -phi. So both pictures say the same: our
Fig. 6 (a) draws V as defined by eq. (7); :func:`figure_paper_view` draws -V and phi, labelled
as such, for a side-by-side reading with the paper.

Arrows never overlap: each arrow is centred on its node and no longer than 0.9 times the
distance, on the page, to the nearest other drawn node; where that is too short to read at the
panel's size the node is drawn as a dot of its direction's colour and a zoomed panel of the
final level (:func:`figure_values`) shows its arrows.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator
from matplotlib.tri import Triangulation
from numpy.typing import NDArray

from morphq.plotting._common import (
    action_names,
    axis_label,
    box_limits,
    finest_mask,
    label_axes,
    legend_below,
    letter_panels,
    level_color,
    level_name,
    new_axes,
    pairs,
    region_patch,
)
from morphq.plotting.source import Level, Run, RunLike, as_run, greedy

__all__ = [
    "ARROW_MIN",
    "arrow_lengths",
    "figure_levels",
    "figure_paper_view",
    "figure_values",
    "move_angles",
    "plot_policy",
    "plot_value_function",
    "policy_other_dims",
    "values_at",
]


#: Top of a one-axis panel's legend below it, axes fraction: under the axis label.
LEGEND_Y_1D = -0.12


def _squares(ax: Axes, x: np.ndarray, y: np.ndarray) -> None:
    if x.size:
        ax.scatter(x, y, s=30, marker="s", facecolors="none", edgecolors="r", lw=0.9, zorder=21)


def _policy_1d(run: Run, indices: list[int], ax: Axes) -> int:
    boundary = 0
    for i in indices:
        lv = run.levels[i]
        act = greedy(lv)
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
    handles = [
        Line2D([], [], ls="", marker="<", color="C0", label=f"move {names[0]}"),
        Line2D([], [], ls="", marker=">", color="C3", label=f"move {names[1]}"),
        Line2D([], [], ls="", marker="x", color="k", label="pseudogoals"),
    ]
    legend_below(ax, handles, ncols=3, y=LEGEND_Y_1D, fontsize="small", frameon=False)
    return boundary


def _policy_projection(
    run: Run, level: int | None, indices: list[int], ax: Axes, pair: tuple[int, int]
) -> None:
    a, b = pair
    ndim = len(run.state)
    colors = [f"C{k}" for k in range(2 * ndim)]
    for i in indices:
        lv = run.levels[i]
        act = greedy(lv)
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
    handles = [
        Line2D([], [], ls="", marker="o", color=colors[k], label=f"move {names[k]}")
        for k in range(2 * ndim)
    ]
    handles.append(Line2D([], [], ls="", marker="x", color="k", label="pseudogoals"))
    style = {"fontsize": "x-small", "frameon": False, "columnspacing": 1.0, "handletextpad": 0.3}
    legend_below(ax, handles, ncols=4, y=-0.15, **style)  # on the panel it would cover dots


def policy_other_dims(run: Run, level: int | None, ax: Axes, pair: tuple[int, int]) -> None:
    """The greedy policy of a state of one axis, or of three or more (projection ``pair``)."""
    indices = list(range(len(run.levels))) if level is None else [level - 1]
    if len(run.state) == 1:
        _policy_1d(run, indices, ax)
    else:
        _policy_projection(run, level, indices, ax, pair)


#: Shortest arrow drawn, inches on the page; shorter ones become dots.
ARROW_MIN = 0.06


def values_at(level: Level) -> NDArray[np.float64]:
    """V at the level's nodes, 0 at pseudogoals (terminal)."""
    return np.where(level.goal, 0.0, level.value_function())


def move_angles(run: Run, level: Level) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Nodes with a greedy move and the move's direction angle, degrees in [0, 360).

    The angle is that of the line from node s to its greedy neighbour s' against the first
    state axis, in coordinates normalised by the domain's extents (the paper's Fig. 6 (b)
    colouring). Pseudogoals, nodes whose moves are all noted, and nodes whose greedy move has
    no neighbour are left out.
    """
    action = greedy(level)
    index = np.flatnonzero((action >= 0) & ~level.goal)
    target = level.neighbors[index, action[index]]
    index, target = index[target >= 0], target[target >= 0]
    extent = run.domain[1] - run.domain[0]
    d = (level.nodes[target] - level.nodes[index]) / extent
    angle = np.degrees(np.arctan2(d[:, 1], d[:, 0])) % 360.0 if d.shape[1] >= 2 else d[:, 0]
    return index.astype(np.int64), angle


def arrow_lengths(page: NDArray[np.float64], typical: float) -> NDArray[np.float64]:
    """Arrow lengths that cannot overlap: min(typical, 0.9 x distance to the nearest point).

    ``page`` are the drawn points in page coordinates (inches).
    Arrows centred on their points with these lengths lie in disjoint discs.
    """
    if page.shape[0] < 2:
        return np.full(page.shape[0], typical)
    return np.minimum(typical, 0.9 * _nearest_distances(page))


def _nearest_distances(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Each point's distance to its nearest other point (``cKDTree``, imported here: in the
    worker that draws the policy, not before the first figure)."""
    from scipy.spatial import cKDTree

    out: NDArray[np.float64] = cKDTree(points).query(points, k=2)[0][:, 1]
    return out


def _value_norm(levels: Sequence[Level]) -> Normalize:
    vs = np.concatenate([values_at(lv) for lv in levels])
    vs = vs[np.isfinite(vs)]
    lo, hi = (float(vs.min()), float(vs.max())) if vs.size else (0.0, 1.0)
    return Normalize(lo, hi if hi > lo else lo + 1e-12)


def plot_value_function(
    run: Run,
    level: int | None = None,
    ax: Axes | None = None,
    pair: tuple[int, int] = (0, 1),
    colorbar: bool = True,
    sign: float = 1.0,
) -> Figure:
    """Fig. 6 (a): V(s) = max_a Q(s, a) at the nodes (0 at pseudogoals), filled contours.

    ``level`` None layers every level over the domain, each finer level over the region it
    covers; an int draws that level (1-based) in its own region. ``sign`` -1 draws -V (the
    paper's ridge; see the module docstring). Three or more state axes: coloured nodes in the
    projection ``pair``; one axis: V against it.
    """
    fig, ax = new_axes(ax)
    chosen = list(run.levels) if level is None else [run.levels[level - 1]]
    name = "value V = max_a Q(s, a)" if sign > 0 else "-V (sign flipped: goal as a ridge)"
    if len(run.state) == 1:
        lines = []
        for lv in chosen:
            order = np.argsort(lv.nodes[:, 0])
            lines += ax.plot(
                lv.nodes[order, 0],
                sign * values_at(lv)[order],
                ".-",
                color=level_color(lv.level),
                ms=4,
                label=f"level {lv.level}",
            )
        ax.set_xlabel(axis_label(run.state[0]))
        ax.set_ylabel(name)
        if len(lines) > 1:  # one level: its title names it
            legend_below(
                ax, lines, ncols=len(lines), y=LEGEND_Y_1D, fontsize="small", frameon=False
            )
    else:
        mappable = _value_panel(run, ax, chosen, pair, sign, framed=level is None)
        if level is None:
            box_limits(ax, run.domain, pair)
        else:
            box_limits(ax, chosen[0].region, pair)
        if colorbar and mappable is not None:
            fig.colorbar(mappable, ax=ax, label=name)
        goals = Line2D([], [], ls="", marker="x", color="r", label="pseudogoals (V = 0)")
        legend_below(ax, [goals], ncols=1, y=-0.12, fontsize="small", frameon=False)
    which = "all levels" if level is None else level_name(chosen[0])
    ax.set_title(("value function" if sign > 0 else "-V") + f", {which}")
    return fig


def _value_panel(
    run: Run, ax: Axes, chosen: list[Level], pair: tuple[int, int], sign: float, framed: bool
) -> Any:
    norm = _value_norm(chosen)
    if sign < 0:
        norm = Normalize(-float(norm.vmax), -float(norm.vmin))  # type: ignore[arg-type]
    levels = MaxNLocator(20).tick_values(float(norm.vmin), float(norm.vmax))  # type: ignore[arg-type]
    cmap = "viridis"  # high values bright: V far from the goal, -V at it (a ridge)
    a, b = pair
    mappable: Any = None
    for lv in chosen:
        v = sign * values_at(lv)
        keep = np.isfinite(v)
        if len(run.state) == 2 and keep.sum() >= 3:
            tri = Triangulation(lv.nodes[keep, a], lv.nodes[keep, b])
            mappable = ax.tricontourf(
                tri, v[keep], levels=levels, cmap=cmap, norm=norm, zorder=lv.level
            )
        else:
            mappable = ax.scatter(
                lv.nodes[keep, a],
                lv.nodes[keep, b],
                c=v[keep],
                s=12,
                cmap=cmap,
                norm=norm,
                lw=0,
                zorder=lv.level,
            )
        g = lv.goal
        size, lw = (10, 0.8) if len(run.state) == 2 else (36, 1.3)  # N >= 3: over the dots
        ax.scatter(lv.nodes[g, a], lv.nodes[g, b], s=size, marker="x", color="r", lw=lw, zorder=20)
        if framed:
            region_patch(ax, lv.region, (a, b), fill=False, ec="w", ls="--", lw=0.8, zorder=19)
    label_axes(ax, run, pair)
    return mappable


def _drawn_moves(
    run: Run, level: int | None
) -> list[tuple[Level, NDArray[np.int64], NDArray[np.float64]]]:
    out = []
    for i in range(len(run.levels)) if level is None else [level - 1]:
        lv = run.levels[i]
        idx, angle = move_angles(run, lv)
        if level is None:
            keep = finest_mask(run, i)[idx]
            idx, angle = idx[keep], angle[keep]
        out.append((lv, idx, angle))
    return out


def plot_policy(
    run: Run,
    level: int | None = None,
    ax: Axes | None = None,
    pair: tuple[int, int] = (0, 1),
    colorbar: bool = True,
    size: tuple[float, float] | None = None,
) -> Figure:
    """Fig. 6 (b): the greedy policy, an arrow per node toward its greedy neighbour.

    ``level`` None draws every level, each only outside the region of the next finer level.
    Arrows are coloured by direction (:func:`move_angles`, cyclic map) and never overlap
    (:func:`arrow_lengths`, on the page as laid out); nodes whose arrow would be shorter than
    :data:`ARROW_MIN` inches are dots of the same colour. Red squares mark nodes whose greedy
    move has no neighbour (a greedy rollout fails there). Three or more axes: nodes coloured
    by their greedy action in the projection ``pair``; one axis: the action against it. Draw
    the policy last in a figure: the arrows are sized for the layout at the time of the call
    (``size``, the axes' width and height in inches, skips laying the figure out to find it).
    """
    fig, ax = new_axes(ax)
    if len(run.state) != 2:
        policy_other_dims(run, level, ax, pair)
        which = "all levels" if level is None else level_name(run.levels[level - 1])
        ax.set_title(f"greedy policy, {which}")
        return fig
    _prepare_policy(run, ax, level)
    if colorbar:
        _direction_colorbar(run, fig, [ax])
    size = size if size is not None else _page_sizes([ax])[0]
    dots, boundary = _arrows(run, ax, _drawn_moves(run, level), size)
    _policy_legend(ax, dots, boundary)
    return fig


def _prepare_policy(run: Run, ax: Axes, level: int | None) -> None:
    """Everything of a policy panel that shapes the layout: limits, labels, title, legend row."""
    box = run.domain if level is None else run.levels[level - 1].region
    box_limits(ax, box, (0, 1))
    label_axes(ax, run, (0, 1))
    which = "all levels" if level is None else level_name(run.levels[level - 1])
    ax.set_title(f"greedy policy, {which}")
    _policy_legend(ax, 0, 0)  # one row, as the final legend: the layout does not change


def _direction_colorbar(run: Run, fig: Figure, axes: list[Axes]) -> None:
    names = action_names(run.state)
    cb = fig.colorbar(
        ScalarMappable(Normalize(0, 360), "hsv"), ax=axes, ticks=[0, 90, 180, 270, 360]
    )
    cb.set_label("direction of the greedy move (deg)")
    cb.ax.set_yticklabels(
        [f"0 ({names[1]})", f"90 ({names[3]})", f"180 ({names[0]})", f"270 ({names[2]})", "360"]
    )


def _page_sizes(axes: list[Axes], freeze: bool = False) -> list[tuple[float, float]]:
    """Width and height in inches of each of ``axes`` (one figure), once it is laid out.

    ``freeze`` keeps that layout for good (the figure's layout engine is switched off): for a
    figure whose every label, title and legend is in place, so that what is added after (the
    arrows, sized for this layout, inside their axes) is drawn without laying it out again.
    """
    fig = axes[0].get_figure(root=True)
    assert isinstance(fig, Figure)
    engine = fig.get_layout_engine()
    if engine is not None:
        engine.execute(fig)
        if freeze:
            fig.set_layout_engine("none")
    return [(float(ax.bbox.width / fig.dpi), float(ax.bbox.height / fig.dpi)) for ax in axes]


def _arrows(run: Run, ax: Axes, moves: list[Any], size: tuple[float, float]) -> tuple[int, int]:
    """Draw the arrows (or dots) of ``moves``; return (dots, boundary squares)."""
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    sx, sy = (x1 - x0) / size[0], (y1 - y0) / size[1]  # data units per inch
    page = [lv.nodes[idx] / [sx, sy] for lv, idx, _ in moves]
    allpage = np.concatenate(page) if page else np.zeros((0, 2))
    lengths = arrow_lengths(allpage, np.inf)
    norm, dots, boundary, start = Normalize(0, 360), 0, 0, 0
    for (lv, idx, angle), p in zip(moves, page, strict=True):
        n = idx.size
        d = _nearest_distances(p) if n >= 2 else np.full(n, 0.5)
        ln = np.minimum(lengths[start : start + n], 0.8 * float(np.median(d)) if n else 0.0)
        start += n
        target = lv.neighbors[idx, greedy(lv)[idx]]
        step = (lv.nodes[target] - lv.nodes[idx]) / [sx, sy]
        unit = step / np.maximum(np.linalg.norm(step, axis=1), 1e-300)[:, None]
        big = ln >= ARROW_MIN
        u, w = unit[big, 0] * ln[big] * sx, unit[big, 1] * ln[big] * sy
        xy = lv.nodes[idx[big]]
        if big.any():
            shaft = float(np.clip(0.1 * np.median(ln[big]), 0.012, 0.03))  # inches
            width = shaft / size[0]  # quiver widths are fractions of the axes' width
            ax.quiver(
                xy[:, 0],
                xy[:, 1],
                u,
                w,
                angle[big],
                cmap="hsv",
                norm=norm,
                angles="xy",
                scale_units="xy",
                scale=1,
                pivot="middle",
                width=width,
                headwidth=3.5,
                headlength=4,
                headaxislength=3.5,
                zorder=3 + lv.level,
            )
        if (~big).any():
            small = lv.nodes[idx[~big]]
            ax.scatter(
                small[:, 0],
                small[:, 1],
                c=angle[~big],
                cmap="hsv",
                norm=norm,
                s=4,
                lw=0,
                zorder=3 + lv.level,
            )
            dots += int((~big).sum())
        boundary += _extras(run, ax, lv, moves)
    return dots, boundary


def _extras(run: Run, ax: Axes, lv: Level, moves: list[Any]) -> int:
    """Pseudogoals, boundary squares and (all levels) region frames of one level."""
    g = lv.goal
    ax.scatter(lv.nodes[g, 0], lv.nodes[g, 1], s=8, color="k", zorder=20)
    shown = finest_mask(run, lv.level - 1) if len(moves) > 1 else np.ones(g.shape, dtype=bool)
    bad = lv.greedy_into_boundary() & shown
    if bad.any():
        ax.scatter(
            lv.nodes[bad, 0],
            lv.nodes[bad, 1],
            s=30,
            marker="s",
            facecolors="none",
            edgecolors="r",
            lw=0.9,
            zorder=21,
        )
    if len(moves) > 1:
        region_patch(ax, lv.region, fill=False, ec="0.3", ls="--", lw=0.8, zorder=19)
    return int(bad.sum())


def _policy_legend(ax: Axes, dots: int, boundary: int) -> None:
    """The policy panel's legend below it: always the same three rows, so the layout measured
    with a placeholder (:func:`_prepare_policy`) is the final one."""
    handles = [
        Line2D([], [], ls="", marker="o", color="k", ms=3, label="pseudogoals"),
        Line2D(
            [],
            [],
            ls="",
            marker="o",
            color="0.5",
            ms=3,
            label=f"dots: {dots} nodes too dense here for arrows",
        ),
        Line2D(
            [],
            [],
            ls="",
            marker="s",
            mfc="none",
            mec="r",
            label=f"{boundary} greedy moves into a boundary",
        ),
    ]
    legend_below(ax, handles, ncols=1, y=-0.12, fontsize="small", frameon=False)


def figure_values(run: RunLike) -> Figure:
    """Fig. 6: (a) V over all levels, (b) the greedy policy over all levels, and below them
    (c) the final level's policy in its own region, wide enough for its arrows.

    Three or more state axes: V and the policy of the final level in each pairwise projection.
    """
    run = as_run(run)
    if len(run.state) >= 3:
        return _figure_values_nd(run)
    fig = Figure(figsize=(12, 11.5), layout="constrained")
    top, bottom = np.asarray(fig.subfigures(2, 1, height_ratios=[5.8, 5.7]))
    a, b = top.subplots(1, 2)
    c = bottom.add_subplot()
    plot_value_function(run, ax=a)
    last = len(run.levels)
    if len(run.state) == 2:
        for ax, lv in ((b, None), (c, last)):  # what shapes the layout first, then measure
            _prepare_policy(run, ax, lv)
            _direction_colorbar(run, ax.get_figure(), [ax])
        letter_panels([a, b, c])  # the titles as drawn, laid out once and for all
        sb, sc = _page_sizes([b, c], freeze=True)
        plot_policy(run, ax=b, colorbar=False, size=sb)
        plot_policy(run, level=last, ax=c, colorbar=False, size=sc)
    else:
        plot_policy(run, ax=b)
        plot_value_function(run, level=last, ax=c)
    letter_panels([a, b, c])
    return fig


def _figure_values_nd(run: Run) -> Figure:
    """V and the policy of the final level in every pairwise projection (N >= 3)."""
    proj = pairs(len(run.state))
    last = len(run.levels)
    fig = Figure(figsize=(4.3 * len(proj) + 1, 9.4), layout="constrained")
    axes = fig.subplots(2, len(proj), squeeze=False)
    for k, pair in enumerate(proj):
        plot_value_function(run, level=last, ax=axes[0, k], pair=pair)
        plot_policy(run, level=last, ax=axes[1, k], pair=pair)
    fig.suptitle(f"final level {last}: projections of the state space")
    letter_panels(list(axes.ravel()))
    return fig


def figure_levels(run: RunLike) -> Figure:
    """V (top row) and the greedy policy (bottom row) of each level in its own region."""
    run = as_run(run)
    m = len(run.levels)
    height = 8.8 if len(run.state) <= 2 else 9.6  # N >= 3: the policy's legend rows below
    fig = Figure(figsize=(max(4.0 * m, 9.0), height), layout="constrained")
    axes = fig.subplots(2, m, squeeze=False)
    for k, lv in enumerate(run.levels):
        plot_value_function(run, level=lv.level, ax=axes[0, k])
    sizes: list[tuple[float, float] | None] = [None] * m
    if len(run.state) == 2:
        _direction_colorbar(run, fig, list(axes[1]))
        for ax, lv in zip(axes[1], run.levels, strict=True):
            _prepare_policy(run, ax, lv.level)
        letter_panels(list(axes.ravel()))  # the titles as drawn, laid out once and for all
        sizes = list(_page_sizes(list(axes[1]), freeze=True))
    for k, lv in enumerate(run.levels):  # last: arrows are sized for the final layout
        plot_policy(run, level=lv.level, ax=axes[1, k], colorbar=False, size=sizes[k])
    letter_panels(list(axes.ravel()))
    return fig


def figure_paper_view(run: RunLike) -> Figure:
    """The paper's view of Fig. 6 (a): -V and the reward's potential -|g - c(s)|, both ridges.

    (a) -V over all levels (V with its sign flipped, nothing else changed); (b) the potential
    phi(s) = -|g - c(s)| at every node, whose increase along a move is the reward (eq. (10)).
    """
    run = as_run(run)
    from morphq.plotting.coefficient import plot_potential

    fig = Figure(figsize=(12, 5.2), layout="constrained")
    a, b = fig.subplots(1, 2)
    plot_value_function(run, ax=a, sign=-1.0)
    plot_potential(run, ax=b)
    letter_panels([a, b])
    fig.suptitle("the paper's view: the goal as a ridge (see docs/figures.md, 'trough or ridge')")
    return fig
