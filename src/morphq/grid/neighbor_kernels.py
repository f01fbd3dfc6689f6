"""The two search kernels of the directional-neighbour table, as plain Python and compiled.

The definition, the floating-point conventions and the two algorithms are described in
:mod:`morphq.grid.neighbors`, which calls these kernels. Every function here is plain Python
(the ``engine="python"`` twin); :func:`_compiled` builds the numba versions from the same
source, with the helpers they call compiled too, so the twin and the kernel cannot drift.

:func:`_k_nearest_kernel` is the brute-force k-nearest search of
:func:`morphq.grid.nearest.k_nearest`.

The pieces: :func:`_consider` is the one cone test and key comparison of a candidate (used by
both algorithms); :func:`_scan_side` is one direction of the sorted scan, :func:`_cell_search`
one direction of the cell search.
"""

from __future__ import annotations

import math
import types
from typing import Any, NamedTuple

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray

from morphq._lapack import load_blas_lapack

#: numba's first kernel load imports SciPy's Cython BLAS: load it without ``scipy.linalg``'s
#: package (a third of a second at each start; :mod:`morphq._lapack`)
load_blas_lapack()

#: Slack of the rotated-coordinate exit test. The rounding error of the rotated coordinates
#: and of the cone test is below 1e-15 for normalised coordinates in [0, 1]; a larger slack only
#: lets a scan run a little longer, never changes the result.
_EXIT_SLACK = 1e-12


class CellGrid(NamedTuple):
    """Nodes bucketed into a grid of ``g`` cells per axis: what the cell search reads.

    ``zc[s]`` is node ``idx[s]``'s normalised position, the rows sorted by linear cell id (C
    order, last axis fastest); ``cells[s]`` is its integer cell coordinates, cell c spanning
    ``origin + c * width`` to ``origin + (c + 1) * width`` (the nodes' bounding box cut into g
    cells per axis); the nodes of cell c are rows ``start[c]:start[c + 1]``.
    """

    zc: NDArray[np.float64]
    idx: NDArray[np.int64]
    cells: NDArray[np.int64]
    start: NDArray[np.int64]
    g: int
    origin: NDArray[np.float64]
    width: NDArray[np.float64]


def _consider(
    z: NDArray[np.float64],
    s: int,
    p: int,
    k: int,
    along: float,
    ids: NDArray[np.int64],
    best: int,
    ba: float,
    bd: float,
) -> tuple[int, float, float]:  # pragma: no cover - run compiled by numba
    """The best of (best, ba, bd) and candidate row ``s`` (node ``ids[s]``) for row ``p`` on axis k.

    ``along`` is the candidate's displacement along the direction, ``u^k`` to the right and
    ``-u^k`` to the left, with ``0 < along <= ba`` (the callers skip the others). The candidate
    is kept when it lies in the cone (``|u^m| <= along`` on every other axis) and wins by the key
    (``along``, squared distance summed in axis order, node index). Returns the new
    (best, ba, bd).
    """
    ndim = z.shape[1]
    for m in range(ndim):
        if m != k and abs(z[s, m] - z[p, m]) > along:
            return best, ba, bd
    d = 0.0
    for m in range(ndim):
        um = z[s, m] - z[p, m]
        d += um * um
    q = ids[s]
    if along < ba or d < bd or (d == bd and q < best):
        return q, along, d
    return best, ba, bd


def _scan_side(
    zs: NDArray, order: NDArray, k: int, p: int, side: int, ext: NDArray
) -> int:  # pragma: no cover - run compiled by numba
    """Neighbour of sorted row ``p`` along axis k to the ``side`` (+1 right, -1 left), or -1.

    The scan walks the rows sorted by coordinate k away from ``p``. To the right ``ext[0]`` and
    ``ext[1]`` are the suffix maxima of the rotated coordinates ``zs[:, k] -/+ zs[:, m]``, to the
    left ``ext[2]`` and ``ext[3]`` their prefix minima; every 32 rows without a candidate the
    scan ends when no later row can lie in the cone (the comparison multiplied by ``side``, which
    is exact).
    """
    ia = 0 if side > 0 else 2  # ext[ia]: zs[:, k] - zs[:, m], ext[ia + 1]: zs[:, k] + zs[:, m]
    n, ndim = zs.shape
    zk = zs[p, k]
    best = -1
    ba = np.inf
    bd = np.inf
    end = n if side > 0 else -1
    for s in range(p + side, end, side):
        uk = zs[s, k] - zk
        along = uk if side > 0 else -uk
        if along > ba:
            break
        if best == -1 and (side * (s - p) - 1) % 32 == 0:
            stop = False
            c = 0
            for m in range(ndim):
                if m == k:
                    continue
                if side * ext[ia, s, c] < side * (zk - zs[p, m]) - _EXIT_SLACK:
                    stop = True
                if side * ext[ia + 1, s, c] < side * (zk + zs[p, m]) - _EXIT_SLACK:
                    stop = True
                c += 1
            if stop:
                break
        if along <= 0.0:
            continue
        best, ba, bd = _consider(zs, s, p, k, along, order, best, ba, bd)
    return best


