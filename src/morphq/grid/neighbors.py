"""Directional neighbours (the learner's actions); the nearest-node lookup
(:mod:`morphq.grid.nearest`, also importable from here).

Definition (METHOD.md section 4; Lampton, Valasek & Kumar 2011, Eqs. (2)-(3))
------------------------------------------------------------------------------
Work in coordinates normalised by the domain's extents, ``z = (x - lower) / (upper - lower)``
(:func:`morphq.grid.box.normalize`). For nodes i and q let ``u = z_q - z_i``. Node j is the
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
``range`` there) with ``engine="python"``. Sets of up to :data:`NUMPY_MAX_NODES` nodes take
a third way by default (``engine="auto"``): every pair compared in NumPy
(:func:`morphq.grid.brute_force.neighbor_table`, the same table), a few milliseconds for a
few hundred nodes and no compile on a machine's first run (issue 21).

References
----------
Lampton, Valasek & Kumar, J. Control Theory Appl. 9(3):431-439, 2011, Sec. 3, Eqs. (2)-(3).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq.grid import neighbor_kernels as _kernels
from morphq.grid.box import check_box, check_points
from morphq.grid.brute_force import neighbor_table

__all__ = [
    "NUMPY_MAX_NODES",
    "boundary_counts",
    "compiled_table",
    "directional_neighbors",
    "find_duplicates",
]

#: Target mean number of nodes per cell of the grid used by the "cells" algorithm.
_NODES_PER_CELL = 1.0

#: Below this many nodes the cell kernel runs on one thread: the table takes about a
#: millisecond, and waking a thread team (on a machine shared with other work) costs more.
_PARALLEL_MIN_NODES = 10_000


#: ``engine="auto"`` builds the tables of up to this many nodes in NumPy, every pair compared
#: (:func:`morphq.grid.brute_force.neighbor_table`): 0.4, 2.5, 6.6 and 29 ms for 100, 200,
#: 400 and 1000 Halton nodes in 2-D against 0.15-1.1 ms compiled (the 2-core test machine,
#: docs/startup.md), and no compile of the cell kernel (about 1 s of CPU) on a first run.
#: The work grows as n**2, so larger sets take the compiled kernel.
NUMPY_MAX_NODES = 1000


def compiled_table(n: int) -> bool:
    """Whether ``engine="auto"`` builds the table of ``n`` nodes with the compiled kernel."""
    return n > NUMPY_MAX_NODES


def _check_engine(engine: str, algorithm: str) -> None:
    if engine not in ("auto", "numba", "numpy", "python"):
        raise ValueError(f"engine must be 'auto', 'numba', 'numpy' or 'python', got {engine!r}")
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
    zc, cells = np.ascontiguousarray(z[order]), np.ascontiguousarray(cells[order])
    kernel(_kernels.CellGrid(zc, order, cells, start, g, origin, width), out)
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
        # the suffix maxima and prefix minima of the rotated coordinates (_scan_side)
        ext = np.stack(
            [
                np.maximum.accumulate(a[::-1], axis=0)[::-1],
                np.maximum.accumulate(b[::-1], axis=0)[::-1],
                np.minimum.accumulate(a, axis=0),
                np.minimum.accumulate(b, axis=0),
            ]
        )
        kernel(zs, order, k, ext, out)
    return out


def directional_neighbors(
    points: ArrayLike,
    lower: ArrayLike,
    upper: ArrayLike,
    *,
    allow_duplicates: bool = False,
    engine: Literal["auto", "numba", "numpy", "python"] = "auto",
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
    engine : {"auto", "numba", "numpy", "python"}
        The compiled kernel, every pair compared in NumPy, or the kernel's code run by the
        Python interpreter (slow; for tests); "auto" (default): "numpy" up to
        :data:`NUMPY_MAX_NODES` nodes, "numba" above. The same table whichever runs.
    algorithm : {"cells", "scan"}
        Cell-grid search (default, fastest) or per-axis sorted scan; both give the same table
        (module docstring). The "numpy" engine compares every pair either way.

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
    x = check_points("points", points, lo.size)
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
    if engine == "auto":
        engine = "numba" if compiled_table(z.shape[0]) else "numpy"
    if engine == "numpy":
        return neighbor_table(z)
    return _table_cells(z, engine) if algorithm == "cells" else _table_scan(z, engine)


def boundary_counts(table: ArrayLike) -> NDArray[np.int64]:
    """Number of nodes without a neighbour in each of the 2N directions (columns of the table)."""
    t = np.asarray(table)
    if t.ndim != 2 or t.shape[1] % 2:
        raise ValueError(f"table must be an (n, 2N) array, got shape {t.shape}")
    counts: NDArray[np.int64] = np.count_nonzero(t < 0, axis=0).astype(np.int64)
    return counts
