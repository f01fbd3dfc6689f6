"""The compiled kernels of the doublet panel method (:mod:`morphq.aero.panels` is the front).

A branch-free ``atan2`` (:func:`atan2_kernel`, so that the panel loops vectorise), the transposed
influence matrix of one geometry (:func:`_influence_t_into`), and the solves of ranges of
geometries by LAPACK's ``dgesv`` or, as its twin and fallback, numba's ``np.linalg.solve``.
Each is tested against the NumPy reference in :mod:`morphq.aero.panels`.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from morphq.aero.batch import HAVE_DGESV, KIND_DOUBLE

if HAVE_DGESV:
    from morphq.aero.batch import dgesv

_INV_2PI = 1.0 / (2.0 * math.pi)


# Cephes' atan (Moshier, Cephes Mathematical Library, atan.c): a rational approximation
# x + x z P(z)/Q(z), z = x^2, on |x| <= 0.66 after reduction, accurate to a few 1e-16
_ATAN_P = (
    -8.750608600031904122785e-1,
    -1.615753718733365076637e1,
    -7.500855792314704667340e1,
    -1.228866684490136173410e2,
    -6.485021904942025371773e1,
)
_ATAN_Q = (
    2.485846490142306297962e1,
    1.650270098316988542046e2,
    4.328810604912902668951e2,
    4.853903996359136964868e2,
    1.945506571482613964425e2,
)
_MOREBITS = 6.123233995736765886130e-17


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def atan2_kernel(y: float, x: float) -> float:  # pragma: no cover - compiled; tested against NumPy
    """atan2 without branches (so the panel loop vectorises), within 5e-16 of libm's.

    Reduction: a = min(|x|, |y|) / max(|x|, |y|) in [0, 1]; above 0.66 use
    atan(a) = pi/4 + atan((a - 1)/(a + 1)); then the octant and quadrant by reflection.
    (y = -0 with x < 0 gives +pi, not -pi: that case is a point on its own panel, whose
    self-influence is set apart.)
    """
    ax = abs(x)
    ay = abs(y)
    mx = max(ax, ay)
    mn = min(ax, ay)
    big = mn > 0.66 * mx
    num = mn - mx if big else mn
    den = mn + mx if big else mx
    t = num / den if den > 0 else 0.0
    z = t * t
    p0, p1, p2, p3, p4 = _ATAN_P
    q0, q1, q2, q3, q4 = _ATAN_Q
    p = (((p0 * z + p1) * z + p2) * z + p3) * z + p4
    q = ((((z + q0) * z + q1) * z + q2) * z + q3) * z + q4
    r = t + t * (z * p / q)
    r = 0.7853981633974483 + (r + 0.5 * _MOREBITS) if big else r
    r = 1.5707963267948966 - r + _MOREBITS if ay > ax else r
    r = 3.141592653589793 - r + 2.0 * _MOREBITS if x < 0 else r
    return -r if y < 0 else r


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def _angle(
    px: float, pz: float, ax: float, az: float, bx: float, bz: float
) -> float:  # pragma: no cover
    dax, daz = ax - px, az - pz
    dbx, dbz = bx - px, bz - pz
    return atan2_kernel(dax * dbz - daz * dbx, dax * dbx + daz * dbz)


@numba.njit(cache=True, nogil=True, fastmath=True, error_model="numpy")
def _influence_t_into(
    nodes: NDArray[np.float64],
    cx: NDArray[np.float64],
    cz: NDArray[np.float64],
    out: NDArray[np.float64],
) -> None:  # pragma: no cover - compiled; tested against influence_matrix
    """Write the *transpose* of influence_matrix(nodes) into ``out`` (n, n), in place.

    Row j of ``out`` is panel j's influence on every collocation point, so the inner loop runs
    over contiguous memory and vectorises; ``out`` in C order is the matrix in the Fortran
    order LAPACK wants. ``cx``, ``cz`` (n,) receive the collocation points. Returns None.
    """
    n = nodes.shape[0] - 1
    for i in range(n):
        cx[i] = 0.5 * (nodes[i, 0] + nodes[i + 1, 0])
        cz[i] = 0.5 * (nodes[i, 1] + nodes[i + 1, 1])
    for j in range(n):
        x1, z1 = nodes[j, 0], nodes[j, 1]
        x2, z2 = nodes[j + 1, 0], nodes[j + 1, 1]
        for i in range(n):
            ax, az = x1 - cx[i], z1 - cz[i]
            bx, bz = x2 - cx[i], z2 - cz[i]
            out[j, i] = -atan2_kernel(ax * bz - az * bx, ax * bx + az * bz) * _INV_2PI
        out[j, j] = 0.5
    wx = 0.5 * (nodes[0, 0] + nodes[n, 0])
    wz = 0.5 * (nodes[0, 1] + nodes[n, 1])
    for i in range(n):
        # half-base segments w -> node 0 (panel 0) and node n -> w (panel n - 1), and the wake
        low = _angle(cx[i], cz[i], wx, wz, nodes[0, 0], nodes[0, 1])
        up = _angle(cx[i], cz[i], nodes[n, 0], nodes[n, 1], wx, wz)
        aw = -atan2_kernel(cz[i] - wz, wx - cx[i]) * _INV_2PI
        out[0, i] -= low * _INV_2PI + aw
        out[n - 1, i] += aw - up * _INV_2PI


@numba.njit(parallel=True, cache=True)
def influence_kernel(nodes: NDArray[np.float64]) -> NDArray[np.float64]:  # pragma: no cover
    nb = nodes.shape[0]
    n = nodes.shape[1] - 1
    out = np.empty((nb, n, n))
    for b in numba.prange(nb):
        at = np.empty((n, n))
        _influence_t_into(nodes[b], np.empty(n), np.empty(n), at)
        out[b] = at.T
    return out


@numba.njit(cache=True, nogil=True)
def _solve_range_dgesv(
    nodes: NDArray[np.float64], lo: int, hi: int, out: NDArray[np.float64]
) -> None:  # pragma: no cover - compiled; tested against the NumPy reference
    """Solve geometries lo..hi-1 into ``out[lo:hi]`` (B, n, 2), in place; returns None.

    One work matrix for the whole range, reused: no allocation per geometry.
    """
    n = nodes.shape[1] - 1
    at = np.empty((n, n))
    rhs = np.empty((2, n))
    cx = np.empty(n)
    cz = np.empty(n)
    ipiv = np.empty(n, dtype=np.int32)
    for b in range(lo, hi):
        _influence_t_into(nodes[b], cx, cz, at)
        for i in range(n):
            rhs[0, i] = -cx[i]
            rhs[1, i] = -cz[i]
        # at (C order) is A in Fortran order, and rhs (C order) is B (n x 2) likewise
        dgesv(KIND_DOUBLE, n, 2, at.ctypes, n, ipiv.ctypes, rhs.ctypes, n)
        for i in range(n):
            out[b, i, 0] = rhs[0, i]
            out[b, i, 1] = rhs[1, i]


@numba.njit(cache=True, nogil=True)
def _solve_range_np(
    nodes: NDArray[np.float64], lo: int, hi: int, out: NDArray[np.float64]
) -> None:  # pragma: no cover - compiled; tested against _solve_range_dgesv
    """The same through numba's np.linalg.solve (it copies; the fallback and the twin)."""
    n = nodes.shape[1] - 1
    at = np.empty((n, n))
    cx = np.empty(n)
    cz = np.empty(n)
    rhs = np.empty((n, 2))
    for b in range(lo, hi):
        _influence_t_into(nodes[b], cx, cz, at)
        rhs[:, 0] = -cx
        rhs[:, 1] = -cz
        out[b] = np.linalg.solve(at.T, rhs)


