"""The compiled kernels of the vortex panel method (:mod:`morphq.aero.vortex` is the front).

A branch-free half-log (:func:`_half_log_into`), the transposed system of one geometry
(:func:`_system_t_into`, the twin of :func:`morphq.aero.vortex_numpy.vortex_system`), and the
solves of ranges of geometries by LAPACK's ``dgesv`` (numba's ``np.linalg.solve`` without it),
and the loads (cl, cm, Cp) of a batch (:func:`loads_into`, the twin of
:func:`morphq.aero.vortex.vortex_loads`' NumPy path).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from morphq.aero.batch import HAVE_DGESV, KIND_DOUBLE
from morphq.aero.panel_kernels import atan2_kernel
from morphq.aero.vortex_numpy import BISECTOR_OFFSET, SHARP_GAP

if HAVE_DGESV:
    from morphq.aero.batch import dgesv

_INV_2PI = 1.0 / (2.0 * math.pi)
_TWO_PI = 2.0 * math.pi
_LN2 = 0.6931471805599453
_SQRT2 = 1.4142135623730951


# the rows of Scratch.work
_PX, _PZ, _LEN, _TX, _TZ, _INVL = 0, 1, 2, 3, 4, 5  # the nodes; the panels' length, tangent, 1/L
_XPREV, _XA, _BA, _LRN, _R2, _TMP = 6, 7, 8, 9, 10, 11
_HALF = 12
_HL, _TH, _FL = 13, 15, 17  # two rows each: triangle rows j (slot j % 2) and j + 1
_WORK_ROWS = 19


class Scratch(NamedTuple):
    """The work space of :func:`_system_t_into` for m nodes, allocated once for a range of
    geometries: ``work`` (18, m), small enough to stay in the L1 cache: the nodes' x and z,
    the panels' lengths and tangents, and two triangle rows of the node pairs' ln r and
    directions (:func:`_triangle_row`) with the rows of panel parts made from them."""

    work: NDArray[np.float64]


def new_scratch(m: int) -> Scratch:
    """A :class:`Scratch` for geometries of m nodes."""
    return Scratch(np.empty((_WORK_ROWS, m)))


@numba.njit(cache=True, nogil=True, fastmath=True, error_model="numpy")
def _half_log_into(
    r2: NDArray[np.float64], work: NDArray[np.float64], out: NDArray[np.float64], count: int
) -> None:  # pragma: no cover - compiled; tested against np.log
    """out[k] = ln(r2[k]) / 2 for positive finite r2, k < count, in place; returns None.

    Branch-free so that the loops vectorise (numba has no vector ``log`` without Intel's
    SVML): r2 = 2^e m with m in [1, 2) read from the bits, m halved above sqrt(2), and
    ln m = 2 atanh(f), f = (m - 1)/(m + 1), |f| <= 0.172, by its series to f^21 (error below
    1e-17). Within 2 ulp of libm's; r2 = 0 gives a finite value, which the callers multiply
    by zero.
    """
    bits = r2.view(np.int64)
    mbits = work.view(np.int64)
    ebits = out.view(np.int64)
    for k in range(count):
        b = bits[k]
        mbits[k] = (b & 0x000FFFFFFFFFFFFF) | 0x3FF0000000000000
        # the exponent as a double without an int-to-float conversion (AVX2 has none for
        # int64): the bits of 2^52 + e_biased, less 2^52 + 1023
        ebits[k] = 0x4330000000000000 | (b >> 52)
    for k in range(count):
        mant = work[k]
        big = mant > _SQRT2
        mant = 0.5 * mant if big else mant
        e = out[k] - 4503599627371519.0  # 2^52 + 1023
        e = e + 1.0 if big else e
        f = (mant - 1.0) / (mant + 1.0)
        z = f * f
        p = 1.0 / 21.0
        p = p * z + 1.0 / 19.0
        p = p * z + 1.0 / 17.0
        p = p * z + 1.0 / 15.0
        p = p * z + 1.0 / 13.0
        p = p * z + 1.0 / 11.0
        p = p * z + 1.0 / 9.0
        p = p * z + 1.0 / 7.0
        p = p * z + 1.0 / 5.0
        p = p * z + 1.0 / 3.0
        p = p * z + 1.0
        out[k] = 0.5 * e * _LN2 + f * p


@numba.njit(cache=True, nogil=True, fastmath=True, error_model="numpy", inline="always")
def _triangle_row(
    work: NDArray[np.float64],
    j: int,
    hl: NDArray[np.float64],
    th: NDArray[np.float64],
    fl: NDArray[np.float64],
) -> None:  # pragma: no cover - compiled; tested through vortex_system
    """Triangle row j of the node pairs (j, k), k > j: hl[k] = ln |P_k - P_j|, th[k] = the
    direction of P_j - P_k (seen from P_k) and fl[k] = that of P_k - P_j (seen from P_j),
    indexed by k; hl[j] = fl[j] = 0 (the node itself). Returns None.

    Each node pair once (ln r is symmetric, the opposite direction differs by pi): half the
    logarithms and ``atan2`` calls of a panel-by-panel fill.
    """
    # every inner loop runs on views from j on: an index from 0 needs no negative-index
    # check, which keeps a loop inside a descending j from vectorising
    r2, tmp = work[_R2], work[_TMP]
    qx, qz = work[_PX, j + 1 :], work[_PZ, j + 1 :]
    hls, ths, fls = hl[j + 1 :], th[j + 1 :], fl[j + 1 :]
    x0, z0 = work[_PX, j], work[_PZ, j]
    count = qx.shape[0]
    for k in range(count):
        dx = x0 - qx[k]
        dz = z0 - qz[k]
        r2[k] = dx * dx + dz * dz
        a = atan2_kernel(dz, dx)
        ths[k] = a
        fls[k] = a - math.pi if a > 0.0 else a + math.pi  # the opposite
    _half_log_into(r2, tmp, hls, count)
    hl[j] = 0.0
    fl[j] = 0.0


@numba.njit(cache=True, nogil=True, fastmath=True, error_model="numpy", inline="always")
def _panel_parts(
    x1: float, y: float, length: float, inv_l: float, lr1: float, lr2: float, dth: float
) -> tuple[float, float]:  # pragma: no cover - compiled; tested through vortex_system
    """(minus the gamma_j part, the gamma_j+1 part) of panel j (length L, P_j -> P_j+1) at a
    node at (x1, y) in the panel's frame, given ln r to both ends and the subtended angle."""
    x2 = x1 - length
    dth = dth - _TWO_PI if dth > math.pi else dth
    dth = dth + _TWO_PI if dth < -math.pi else dth
    yy = y * y
    r1s = x1 * x1 + yy
    r2s = x2 * x2 + yy
    i0 = x1 * lr1 - x2 * lr2 - length + y * dth
    i1 = x1 * i0 - 0.5 * (r1s * lr1 - r2s * lr2) + 0.25 * (r1s - r2s)
    return (i0 - i1 * inv_l) * _INV_2PI, -i1 * inv_l * _INV_2PI


