"""Fig. 1 (point generators) and Fig. 2 (directional neighbours) of the paper, for any box.

- :func:`figure_generators`: a lattice, pseudo-random (Monte Carlo) points and the Halton
  sequence side by side, in two dimensions and in three, each titled with its centred L2
  discrepancy (:func:`morphq.grid.coverage.discrepancy`, SciPy's; lower is more even).
- :func:`figure_neighbors`: one node's directional neighbours (eqs. (2)-(3)): the 2N cones
  ``|u^n| <= |u^k|`` (in coordinates normalised by the box's extents) that define a move along
  axis k, the neighbour chosen in each (the smallest ``|u^k|`` in the cone), and the line
  ``u^k = const`` through it: no other node of the cone lies between that line and the node.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon
from numpy.typing import ArrayLike, NDArray

from morphq.plotting._common import SHORT, axis_label, box_limits, letter_panels

__all__ = ["DIRECTION_COLORS", "figure_generators", "figure_neighbors", "plot_neighbors"]

#: Colours of the moves -x1, +x1, -x2, +x2, ... (column order of the neighbour table).
DIRECTION_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#8c564b", "#e377c2")
_GENERATORS = ("lattice", "random", "halton")
_NAMES = {
    "lattice": "lattice",
    "random": "pseudo-random (Monte Carlo)",
    "halton": "Halton",
    "scrambled_halton": "scrambled Halton",
    "sobol": "Sobol",
}


def _title(
    method: str, points: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64]
) -> str:
    from morphq.grid.coverage import discrepancy  # scipy.stats: in the worker drawing Fig. 1

    d = discrepancy(points, lo, hi)
    return f"{_NAMES.get(method, method)}: {points.shape[0]} nodes\ncentred L2 discrepancy {d:.2e}"


def figure_generators(
    n: int,
    lower: ArrayLike,
    upper: ArrayLike,
    *,
    methods: Sequence[str] = _GENERATORS,
    seed: int = 0,
    axes: Sequence[str] | None = None,
) -> Figure:
    """Fig. 1: point sets of ``methods`` with n nodes, 2-D (top row) and 3-D (bottom row).

    The 2-D row uses the first two axes of the box ``[lower, upper]``; the 3-D row its first
    three axes, or the unit cube when the box has fewer. ``seed`` drives the random methods.
    """
    from morphq.grid.points import sample_nodes

    lo, hi = np.asarray(lower, dtype=np.float64), np.asarray(upper, dtype=np.float64)
    if lo.size < 2:
        raise ValueError(f"Fig. 1 needs a box of two axes or more, got {lo.size}")
    names = list(axes) if axes is not None else [f"x{k}" for k in range(lo.size)]
    lo3 = lo[:3] if lo.size >= 3 else np.zeros(3)
    hi3 = hi[:3] if hi.size >= 3 else np.ones(3)
    names3 = names[:3] if lo.size >= 3 else ["x0 (unit cube)", "x1", "x2"]
    cols = len(methods)
    fig = Figure(figsize=(4.0 * cols, 8.6), layout="constrained")
    flat: list[Axes] = []
    for k, method in enumerate(methods):
        p2 = sample_nodes(method, n, lo[:2], hi[:2], seed=seed)  # type: ignore[arg-type]
        ax = fig.add_subplot(2, cols, k + 1)
        ax.scatter(p2[:, 0], p2[:, 1], s=9, color="C0", lw=0)
        box_limits(ax, np.array([lo[:2], hi[:2]]), (0, 1))
        ax.set_xlabel(axis_label(names[0]))
        ax.set_ylabel(axis_label(names[1]))
        ax.set_title(_title(method, p2, lo[:2], hi[:2]), fontsize="medium")
        flat.append(ax)
    for k, method in enumerate(methods):
        p3 = sample_nodes(method, n, lo3, hi3, seed=seed)  # type: ignore[arg-type]
        ax3 = fig.add_subplot(2, cols, cols + k + 1, projection="3d")
        ax3.scatter(p3[:, 0], p3[:, 1], p3[:, 2], s=5, color="C1", depthshade=True)
        ax3.set_xlabel(axis_label(names3[0]), fontsize="small")
        ax3.set_ylabel(axis_label(names3[1]), fontsize="small")
        ax3.set_zlabel(axis_label(names3[2]), fontsize="small")
        ax3.set_title(_title(method, p3, lo3, hi3), fontsize="medium")
        flat.append(ax3)
    letter_panels(flat)
    return fig


def _cone(
    z0: NDArray[np.float64], k: int, side: int, lo: NDArray[np.float64], ext: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The cone of move (k, side) from z0, as a triangle reaching past the unit square (data)."""
    other = 1 - k
    far = 3.0
    a, b = np.zeros(2), np.zeros(2)
    a[k] = b[k] = side * far
    a[other], b[other] = far, -far
    tri = np.array([z0, z0 + a, z0 + b])
    return lo + tri * ext


