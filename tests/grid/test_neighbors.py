"""Tests of morphq.grid.neighbors against a brute-force reference written from METHOD.md section 4.

The reference below loops over every pair (O(n**2)) and applies the definition literally:
u = z_q - z_i in coordinates normalised by the domain's extents (computed once), right along k
when u^k > 0 and u^k >= |u^m| for all m, minimal u^k, ties by smaller squared Euclidean distance
(summed over the axes in order, as the module does), then smaller index; left mirrored.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from morphq.grid import nearest, neighbors
from morphq.grid.lattice import lattice_nodes
from morphq.grid.nearest import nearest_nodes
from morphq.grid.neighbors import (
    boundary_counts,
    directional_neighbors,
    find_duplicates,
)
from morphq.grid.points import sample_nodes


def reference_neighbors(
    points: NDArray[np.float64], lower: NDArray[np.float64], upper: NDArray[np.float64]
) -> NDArray[np.int64]:
    """Brute force straight from the definition (slow; for small n)."""
    z = (np.asarray(points, float) - lower) / (upper - lower)
    n, ndim = z.shape
    out = np.full((n, 2 * ndim), -1, dtype=np.int64)
    for i in range(n):
        for k in range(ndim):
            for side, col in ((-1, 2 * k), (+1, 2 * k + 1)):
                best: tuple[float, float, int] | None = None
                for q in range(n):
                    if q == i:
                        continue
                    u = [float(z[q, m] - z[i, m]) for m in range(ndim)]
                    along = side * u[k]  # > 0 on the stated side
                    if not along > 0:
                        continue
                    if any(abs(u[m]) > along for m in range(ndim)):
                        continue
                    d2 = 0.0
                    for m in range(ndim):
                        d2 += u[m] * u[m]
                    key = (along, d2, q)  # nearest along k, then Euclidean, then index
                    if best is None or key < best:
                        best = key
                out[i, col] = -1 if best is None else best[2]
    return out


def both_algorithms(points: NDArray[np.float64], *args: Any, **kw: Any) -> NDArray[np.int64]:
    """The table from the compiled "cells" algorithm, after checking that the compiled "scan"
    and the NumPy brute force (and "auto", whichever it picks) give the same."""
    cells = directional_neighbors(points, *args, algorithm="cells", engine="numba", **kw)
    for other in (
        directional_neighbors(points, *args, algorithm="scan", engine="numba", **kw),
        directional_neighbors(points, *args, engine="numpy", **kw),
        directional_neighbors(points, *args, **kw),
    ):
        np.testing.assert_array_equal(other, cells)
    return cells


# --------------------------------------------------------------------------- reference checks


@pytest.mark.parametrize("ndim", [1, 2, 3, 4])
@pytest.mark.parametrize("method", ["random", "halton", "sobol", "scrambled_halton"])
def test_matches_reference_on_generated_sets(method: str, ndim: int) -> None:
    lower, upper = np.arange(ndim) - 1.0, np.arange(ndim) * 3.0 + 2.0  # unequal extents
    pts = sample_nodes(method, 60, lower, upper, seed=7)  # type: ignore[arg-type]
    np.testing.assert_array_equal(
        both_algorithms(pts, lower, upper), reference_neighbors(pts, lower, upper)
    )


def test_matches_reference_in_six_dimensions() -> None:
    lower, upper = np.zeros(6), np.arange(1.0, 7.0)
    rng = np.random.default_rng(6)
    pts = np.concatenate(
        [
            sample_nodes("scrambled_halton", 40, lower, upper, seed=1),
            np.round(rng.random((30, 6)) * 2) / 2 * upper,  # ties and cone-boundary points
        ]
    )
    pts = np.unique(pts, axis=0)
    np.testing.assert_array_equal(
        both_algorithms(pts, lower, upper), reference_neighbors(pts, lower, upper)
    )


@pytest.mark.parametrize("counts", [(7,), (5, 4), (4, 3, 5), (3, 3, 3, 3)])
def test_matches_reference_on_lattices(counts: tuple[int, ...]) -> None:
    # Lattices are full of exact ties and of points on the cone's boundary.
    ndim = len(counts)
    lower, upper = -np.ones(ndim), np.linspace(2.0, 5.0, ndim)
    pts = lattice_nodes(counts, lower, upper)
    table = both_algorithms(pts, lower, upper)
    np.testing.assert_array_equal(table, reference_neighbors(pts, lower, upper))


@pytest.mark.parametrize("ndim", [1, 2, 3, 4])
def test_matches_reference_in_a_small_region_of_the_domain(ndim: int) -> None:
    # a refined level: nodes in a small sub-box, normalised by the whole domain's extents
    lower, upper = np.zeros(ndim), np.full(ndim, 10.0)
    sub_lo = np.full(ndim, 3.0)
    sub_hi = sub_lo + np.linspace(1e-3, 2e-3, ndim)
    halton = sample_nodes("halton", 50, sub_lo, sub_hi)
    lattice = lattice_nodes((3,) * ndim, sub_lo, sub_hi)  # shares nodes with Halton's
    pts = np.unique(np.concatenate([halton, lattice]), axis=0)
    np.testing.assert_array_equal(
        both_algorithms(pts, lower, upper), reference_neighbors(pts, lower, upper)
    )


def test_lattice_neighbours_are_the_grid_steps() -> None:
    # An independent check: on a 4 x 3 lattice (C order, last axis fastest) the neighbours are
    # the adjacent lattice nodes, -1 on the faces.
    pts = lattice_nodes((4, 3), [0, 0], [3, 2])
    table = both_algorithms(pts, [0, 0], [3, 2])
    for a, b in itertools.product(range(4), range(3)):
        i = 3 * a + b
        assert table[i, 0] == (3 * (a - 1) + b if a > 0 else -1)
        assert table[i, 1] == (3 * (a + 1) + b if a < 3 else -1)
        assert table[i, 2] == (i - 1 if b > 0 else -1)
        assert table[i, 3] == (i + 1 if b < 2 else -1)


def test_worked_example_from_docs() -> None:
    # docs/grids.md: node 0 at the centre; node 1 is nearer along x but lies on the cone
    # boundary of both x and y (|u^x| == |u^y|), node 2 is straight up.
    pts = np.array([[0.5, 0.5], [0.6, 0.6], [0.5, 0.8], [0.9, 0.5], [0.2, 0.45]])
    table = both_algorithms(pts, [0, 0], [1, 1])
    np.testing.assert_array_equal(table[0], [4, 1, -1, 1])
    np.testing.assert_array_equal(table, reference_neighbors(pts, np.zeros(2), np.ones(2)))


def test_normalisation_by_extents_changes_the_axis() -> None:
    # u = (1, 3) in raw units is "along y"; in a box 10 wide and 5 tall it is (0.1, 0.6) -> y,
    # but in a box 1 wide and 10 tall it is (1, 0.3) -> x.
    pts = np.array([[0.0, 0.0], [1.0, 3.0]])
    t1 = both_algorithms(pts, [0, 0], [10, 5])
    t2 = both_algorithms(pts, [0, 0], [1, 10])
    assert t1[0].tolist() == [-1, -1, -1, 1]
    assert t2[0].tolist() == [-1, 1, -1, -1]


def test_ties_by_distance_then_index() -> None:
    # Nodes 1, 2, 3 share u^x = 0.5; 2 and 3 are nearer than 1 (|u^y| = 0.125 against 0.375)
    # and tie exactly with each other (dyadic values): the smaller index, 2, wins.
    pts = np.array([[0.0, 0.5], [0.5, 0.875], [0.5, 0.375], [0.5, 0.625]])
    table = both_algorithms(pts, [0, 0], [1, 1])
    assert table[0, 1] == 2
    np.testing.assert_array_equal(table, reference_neighbors(pts, np.zeros(2), np.ones(2)))


def test_collinear_points() -> None:
    # On a line along x, the neighbours are the sorted predecessor and successor; nothing along y.
    x = np.array([0.3, 0.1, 0.9, 0.5, 0.0])
    pts = np.stack([x, np.full_like(x, 0.5)], axis=1)
    table = both_algorithms(pts, [0, 0], [1, 1])
    assert table[:, 0].tolist() == [1, 4, 3, 0, -1]
    assert table[:, 1].tolist() == [3, 0, -1, 2, 1]
    assert (table[:, 2:] == -1).all()
    # on the diagonal, every step lies on the cone boundary of both axes
    d = np.linspace(0, 1, 6)
    diag = np.stack([d, d], axis=1)
    np.testing.assert_array_equal(
        both_algorithms(diag, [0, 0], [1, 1]),
        reference_neighbors(diag, np.zeros(2), np.ones(2)),
    )


def test_adversarial_line_just_off_an_axis() -> None:
    # nodes along y with x drifting by less than the spacing: no x neighbours at all (the
    # scan's early exit must not skip real ones).
    n = 80
    i = np.arange(n)
    pts = np.stack([i * 0.5 / n**2, i / n], axis=1)
    np.testing.assert_array_equal(
        both_algorithms(pts, [0, 0], [1, 1]),
        reference_neighbors(pts, np.zeros(2), np.ones(2)),
    )


def test_duplicates_rejected_by_default() -> None:
    pts = np.array([[0.1, 0.2], [0.5, 0.5], [0.1, 0.2], [0.9, 0.9]])
    with pytest.raises(ValueError, match=r"distinct.*nodes 0 and 2"):
        both_algorithms(pts, [0, 0], [1, 1])


def test_duplicates_allowed_follow_the_definition() -> None:
    rng = np.random.default_rng(3)
    base = rng.random((25, 3))
    pts = np.concatenate([base, base[[4, 9, 9]]])  # a twin and a triplet
    table = both_algorithms(pts, np.zeros(3), np.ones(3), allow_duplicates=True)
    np.testing.assert_array_equal(table, reference_neighbors(pts, np.zeros(3), np.ones(3)))
    np.testing.assert_array_equal(table[25], table[4])  # twins have the same row
    assert 25 not in table and 26 not in table and 27 not in table  # later copies unreachable
    np.testing.assert_array_equal(find_duplicates(pts), [[4, 25], [9, 26], [9, 27]])


def test_exact_ties_from_quantised_coordinates() -> None:
    # Coordinates on a coarse dyadic grid with random gaps: many equal u^k and equal distances.
    rng = np.random.default_rng(11)
    for ndim in (2, 3, 4):
        pts = np.unique(rng.integers(0, 5, size=(70, ndim)) / 4.0, axis=0)
        lower, upper = np.zeros(ndim), np.ones(ndim)
        np.testing.assert_array_equal(
            both_algorithms(pts, lower, upper), reference_neighbors(pts, lower, upper)
        )


@pytest.mark.parametrize("algorithm", ["cells", "scan"])
@pytest.mark.parametrize("ndim", [1, 2, 3, 5])
def test_numba_and_python_engines_agree(ndim: int, algorithm: str) -> None:
    # Halton nodes plus a lattice (exact ties, cone-boundary points; its corner 0 is Halton's)
    pts = sample_nodes("halton", 150 if ndim < 5 else 60, np.zeros(ndim), np.ones(ndim))
    side = 3 if ndim < 5 else 2
    pts = np.concatenate([pts, lattice_nodes((side,) * ndim, np.zeros(ndim), np.ones(ndim))[1:]])
    kw: dict[str, Any] = {"algorithm": algorithm, "allow_duplicates": True}
    fast = directional_neighbors(pts, np.zeros(ndim), np.ones(ndim), engine="numba", **kw)
    slow = directional_neighbors(pts, np.zeros(ndim), np.ones(ndim), engine="python", **kw)
    brute = directional_neighbors(pts, np.zeros(ndim), np.ones(ndim), engine="numpy", **kw)
    np.testing.assert_array_equal(fast, slow)
    np.testing.assert_array_equal(fast, brute)
    np.testing.assert_array_equal(fast, reference_neighbors(pts, np.zeros(ndim), np.ones(ndim)))


@pytest.mark.parametrize(("n", "ndim"), [(1000, 2), (700, 3), (300, 6)])
def test_the_numpy_table_is_the_kernels_on_run_sized_sets(n: int, ndim: int) -> None:
    # the NumPy brute force against the compiled cell kernel up to NUMPY_MAX_NODES: Halton
    # nodes, a lattice (exact ties, cone boundaries), a clustered set with duplicates, a tiny
    # region of D
    lower, upper = np.zeros(ndim), np.ones(ndim)
    rng = np.random.default_rng(n)
    clustered = np.clip(0.5 + 0.05 * rng.standard_normal((n, ndim)), 0, 1)
    sets = [
        sample_nodes("halton", n, lower, upper),
        lattice_nodes((round(n ** (1 / ndim)),) * ndim, lower, upper),
        np.vstack([clustered, clustered[:20]]),
        sample_nodes("halton", n, lower + 0.2, lower + 0.2 + 1e-3),
    ]
    for pts in sets:
        kw: dict[str, Any] = {"allow_duplicates": True}
        want = directional_neighbors(pts, lower, upper, engine="numba", **kw)
        np.testing.assert_array_equal(
            directional_neighbors(pts, lower, upper, engine="numpy", **kw), want
        )


def test_auto_takes_numpy_up_to_its_threshold_and_the_kernel_above(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    assert not neighbors.compiled_table(neighbors.NUMPY_MAX_NODES)
    assert neighbors.compiled_table(neighbors.NUMPY_MAX_NODES + 1)
    seen: list[int] = []
    kernel = neighbors._kernels.cell_kernel_serial
    monkeypatch.setattr(
        neighbors._kernels,
        "cell_kernel_serial",
        lambda grid, *a: seen.append(len(grid.zc)) or kernel(grid, *a),
    )
    for n in (50, neighbors.NUMPY_MAX_NODES, neighbors.NUMPY_MAX_NODES + 1):
        pts = sample_nodes("halton", n, np.zeros(2), np.ones(2))
        directional_neighbors(pts, np.zeros(2), np.ones(2))
    assert seen == [neighbors.NUMPY_MAX_NODES + 1]


@pytest.mark.parametrize("parallel", [False, True])
@pytest.mark.parametrize(("n", "ndim"), [(5000, 2), (3000, 3), (3000, 4), (1500, 6)])
def test_cells_and_scan_agree_on_larger_sets(
    n: int, ndim: int, parallel: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    # the cell kernel's serial and parallel builds, against the (parallel) scan
    monkeypatch.setattr(neighbors, "_PARALLEL_MIN_NODES", 0 if parallel else 10**9)
    # two independent fast algorithms, on Halton nodes plus a lattice (ties) and a clustered set
    lower, upper = np.zeros(ndim), np.ones(ndim)
    rng = np.random.default_rng(n + ndim)
    sets = [
        sample_nodes("halton", n, lower, upper),
        lattice_nodes((4,) * ndim, lower, upper),
        np.clip(0.5 + 0.05 * rng.standard_normal((n, ndim)), 0, 1),  # clustered
        sample_nodes("halton", n, lower + 0.2, lower + 0.2 + 1e-3),  # a tiny region of D
    ]
    for pts in sets:
        a = directional_neighbors(pts, lower, upper, algorithm="cells")
        b = directional_neighbors(pts, lower, upper, algorithm="scan")
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(
    ("algorithm", "engine"), [("cells", "numba"), ("scan", "numba"), ("cells", "numpy")]
)
def test_larger_set_against_vectorised_reference(algorithm: str, engine: str) -> None:
    # A vectorised form of the same definition, for n = 1500 in 2-D and 600 in 4-D.
    for n, ndim in ((1500, 2), (600, 4)):
        pts = sample_nodes("random", n, np.zeros(ndim), np.ones(ndim), seed=5)
        z = pts.copy()
        want = np.full((n, 2 * ndim), -1, dtype=np.int64)
        for i in range(n):
            u = z - z[i]
            d2 = u[:, 0] * u[:, 0]
            for m in range(1, ndim):
                d2 = d2 + u[:, m] * u[:, m]
            for k in range(ndim):
                for side, col in ((-1, 2 * k), (1, 2 * k + 1)):
                    along = side * u[:, k]
                    ok = (along > 0) & np.all(np.abs(u) <= along[:, None], axis=1)
                    q = np.flatnonzero(ok)
                    if q.size:
                        want[i, col] = q[np.lexsort((q, d2[q], along[q]))[0]]
        got = directional_neighbors(
            pts, np.zeros(ndim), np.ones(ndim), algorithm=algorithm, engine=engine
        )  # type: ignore[arg-type]
        np.testing.assert_array_equal(got, want)


# --------------------------------------------------------------------------- properties


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(2, 40),
    ndim=st.integers(1, 4),
    grid=st.sampled_from([0, 3, 8]),
)
def test_property_table_is_valid_and_optimal(seed: int, n: int, ndim: int, grid: int) -> None:
    rng = np.random.default_rng(seed)
    pts = rng.random((n, ndim))
    if grid:  # quantise to force ties and cone-boundary cases
        pts = np.round(pts * grid) / grid
    lower, upper = np.zeros(ndim), np.ones(ndim)
    table = both_algorithms(pts, lower, upper, allow_duplicates=True)
    assert table.shape == (n, 2 * ndim)
    assert table.dtype == np.int64
    assert np.all((table == -1) | ((table >= 0) & (table < n)))
    assert not np.any(table == np.arange(n)[:, None])  # never the node itself
    for i, c in zip(*np.nonzero(table >= 0), strict=True):
        k, side = divmod(int(c), 2)
        u = pts[table[i, c]] - pts[i]
        along = u[k] if side else -u[k]
        assert along > 0  # on the stated side
        assert np.all(np.abs(u) <= along)  # along the stated axis
        # no node satisfying the conditions is nearer along k
        v = pts - pts[i]
        a = v[:, k] if side else -v[:, k]
        ok = (a > 0) & np.all(np.abs(v) <= a[:, None], axis=1)
        assert a[ok].min() == along
    np.testing.assert_array_equal(table, reference_neighbors(pts, lower, upper))


# --------------------------------------------------------------------------- bad input


def test_bad_input_messages() -> None:
    good = np.array([[0.1, 0.2], [0.3, 0.4]])
    with pytest.raises(ValueError, match="at least 2 nodes"):
        directional_neighbors(good[:1], [0, 0], [1, 1])
    with pytest.raises(ValueError, match=r"lower must be below upper.*lower\[1\] = 1"):
        directional_neighbors(good, [0, 1], [1, 1])
    with pytest.raises(ValueError, match="one column per axis of the box \\(3\\), got 2"):
        directional_neighbors(good, [0, 0, 0], [1, 1, 1])
    with pytest.raises(ValueError, match="finite numbers, got 1 NaN"):
        directional_neighbors(np.array([[0.1, np.nan], [0.3, 0.4]]), [0, 0], [1, 1])
    with pytest.raises(ValueError, match=r"lie in the domain.*row 1"):
        directional_neighbors(np.array([[0.1, 0.2], [1.3, 0.4]]), [0, 0], [1, 1])
    with pytest.raises(ValueError, match="engine must be"):
        directional_neighbors(good, [0, 0], [1, 1], engine="fortran")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="algorithm must be 'cells' or 'scan', got 'tree'"):
        directional_neighbors(good, [0, 0], [1, 1], algorithm="tree")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="same length"):
        directional_neighbors(good, [0, 0], [1, 1, 1])


def test_boundary_counts() -> None:
    pts = lattice_nodes((4, 3), [0, 0], [1, 1])
    table = both_algorithms(pts, [0, 0], [1, 1])
    assert boundary_counts(table).tolist() == [3, 3, 4, 4]


# --------------------------------------------------------------------------- nearest nodes


def test_nearest_nodes_against_distance_matrix() -> None:
    rng = np.random.default_rng(2)
    lower, upper = np.array([10.0, 0.0, -5.0]), np.array([18.0, 5.0, 5.0])
    pts = sample_nodes("halton", 200, lower, upper)
    query = lower + rng.random((300, 3)) * (upper - lower) * 1.2 - 0.1  # some outside D
    got = nearest_nodes(pts, query, lower, upper)
    zp, zq = (pts - lower) / (upper - lower), (query - lower) / (upper - lower)
    d = ((zq[:, None, :] - zp[None, :, :]) ** 2).sum(axis=2)
    np.testing.assert_array_equal(got, d.argmin(axis=1))
    # raw metric without the box
    d_raw = ((query[:, None, :] - pts[None, :, :]) ** 2).sum(axis=2)
    np.testing.assert_array_equal(nearest_nodes(pts, query), d_raw.argmin(axis=1))


def test_nearest_nodes_ties_go_to_smaller_index() -> None:
    # the centre of a lattice cell is equally far from its 2**N corners (16 in 4-D)
    pts = lattice_nodes((3, 3, 3, 3), np.zeros(4), np.ones(4))[::-1].copy()
    centre = np.full(4, 0.25)
    corners = np.flatnonzero(np.all(np.isin(pts, [0.0, 0.5]), axis=1))
    assert int(nearest_nodes(pts, centre, np.zeros(4), np.ones(4))) == corners.min()
    assert nearest_nodes(pts, centre).shape == ()
    assert nearest_nodes(pts, centre[None, :]).tolist() == [corners.min()]


def test_nearest_nodes_bad_input() -> None:
    pts = np.array([[0.0, 0.0], [1.0, 1.0]])
    with pytest.raises(ValueError, match="both lower and upper"):
        nearest_nodes(pts, [0.2, 0.2], [0, 0])
    with pytest.raises(ValueError, match="query must have one column per axis"):
        nearest_nodes(pts, [[0.2, 0.2, 0.1]])
    with pytest.raises(ValueError, match="query must contain only finite"):
        nearest_nodes(pts, [np.nan, 0.2])


# --------------------------------------------------------------------------- k nearest nodes


def reference_k_nearest(
    points: NDArray[np.float64], query: NDArray[np.float64], k: int
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Every pair, squared distances summed in axis order, sorted by (d2, index)."""
    u = points[None, :, :] - query[:, None, :]
    d2 = u[..., 0] * u[..., 0]
    for m in range(1, u.shape[-1]):
        d2 = d2 + u[..., m] * u[..., m]
    ids = np.arange(points.shape[0])
    order = np.array([np.lexsort((ids, row))[:k] for row in d2], dtype=np.int64)
    return order, np.sqrt(np.take_along_axis(d2, order, axis=1))