# The key comparison in _consider relies on the scan order: a candidate reaching it has an
# ``along`` equal to ``ba`` or better (a worse one has ended the scan), so "along < ba or d < bd
# or ..." is the lexicographic (along, distance, index) comparison.


def _scan_axis(
    zs: NDArray, order: NDArray, k: int, ext: NDArray, out: NDArray
) -> None:  # pragma: no cover - run compiled by numba; the Python run is tested via engine
    """Fill columns 2k, 2k+1 of ``out`` (in place) for nodes sorted along axis k.

    ``zs[p]`` is node ``order[p]``'s normalised position, sorted by coordinate k. ``ext[0, p, c]``
    is the max over positions >= p of ``zs[:, k] - zs[:, m_c]``, ``ext[1]`` the same for
    ``zs[:, k] + zs[:, m_c]`` (m_c the c-th axis other than k); ``ext[2]`` and ``ext[3]`` are
    their minima over positions <= p. Returns None.
    """
    n = zs.shape[0]
    for p in prange(n):
        out[order[p], 2 * k + 1] = _scan_side(zs, order, k, p, 1, ext)
        out[order[p], 2 * k] = _scan_side(zs, order, k, p, -1, ext)


def _cell_search(
    grid: CellGrid, p: int, k: int, side: int, work: NDArray
) -> int:  # pragma: no cover - run compiled by numba
    """Neighbour of row ``p`` of ``grid`` along axis k to the ``side`` (+1 right, -1 left), or -1.

    Layer L holds the cells whose coordinate k is shifted by L to the side; each is restricted
    on the other axes to the cells the cone can reach with ``along`` below the best so far, and
    the search ends when a layer cannot hold a node as near as the best (or leaves the grid).
    ``work`` is a (3, N) int64 work array: the cells' lower and upper bounds and the odometer.
    """
    zc, idx, cells, start, g, origin, width = grid
    lo_c, hi_c, cur = work[0], work[1], work[2]
    ndim = zc.shape[1]
    last = ndim - 1
    zk = zc[p, k]
    best = -1
    ba = np.inf  # best distance along the side, |u^k|
    bd = np.inf
    layer = 0
    while True:
        ck = cells[p, k] + side * layer
        if ck < 0 or ck >= g:
            return best
        c_lo = origin[k] + ck * width[k]
        c_hi = origin[k] + (ck + 1) * width[k]
        amin = c_lo - zk if side > 0 else zk - c_hi
        amax = c_hi - zk if side > 0 else zk - c_lo
        if layer > 0 and amin - _EXIT_SLACK > ba:
            return best
        # min() and int(np.floor()) written out: numba compiles those as functions of their own
        # (a first run's compile, issue 21); the same values (t and the floors are finite)
        t = (ba if ba < amax else amax) + _EXIT_SLACK
        for m in range(ndim):  # the cells of the layer the cone can reach
            if m == k:
                lo_c[m] = ck
                hi_c[m] = ck
            else:
                lo = math.floor((zc[p, m] - t - origin[m]) / width[m])
                hi = math.floor((zc[p, m] + t - origin[m]) / width[m])
                lo_c[m] = 0 if lo < 0 else (g - 1 if lo > g - 1 else lo)
                hi_c[m] = 0 if hi < 0 else (g - 1 if hi > g - 1 else hi)
            cur[m] = lo_c[m]
        while True:  # cell rows: an odometer over axes 0..N-2, the last axis a span of rows
            base = 0
            for m in range(last):
                base = base * g + cur[m]
            base = base * g
            for s in range(start[base + lo_c[last]], start[base + hi_c[last] + 1]):
                uk = zc[s, k] - zk
                along = uk if side > 0 else -uk
                if not along > 0.0 or along > ba:
                    continue
                best, ba, bd = _consider(zc, s, p, k, along, idx, best, ba, bd)
            m = last - 1
            while m >= 0:
                cur[m] += 1
                if cur[m] <= hi_c[m]:
                    break
                cur[m] = lo_c[m]
                m -= 1
            if m < 0:
                break
        layer += 1