def plot_neighbors(
    points: ArrayLike,
    lower: ArrayLike,
    upper: ArrayLike,
    node: int,
    *,
    ax: Axes | None = None,
    axes: Sequence[str] | None = None,
    table: ArrayLike | None = None,
) -> Figure:
    """Fig. 2: node ``node``'s directional neighbours, the cones that define them, and the
    closeness lines ``u^k = const`` through each neighbour (two axes; more: the projection on
    the first two, without cones, since they are not planar). The dotted segment through
    each neighbour is the cone's cross-section at its ``|u^k|``: no node of the cone lies
    between it and node ``node``. ``table`` is the points' directional-neighbour table
    (:func:`morphq.grid.neighbors.directional_neighbors` in the box), computed when omitted; a
    run's level 1 has saved its own.

    Raises
    ------
    ValueError
        If ``node`` is not an index of ``points``.
    """
    p = np.asarray(points, dtype=np.float64)
    lo, hi = np.asarray(lower, dtype=np.float64), np.asarray(upper, dtype=np.float64)
    if not 0 <= node < p.shape[0]:
        raise ValueError(f"--neighbors must be a node index in 0..{p.shape[0] - 1}, got {node}")
    if ax is None:
        ax = Figure(figsize=(8.0, 6.6), layout="constrained").add_subplot()
    fig = ax.get_figure(root=True)
    if table is None:
        from morphq.grid.neighbors import directional_neighbors

        table = directional_neighbors(p, lo, hi)
    table = np.asarray(table)
    names = list(axes) if axes is not None else [f"x{k}" for k in range(lo.size)]
    ext = hi - lo
    z0 = (p[node] - lo) / ext
    ax.scatter(p[:, 0], p[:, 1], s=14, color="0.55", lw=0, zorder=2)
    handles = [Line2D([], [], ls="", marker="o", color="0.55", ms=4, label="nodes")]
    for col in range(2 * lo.size):
        k, side = divmod(col, 2)
        side = 1 if side else -1
        color = DIRECTION_COLORS[col % len(DIRECTION_COLORS)]
        name = f"{'+' if side > 0 else '-'}{SHORT.get(names[k], names[k])}"
        if k < 2 and lo.size == 2:
            ax.add_patch(
                Polygon(
                    _cone(z0, k, side, lo[:2], ext[:2]),
                    closed=True,
                    fc=color,
                    alpha=0.10,
                    ec=color,
                    lw=0.6,
                    zorder=1,
                )
            )
        j = int(table[node, col])
        if j < 0:
            handles.append(
                Line2D([], [], color=color, lw=6, alpha=0.3, label=f"{name}: none (boundary)")
            )
            continue
        _mark(ax, p, node, j, k, color, lo.size == 2, lo, hi)
        handles.append(
            Line2D(
                [],
                [],
                color=color,
                marker="o",
                mfc="none",
                ms=9,
                mew=1.8,
                label=f"{name}: node {j}",
            )
        )
    ax.scatter(p[node, 0], p[node, 1], s=90, color="k", zorder=6)
    ax.annotate(
        f"node {node}",
        (p[node, 0], p[node, 1]),
        xytext=(6, 6),
        textcoords="offset points",
        fontsize="small",
        zorder=7,
    )
    box_limits(ax, np.array([lo[:2], hi[:2]]), (0, 1))
    ax.set_xlabel(axis_label(names[0]))
    ax.set_ylabel(axis_label(names[1]))
    ax.legend(handles=handles, fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    shown = (
        "shaded: the cones"
        if lo.size == 2
        else f"\nprojected on {names[0]}, {names[1]}: the cones of {lo.size} axes are not drawn"
    )
    ax.set_title(f"directional neighbours of node {node} (eqs. 2-3); {shown}")
    assert isinstance(fig, Figure)
    return fig


def _mark(
    ax: Axes,
    p: NDArray[np.float64],
    i: int,
    j: int,
    k: int,
    color: str,
    plane: bool,
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
) -> None:
    """Ring neighbour j of i, an arrow to it, and (in a plane) its closeness line."""
    ax.scatter(p[j, 0], p[j, 1], s=120, facecolors="none", edgecolors=color, lw=1.8, zorder=5)
    ax.annotate(
        "",
        (p[j, 0], p[j, 1]),
        xytext=(p[i, 0], p[i, 1]),
        zorder=4,
        arrowprops={"arrowstyle": "->", "color": color, "lw": 1.4},
    )
    if plane:  # the cone's cross-section |u^n| <= |u^k| at the neighbour's u^k
        ext = hi - lo
        u = abs(p[j, k] - p[i, k]) / ext[k]
        other = 1 - k
        seg = np.array([p[j, :2], p[j, :2]])
        seg[0, other] = p[i, other] - u * ext[other]
        seg[1, other] = p[i, other] + u * ext[other]
        ax.plot(seg[:, 0], seg[:, 1], color=color, ls=":", lw=1.2, zorder=3)


def figure_neighbors(
    points: ArrayLike,
    lower: ArrayLike,
    upper: ArrayLike,
    node: int,
    *,
    axes: Sequence[str] | None = None,
    table: ArrayLike | None = None,
) -> Figure:
    """Fig. 2 as a figure of its own (see :func:`plot_neighbors`)."""
    return plot_neighbors(points, lower, upper, node, axes=axes, table=table)