if not HAVE_DGESV:  # pragma: no cover - a numba without the binding
    _solve_range_dgesv = _solve_range_np


@numba.njit(parallel=True, cache=True, nogil=True)
def _solve_chunks(
    nodes: NDArray[np.float64], chunks: int, lapack: bool
) -> NDArray[np.float64]:  # pragma: no cover
    """Unit-free-stream strengths (B, n, 2), chunks of geometries in parallel.

    ``lapack``: through :func:`_solve_range_dgesv`, else :func:`_solve_range_np`.
    """
    nb = nodes.shape[0]
    out = np.empty((nb, nodes.shape[1] - 1, 2))
    for c in numba.prange(chunks):
        lo, hi = c * nb // chunks, (c + 1) * nb // chunks
        if lapack:
            _solve_range_dgesv(nodes, lo, hi, out)
        else:
            _solve_range_np(nodes, lo, hi, out)
    return out


def _solve_kernel_dgesv(nodes: NDArray[np.float64], chunks: int) -> NDArray[np.float64]:
    """Unit-free-stream strengths (B, n, 2), chunks of geometries in parallel (LAPACK)."""
    return np.asarray(_solve_chunks(nodes, chunks, True))


def _solve_kernel_np(nodes: NDArray[np.float64], chunks: int) -> NDArray[np.float64]:
    """As :func:`_solve_kernel_dgesv`, through np.linalg.solve."""
    return np.asarray(_solve_chunks(nodes, chunks, False))


_solve_kernel = _solve_kernel_dgesv if HAVE_DGESV else _solve_kernel_np
_solve_range = _solve_range_dgesv if HAVE_DGESV else _solve_range_np


