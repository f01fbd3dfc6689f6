"""Linear-strength vortex panel method with the stream-function condition (XFOIL's inviscid method).

Drela (1989), Sec. 2 (the inviscid formulation of XFOIL); Katz & Plotkin (2001), Sec. 11.3
(linear-strength vortex method) with the element of Sec. 10.4.2, written here in terms of the
stream function. Every function is a function of arrays; :mod:`morphq.aero.model` is the shell.

Conventions (what a reader cannot guess)
----------------------------------------
* **Geometry.** Unit chord, nodes ``P_0 .. P_n`` of shape ``(n + 1, 2)`` clockwise from the lower
  trailing edge (node 0) round the leading edge to the upper trailing edge (node n), as in
  :mod:`morphq.aero.panels`. Panel j runs from P_j to P_j+1 with unit tangent t_j and normal
  n_j = (-t_z, t_x) (outward for clockwise order).
* **Unknowns.** The vortex-sheet strength gamma_i *at the nodes* (counter-clockwise circulation
  per unit length positive), linear along each panel. With zero velocity inside the body the
  outer tangential velocity along the node order is -gamma: Cp_i = 1 - gamma_i^2 (unit free
  stream) and the surface speed is |gamma_i|.
* **Stream-function condition.** The body is a streamline: at every node,
  psi_panels(P_i) + psi_inf(P_i) = Psi_0, with Psi_0 a further unknown and
  psi_inf = z cos(a) - x sin(a) for a unit free stream at incidence a to the chord line.
  A panel's stream function is psi = -1/(2 pi) int gamma(xi) ln r dxi, integrated exactly
  (module notes below).
* **Kutta condition.** gamma_0 + gamma_n = 0 (equal speeds leaving the two trailing-edge nodes),
  which eliminates gamma_n: the system has n + 1 unknowns (gamma_0 .. gamma_n-1, Psi_0) and
  n + 1 equations (the nodes).
* **Blunt trailing edge** (gap >= :data:`SHARP_GAP` chords). As in XFOIL (Drela 1989): a base
  panel from P_n to P_0 carries a uniform source sigma and a uniform vortex gamma_b, set by the
  mean trailing-edge velocity q s, q = (gamma_0 - gamma_n)/2 and s = (t_n-1 - t_0)/2 the mean of
  the two trailing-edge tangents (pointing aft): sigma = q s . n_b (the flow leaves through
  the base) and gamma_b = -q s . t_b (the tangential jump), which fold into column 0. The
  source's stream function is measured from the direction into the body, so its branch cut
  runs aft from the base into the wake and never crosses the surface.
* **Sharp or cusped trailing edge** (gap below :data:`SHARP_GAP`). P_0 and P_n are moved to
  their midpoint (:func:`close_sharp_edge`; a gap of a fraction of the last panel otherwise
  leaves a nearly singular system whose lift depends on which equation is dropped: 0.4 % for
  NACA 2312 at a gap of 5e-5), so their two equations are the same; as in XFOIL the
  equation of node n is replaced by a zero
  velocity along the trailing-edge bisector at a point inside the body, a tenth of the shorter
  trailing-edge panel ahead of the trailing edge. No base panel. Cusps need nothing else.
* **Lift.** From the circulation (Kutta-Joukowski): cl = -2 Gamma_ccw / (V c) with
  Gamma_ccw = sum_j l_j (gamma_j + gamma_j+1)/2 + l_b gamma_b (the sources give no lift).
  From the pressure: Cp linear along each panel (the base panel included, as XFOIL's CLCALC),
  force -sum int Cp n dl, lift normal to the free stream; cm is the nose-up moment about
  (0.25, 0) of the same linear Cp.
* **Many incidences, one factorisation.** The matrix does not depend on the incidence; the
  right-hand side is cos(a) (-z) + sin(a) (x) (bisector row: -(b_x cos a + b_z sin a)), so
  each geometry is solved for the two unit right-hand sides and
  gamma(a) = cos(a) gamma_x + sin(a) gamma_z.

Notes (the panel integrals)
---------------------------
In panel coordinates (x along t_j from P_j, y along n_j) of a field point, x1 = x, x2 = x - l,
r1 = |P - P_j|, r2 = |P - P_j+1|, dtheta = atan2(y l, x1 x2 + y^2) (the angle the panel
subtends):

* I0 = int_0^l ln r dxi = x1 ln r1 - x2 ln r2 - l + y dtheta,
* I1 = int_0^l xi ln r dxi = x1 I0 - (r1^2 ln r1 - r2^2 ln r2)/2 + (r1^2 - r2^2)/4,

so a linear vortex panel adds -(I0 - I1/l)/(2 pi) to the coefficient of gamma_j and
-(I1/l)/(2 pi) to that of gamma_j+1; their x and y derivatives (for the bisector row) are
dI0 = (ln r1 - ln r2, dtheta), dI1 = (x1 (ln r1 - ln r2) - l + y dtheta, x1 dtheta -
y (ln r1 - ln r2)). A uniform source panel gives sigma/(2 pi) int phi dxi with phi the angle
of P - S(xi) from -n_b: int = G(x1) - G(x2), G(u) = u atan2(u, -y) + y ln r.

Implementations (their agreement is tested): the NumPy reference :func:`vortex_system`
(broadcast over nodes and panels) with ``np.linalg.solve``, and the compiled
:func:`solve_vortex_unit_batch` (``kernel="numba"``), one numba loop parallel over chunks of
geometries that fills each transposed matrix (Fortran order; ln r from a branch-free,
vectorised log, :func:`_half_log_into`), eliminates Psi_0 and factorises the n x n rest with
LAPACK's ``dgesv``, as :mod:`morphq.aero.panels` does for the doublet method.

References
----------
Drela, "XFOIL: An Analysis and Design System for Low Reynolds Number Airfoils", in Mueller
(ed.), Low Reynolds Number Aerodynamics, Lecture Notes in Engineering 54, Springer, 1989.
Katz & Plotkin, *Low-Speed Aerodynamics*, 2nd ed., Cambridge University Press, 2001.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq.aero.panels import Kernel, _single_threaded_blas
from morphq.aero.panels_compiled import _HAVE_DGESV, _KIND_DOUBLE, PARALLEL_MIN, _atan2

if _HAVE_DGESV:
    from morphq.aero.panels_compiled import _dgesv

__all__ = [
    "SHARP_GAP",
    "VortexSolution",
    "close_sharp_edge",
    "solve_vortex",
    "solve_vortex_unit_batch",
    "trailing_edge_angle_deg",
    "vortex_loads",
    "vortex_system",
    "vortex_system_numba",
]

#: A trailing-edge gap below this many chords is treated as sharp (XFOIL's 1e-4).
SHARP_GAP = 1e-4
#: Distance of the bisector control point ahead of a sharp trailing edge, in shorter-panel lengths.
BISECTOR_OFFSET = 0.1

_INV_2PI = 1.0 / (2.0 * math.pi)
_TWO_PI = 2.0 * math.pi


def close_sharp_edge(nodes: ArrayLike) -> NDArray[np.float64]:
    """Nodes (..., n + 1, 2) with a trailing-edge gap below :data:`SHARP_GAP` closed at its midpoint.

    A new array; geometries with a larger gap are unchanged.
    """
    x = np.array(nodes, dtype=np.float64)
    gap = np.hypot(*np.moveaxis(x[..., 0, :] - x[..., -1, :], -1, 0))
    mid = 0.5 * (x[..., 0, :] + x[..., -1, :])
    sharp = (gap < SHARP_GAP)[..., None]
    x[..., 0, :] = np.where(sharp, mid, x[..., 0, :])
    x[..., -1, :] = np.where(sharp, mid, x[..., -1, :])
    return x


def _te_frame(x: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
    """Trailing-edge quantities of nodes (..., n + 1, 2): gap, sharpness, s, base panel, bisector."""
    t0 = x[..., 1, :] - x[..., 0, :]
    l0 = np.hypot(t0[..., 0], t0[..., 1])
    t0 = t0 / l0[..., None]
    tn = x[..., -1, :] - x[..., -2, :]
    ln_ = np.hypot(tn[..., 0], tn[..., 1])
    tn = tn / ln_[..., None]
    s = 0.5 * (tn - t0)  # mean of the two trailing-edge tangents, pointing aft
    base = x[..., 0, :] - x[..., -1, :]  # P_n -> P_0
    gap = np.hypot(base[..., 0], base[..., 1])
    sharp = gap < SHARP_GAP
    tb = base / np.where(sharp, 1.0, gap)[..., None]
    nb = np.stack([-tb[..., 1], tb[..., 0]], axis=-1)
    c_src = np.where(sharp, 0.0, (s * nb).sum(-1))
    c_vor = np.where(sharp, 0.0, -(s * tb).sum(-1))
    bis = s / np.hypot(s[..., 0], s[..., 1])[..., None]
    te = 0.5 * (x[..., 0, :] + x[..., -1, :])
    pbis = te - BISECTOR_OFFSET * np.minimum(l0, ln_)[..., None] * bis
    return {
        "gap": gap,
        "sharp": sharp,
        "c_src": c_src,
        "c_vor": c_vor,
        "bis": bis,
        "pbis": pbis,
    }


def _log_r(d: NDArray[np.float64]) -> NDArray[np.float64]:
    r2 = (d * d).sum(-1)
    with np.errstate(divide="ignore"):
        return np.where(r2 > 0, 0.5 * np.log(np.where(r2 > 0, r2, 1.0)), 0.0)


def _panel_integrals(
    p: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]
) -> tuple[NDArray[np.float64], ...]:
    """x1, y, l, ln r1, ln r2, dtheta of points p seen from panels a -> b (broadcast)."""
    ab = b - a
    length = np.hypot(ab[..., 0], ab[..., 1])
    tx, tz = ab[..., 0] / length, ab[..., 1] / length
    d = p - a
    x1 = d[..., 0] * tx + d[..., 1] * tz
    y = -d[..., 0] * tz + d[..., 1] * tx
    x2 = x1 - length
    lr1 = _log_r(p - a)
    lr2 = _log_r(p - b)
    dth = np.arctan2(y * length, x1 * x2 + y * y)
    return x1, y, length, lr1, lr2, dth, tx, tz


def vortex_system(nodes: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The linear system of the vortex method with the Kutta condition folded in (NumPy reference).

    Parameters
    ----------
    nodes : array_like, shape (..., n + 1, 2)
        Surface nodes, clockwise from the lower trailing edge (module docstring).

    Returns
    -------
    matrix : ndarray, shape (..., n + 1, n + 1)
        Row i is the stream-function equation of node i (the bisector condition in row n for a
        sharp trailing edge); columns are gamma_0 .. gamma_n-1 (gamma_n = -gamma_0 folded into
        column 0) and Psi_0 (column n, -1 in every stream-function row).
    rhs : ndarray, shape (..., n + 1, 2)
        The right-hand sides of the free streams (1, 0) and (0, 1).
    """
    x = close_sharp_edge(nodes)
    n = x.shape[-2] - 1
    p = x[..., :, None, :]  # field points (..., n + 1, 1, 2)
    x1, y, length, lr1, lr2, dth, _, _ = _panel_integrals(
        p, x[..., None, :-1, :], x[..., None, 1:, :]
    )
    i0 = x1 * lr1 - (x1 - length) * lr2 - length + y * dth
    i1 = x1 * i0 - 0.5 * ((x1 * x1 + y * y) * lr1 - ((x1 - length) ** 2 + y * y) * lr2)
    i1 = i1 + 0.25 * ((x1 * x1 + y * y) - ((x1 - length) ** 2 + y * y))
    full = np.zeros((*x.shape[:-2], n + 1, n + 1))
    full[..., :, :-1] += -(i0 - i1 / length) * _INV_2PI
    full[..., :, 1:] += -(i1 / length) * _INV_2PI
    te = _te_frame(x)
    # base panel P_n -> P_0: uniform source c_src q and vortex c_vor q, q = (g_0 - g_n)/2
    # (a dummy unit panel where the edge is sharp: its coefficients are zero there)
    end = np.where(te["sharp"][..., None], x[..., -1, :] + [0.0, -1.0], x[..., 0, :])
    bx1, by, bl, blr1, blr2, bdth, _, _ = _panel_integrals(
        x, x[..., None, -1, :], end[..., None, :]
    )
    b_i0 = bx1 * blr1 - (bx1 - bl) * blr2 - bl + by * bdth
    bx2 = bx1 - bl
    b_src = bx1 * np.arctan2(bx1, -by) - bx2 * np.arctan2(bx2, -by) + by * (blr1 - blr2)
    base = te["c_src"][..., None] * b_src * _INV_2PI - te["c_vor"][..., None] * b_i0 * _INV_2PI
    full[..., :, 0] += 0.5 * base
    full[..., :, n] -= 0.5 * base
    m = full.copy()
    m[..., :, 0] -= full[..., :, n]  # Kutta: gamma_n = -gamma_0
    m[..., :, n] = -1.0  # Psi_0
    rhs = np.stack([-x[..., 1], x[..., 0]], axis=-1)
    sharp = te["sharp"]
    if np.any(sharp):
        row, rrow = _bisector_row(x, te)
        m[..., n, :] = np.where(sharp[..., None], row, m[..., n, :])
        rhs[..., n, :] = np.where(sharp[..., None], rrow, rhs[..., n, :])
    return m, rhs