def k_nearest_both_ways(
    points: NDArray[np.float64], query: NDArray[np.float64], k: int
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """k_nearest by the compiled brute force, by the tree and by the plain-Python twin: equal."""
    idx, dist = nearest.k_nearest(points, query, k)
    saved = nearest._BRUTE_FORCE_PAIRS
    try:
        nearest._BRUTE_FORCE_PAIRS = 0
        idx_tree, dist_tree = nearest.k_nearest(points, query, k)
    finally:
        nearest._BRUTE_FORCE_PAIRS = saved
    np.testing.assert_array_equal(idx_tree, idx)
    np.testing.assert_array_equal(dist_tree, dist)
    from morphq.grid import brute_force, neighbor_kernels

    kk = idx.shape[1]
    for kernel in (neighbor_kernels.k_nearest_python, neighbor_kernels.k_nearest_jit):
        idx_k, d2_k = np.empty((query.shape[0], kk), np.int64), np.empty((query.shape[0], kk))
        kernel(points, query, idx_k, d2_k)  # the twin and the compiled kernel, whatever k
        np.testing.assert_array_equal(idx_k, idx)
        np.testing.assert_array_equal(np.sqrt(d2_k), dist)
    if kk == 1:  # NumPy's nearest node (k_nearest's path for k = 1)
        idx_np, d2_np = brute_force.k_nearest_one(points, query)
        np.testing.assert_array_equal(idx_np, idx)
        np.testing.assert_array_equal(np.sqrt(d2_np), dist)
    return idx, dist


def test_k_nearest_takes_numpy_for_the_nearest_node_and_the_kernel_for_more(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from morphq.grid import neighbor_kernels

    seen: list[int] = []
    kernel = neighbor_kernels.k_nearest_jit
    monkeypatch.setattr(
        neighbor_kernels,
        "k_nearest_jit",
        lambda p, q, i, d: seen.append(i.shape[1]) or kernel(p, q, i, d),
    )
    rng = np.random.default_rng(3)
    pts, query = rng.random((100, 2)), rng.random((10_000, 2))  # the tuned run's level 1
    for k in (1, 2, 4):
        nearest.k_nearest(pts, query, k)
    assert seen == [2, 4]
    assert not nearest.compiled_search(100, 10_000, 1) and nearest.compiled_search(100, 10_000, 4)
    assert not nearest.compiled_search(1, 10, 4)  # one node: k is 1
    # a large set: the tree, not the brute force
    assert not nearest.compiled_search(2000, 2000, 4)


@pytest.mark.parametrize("ndim", [1, 2, 3, 4])
def test_k_nearest_distances_are_the_kd_trees_bit_for_bit(ndim: int) -> None:
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(ndim)
    pts, query = rng.random((120, ndim)), rng.random((90, ndim)) * 1.2 - 0.1
    for k in (1, 4, 7):
        idx, dist = k_nearest_both_ways(pts, query, k)
        ref_idx, ref_dist = reference_k_nearest(pts, query, k)
        np.testing.assert_array_equal(idx, ref_idx)
        np.testing.assert_array_equal(dist, ref_dist)
        tree_dist, tree_idx = cKDTree(pts).query(query, k=k)
        np.testing.assert_array_equal(dist, np.asarray(tree_dist).reshape(90, k))
        np.testing.assert_array_equal(idx, np.asarray(tree_idx).reshape(90, k))  # no ties here


def test_k_nearest_ties_go_to_the_smaller_index_at_the_cut_too() -> None:
    # lattice nodes, queried at cell centres, nodes and edge midpoints: many exact ties
    pts = lattice_nodes((5, 5), np.zeros(2), np.ones(2))[::-1].copy()
    query = np.vstack([pts[1:] + 0.125, pts, pts[1:] + np.array([0.125, 0.0])])
    for k in (1, 2, 3, 4, 5, 8, 25, 30):
        idx, dist = k_nearest_both_ways(pts, query, k)
        ref_idx, ref_dist = reference_k_nearest(pts, query, min(k, 25))
        np.testing.assert_array_equal(idx, ref_idx)
        np.testing.assert_array_equal(dist, ref_dist)


def test_k_nearest_bad_input() -> None:
    with pytest.raises(ValueError, match="k must be >= 1"):
        nearest.k_nearest(np.zeros((3, 2)), np.zeros((1, 2)), 0)
    with pytest.raises(ValueError, match="columns"):
        nearest.k_nearest(np.zeros((3, 2)), np.zeros((1, 3)), 1)