@numba.njit(cache=True, nogil=True, fastmath=True, error_model="numpy", inline="always")
def _node_panels(
    work: NDArray[np.float64], j: int, hl: NDArray[np.float64], th: NDArray[np.float64]
) -> None:  # pragma: no cover - compiled; tested through vortex_system
    """Node j seen by the panels p > j (from triangle row j): minus their gamma_p parts into
    ``work[_XA, p]``, their gamma_p+1 parts into ``work[_BA, p]``; returns None."""
    s = j + 1  # views from panel j + 1 on
    px, pz = work[_PX, s:], work[_PZ, s:]
    lens, txs, tzs, invs = work[_LEN, s:], work[_TX, s:], work[_TZ, s:], work[_INVL, s:]
    xa, ba = work[_XA, s:], work[_BA, s:]
    hl1, hl2, th1, th2 = hl[s:], hl[s + 1 :], th[s:], th[s + 1 :]
    qx, qz = work[_PX, j], work[_PZ, j]
    for p in range(hl2.shape[0]):
        dx = qx - px[p]
        dz = qz - pz[p]
        tx, tz = txs[p], tzs[p]
        x1 = dx * tx + dz * tz
        y = -dx * tz + dz * tx
        xa[p], ba[p] = _panel_parts(x1, y, lens[p], invs[p], hl1[p], hl2[p], th2[p] - th1[p])


