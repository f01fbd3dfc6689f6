"""Fig. 1 (generators) and Fig. 2 (directional neighbours), against the library and brute force."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.collections import PathCollection

from morphq.grid.coverage import coverage
from morphq.grid.neighbors import directional_neighbors
from morphq.grid.points import sample_nodes
from morphq.plotting.nodes import figure_generators, figure_neighbors

LO, HI = np.array([10.0, 0.0]), np.array([18.0, 5.0])


def test_generators_side_by_side_in_2d_and_3d() -> None:
    fig = figure_generators(50, LO, HI, axes=["thickness", "camber"])
    axes = fig.get_axes()
    assert len(axes) == 6
    for ax, method in zip(axes[:3], ("lattice", "random", "halton"), strict=True):
        (points,) = [c for c in ax.collections if isinstance(c, PathCollection)]
        want = sample_nodes(method, 50, LO, HI, seed=0)
        np.testing.assert_array_equal(points.get_offsets(), want)
        assert f"{coverage(want, LO, HI).discrepancy:.2e}" in ax.get_title()
    for ax in axes[3:]:
        assert ax.name == "3d"
        assert "discrepancy" in ax.get_title()
    # Halton is the most even of the three in both dimensions
    disc = [float(ax.get_title().rsplit(" ", 1)[1]) for ax in axes]
    assert disc[2] < disc[1] and disc[5] < disc[4]


def _cone_members(p: np.ndarray, i: int, col: int) -> np.ndarray:
    """Brute force: the nodes in the cone of move ``col`` from node i (eqs. (2)-(3))."""
    z = (p - LO) / (HI - LO)
    u = z - z[i]
    k, side = divmod(col, 2)
    s = 1.0 if side else -1.0
    inside = (s * u[:, k] > 0) & np.all(np.abs(u) <= s * u[:, [k]], axis=1)
    inside[i] = False
    return np.flatnonzero(inside)


@pytest.mark.parametrize("node", [0, 17, 40])
def test_neighbors_marked_are_the_closest_in_their_cone(node: int) -> None:
    p = sample_nodes("halton", 64, LO, HI)
    table = directional_neighbors(p, LO, HI)
    fig = figure_neighbors(p, LO, HI, node, axes=["thickness", "camber"])
    ax = fig.axes[0]
    rings = [c for c in ax.collections if isinstance(c, PathCollection)][1:-1]
    marked = [tuple(np.round(r.get_offsets()[0], 12)) for r in rings]
    want = [tuple(np.round(p[j], 12)) for j in table[node] if j >= 0]
    assert marked == want
    z = (p - LO) / (HI - LO)
    for col, j in enumerate(table[node]):
        members = _cone_members(p, node, col)
        if j < 0:
            assert members.size == 0
            continue
        k = col // 2
        gaps = np.abs(z[members, k] - z[node, k])
        assert j in members and gaps.min() == pytest.approx(abs(z[j, k] - z[node, k]))


def test_bad_node_index() -> None:
    p = sample_nodes("halton", 10, LO, HI)
    with pytest.raises(ValueError, match=r"node index in 0\.\.9"):
        figure_neighbors(p, LO, HI, 10)


def test_run_fig2_marks_the_neighbours_of_the_table_computed_again(run2) -> None:  # type: ignore[no-untyped-def]
    """Fig. 2 of a run draws with level 1's saved table: the rings are those of the table
    computed from level 1's nodes in the domain."""
    from morphq.plotting.figures import figure_run_neighbors
    from morphq.plotting.source import as_run

    run = as_run(run2)
    p = run.levels[0].nodes
    lo, hi = run.domain
    fig = figure_run_neighbors(run)
    node = int(fig.axes[0].texts[-1].get_text().split()[1])  # "node 94"
    table = directional_neighbors(p, lo, hi)
    rings = [c for c in fig.axes[0].collections if isinstance(c, PathCollection)][1:-1]
    assert [tuple(r.get_offsets()[0]) for r in rings] == [
        tuple(p[j]) for j in table[node] if j >= 0
    ]


def test_neighbors_of_more_than_two_axes_say_they_are_a_projection() -> None:
    """On three axes no cone is shaded (they are not planar): the title said "shaded: the
    cones" over a plot with none."""
    from matplotlib.patches import Polygon

    p = sample_nodes("halton", 50, [0, 0, 0], [1, 1, 1])
    fig = figure_neighbors(p, [0, 0, 0], [1, 1, 1], 3, axes=["a", "b", "c"])
    ax = fig.axes[0]
    assert not [q for q in ax.patches if isinstance(q, Polygon)]
    assert "projected on a, b: the cones of 3 axes are not drawn" in ax.get_title()
    assert "shaded" not in ax.get_title()
    flat = figure_neighbors(p[:, :2], [0, 0], [1, 1], 3)
    assert flat.axes[0].get_title().endswith("shaded: the cones")


def test_unnamed_axes_are_named_as_the_learner_names_them() -> None:
    """Fig. 1 labelled an unnamed box x1, x2, x3 where `morphq nodes` and the generic learner
    (``BoxConfig``) say x0, x1, x2."""
    from morphq.learn.config import BoxConfig
    from morphq.plotting.nodes import figure_generators

    fig = figure_generators(30, [0.0, 0.0, 0.0], [1.0, 2.0, 3.0], methods=["halton"])
    labels = {ax.get_xlabel() for ax in fig.axes} | {ax.get_ylabel() for ax in fig.axes}
    assert {"x0", "x1"} <= labels and "x3" not in labels
    assert BoxConfig(lower=(0.0, 0.0, 0.0), upper=(1.0, 1.0, 1.0)).state == ("x0", "x1", "x2")
