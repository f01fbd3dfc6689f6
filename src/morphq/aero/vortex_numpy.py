"""The NumPy reference of the vortex panel method: the linear system, broadcast over geometries.

The formulation is in :mod:`morphq.aero.vortex` (its module docstring); the compiled twin of
:func:`vortex_system` is in :mod:`morphq.aero.vortex_kernels`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: A trailing-edge gap below this many chords is treated as sharp (XFOIL's 1e-4).
SHARP_GAP = 1e-4
#: Distance of the bisector control point ahead of a sharp trailing edge, in shorter-panel lengths.
BISECTOR_OFFSET = 0.1

_INV_2PI = 1.0 / (2.0 * math.pi)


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


def te_frame(x: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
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
    te = te_frame(x)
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