def _bisector_row(
    x: NDArray[np.float64], te: dict[str, NDArray[np.float64]]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Velocity along the bisector at the inner control point: coefficients and right side."""
    n = x.shape[-2] - 1
    pb = te["pbis"][..., None, :]
    x1, y, length, lr1, lr2, dth, tx, tz = _panel_integrals(pb, x[..., :-1, :], x[..., 1:, :])
    dl = lr1 - lr2
    di0 = (dl, dth)
    di1 = (x1 * dl - length + y * dth, x1 * dth - y * dl)
    bis = te["bis"]
    perp = np.stack([-bis[..., 1], bis[..., 0]], axis=-1)[..., None, :]  # b rotated +90 deg
    # d psi / d(b_perp) = dpsi/dx_loc (t . b_perp) + dpsi/dy_loc (n . b_perp)
    wt = tx * perp[..., 0] + tz * perp[..., 1]
    wn = -tz * perp[..., 0] + tx * perp[..., 1]
    ca = -((di0[0] - di1[0] / length) * wt + (di0[1] - di1[1] / length) * wn) * _INV_2PI
    cb = -((di1[0] / length) * wt + (di1[1] / length) * wn) * _INV_2PI
    full = np.zeros((*x.shape[:-2], n + 1))
    full[..., :-1] += ca
    full[..., 1:] += cb
    row = full.copy()
    row[..., 0] -= full[..., n]
    row[..., n] = 0.0
    rrow = np.stack([-bis[..., 0], -bis[..., 1]], axis=-1)
    return row, rrow


_LN2 = 0.6931471805599453
_SQRT2 = 1.4142135623730951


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


@numba.njit(cache=True, nogil=True, fastmath=True, error_model="numpy")
def _system_t_into(
    nodes: NDArray[np.float64],
    lr: NDArray[np.float64],
    ang: NDArray[np.float64],
    out: NDArray[np.float64],
    rhs: NDArray[np.float64],
    work: NDArray[np.float64],
) -> None:  # pragma: no cover - compiled; tested against vortex_system
    """Write the *transpose* of vortex_system(nodes)[0] into ``out`` (n + 1, n + 1), in place.

    ``rhs`` (2, n + 1) receives the right-hand sides; ``lr`` and ``ang`` (n + 1, n + 1) are
    work space for ln |P_i - P_k| and the direction of P_i - P_k (half of each computed, the
    other half by symmetry), ``work`` (6, n + 1) more. Row j of ``out`` is column j of the matrix
    (Fortran order), filled from panel j (its gamma_j part) and panel j - 1 (its gamma_j
    part), so that every inner loop writes one row and vectorises. Returns None.
    """
    m = nodes.shape[0]
    n = m - 1
    r2 = work[0]
    prev = work[2]
    px = work[3]
    pz = work[4]
    for i in range(m):
        px[i] = nodes[i, 0]
        pz[i] = nodes[i, 1]
    half = work[5]
    theta = work[2]  # (prev is set up after the tables)
    for i in range(m):  # the symmetric tables of ln r and of angles, one row at a time
        lr[i, i] = 0.0
        ang[i, i] = 0.0
        count = m - 1 - i
        for k in range(count):
            dx = px[i] - px[i + 1 + k]
            dz = pz[i] - pz[i + 1 + k]
            r2[k] = dx * dx + dz * dz
            theta[k] = _atan2(dz, dx)  # ang[k', i], k' = i + 1 + k: direction of P_i - P_k'
        _half_log_into(r2, work[1], half, count)
        for k in range(count):
            lr[i, i + 1 + k] = half[k]
            lr[i + 1 + k, i] = half[k]
            a = theta[k]
            ang[i + 1 + k, i] = a
            ang[i, i + 1 + k] = a - math.pi if a > 0.0 else a + math.pi  # the opposite
    for i in range(m):
        prev[i] = 0.0
    for j in range(n):
        ax, az = nodes[j, 0], nodes[j, 1]
        bx, bz = nodes[j + 1, 0], nodes[j + 1, 1]
        length = math.sqrt((bx - ax) ** 2 + (bz - az) ** 2)
        tx, tz = (bx - ax) / length, (bz - az) / length
        inv_l = 1.0 / length
        lra = lr[j]
        lrb = lr[j + 1]
        anga = ang[j]
        angb = ang[j + 1]
        row = out[j]
        for i in range(m):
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
    for i in range(m):
        out[n, i] = prev[i]
    # trailing edge
    t0x, t0z = nodes[1, 0] - nodes[0, 0], nodes[1, 1] - nodes[0, 1]
    l0 = math.sqrt(t0x * t0x + t0z * t0z)
    t0x, t0z = t0x / l0, t0z / l0
    tnx, tnz = nodes[n, 0] - nodes[n - 1, 0], nodes[n, 1] - nodes[n - 1, 1]
    ln_ = math.sqrt(tnx * tnx + tnz * tnz)
    tnx, tnz = tnx / ln_, tnz / ln_
    sx, sz = 0.5 * (tnx - t0x), 0.5 * (tnz - t0z)
    gx, gz = nodes[0, 0] - nodes[n, 0], nodes[0, 1] - nodes[n, 1]
    gap = math.sqrt(gx * gx + gz * gz)
    sharp = gap < SHARP_GAP
    if not sharp:
        tbx, tbz = gx / gap, gz / gap
        c_src = sx * (-tbz) + sz * tbx
        c_vor = -(sx * tbx + sz * tbz)
        for i in range(m):
            dx = nodes[i, 0] - nodes[n, 0]
            dz = nodes[i, 1] - nodes[n, 1]
            x1 = dx * tbx + dz * tbz
            y = -dx * tbz + dz * tbx
            x2 = x1 - gap
            lr1 = lr[n, i]
            lr2 = lr[0, i]
            dth = _atan2(y * gap, x1 * x2 + y * y)
            i0 = x1 * lr1 - x2 * lr2 - gap + y * dth
            src = x1 * _atan2(x1, -y) - x2 * _atan2(x2, -y) + y * (lr1 - lr2)
            base = (c_src * src - c_vor * i0) * _INV_2PI
            out[0, i] += 0.5 * base
            out[n, i] -= 0.5 * base
    for i in range(m):
        out[0, i] -= out[n, i]  # Kutta: gamma_n = -gamma_0
        out[n, i] = -1.0  # Psi_0
        rhs[0, i] = -nodes[i, 1]
        rhs[1, i] = nodes[i, 0]
    if sharp:
        bl = math.sqrt(sx * sx + sz * sz)
        bisx, bisz = sx / bl, sz / bl
        px, pz = -bisz, bisx
        off = BISECTOR_OFFSET * min(l0, ln_)
        cx = 0.5 * (nodes[0, 0] + nodes[n, 0]) - off * bisx
        cz = 0.5 * (nodes[0, 1] + nodes[n, 1]) - off * bisz
        for j in range(m):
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
            lr1 = 0.5 * math.log(x1 * x1 + y * y)
            lr2 = 0.5 * math.log(x2 * x2 + y * y)
            dth = _atan2(y * length, x1 * x2 + y * y)
            dl = lr1 - lr2
            wt = tx * px + tz * pz
            wn = -tz * px + tx * pz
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


@numba.njit(cache=True, nogil=True)
def _solve_range(
    nodes: NDArray[np.float64], lo: int, hi: int, out: NDArray[np.float64]
) -> None:  # pragma: no cover - compiled; tested against the NumPy reference
    """gamma_0 .. gamma_n-1 of geometries lo..hi-1 into out[lo:hi, :n], in place; returns None.

    Psi_0 is eliminated before the factorisation by subtracting node 0's equation from the
    other stream-function equations (not from a sharp edge's bisector row, which has no
    Psi_0), which leaves n equations in n unknowns (an LU of n, not n + 1), factorised in
    place as the sub-matrix of rows 1..n and columns 0..n-1 (leading dimension n + 1).
    out[:, n] is left for the caller (gamma_n = -gamma_0).
    """
    m = nodes.shape[1]
    n = m - 1
    at = np.empty((m, m))
    lr = np.empty((m, m))
    ang = np.empty((m, m))
    rhs = np.empty((2, m))
    work = np.empty((6, m))
    ipiv = np.empty(n, dtype=np.int32)
    sub = at[:, 1:]  # the reduced matrix in place: rows 1..n of the equations, lda = m
    sub_rhs = rhs[:, 1:]
    for b in range(lo, hi):
        _system_t_into(nodes[b], lr, ang, at, rhs, work)
        keep = n if at[n, n] == 0.0 else m  # a bisector row (sharp edge) has no Psi_0
        for j in range(n):
            c0 = at[j, 0]
            for i in range(1, keep):
                at[j, i] -= c0
        for k in range(2):
            r0 = rhs[k, 0]
            for i in range(1, keep):
                rhs[k, i] -= r0
        if _HAVE_DGESV:
            _dgesv(_KIND_DOUBLE, n, 2, sub.ctypes, m, ipiv.ctypes, sub_rhs.ctypes, m)
            for i in range(n):
                out[b, i, 0] = rhs[0, i + 1]
                out[b, i, 1] = rhs[1, i + 1]
        else:
            out[b, :n] = np.linalg.solve(at[:n, 1:].T, rhs[:, 1:].T.copy())
        out[b, n, 0] = np.nan
        out[b, n, 1] = np.nan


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
def _system_kernel(
    nodes: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:  # pragma: no cover
    nb, m = nodes.shape[0], nodes.shape[1]
    mat = np.empty((nb, m, m))
    rhs = np.empty((nb, m, 2))
    for b in numba.prange(nb):
        at = np.empty((m, m))
        r = np.empty((2, m))
        _system_t_into(nodes[b], np.empty((m, m)), np.empty((m, m)), at, r, np.empty((6, m)))
        mat[b] = at.T
        rhs[b] = r.T
    return mat, rhs


def vortex_system_numba(nodes: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The same system as :func:`vortex_system`, from the compiled kernel (shape (B, n + 1, 2))."""
    x = np.ascontiguousarray(close_sharp_edge(nodes))
    mat, rhs = _system_kernel(x)
    return np.asarray(mat), np.asarray(rhs)


def _unknowns_to_gamma(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """(..., n + 1, 2) unknowns (gamma_0 .. gamma_n-1, Psi_0) -> gamma at all n + 1 nodes."""
    g = u.copy()
    g[..., -1, :] = -u[..., 0, :]
    return g


def solve_vortex_unit_batch(nodes: ArrayLike, kernel: Kernel = "numba") -> NDArray[np.float64]:
    """Node vorticity of many geometries for the two unit free streams.

    Parameters
    ----------
    nodes : array_like, shape (B, n + 1, 2)
        B geometries with the same node count, clockwise from the lower trailing edge.
    kernel : {"numba", "numpy"}
        "numba": one compiled loop parallel over geometries (LAPACK ``dgesv``); "numpy": the
        reference :func:`vortex_system` with ``np.linalg.solve``.

    Returns
    -------
    ndarray, shape (B, n + 1, 2)
        gamma[..., 0] for the free stream (1, 0) and gamma[..., 1] for (0, 1); at incidence a,
        gamma = cos(a) gamma[..., 0] + sin(a) gamma[..., 1]. gamma_n = -gamma_0 (Kutta).

    Raises
    ------
    ValueError
        For a wrong shape, non-finite nodes or a repeated consecutive point (a panel of
        zero length).
    """
    x = np.asarray(nodes, dtype=np.float64)
    if x.ndim != 3 or x.shape[-1] != 2 or x.shape[1] < 4:
        raise ValueError(f"nodes must have shape (B, n + 1, 2) with n >= 3, got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("nodes must be finite")
    seg = np.diff(x, axis=1)
    if np.any((seg[..., 0] == 0) & (seg[..., 1] == 0)):
        b, j = (int(v) for v in np.argwhere((seg[..., 0] == 0) & (seg[..., 1] == 0))[0])
        raise ValueError(f"nodes repeat a point (geometry {b}, nodes {j} and {j + 1})")
    x = np.ascontiguousarray(close_sharp_edge(x))
    with _single_threaded_blas():
        if kernel == "numpy":
            m, rhs = vortex_system(x)
            return _unknowns_to_gamma(np.asarray(np.linalg.solve(m, rhs), dtype=np.float64))
        if x.shape[0] < PARALLEL_MIN:
            out = np.empty((x.shape[0], x.shape[1], 2))
            _solve_range(x, 0, x.shape[0], out)
        else:
            chunks = min(x.shape[0], 8 * numba.get_num_threads())
            out = np.asarray(_solve_kernel(x, chunks))
    return _unknowns_to_gamma(out)


def vortex_loads(
    nodes: ArrayLike, gamma: ArrayLike, incidence_rad: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Lift (two ways), moment about c/4 and Cp from the node vorticity.

    Parameters
    ----------
    nodes : array_like, shape (..., n + 1, 2)
    gamma : array_like, shape (..., n + 1)
        Node vorticity at the incidence (unit free stream).
    incidence_rad : array_like, shape (...)

    Returns
    -------
    cl, cl_pressure, cm, cp
        cl from the circulation, cl_pressure and cm (about (0.25, 0), nose up) from Cp linear
        along every panel and the base panel; cp at the nodes, shape (..., n + 1).
    """
    x = close_sharp_edge(nodes)
    g = np.asarray(gamma, dtype=np.float64)
    a = np.asarray(incidence_rad, dtype=np.float64)
    te = _te_frame(x)
    seg = np.diff(x, axis=-2)
    length = np.hypot(seg[..., 0], seg[..., 1])
    q = 0.5 * (g[..., 0] - g[..., -1])
    circulation = (length * 0.5 * (g[..., :-1] + g[..., 1:])).sum(-1) + te["gap"] * te["c_vor"] * q
    cl = -2.0 * circulation
    cp = 1.0 - g * g
    # closed contour P_0 .. P_n, P_0 (the base panel, of zero length when sharp)
    c = np.concatenate([x, x[..., :1, :]], axis=-2)
    cpc = np.concatenate([cp, cp[..., :1]], axis=-1)
    d = np.diff(c, axis=-2)
    cpa, cpb = cpc[..., :-1], cpc[..., 1:]
    avg = 0.5 * (cpa + cpb)
    fx = (avg * d[..., 1]).sum(-1)  # -Cp n l, n l = (-dz, dx)
    fz = (-avg * d[..., 0]).sum(-1)
    cl_p = fz * np.cos(a) - fx * np.sin(a)
    rx, rz = c[..., :-1, 0] - 0.25, c[..., :-1, 1]
    cross = rx * d[..., 0] + rz * d[..., 1]  # (A - ref) x (n l) with n l = (-dz, dx)
    l2 = (d * d).sum(-1)
    moment_ccw = -(cross * avg + l2 * (cpa / 6.0 + cpb / 3.0)).sum(-1)
    return cl, cl_p, -moment_ccw, cp


def trailing_edge_angle_deg(nodes: ArrayLike, span: float = 0.02) -> NDArray[np.float64]:
    """Trailing-edge angle (deg) between the upper and lower surfaces over the last ``span`` chords.

    The direction of each surface is the chord of the contour from its trailing-edge node to
    the first node at least ``span`` (chord fractions, along x) ahead of it: an average over
    the last 2 % of the chord by default, so that it does not depend on one short panel.
    Zero or negative for a cusp.
    """
    x = np.asarray(nodes, dtype=np.float64)
    if x.ndim == 2:
        return trailing_edge_angle_deg(x[None], span)[0]
    out = np.empty(x.shape[0])
    for b, p in enumerate(x):
        lo = int(np.argmax(p[:, 0] <= p[0, 0] - span))
        hi = len(p) - 1 - int(np.argmax(p[::-1, 0] <= p[-1, 0] - span))
        d_low = p[lo] - p[0]
        d_up = p[hi] - p[-1]
        ang = math.atan2(d_low[0] * d_up[1] - d_low[1] * d_up[0], float(d_low @ d_up))
        out[b] = math.degrees(abs(ang))
    return out


@dataclass(frozen=True)
class VortexSolution:
    """The vortex-method solution of one geometry at one or more incidences.

    Attributes
    ----------
    nodes : ndarray, shape (n + 1, 2)
        Panel nodes, clockwise from the lower trailing edge; gamma and Cp are given at them.
    incidence_deg : ndarray, shape (k,)
    gamma : ndarray, shape (k, n + 1)
        Node vorticity (unit free stream); the surface speed is |gamma|.
    cp : ndarray, shape (k, n + 1)
    cl, cl_pressure, cm : ndarray, shape (k,)
        Lift from the circulation, lift from the integrated Cp, moment about c/4 (nose up).
    sharp_trailing_edge : bool
        Whether the gap is below :data:`SHARP_GAP` (bisector condition, no base panel).
    """

    nodes: NDArray[np.float64]
    incidence_deg: NDArray[np.float64]
    gamma: NDArray[np.float64]
    cp: NDArray[np.float64]
    cl: NDArray[np.float64]
    cl_pressure: NDArray[np.float64]
    cm: NDArray[np.float64]
    sharp_trailing_edge: bool


def solve_vortex(
    nodes: ArrayLike, incidence_deg: ArrayLike, kernel: Kernel = "numba"
) -> VortexSolution:
    """Solve one geometry at several incidences with one factorisation.

    Parameters
    ----------
    nodes : array_like, shape (n + 1, 2)
        Unit-chord geometry, clockwise from the lower trailing edge.
    incidence_deg : array_like, shape (k,) or scalar
        Angles of attack, degrees.
    kernel : {"numba", "numpy"}

    Returns
    -------
    VortexSolution

    Examples
    --------
    >>> from morphq.aero.naca import naca4_coordinates
    >>> s = solve_vortex(naca4_coordinates(12, 0, 40, panels=160), [0.0, 4.0])
    >>> abs(float(s.cl[0])) < 1e-12, round(float(s.cl[1]), 3)
    (True, 0.483)
    """
    x = np.asarray(nodes, dtype=np.float64)
    alpha_deg = np.atleast_1d(np.asarray(incidence_deg, dtype=np.float64))
    alpha = np.deg2rad(alpha_deg)
    unit = solve_vortex_unit_batch(x[None], kernel=kernel)[0]
    g = np.cos(alpha)[:, None] * unit[None, :, 0] + np.sin(alpha)[:, None] * unit[None, :, 1]
    cl, cl_p, cm, cp = vortex_loads(x[None], g, alpha)
    return VortexSolution(
        nodes=x,
        incidence_deg=alpha_deg,
        gamma=g,
        cp=cp,
        cl=cl,
        cl_pressure=cl_p,
        cm=cm,
        sharp_trailing_edge=bool(_te_frame(x)["sharp"]),
    )
