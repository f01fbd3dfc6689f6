"""The neighbour table and the nearest nodes of small sets by brute force, in NumPy.

Every (node, candidate) pair is compared, in blocks of rows of about :data:`BLOCK` pairs.
For a few hundred nodes that is as fast end to end as the compiled searches
(:mod:`morphq.grid.neighbor_kernels`) and needs no compile, so a first run on a machine does
not wait for one (issue 21): :mod:`morphq.grid.neighbors` and :mod:`morphq.grid.nearest`
choose this path by the size of the set (their ``NUMPY_MAX_*`` constants). The results are
the compiled searches' exactly (tested): the same floating-point numbers compared by the same
keys.

- :func:`neighbor_table`: with ``u = z_q - z_i`` and ``L = max_m |u^m|``, node q lies in the
  cone of i along axis k to the right exactly when ``u^k == L > 0`` (``|u^m| <= u^k`` for
  every m), to the left when ``u^k == -L``, and its displacement along that direction is
  ``L`` either way (the kernels' ``along``, the same number). So every direction's key is
  (``L``, squared distance summed in axis order, index), over a different set of candidates.
- :func:`k_nearest_one`: the nearest node of each query point (squared distance summed in
  axis order, ties to the smaller index: ``argmin``'s first minimum).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["BLOCK", "k_nearest_one", "neighbor_table"]

#: Pairs per block of rows (bounds the work arrays: about 0.5 MB each)
BLOCK = 1 << 16


def _first_best(key: NDArray[np.float64], tie: NDArray[np.float64], out: NDArray[np.int64]) -> None:
    """Per row of ``key`` (inf: not a candidate) the column of the smallest key, ties to the
    smaller ``tie`` and then the smaller column, into ``out`` (-1 for a row of no candidate).
    ``key`` is overwritten."""
    rows = np.arange(key.shape[0])
    j = key.argmin(axis=1)
    best = key[rows, j]
    found = np.isfinite(best)
    out[:] = np.where(found, j, -1)
    key[rows, j] = np.inf  # is the smallest key there twice?
    many = np.flatnonzero(found & (key.min(axis=1) == best))
    if many.size:  # equal keys (a lattice): the smaller tie, then the smaller column
        key[many, j[many]] = best[many]
        same = key[many] == best[many, None]
        t = np.where(same, tie[many], np.inf)
        out[many] = (same & (t == t.min(axis=1)[:, None])).argmax(axis=1)


def neighbor_table(z: NDArray[np.float64]) -> NDArray[np.int64]:
    """The directional-neighbour table of normalised nodes ``z`` (n, N), as
    :func:`morphq.grid.neighbors.directional_neighbors` defines it (duplicates allowed)."""
    n, ndim = z.shape
    out = np.full((n, 2 * ndim), -1, dtype=np.int64)
    zt = np.ascontiguousarray(z.T)
    rows = max(1, BLOCK // n)
    for p0 in range(0, n, rows):
        zp = z[p0 : p0 + rows]
        u = zt[:, None, :] - zp.T[:, :, None]  # (N, b, n): u[m, i, q] = z[q, m] - z[p0 + i, m]
        d = u[0] * u[0]
        for m in range(1, ndim):
            d += u[m] * u[m]
        dist = np.abs(u).max(axis=0)
        dist[dist == 0.0] = np.inf  # the node itself and its copies: in no cone
        neg = -dist
        for k in range(ndim):
            for side, col in ((-1, 2 * k), (1, 2 * k + 1)):
                key = np.where(u[k] == (dist if side > 0 else neg), dist, np.inf)
                _first_best(key, d, out[p0 : p0 + rows, col])
    return out


def k_nearest_one(
    points: NDArray[np.float64], query: NDArray[np.float64]
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """The nearest node of each query point and its squared distance, shapes (m, 1)."""
    m, ndim = query.shape
    n = points.shape[0]
    idx = np.empty((m, 1), dtype=np.int64)
    d2 = np.empty((m, 1))
    pt = np.ascontiguousarray(points.T)
    rows = max(1, BLOCK // n)
    d = np.empty((min(rows, m), n))
    w = np.empty_like(d)
    for r0 in range(0, m, rows):
        q = query[r0 : r0 + rows]
        b = q.shape[0]
        db, wb = d[:b], w[:b]
        np.subtract(pt[0][None, :], q[:, :1], out=db)
        np.multiply(db, db, out=db)
        for a in range(1, ndim):
            np.subtract(pt[a][None, :], q[:, a : a + 1], out=wb)
            np.multiply(wb, wb, out=wb)
            np.add(db, wb, out=db)
        j = db.argmin(axis=1)
        idx[r0 : r0 + b, 0] = j
        d2[r0 : r0 + b, 0] = db[np.arange(b), j]
    return idx, d2