@numba.njit(cache=True, nogil=True, fastmath=True, error_model="numpy", inline="always")
def _panel_nodes(
    work: NDArray[np.float64],
    j: int,
    hla: NDArray[np.float64],
    fla: NDArray[np.float64],
    hlb: NDArray[np.float64],
    flb: NDArray[np.float64],
    row: NDArray[np.float64],
) -> None:  # pragma: no cover - compiled; tested through vortex_system
    """Panel j seen by the nodes i >= j (from triangle rows j and j + 1: ``hla``, ``fla`` and
    ``hlb``, ``flb``, filled at i >= j): its gamma_j+1 part less ``work[_XPREV, i]`` (minus
    panel j + 1's gamma_j+1 part) into ``row[i]`` (row j + 1 of the transposed matrix), and
    minus its gamma_j part into ``work[_XPREV, i]``; returns None."""
    px, pz, xprev = work[_PX, j:], work[_PZ, j:], work[_XPREV, j:]  # views from node j on
    hl1, fl1, hl2, fl2, out = hla[j:], fla[j:], hlb[j:], flb[j:], row[j:]
    ax, az = work[_PX, j], work[_PZ, j]
    length, inv_l = work[_LEN, j], work[_INVL, j]
    tx, tz = work[_TX, j], work[_TZ, j]
    for i in range(px.shape[0]):
        dx = px[i] - ax
        dz = pz[i] - az
        x1 = dx * tx + dz * tz
        y = -dx * tz + dz * tx
        # the angle the panel subtends: the difference of the directions to its two ends
        xj, bj = _panel_parts(x1, y, length, inv_l, hl1[i], hl2[i], fl2[i] - fl1[i])
        out[i] = bj - xprev[i]
        xprev[i] = xj


@numba.njit(cache=True, nogil=True, fastmath=True, error_model="numpy", inline="always")
def _te_tangents(nodes: NDArray[np.float64]) -> tuple[float, float, float, float]:
    """(s_x, s_z, l_0, l_n-1): the mean of the two trailing-edge tangents (aft) and the two
    trailing-edge panel lengths."""
    n = nodes.shape[0] - 1
    t0x, t0z = nodes[1, 0] - nodes[0, 0], nodes[1, 1] - nodes[0, 1]
    l0 = math.sqrt(t0x * t0x + t0z * t0z)
    tnx, tnz = nodes[n, 0] - nodes[n - 1, 0], nodes[n, 1] - nodes[n - 1, 1]
    ln_ = math.sqrt(tnx * tnx + tnz * tnz)
    return 0.5 * (tnx / ln_ - t0x / l0), 0.5 * (tnz / ln_ - t0z / l0), l0, ln_


@numba.njit(cache=True, nogil=True, fastmath=True, error_model="numpy", inline="always")
def _base_panel(
    nodes: NDArray[np.float64],
    sx: float,
    sz: float,
    lr0: NDArray[np.float64],
    lrn: NDArray[np.float64],
    out: NDArray[np.float64],
) -> None:  # pragma: no cover - compiled; tested through vortex_system
    """A blunt trailing edge's base panel P_n -> P_0 (uniform source and vortex set by
    q = (gamma_0 - gamma_n)/2) into columns 0 and n of ``out``; returns None.

    ``lr0``, ``lrn``: ln |P_i - P_0| and ln |P_i - P_n| for every node i.
    """
    n = nodes.shape[0] - 1
    gx, gz = nodes[0, 0] - nodes[n, 0], nodes[0, 1] - nodes[n, 1]
    gap = math.sqrt(gx * gx + gz * gz)
    tbx, tbz = gx / gap, gz / gap
    c_src = sx * (-tbz) + sz * tbx
    c_vor = -(sx * tbx + sz * tbz)
    for i in range(n + 1):
        dx = nodes[i, 0] - nodes[n, 0]
        dz = nodes[i, 1] - nodes[n, 1]
        x1 = dx * tbx + dz * tbz
        y = -dx * tbz + dz * tbx
        x2 = x1 - gap
        lr1 = lrn[i]
        lr2 = lr0[i]
        dth = atan2_kernel(y * gap, x1 * x2 + y * y)
        i0 = x1 * lr1 - x2 * lr2 - gap + y * dth
        src = x1 * atan2_kernel(x1, -y) - x2 * atan2_kernel(x2, -y) + y * (lr1 - lr2)
        base = (c_src * src - c_vor * i0) * _INV_2PI
        out[0, i] += 0.5 * base
        out[n, i] -= 0.5 * base