def _cell_kernel(
    grid: CellGrid, out: NDArray
) -> None:  # pragma: no cover - run compiled by numba; the Python run is tested via engine
    """Fill ``out`` (in place) from the nodes of ``grid`` (:class:`CellGrid`); returns None.

    Every node examined is compared by the full key (along, squared distance, index), so the
    visiting order of :func:`_cell_search` is irrelevant to the result.
    """
    n, ndim = grid.zc.shape
    for p in prange(n):
        work = np.empty((3, ndim), dtype=np.int64)
        for k in range(ndim):
            for side in (-1, 1):
                out[grid.idx[p], 2 * k + (1 if side > 0 else 0)] = _cell_search(
                    grid, p, k, side, work
                )


def _k_nearest_kernel(
    points: NDArray[np.float64],
    query: NDArray[np.float64],
    idx: NDArray[np.int64],
    d2: NDArray[np.float64],
) -> None:  # pragma: no cover - run compiled by numba; the Python run is tested directly
    """Fill ``idx`` and ``d2`` (m, k) with each query point's k nearest nodes; returns None.

    Every node is compared (brute force): the squared distance summed in axis order, kept in
    a list sorted by (squared distance, node index) by insertion. Nodes come in index order
    and a node only displaces one strictly farther, so ties go to the smaller index.
    """
    n, ndim = points.shape
    k = idx.shape[1]
    for r in range(query.shape[0]):
        count = 0
        worst = np.inf  # the k-th smallest so far (once k are kept)
        for j in range(n):
            d = 0.0
            for a in range(ndim):
                u = points[j, a] - query[r, a]
                d += u * u
            if count == k and not d < worst:
                continue
            if count < k:
                pos = count
                count += 1
            else:
                pos = k - 1
            while pos > 0 and d2[r, pos - 1] > d:
                d2[r, pos] = d2[r, pos - 1]
                idx[r, pos] = idx[r, pos - 1]
                pos -= 1
            d2[r, pos] = d
            idx[r, pos] = j
            if count == k:
                worst = d2[r, k - 1]


# --------------------------------------------------------------------------- compiled builds

#: The helpers the kernels call, compiled into the namespace of the compiled kernels.
_HELPERS = (_consider, _scan_side, _cell_search)


def _rebind(fn: Any, name: str, namespace: dict[str, Any]) -> Any:
    """A copy of ``fn`` named ``name`` whose globals are ``namespace``.

    The name matters: numba's on-disk cache is keyed by the function's qualified name and
    source line, not by the compile options, so a serial and a parallel build of one function
    need different names or they would load each other's machine code.
    """
    copy = types.FunctionType(fn.__code__, namespace, name, fn.__defaults__, fn.__closure__)
    copy.__qualname__ = name
    copy.__doc__ = fn.__doc__
    return copy


def _compiled_namespace() -> dict[str, Any]:
    """This module's globals with every helper replaced by its compiled build."""
    namespace = dict(globals())
    for helper in _HELPERS:
        namespace[helper.__name__] = njit(inline="always")(
            _rebind(helper, helper.__name__, namespace)
        )
    return namespace


_JIT_NAMESPACE = _compiled_namespace()


def _compiled(fn: Any, name: str, **options: Any) -> Any:
    """The numba build of kernel ``fn`` under ``name``, calling the compiled helpers."""
    return njit(cache=True, **options)(_rebind(fn, name, _JIT_NAMESPACE))


scan_axis_jit = _compiled(_scan_axis, "_scan_axis", parallel=True)
cell_kernel_jit = _compiled(_cell_kernel, "_cell_kernel_parallel", parallel=True)
cell_kernel_serial = _compiled(_cell_kernel, "_cell_kernel")
k_nearest_jit = _compiled(_k_nearest_kernel, "_k_nearest_kernel")
scan_axis = _scan_axis
cell_kernel = _cell_kernel
k_nearest_python = _k_nearest_kernel
