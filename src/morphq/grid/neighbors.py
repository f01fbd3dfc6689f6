"""Directional neighbours (the learner's actions) and the nearest-node lookup.

Definition (METHOD.md section 4; Lampton, Valasek & Kumar 2011, Eqs. (2)-(3))
------------------------------------------------------------------------------
Work in coordinates normalised by the domain's extents, ``z = (x - lower) / (upper - lower)``
(:func:`morphq.grid.points.normalize`). For nodes i and q let ``u = z_q - z_i``. Node j is the
neighbour of i **to the right along axis k** when, among all q != i with

* ``u^k > 0`` and
* ``u^k >= |u^n|`` for every axis n (axis k carries the displacement's largest component;
  points on the cone's boundary ``|u^n| == u^k`` count),

j has the smallest ``u^k``; ties go to the smaller Euclidean distance ``|u|`` (normalised), then
the smaller index. The **left** neighbour is the same with ``u^k < 0``, ``-u^k >= |u^n|`` and
the largest (closest to zero) ``u^k``. A node without a candidate has no neighbour in that
direction: a boundary, marked -1.

The table has shape (n, 2N): column 2k is the left neighbour along axis k, column 2k+1 the right
one. The two directions of one axis are disjoint cones, so j is never both the left and the right
neighbour of i along the same axis; it can be a neighbour along two axes only when it lies on
both cones' boundary (``|u^k| == |u^n|``), which the definition allows.

Floating point: ``u`` is computed as ``z[q] - z[i]`` from the normalised array computed once,
the cone test compares those computed differences, and the distance is
``sum(u[m] * u[m] for m in 0..N-1)`` in that order; the reference in the tests does the same, so
exact ties (lattices, cone-boundary points) resolve identically.

Duplicates: coincident nodes (equal normalised coordinates) have ``u = 0``, which lies in no
cone, and the second copy could never be reached (it always loses the index tie to the first), so
by default :func:`directional_neighbors` raises. With ``allow_duplicates=True`` the definition is
applied as stated: twins are not neighbours of each other, have identical rows, and every other
node picks the copy with the smaller index.

Algorithms (both exact, tested equal to each other and to a brute-force reference)
---------------------------------------------------------------------------------
``algorithm="cells"`` (default): the nodes' bounding box (in normalised coordinates) is cut
into g**N equal cells, g about n**(1/N) (one node per cell on average, so g**N <= n and memory
stays O(n N)), and the nodes are bucketed by cell. Using the bounding box rather than the unit
cube keeps the cells filled when the nodes occupy a small region of the domain (a refined
level). For node i and a direction (k, side) the cells are visited layer by layer
along axis k (layer L: cell coordinate k shifted by L to that side), each layer restricted on the
other axes to the cells the cone ``|u^n| <= |u^k|`` can reach with ``|u^k|`` below the best
found so far. The search stops when a layer's nearest possible ``|u^k|`` exceeds the best found
(a tolerance of 1e-12, far above the rounding error of the cell bounds, keeps the pruning safe:
it can only make the search visit more cells) or the layer leaves the grid. Every node examined
is compared by the full key (``|u^k|``, squared distance, index), so the visiting order does not
matter. Cost for evenly spread nodes: O(n N) to bucket plus about O(n N 3**(N-1)) cells
visited, linear in n; for a boundary node (no neighbour) the search runs to the face, a few
layers. Worst case (a few tight clusters far apart, so that most nodes share a few cells): O(n)
per node.

``algorithm="scan"``: for each axis k the nodes are sorted by z^k and node i scans forward
(right) in that order. The computed ``u^k`` is non-decreasing along the scan (floating-point
subtraction is monotone), so the first cone member has the minimal ``u^k`` and the scan goes on
only through the candidates with that same ``u^k`` (the ties). The cone test is equivalent to
``z_q^k - z_q^n >= z_i^k - z_i^n`` and ``z_q^k + z_q^n >= z_i^k + z_i^n`` for every n != k;
suffix maxima of those rotated coordinates (same 1e-12 tolerance) end a scan as soon as no later
node can be in the cone, so boundary nodes stop at once. The left scan is the mirror image. Cost:
O(n log n + n s N) per axis, s the nodes passed over, about n**(1 - 1/N) for evenly spread nodes
(worst case O(n) per node, when many nodes lie in the slab but outside the cone); memory O(n N).

Both kernels (:mod:`morphq.grid.neighbor_kernels`) are compiled with numba (``cache=True``, parallel over nodes; the cell kernel runs
on one thread below 10,000 nodes); the same source runs as plain Python (``numba.prange`` is
``range`` there) with ``engine="python"``.

References
----------
Lampton, Valasek & Kumar, J. Control Theory Appl. 9(3):431-439, 2011, Sec. 3, Eqs. (2)-(3).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import check_finite_array
from morphq.grid import neighbor_kernels as _kernels
from morphq.grid.box import _check_points, check_box

__all__ = [
    "boundary_counts",
    "directional_neighbors",
    "find_duplicates",
    "k_nearest",
    "nearest_nodes",
]

#: Target mean number of nodes per cell of the grid used by the "cells" algorithm.
_NODES_PER_CELL = 1.0

#: Below this many nodes the cell kernel runs on one thread: the table takes about a
#: millisecond, and waking a thread team (on a machine shared with other work) costs more.
_PARALLEL_MIN_NODES = 10_000


def _check_engine(engine: str, algorithm: str) -> None:
    if engine not in ("numba", "python"):
        raise ValueError(f"engine must be 'numba' or 'python', got {engine!r}")
    if algorithm not in ("cells", "scan"):
        raise ValueError(f"algorithm must be 'cells' or 'scan', got {algorithm!r}")


def cell_count(n: int, ndim: int) -> int:
    """Cells per axis of the bucketing grid: about one node per cell (g**N <= n), g >= 1."""
    g = max(1, int((n / _NODES_PER_CELL) ** (1.0 / ndim)))
    while g > 1 and g**ndim > n:
        g -= 1
    return g


def _table_cells(z: NDArray[np.float64], engine: str) -> NDArray[np.int64]:
    n, ndim = z.shape
    g = cell_count(n, ndim)
    origin = z.min(axis=0)
    span = z.max(axis=0) - origin
    width = np.where(span > 0, span / g, 1.0)  # a flat axis: one cell
    cells = np.clip(np.floor((z - origin) / width), 0, g - 1).astype(np.int64)
    cid = np.zeros(n, dtype=np.int64)
    for m in range(ndim):
        cid = cid * g + cells[:, m]
    order = np.argsort(cid, kind="stable").astype(np.int64)
    start = np.zeros(g**ndim + 1, dtype=np.int64)
    np.cumsum(np.bincount(cid, minlength=g**ndim), out=start[1:])
    out = np.full((n, 2 * ndim), -1, dtype=np.int64)
    if engine == "python":
        kernel = _kernels.cell_kernel
    elif n >= _PARALLEL_MIN_NODES:
        kernel = _kernels.cell_kernel_jit
    else:
        kernel = _kernels.cell_kernel_serial
    kernel(
        np.ascontiguousarray(z[order]),
        order,
        np.ascontiguousarray(cells[order]),
        start,
        g,
        origin,
        width,
        out,
    )
    return out


def find_duplicates(z: NDArray[np.float64]) -> NDArray[np.int64]:
    """Pairs (first, later) of exactly equal rows of ``z``, shape (m, 2), sorted by row.

    ``first`` is the smallest index of its group of equal rows; every other member of the group
    appears once as ``later``.
    """
    n = z.shape[0]
    if n < 2:
        return np.empty((0, 2), dtype=np.int64)
    order = np.lexsort(z.T[::-1])
    zs = z[order]
    same = np.all(zs[1:] == zs[:-1], axis=1)
    if not same.any():
        return np.empty((0, 2), dtype=np.int64)
    group = np.concatenate([[0], np.cumsum(~same)])  # group number of each sorted row
    starts = np.flatnonzero(np.concatenate([[True], ~same]))
    first = np.minimum.reduceat(order, starts)[group]
    later = order != first
    pairs = np.stack([first[later], order[later]], axis=1).astype(np.int64)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


def _table_scan(z: NDArray[np.float64], engine: str) -> NDArray[np.int64]:
    n, ndim = z.shape
    kernel = _kernels.scan_axis_jit if engine == "numba" else _kernels.scan_axis
    out = np.full((n, 2 * ndim), -1, dtype=np.int64)
    for k in range(ndim):
        order = np.argsort(z[:, k], kind="stable").astype(np.int64)
        zs = np.ascontiguousarray(z[order])
        others = [m for m in range(ndim) if m != k]
        if others:
            a = zs[:, [k]] - zs[:, others]
            b = zs[:, [k]] + zs[:, others]
        else:
            a = np.zeros((n, 1))
            b = np.zeros((n, 1))
        smax_a = np.ascontiguousarray(np.maximum.accumulate(a[::-1], axis=0)[::-1])
        smax_b = np.ascontiguousarray(np.maximum.accumulate(b[::-1], axis=0)[::-1])
        pmin_a = np.minimum.accumulate(a, axis=0)
        pmin_b = np.minimum.accumulate(b, axis=0)
        kernel(zs, order, k, smax_a, smax_b, pmin_a, pmin_b, out)
    return out


def directional_neighbors(
    points: ArrayLike,
    lower: ArrayLike,
    upper: ArrayLike,
    *,
    allow_duplicates: bool = False,
    engine: Literal["numba", "python"] = "numba",
    algorithm: Literal["cells", "scan"] = "cells",
) -> NDArray[np.int64]:
    """The directional-neighbour table of a node set (the learner's 2N actions per node).

    Parameters
    ----------
    points : array_like, shape (n, N)
        The nodes, n >= 2, inside the domain.
    lower, upper : array_like, shape (N,)
        The domain D whose extents normalise the coordinates (METHOD.md section 4); for a
        refined level this is still D, not the level's region.
    allow_duplicates : bool
        If False (default), coincident nodes are an error. If True, the definition is applied
        as is (see the module docstring).
    engine : {"numba", "python"}
        The compiled kernel or the same code run by the Python interpreter (slow; for tests).
    algorithm : {"cells", "scan"}
        Cell-grid search (default, fastest) or per-axis sorted scan; both give the same table
        (module docstring).

    Returns
    -------
    ndarray, shape (n, 2N), int64
        ``table[i, 2k]`` is the left and ``table[i, 2k + 1]`` the right neighbour of node i
        along axis k, or -1 when there is none.

    Raises
    ------
    ValueError
        For fewer than 2 nodes, NaN or infinite coordinates, a dimension mismatch with the box,
        a bad box, nodes outside the box, or (unless allowed) coincident nodes.

    Notes
    -----
    Lampton, Valasek & Kumar (2011), Eqs. (2)-(3), as settled by METHOD.md section 4 (the
    normalisation, the non-strict cone boundary and the tie-breaking are the project's).
    """
    _check_engine(engine, algorithm)
    lo, hi = check_box(lower, upper)
    x = _check_points("points", points, lo.size)
    if x.shape[0] < 2:
        raise ValueError(f"points must hold at least 2 nodes, got {x.shape[0]}")
    if not isinstance(allow_duplicates, bool):
        raise TypeError(f"allow_duplicates must be True or False, got {allow_duplicates!r}")
    outside = np.flatnonzero(np.any((x < lo) | (x > hi), axis=1))
    if outside.size:
        raise ValueError(
            f"points must lie in the domain [lower, upper], got {outside.size} outside "
            f"(first: row {int(outside[0])}, {x[outside[0]].tolist()})"
        )
    z = (x - lo) / (hi - lo)
    if not allow_duplicates:
        dup = find_duplicates(z)
        if dup.size:
            raise ValueError(
                "points must be distinct (in coordinates normalised by the domain's extents), "
                f"got {dup.shape[0]} duplicate node(s) (first: nodes "
                f"{int(dup[0, 0])} and {int(dup[0, 1])} at {x[dup[0, 0]].tolist()}); remove them "
                "or pass allow_duplicates=True"
            )
    z = np.ascontiguousarray(z)
    return _table_cells(z, engine) if algorithm == "cells" else _table_scan(z, engine)


def boundary_counts(table: ArrayLike) -> NDArray[np.int64]:
    """Number of nodes without a neighbour in each of the 2N directions (columns of the table)."""
    t = np.asarray(table)
    if t.ndim != 2 or t.shape[1] % 2:
        raise ValueError(f"table must be an (n, 2N) array, got shape {t.shape}")
    counts: NDArray[np.int64] = np.count_nonzero(t < 0, axis=0).astype(np.int64)
    return counts


def nearest_nodes(
    points: ArrayLike,
    query: ArrayLike,
    lower: ArrayLike | None = None,
    upper: ArrayLike | None = None,
) -> NDArray[np.int64]:
    """Index of the node nearest to each query point.

    Parameters
    ----------
    points : array_like, shape (n, N)
        The nodes, n >= 1.
    query : array_like, shape (m, N), or (N,) for one point
        Points anywhere in R^N (inside the domain or not). For N = 1 a 1-D query holds m
        points.
    lower, upper : array_like, shape (N,), optional
        The domain whose extents normalise the coordinates. Give them (both) to measure
        distance as :func:`directional_neighbors` does; without them the distance is measured
        in the raw coordinates.

    Returns
    -------
    ndarray of int64, shape (m,), or shape () for a single (N,) query (N > 1)

    Notes
    -----
    Metric: Euclidean, on ``(x - lower) / (upper - lower)`` when the domain is given. Ties (two
    nodes exactly equally far, as the centre of a lattice cell is from its corners) go to the
    smaller node index: :func:`k_nearest` with k = 1, exact on squared distances summed over the
    axes in order.
    """
    if (lower is None) != (upper is None):
        raise ValueError("nearest_nodes needs both lower and upper, or neither")
    if lower is not None and upper is not None:
        lo, hi = check_box(lower, upper)
        x = _check_points("points", points, lo.size)
    else:
        x = _check_points("points", points)
    n, ndim = x.shape
    if n < 1:
        raise ValueError("points must hold at least 1 node, got none")
    q = check_finite_array("query", query)
    single = q.ndim == 1 and ndim > 1
    qq = _check_points("query", q[None, :] if single else q, ndim)
    if lower is not None and upper is not None:
        x = (x - lo) / (hi - lo)
        qq = (qq - lo) / (hi - lo)
    idx, _ = k_nearest(x, qq, 1)
    result = idx[:, 0]
    return result[0] if single else result


#: Up to this many (query, node) pairs :func:`k_nearest` compares every pair (a compiled loop,
#: :func:`morphq.grid.neighbor_kernels._k_nearest_kernel`, 10-25 ns a pair on the 2-core test
#: machine) instead of building a ``scipy.spatial.cKDTree``: no import of ``scipy.spatial`` (a
#: few tenths of a second at start-up) and, for the paper's levels (359 x 2003 pairs: 11 ms
#: against the tree's 9 ms), about as fast. Both ways give the same result bit for bit (tested).
_BRUTE_FORCE_PAIRS = 2_000_000


def k_nearest(
    points: NDArray[np.float64], query: NDArray[np.float64], k: int
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """The k nodes nearest to each query point, nearest first, and their distances.

    Parameters
    ----------
    points : ndarray, shape (n, N), n >= 1
        The nodes (finite; already in the coordinates the distance is measured in).
    query : ndarray, shape (m, N)
        The query points (finite).
    k : int
        Neighbours per query point, k >= 1; at most n are returned.

    Returns
    -------
    idx : ndarray of int64, shape (m, min(k, n))
        Per query point the nodes with the smallest squared distances, ordered by (squared
        distance, node index): ties go to the smaller index, at the cut after the k-th too.
    dist : ndarray of float64, shape (m, min(k, n))
        Their Euclidean distances.

    Notes
    -----
    The squared distance is ``sum((x[m] - q[m])**2 for m in 0..N-1)`` in axis order and the
    distance its square root: the same floating-point numbers ``scipy.spatial.cKDTree.query``
    returns (tested), so :func:`morphq.learn.refine.idw_interpolate` weights as it did with
    the tree. Up to :data:`_BRUTE_FORCE_PAIRS` pairs every pair is compared (compiled);
    above, a ``cKDTree`` gives the candidates and the comparison stays exact.

    Examples
    --------
    >>> import numpy as np
    >>> nodes = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    >>> idx, dist = k_nearest(nodes, np.array([[0.5, 0.0]]), 2)
    >>> idx.tolist(), dist.tolist()
    ([[0, 1]], [[0.5, 0.5]])
    """
    points = np.ascontiguousarray(points, dtype=np.float64)
    query = np.ascontiguousarray(query, dtype=np.float64)
    n, m = points.shape[0], query.shape[0]
    k = min(int(k), n)
    if k < 1:
        raise ValueError(f"k must be >= 1 and points non-empty, got k={k}, {n} points")
    if points.shape[1] != query.shape[1]:
        raise ValueError(f"points have {points.shape[1]} columns, query {query.shape[1]}")
    if m * n > _BRUTE_FORCE_PAIRS:
        return _k_nearest_tree(points, query, k)
    idx = np.empty((m, k), dtype=np.int64)
    d2 = np.empty((m, k))
    _kernels.k_nearest_jit(points, query, idx, d2)
    return idx, np.sqrt(d2)


def _k_smallest(
    d2: NDArray[np.float64], k: int, cand: NDArray[np.int64]
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Per row of d2 (r, c) the k smallest by (value, node ``cand``), ordered: (nodes, values)."""
    order = np.lexsort((cand, d2), axis=-1)[:, :k]
    return np.take_along_axis(cand, order, axis=1), np.take_along_axis(d2, order, axis=1)


def _k_nearest_tree(
    points: NDArray[np.float64], query: NDArray[np.float64], k: int
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """:func:`k_nearest` of a large set: cKDTree candidates, exact squared distances."""
    from scipy.spatial import cKDTree

    n, m = points.shape[0], query.shape[0]
    tree = cKDTree(points)
    kk = min(n, k + 1)  # one more, to see whether a node beyond the k-th could tie with it
    _, cand = tree.query(query, k=kk)
    cand = np.asarray(cand, dtype=np.int64).reshape(m, kk)
    d2 = _sqdist(points[cand], query[:, None, :])
    idx, best = _k_smallest(d2, k, cand)
    if kk > k:
        # a node the tree did not return could tie with (or, by rounding, beat) the k-th
        tol = np.sqrt(best[:, -1]) * (1 + 1e-9) + 1e-300
        far = np.sqrt(d2.max(axis=1))
        for row in np.flatnonzero(far <= tol):
            near = np.asarray(tree.query_ball_point(query[row], tol[row]), dtype=np.int64)
            nd2 = _sqdist(points[near], query[row][None, :])
            i, b = _k_smallest(nd2[None, :], k, near[None, :])
            idx[row], best[row] = i[0], b[0]
    return idx, np.sqrt(best)


def _sqdist(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Squared distance summed over the last axis in axis order (a - b broadcast)."""
    u = a - b
    d = u[..., 0] * u[..., 0]
    for m in range(1, u.shape[-1]):
        d = d + u[..., m] * u[..., m]
    return d
