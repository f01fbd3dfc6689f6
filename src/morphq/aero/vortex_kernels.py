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
# atanh(f) = f + f z P(z), z = f^2 <= 0.0296 (|f| <= (sqrt 2 - 1)/(sqrt 2 + 1) = 0.1716): a
# least-squares fit at Chebyshev nodes in 40-digit arithmetic, relative error below 5e-18
_ATANH_P = (
    0.3333333333333335,
    0.19999999999947776,
    0.14285714313866574,
    0.11111105426222011,
    0.09091454710332601,
    0.07665527400213447,
    0.07312303868710124,
)


class Scratch(NamedTuple):
    """The work space of :func:`_system_t_into` for m nodes, allocated once for a range of
    geometries: ``lr`` and ``ang`` (m, m), ln |P_i - P_k| and the direction of P_i - P_k
    (:func:`_tables_into`), and ``work`` (7, m): the nodes' x and z, panel j - 1's part
    (:func:`_panel_row`) and four rows of the tables' scratch."""

    lr: NDArray[np.float64]
    ang: NDArray[np.float64]
    work: NDArray[np.float64]


@numba.njit(cache=True, nogil=True, fastmath=True, error_model="numpy")
def _half_log_into(
    r2: NDArray[np.float64], work: NDArray[np.float64], out: NDArray[np.float64], count: int
) -> None:  # pragma: no cover - compiled; tested against np.log
    """out[k] = ln(r2[k]) / 2 for positive finite r2, k < count, in place; returns None.

    Branch-free so that the loops vectorise (numba has no vector ``log`` without Intel's
    SVML): r2 = 2^e m with m in [1, 2) read from the bits, m halved above sqrt(2), and
    ln m = 2 atanh(f), f = (m - 1)/(m + 1), |f| <= 0.172, atanh(f) = f + f z P(z), z = f^2,
    P the 7-term fit ``_ATANH_P`` (error below 5e-18, where the series needs 11 terms).
    Within 2 ulp of libm's; r2 = 0 gives a finite value, which the callers multiply by zero.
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
        c0, c1, c2, c3, c4, c5, c6 = _ATANH_P
        p = (((((c6 * z + c5) * z + c4) * z + c3) * z + c2) * z + c1) * z + c0
        out[k] = 0.5 * e * _LN2 + (f + f * (z * p))


@numba.njit(cache=True, nogil=True, fastmath=True, error_model="numpy", inline="always")
def _tables_into(
    scratch: Scratch,
) -> None:  # pragma: no cover - compiled; tested through vortex_system
    """lr[k, i] = ln |P_i - P_k| and ang[k, i] = the direction of P_i - P_k (row k: seen from P_k).

    The nodes' x and z are rows 0 and 1 of ``scratch.work``, rows 3 to 6 its scratch space;
    ``lr`` and ``ang`` are those of ``scratch``. Each node pair once (ln r is symmetric, the
    opposite direction differs by pi): half the logarithms and ``atan2`` calls of a
    panel-by-panel fill. Returns None.
    """
    lr, ang, work = scratch
    px, pz = work[0], work[1]
    m = px.shape[0]
    r2, tmp, theta, half = work[3], work[4], work[5], work[6]
    for i in range(m):  # one row at a time, contiguous and vectorised
        lr[i, i] = 0.0
        ang[i, i] = 0.0
        count = m - 1 - i
        for k in range(count):
            dx = px[i] - px[i + 1 + k]
            dz = pz[i] - pz[i + 1 + k]
            r2[k] = dx * dx + dz * dz
            theta[k] = atan2_kernel(dz, dx)  # ang[k', i], k' = i + 1 + k: direction of P_i - P_k'
        _half_log_into(r2, tmp, half, count)
        for k in range(count):  # row i: contiguous, vectorised
            lr[i, i + 1 + k] = half[k]
            a = theta[k]
            ang[i, i + 1 + k] = a - math.pi if a > 0.0 else a + math.pi  # the opposite
        for k in range(count):  # column i: strided
            lr[i + 1 + k, i] = half[k]
            ang[i + 1 + k, i] = theta[k]


@numba.njit(cache=True, nogil=True, fastmath=True, error_model="numpy", inline="always")
def _panel_row(
    scratch: Scratch, j: int, row: NDArray[np.float64]
) -> None:  # pragma: no cover - compiled; tested through vortex_system
    """Panel j's influence on every node: its gamma_j part plus ``prev`` (panel j - 1's
    gamma_j part) into ``row``, its gamma_j+1 part into ``prev``; returns None.

    ``px``, ``pz`` and ``prev`` are rows 0 to 2 of ``scratch.work``; ``lr``, ``ang`` the tables
    of :func:`_tables_into`.
    """
    lr, ang, work = scratch
    px, pz, prev = work[0], work[1], work[2]
    ax, az = px[j], pz[j]
    bx, bz = px[j + 1], pz[j + 1]
    length = math.sqrt((bx - ax) ** 2 + (bz - az) ** 2)
    tx, tz = (bx - ax) / length, (bz - az) / length
    inv_l = 1.0 / length
    lra = lr[j]
    lrb = lr[j + 1]
    anga = ang[j]
    angb = ang[j + 1]
    for i in range(px.shape[0]):
        dx = px[i] - ax
        dz = pz[i] - az
        x1 = dx * tx + dz * tz
        y = -dx * tz + dz * tx
        x2 = x1 - length
        lr1 = lra[i]
        lr2 = lrb[i]
        # the angle the panel subtends: the difference of the directions to its two ends
        dth = angb[i] - anga[i]
        dth = dth - _TWO_PI if dth > math.pi else dth
        dth = dth + _TWO_PI if dth < -math.pi else dth
        yy = y * y
        r1s = x1 * x1 + yy
        r2s = x2 * x2 + yy
        i0 = x1 * lr1 - x2 * lr2 - length + y * dth
        i1 = x1 * i0 - 0.5 * (r1s * lr1 - r2s * lr2) + 0.25 * (r1s - r2s)
        row[i] = prev[i] - (i0 - i1 * inv_l) * _INV_2PI
        prev[i] = -i1 * inv_l * _INV_2PI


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
    (:class:`Scratch`, m = n + 1). Row j of ``out`` is column j of the matrix (Fortran order),
    filled from panel j (its gamma_j part) and panel j - 1 (its gamma_j part), so that every
    inner loop writes one row and vectorises (:func:`_panel_row`). Returns None.
    """
    lr, work = scratch.lr, scratch.work
    m = nodes.shape[0]
    n = m - 1
    px, pz, prev = work[0], work[1], work[2]
    for i in range(m):
        px[i] = nodes[i, 0]
        pz[i] = nodes[i, 1]
        prev[i] = 0.0
    _tables_into(scratch)
    for j in range(n):
        _panel_row(scratch, j, out[j])
    for i in range(m):
        out[n, i] = prev[i]
    sx, sz, l0, ln_ = _te_tangents(nodes)
    gx, gz = nodes[0, 0] - nodes[n, 0], nodes[0, 1] - nodes[n, 1]
    sharp = math.sqrt(gx * gx + gz * gz) < SHARP_GAP
    if not sharp:
        _base_panel(nodes, sx, sz, lr[0], lr[n], out)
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
    scratch = Scratch(np.empty((m, m)), np.empty((m, m)), np.empty((7, m)))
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
        _system_t_into(
            nodes[b], at, r, Scratch(np.empty((m, m)), np.empty((m, m)), np.empty((7, m)))
        )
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