@numba.njit(cache=True, nogil=True, fastmath=True, error_model="numpy", inline="always")
def _bisector_row(
    nodes: NDArray[np.float64],
    sx: float,
    sz: float,
    off: float,
    out: NDArray[np.float64],
    rhs: NDArray[np.float64],
) -> None:  # pragma: no cover - compiled; tested through vortex_system
    """A sharp trailing edge: equation n becomes zero velocity along the bisector at a point
    ``off`` inside the edge (column n of ``out``, the Kutta condition folded in, and
    ``rhs[:, n]``); returns None."""
    n = nodes.shape[0] - 1
    bl = math.sqrt(sx * sx + sz * sz)
    bisx, bisz = sx / bl, sz / bl
    perx, perz = -bisz, bisx
    cx = 0.5 * (nodes[0, 0] + nodes[n, 0]) - off * bisx
    cz = 0.5 * (nodes[0, 1] + nodes[n, 1]) - off * bisz
    for j in range(n + 1):
        out[j, n] = 0.0
    last = 0.0  # coefficient of gamma_n, folded into gamma_0 below
    for j in range(n):
        ax, az = nodes[j, 0], nodes[j, 1]
        bx, bz = nodes[j + 1, 0], nodes[j + 1, 1]
        length = math.sqrt((bx - ax) ** 2 + (bz - az) ** 2)
        tx, tz = (bx - ax) / length, (bz - az) / length
        dx, dz = cx - ax, cz - az
        x1 = dx * tx + dz * tz
        y = -dx * tz + dz * tx
        x2 = x1 - length
        dl = 0.5 * math.log(x1 * x1 + y * y) - 0.5 * math.log(x2 * x2 + y * y)
        dth = atan2_kernel(y * length, x1 * x2 + y * y)
        wt = tx * perx + tz * perz
        wn = -tz * perx + tx * perz
        d1x = x1 * dl - length + y * dth
        d1y = x1 * dth - y * dl
        ca = -((dl - d1x / length) * wt + (dth - d1y / length) * wn) * _INV_2PI
        cb = -((d1x / length) * wt + (d1y / length) * wn) * _INV_2PI
        out[j, n] += ca
        if j + 1 < n:
            out[j + 1, n] += cb
        else:
            last += cb
    out[0, n] -= last
    rhs[0, n] = -bisx
    rhs[1, n] = -bisz


