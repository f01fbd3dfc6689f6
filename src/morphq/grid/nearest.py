"""The nearest nodes of query points: :func:`nearest_nodes` (the controller's start and hand-over
node) and :func:`k_nearest` (the carry-over of Q between levels, :mod:`morphq.learn.refine`).

Metric: Euclidean, the squared distance summed over the axes in order; ties go to the smaller
node index. Both are exact: a brute force up to :data:`_BRUTE_FORCE_PAIRS` (query, node)
pairs, in NumPy for the nearest node alone (:func:`morphq.grid.brute_force.k_nearest_one`, as
fast as compiled there and no compile on a first run) and compiled for k > 1
(:func:`morphq.grid.neighbor_kernels._k_nearest_kernel`), a ``scipy.spatial.cKDTree`` for the
candidates above, with the final comparison exact either way. Also importable from
:mod:`morphq.grid.neighbors`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import check_finite_array
from morphq.grid import neighbor_kernels as _kernels
from morphq.grid.box import check_box, check_points
from morphq.grid.brute_force import k_nearest_one

__all__ = ["compiled_search", "k_nearest", "nearest_nodes"]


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
        x = check_points("points", points, lo.size)
    else:
        x = check_points("points", points)
    n, ndim = x.shape
    if n < 1:
        raise ValueError("points must hold at least 1 node, got none")
    q = check_finite_array("query", query)
    single = q.ndim == 1 and ndim > 1
    qq = check_points("query", q[None, :] if single else q, ndim)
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


def compiled_search(points: int, queries: int, k: int) -> bool:
    """Whether :func:`k_nearest` of ``queries`` points among ``points`` nodes runs the compiled
    brute force: k > 1 (k = 1 takes NumPy's, which is within 1 ms of it up to the threshold:
    1M pairs in 3-4 ms against 2.7 ms compiled, docs/startup.md) and at most
    :data:`_BRUTE_FORCE_PAIRS` pairs (above: the tree)."""
    return min(k, points) > 1 and points * queries <= _BRUTE_FORCE_PAIRS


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
    the tree. Up to :data:`_BRUTE_FORCE_PAIRS` pairs every pair is compared (in NumPy for
    k = 1, compiled for k > 1: :func:`compiled_search`); above, a ``cKDTree`` gives the
    candidates and the comparison stays exact.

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
    if not compiled_search(n, m, k):
        idx, d2 = k_nearest_one(points, query)
        return idx, np.sqrt(d2)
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