@numba.njit(cache=True, nogil=True)
def _block_sum(a: NDArray[np.float64], n: int) -> float:  # pragma: no cover
    """NumPy's pairwise summation of a[:n] for n <= 128: eight interleaved partial
    sums (below 8 elements one), combined as a tree, then the rest in order."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[i]
        return res
    r0, r1, r2, r3, r4, r5, r6, r7 = a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7]
    i = 8
    while i < n - n % 8:
        r0 += a[i]
        r1 += a[i + 1]
        r2 += a[i + 2]
        r3 += a[i + 3]
        r4 += a[i + 4]
        r5 += a[i + 5]
        r6 += a[i + 6]
        r7 += a[i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[i]
        i += 1
    return res


@numba.njit(cache=True, nogil=True)
def _pairwise_sum(a: NDArray[np.float64], n: int) -> float:  # pragma: no cover
    """a[0] + ... + a[n - 1] in the order of NumPy's pairwise summation (its ``sum``
    along a contiguous axis): halves (the first rounded down to a multiple of 8) until a block
    holds at most 128, :func:`_block_sum` on each. NumPy's recursion as a recursion on the
    array's tail (no offset argument, so that numba compiles it for one signature only): 0.4 s
    of compile against 1.0-1.5 s for an explicit stack (docs/startup.md); 6 deep at 4000."""
    if n <= 128:
        return _block_sum(a, n)
    half = n // 2
    half -= half % 8
    return _pairwise_sum(a, half) + _pairwise_sum(a[half:], n - half)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def loads_into(
    nodes: NDArray[np.float64],
    mu: NDArray[np.float64],
    cos_a: NDArray[np.float64],
    sin_a: NDArray[np.float64],
    out: NDArray[np.float64],
    cp: NDArray[np.float64],
) -> None:  # pragma: no cover - compiled; tested to the bit against surface_loads
    """cl, cl_pressure, cm of rows b into out[b, :3] and Cp into cp[b], in place; returns None.

    The twin of :func:`morphq.aero.panels.surface_loads` on nodes (B, n + 1, 2), strengths
    mu (B, n) and the cosines and sines of the incidences (B,), operation for operation in
    the same order (no ``fastmath``; NumPy's pairwise sums), so that the numbers are the
    same to the bit: the paper configuration's loads.
    """
    nb, n = mu.shape
    s = np.empty(n)
    h = np.empty(n - 1)
    fx = np.empty(n + 2)
    fz = np.empty(n + 2)
    mom = np.empty(n + 2)
    for b in range(nb):
        x = nodes[b]
        f = mu[b]
        c = cp[b]
        acc = 0.0
        for j in range(n):  # arc length at the collocation points
            length = math.hypot(x[j + 1, 0] - x[j, 0], x[j + 1, 1] - x[j, 1])
            acc += length
            s[j] = acc - 0.5 * length
        for j in range(n - 1):
            h[j] = s[j + 1] - s[j]
        for j in range(1, n - 1):
            h1, h2 = h[j - 1], h[j]
            d = (
                -h2 / (h1 * (h1 + h2)) * f[j - 1]
                + (h2 - h1) / (h1 * h2) * f[j]
                + h1 / (h2 * (h1 + h2)) * f[j + 1]
            )
            c[j] = 1.0 - d * d
        ha, hb = h[0], h[1]
        d = (
            -(2 * ha + hb) / (ha * (ha + hb)) * f[0]
            + (ha + hb) / (ha * hb) * f[1]
            - ha / (hb * (ha + hb)) * f[2]
        )
        c[0] = 1.0 - d * d
        ha, hb = h[n - 2], h[n - 3]
        d = (
            (2 * ha + hb) / (ha * (ha + hb)) * f[n - 1]
            - (ha + hb) / (ha * hb) * f[n - 2]
            + ha / (hb * (ha + hb)) * f[n - 3]
        )
        c[n - 1] = 1.0 - d * d
        # contour w -> node 0 ... node n -> w, Cp extended onto the half-base segments
        wx = 0.5 * (x[0, 0] + x[n, 0])
        wz = 0.5 * (x[0, 1] + x[n, 1])
        ax, az = wx, wz  # segment j runs from contour point j (a) to j + 1 (b)
        for j in range(n + 2):
            bx, bz = (x[j, 0], x[j, 1]) if j <= n else (wx, wz)
            p = c[max(j - 1, 0)] if j <= n else c[n - 1]
            px = p * (bz - az)
            pz = -p * (bx - ax)
            fx[j] = px
            fz[j] = pz
            mom[j] = (0.5 * (ax + bx) - 0.25) * pz - 0.5 * (az + bz) * px
            ax, az = bx, bz
        sx = _pairwise_sum(fx, n + 2)
        sz = _pairwise_sum(fz, n + 2)
        out[b, 0] = -2.0 * (f[n - 1] - f[0])
        out[b, 1] = sz * cos_a[b] - sx * sin_a[b]
        out[b, 2] = -_pairwise_sum(mom, n + 2)