@numba.njit(cache=True, nogil=True, fastmath=True, error_model="numpy")
def _system_t_into(
    nodes: NDArray[np.float64], out: NDArray[np.float64], rhs: NDArray[np.float64], scratch: Scratch
) -> None:  # pragma: no cover - compiled; tested against vortex_system
    """Write the *transpose* of vortex_system(nodes)[0] into ``out`` (n + 1, n + 1), in place.

    ``rhs`` (2, n + 1) receives the right-hand sides; ``scratch`` is the work space
    (:class:`Scratch`, m = n + 1). Row j of ``out`` is column j of the matrix (Fortran order).
    The node pairs' triangle rows are made one at a time, j = n - 1 down to 0, and used at
    once, while they are in the L1 cache: panel j's influence on the nodes i >= j from rows j
    and j + 1 (:func:`_panel_nodes`, row j + 1 of ``out`` from i = j on, contiguous), node j's
    from the panels p > j from row j (:func:`_node_panels`, column j of ``out`` below its
    diagonal). No table of all pairs is stored. Returns None.
    """
    work = scratch.work
    m = nodes.shape[0]
    n = m - 1
    px, pz, xprev, xa, ba, lrn = (
        work[_PX],
        work[_PZ],
        work[_XPREV],
        work[_XA],
        work[_BA],
        work[_LRN],
    )
    for i in range(m):
        px[i] = nodes[i, 0]
        pz[i] = nodes[i, 1]
        xprev[i] = 0.0
    for p in range(n):
        ax, az = px[p], pz[p]
        bx, bz = px[p + 1], pz[p + 1]
        length = math.sqrt((bx - ax) ** 2 + (bz - az) ** 2)
        work[_LEN, p] = length
        work[_TX, p] = (bx - ax) / length
        work[_TZ, p] = (bz - az) / length
        work[_INVL, p] = 1.0 / length
    xa[n] = 0.0  # no panel n: node j's last entry, gamma_n's, is panel n - 1's part alone
    lrn[n] = 0.0
    b = n % 2  # the slot of triangle row n (no pairs: only its node's zeros)
    work[_HL + b, n] = 0.0
    work[_FL + b, n] = 0.0
    for j in range(n - 1, -1, -1):
        a = j % 2
        b = 1 - a
        hla, tha, fla = work[_HL + a], work[_TH + a], work[_FL + a]
        hlb, flb = work[_HL + b], work[_FL + b]
        _triangle_row(work, j, hla, tha, fla)
        lrn[j] = hla[n]
        _node_panels(work, j, hla, tha)
        col, bas, xas = out[j + 2 :, j], ba[j + 1 :], xa[j + 2 :]
        for p in range(col.shape[0]):  # out[j + 2 + p, j]
            col[p] = bas[p] - xas[p]
        xprev[j] = xa[j + 1]  # minus panel j + 1's gamma_j+1 part at node j
        hlb[j] = hla[j + 1]  # row j + 1 at node j: the pair (j, j + 1) seen from P_j+1
        flb[j] = tha[j + 1]
        _panel_nodes(work, j, hla, fla, hlb, flb, out[j + 1])
    for i in range(m):
        out[0, i] = 0.0 - xprev[i]
    sx, sz, l0, ln_ = _te_tangents(nodes)
    gx, gz = nodes[0, 0] - nodes[n, 0], nodes[0, 1] - nodes[n, 1]
    sharp = math.sqrt(gx * gx + gz * gz) < SHARP_GAP
    if not sharp:
        _base_panel(nodes, sx, sz, work[_HL], lrn, out)  # slot 0 holds triangle row 0
    for i in range(m):
        out[0, i] -= out[n, i]  # Kutta: gamma_n = -gamma_0
        out[n, i] = -1.0  # Psi_0
        rhs[0, i] = -nodes[i, 1]
        rhs[1, i] = nodes[i, 0]
    if sharp:
        _bisector_row(nodes, sx, sz, BISECTOR_OFFSET * min(l0, ln_), out, rhs)


@numba.njit(cache=True, nogil=True)
def _solve_range(
    nodes: NDArray[np.float64], lo: int, hi: int, out: NDArray[np.float64]
) -> None:  # pragma: no cover - compiled; tested against the NumPy reference
    """gamma_0 .. gamma_n-1 of geometries lo..hi-1 into out[lo:hi, :n], in place; returns None.

    Psi_0 is eliminated before the factorisation (:func:`_eliminate_psi0`), which leaves n
    equations in n unknowns (an LU of n, not n + 1), factorised in place as the leading
    n x n block of the work matrix (leading dimension n + 1). out[:, n] is left for the
    caller (gamma_n = -gamma_0).
    """
    m = nodes.shape[1]
    n = m - 1
    at = np.empty((m, m))
    rhs = np.empty((2, m))
    scratch = Scratch(np.empty((_WORK_ROWS, m)))
    ipiv = np.empty(n, dtype=np.int32)
    for b in range(lo, hi):
        _system_t_into(nodes[b], at, rhs, scratch)
        _eliminate_psi0(at, rhs)
        if HAVE_DGESV:
            dgesv(KIND_DOUBLE, n, 2, at.ctypes, m, ipiv.ctypes, rhs.ctypes, m)
            for i in range(n):
                out[b, i, 0] = rhs[0, i]
                out[b, i, 1] = rhs[1, i]
        else:
            out[b, :n] = np.linalg.solve(at[:n, :n].T, rhs[:, :n].T.copy())
        out[b, n, 0] = np.nan
        out[b, n, 1] = np.nan


@numba.njit(cache=True, nogil=True)
def _eliminate_psi0(at: NDArray[np.float64], rhs: NDArray[np.float64]) -> None:  # pragma: no cover
    """Eliminate Psi_0 from the transposed system ``at`` (n + 1, n + 1) and ``rhs`` in place.

    Node 0's equation is subtracted from the other stream-function equations (not from a
    sharp edge's bisector row, which has no Psi_0). The n equations left are stored as rows
    (node n, node 1, ..., node n - 1) of the leading n x n block, node n's in the place of node
    0's: so ordered, equation k's largest coefficient is nearly always gamma_k's (node n's is
    gamma_0's, by the Kutta condition), and the partial pivoting of the LU swaps ~12 rows
    instead of ~159 (each swap is a strided pass over the Fortran-ordered matrix).
    Returns None.
    """
    n = at.shape[0] - 1
    stream_row_n = at[n, n] != 0.0  # a bisector row (sharp edge) has no Psi_0
    for j in range(n):
        c0 = at[j, 0]
        for i in range(1, n):
            at[j, i] -= c0
        at[j, 0] = at[j, n] - c0 if stream_row_n else at[j, n]
    for k in range(2):
        r0 = rhs[k, 0]
        for i in range(1, n):
            rhs[k, i] -= r0
        rhs[k, 0] = rhs[k, n] - r0 if stream_row_n else rhs[k, n]


@numba.njit(parallel=True, cache=True, nogil=True)
def _solve_kernel(
    nodes: NDArray[np.float64], chunks: int
) -> NDArray[np.float64]:  # pragma: no cover
    nb = nodes.shape[0]
    out = np.empty((nb, nodes.shape[1], 2))
    for c in numba.prange(chunks):
        _solve_range(nodes, c * nb // chunks, (c + 1) * nb // chunks, out)
    return out


@numba.njit(parallel=True, cache=True)
def system_kernel(
    nodes: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:  # pragma: no cover
    nb, m = nodes.shape[0], nodes.shape[1]
    mat = np.empty((nb, m, m))
    rhs = np.empty((nb, m, 2))
    for b in numba.prange(nb):
        at = np.empty((m, m))
        r = np.empty((2, m))
        _system_t_into(nodes[b], at, r, Scratch(np.empty((_WORK_ROWS, m))))
        mat[b] = at.T
        rhs[b] = r.T
    return mat, rhs


@numba.njit(cache=True, nogil=True, fastmath=True, error_model="numpy")
def loads_into(
    nodes: NDArray[np.float64],
    gamma: NDArray[np.float64],
    alpha: NDArray[np.float64],
    mach: float,
    out: NDArray[np.float64],
    cp: NDArray[np.float64],
) -> None:  # pragma: no cover - compiled; tested against vortex_loads' NumPy path
    """cl, cl_pressure, cm of rows b into out[b, :3] and Cp into cp[b], in place; returns None.

    The twin of the NumPy path of :func:`morphq.aero.vortex.vortex_loads`, on nodes (B, m, 2)
    whose sharp edges are already closed, gamma (B, m) and incidences alpha (B,) in radians.
    """
    nb, m = gamma.shape
    n = m - 1
    beta = math.sqrt(1.0 - mach * mach)
    bfac = 0.5 * mach * mach / (1.0 + beta)
    for b in range(nb):
        x = nodes[b]
        g = gamma[b]
        c = cp[b]
        sx, sz = _te_tangents(x)[:2]
        gx, gz = x[0, 0] - x[n, 0], x[0, 1] - x[n, 1]
        gap = math.sqrt(gx * gx + gz * gz)
        c_vor = 0.0 if gap < SHARP_GAP else -(sx * gx + sz * gz) / gap
        circulation = gap * c_vor * 0.5 * (g[0] - g[n])
        for j in range(n):
            dx, dz = x[j + 1, 0] - x[j, 0], x[j + 1, 1] - x[j, 1]
            circulation += math.sqrt(dx * dx + dz * dz) * 0.5 * (g[j] + g[j + 1])
        for i in range(m):
            v = 1.0 - g[i] * g[i]
            c[i] = v / (beta + bfac * v) if mach > 0 else v
        fx = 0.0
        fz = 0.0
        moment_ccw = 0.0
        for j in range(m):  # the closed contour, the base panel P_n -> P_0 last
            k = j + 1 if j < n else 0
            dx, dz = x[k, 0] - x[j, 0], x[k, 1] - x[j, 1]
            cpa, cpb = c[j], c[k]
            avg = 0.5 * (cpa + cpb)
            fx += avg * dz
            fz -= avg * dx
            cross = (x[j, 0] - 0.25) * dx + x[j, 1] * dz
            moment_ccw -= cross * avg + (dx * dx + dz * dz) * (cpa / 6.0 + cpb / 3.0)
        cl_p = fz * math.cos(alpha[b]) - fx * math.sin(alpha[b])
        out[b, 0] = cl_p if mach > 0 else -2.0 * circulation
        out[b, 1] = cl_p
        out[b, 2] = -moment_ccw
