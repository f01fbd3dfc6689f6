"""XFOIL's NACA sections: the geometry of its ``NACA`` command and its ``PANE`` paneling (pure).

XFOIL builds a NACA section differently from NACA's definition (:mod:`morphq.aero.naca`):

* **Thickness added vertically** to the mean line, ``z = z_c +- y_t`` at the same x, instead of
  normal to it. The difference grows with camber: NACA 2412 at 4 deg has cl 0.7376 in XFOIL
  against 0.7439 with the normal thickness, NACA 4415 at 2 deg 0.7687 against 0.7858.
* **Buffer points.** ``NSIDE`` stations per surface at
  ``x = 1 - (a + 1) f (1 - f)^a - (1 - f)^(a + 1)``, ``f = (i - 1) / (NSIDE - 1)``, ``a = 1.5``
  (bunched at both edges), with the open trailing edge of the standard thickness (-0.1015 on
  x^4): the points (1, +-y_t(1)) about a mean line ending at (1, 0). Debian's XFOIL 6.99 prints
  "Buffer airfoil set using 245 points": :data:`NSIDE` = 123.
* **Mean lines.** 4-digit as NACA's; 5-digit only the standard series 210xx-250xx (design
  lift coefficient 0.3) with XFOIL's constants, which are those of
  :data:`morphq.aero.naca5.MEAN_LINES`.
* **Paneling** (``PANE``, also run by ``NACA``): the buffer is splined in arc length (XFOIL's
  ``SEGSPL``: cubic, zero third derivative at both ends) and ``NPAN`` nodes (160 by default) are
  placed so that ``(1 + 6 CVPAR kappa) ds`` is the same on both sides of every node, where kappa
  is the curvature, normalised by its maximum after a smoothing over a length ``1 /
  kappa_LE`` (a tridiagonal diffusion), with an artificial curvature ``CTERAT`` times the
  leading edge's at the trailing edge and the trailing-edge panels 0.667 of their neighbours'
  size; the node positions are solved by XFOIL's Newton iteration on five times as many
  points, stopped as XFOIL stops it. Defaults are XFOIL's: CVPAR 1, CTERAT 0.15, no refined
  areas.

This module reimplements those steps from their description (XFOIL's ``naca.f`` and
``xfoil.f``: ``NACA4``, ``NACA5``, ``PANGEN``; ``spline.f``: ``SPLIND``, ``SEVAL``, ``CURV``;
``xgeom.f``: ``LEFIND``), in double precision: the nodes agree with those XFOIL saves (7
digits) to about 1e-6 of the chord, and the vortex method on them with XFOIL's cl and cm
(``tests/aero/test_xfoil_naca.py``).

References
----------
Drela, "XFOIL: An Analysis and Design System for Low Reynolds Number Airfoils", in *Low
Reynolds Number Aerodynamics*, Lecture Notes in Engineering 54, Springer, 1989; XFOIL 6.99
sources (GPL), Drela & Youngren, MIT.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq.aero.naca import check_panels, naca4_camber, naca4_thickness

__all__ = [
    "CTERAT",
    "CVPAR",
    "NPAN",
    "NSIDE",
    "pangen",
    "xfoil_buffer",
    "xfoil_naca4_nodes",
    "xfoil_naca_nodes",
]

#: Buffer points per surface of Debian's XFOIL 6.99 (``IQX / 3``; 245 points in all).
NSIDE = 123
#: XFOIL's default number of panel nodes (``PPAR N``): 159 panels.
NPAN = 160
#: XFOIL's default panel bunching parameter (``PPAR P``).
CVPAR = 1.0
#: XFOIL's default TE/LE panel density ratio (``PPAR T``).
CTERAT = 0.15

_AN = 1.5  # XFOIL's TE point bunching parameter of the buffer
_IPFAC = 5  # PANGEN's temporary nodes per panel
_RDSTE = 0.667  # ratio of the TE panel to the next one

#: XFOIL's 5-digit mean lines (first three digits 210 .. 250): (m, k1)
_NACA5 = {1: (0.0580, 361.4), 2: (0.1260, 51.64), 3: (0.2025, 15.957), 4: (0.2900, 6.643), 5: (0.3910, 3.230)}  # fmt: skip


def _stations(nside: int) -> NDArray[np.float64]:
    frac = np.arange(nside, dtype=np.float64) / (nside - 1)
    x = 1.0 - (_AN + 1.0) * frac * (1.0 - frac) ** _AN - (1.0 - frac) ** (_AN + 1.0)
    x[-1] = 1.0
    return np.asarray(x)


def xfoil_buffer(
    thickness: float, mean_line: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
    *, x: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:  # fmt: skip
    """XFOIL's buffer airfoil from a thickness and the mean line at its stations (no checks).

    Parameters
    ----------
    thickness : float
        Maximum thickness, fraction of chord.
    mean_line : (x, z_c) or None
        The stations and the mean line there; None: :func:`_stations` and a flat line.
    x : ndarray or None
        The stations, when ``mean_line`` is None.

    Returns
    -------
    ndarray, shape (2 NSIDE - 1, 2)
        XFOIL's order: from the upper trailing edge round the leading edge to the lower one.
    """
    if mean_line is None:
        xs = _stations(NSIDE) if x is None else x
        zc = np.zeros_like(xs)
    else:
        xs, zc = mean_line
    yt = naca4_thickness(xs, thickness, False)
    upper = np.column_stack([xs, zc + yt])[::-1]
    lower = np.column_stack([xs, zc - yt])[1:]
    return np.concatenate([upper, lower])


def _naca_buffer(designation: str) -> NDArray[np.float64]:
    """The buffer of XFOIL's ``NACA`` command for 4 digits or 5 digits 2P0TT (ValueError else)."""
    d = designation.strip().upper().removeprefix("NACA").strip()
    x = _stations(NSIDE)
    if len(d) == 4 and d.isdigit():
        m, p, t = int(d[0]) / 100.0, int(d[1]) / 10.0, int(d[2:]) / 100.0
        if m > 0 and p == 0:
            raise ValueError(f"NACA {d}: a cambered section needs its camber position digit")
        zc = naca4_camber(x, m, p if m > 0 else 0.5)[0]
        return xfoil_buffer(t, (x, zc))
    if len(d) == 5 and d.isdigit() and d[0] == "2" and d[2] == "0" and int(d[1]) in _NACA5:
        m, k1 = _NACA5[int(d[1])]
        zc = np.where(x < m, k1 / 6.0 * (x**3 - 3 * m * x**2 + m * m * (3 - m) * x),
                      k1 / 6.0 * m**3 * (1.0 - x))  # fmt: skip
        return xfoil_buffer(int(d[3:]) / 100.0, (x, zc))
    raise ValueError(
        f"XFOIL's NACA command builds 4-digit sections and the 5-digit 210xx-250xx series "
        f"(2P0TT), not {designation!r}"
    )


# --- XFOIL's splines: x(s) with dx/ds at the knots, evaluated as cubic Hermite pieces ---------


def _trisol(
    diag: NDArray[np.float64], low: NDArray[np.float64], up: NDArray[np.float64],
    rhs: NDArray[np.float64],
) -> NDArray[np.float64]:  # fmt: skip
    """Solve the tridiagonal system low[k] x[k-1] + diag[k] x[k] + up[k] x[k+1] = rhs[k].

    LAPACK's ``dgtsv`` (Gaussian elimination with partial pivoting; XFOIL's TRISOL does none).
    """
    from scipy.linalg.lapack import dgtsv

    *_, x, info = dgtsv(low[1:], diag, up[:-1], rhs)
    if info != 0:
        raise ValueError(f"PANE: a singular tridiagonal system (LAPACK info {info})")
    return np.asarray(x)


def _splind(x: NDArray[np.float64], s: NDArray[np.float64]) -> NDArray[np.float64]:
    """dx/ds at the knots of XFOIL's spline, zero third derivative at both ends (SPLIND -999)."""
    n = x.shape[0]
    dsm, dsp = s[1:-1] - s[:-2], s[2:] - s[1:-1]
    diag, low, up, rhs = np.ones(n), np.zeros(n), np.zeros(n), np.zeros(n)
    low[1:-1], diag[1:-1], up[1:-1] = dsp, 2.0 * (dsm + dsp), dsm
    rhs[1:-1] = 3.0 * ((x[2:] - x[1:-1]) * dsm / dsp + (x[1:-1] - x[:-2]) * dsp / dsm)
    up[0], rhs[0] = 1.0, 2.0 * (x[1] - x[0]) / (s[1] - s[0])
    low[-1], rhs[-1] = 1.0, 2.0 * (x[-1] - x[-2]) / (s[-1] - s[-2])
    return _trisol(diag, low, up, rhs)


def _piece(
    ss: ArrayLike, x: NDArray[np.float64], xs: NDArray[np.float64], s: NDArray[np.float64]
) -> tuple[NDArray[np.float64], ...]:
    """Interval data at ``ss``: t, ds, x[i-1], x[i], and XFOIL's cx1, cx2."""
    q = np.asarray(ss, dtype=np.float64)
    i = np.clip(np.searchsorted(s, q, side="right"), 1, s.shape[0] - 1)
    ds = s[i] - s[i - 1]
    t = (q - s[i - 1]) / ds
    cx1 = ds * xs[i - 1] - x[i] + x[i - 1]
    cx2 = ds * xs[i] - x[i] + x[i - 1]
    return t, ds, x[i - 1], x[i], cx1, cx2


def _seval(ss: ArrayLike, x: NDArray[np.float64], xs: NDArray[np.float64], s: NDArray[np.float64]) -> NDArray[np.float64]:  # fmt: skip
    t, _, x0, x1, c1, c2 = _piece(ss, x, xs, s)
    return np.asarray(t * x1 + (1 - t) * x0 + (t - t * t) * ((1 - t) * c1 - t * c2))


def _deval(ss: ArrayLike, x: NDArray[np.float64], xs: NDArray[np.float64], s: NDArray[np.float64]) -> NDArray[np.float64]:  # fmt: skip
    t, ds, x0, x1, c1, c2 = _piece(ss, x, xs, s)
    return np.asarray((x1 - x0 + (1 - 4 * t + 3 * t * t) * c1 + t * (3 * t - 2) * c2) / ds)


def _d2val(ss: ArrayLike, x: NDArray[np.float64], xs: NDArray[np.float64], s: NDArray[np.float64]) -> NDArray[np.float64]:  # fmt: skip
    t, ds, _, _, c1, c2 = _piece(ss, x, xs, s)
    return np.asarray(((6 * t - 4) * c1 + (6 * t - 2) * c2) / ds**2)


class _Curve:
    """A contour splined as XFOIL splines it (SCALC + SEGSPL on a contour without corners)."""

    def __init__(self, xy: NDArray[np.float64]) -> None:
        self.x, self.y = xy[:, 0].copy(), xy[:, 1].copy()
        self.s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(self.x), np.diff(self.y)))])
        self.xs, self.ys = _splind(self.x, self.s), _splind(self.y, self.s)

    def point(self, ss: ArrayLike) -> NDArray[np.float64]:
        return np.stack(
            [_seval(ss, self.x, self.xs, self.s), _seval(ss, self.y, self.ys, self.s)], axis=-1
        )

    def curvature(self, ss: ArrayLike) -> NDArray[np.float64]:
        """XFOIL's CURV: signed curvature of the spline at ``ss``."""
        t, ds, x0, x1, cx1, cx2 = _piece(ss, self.x, self.xs, self.s)
        _, _, y0, y1, cy1, cy2 = _piece(ss, self.y, self.ys, self.s)
        xd = x1 - x0 + (1 - 4 * t + 3 * t * t) * cx1 + t * (3 * t - 2) * cx2
        yd = y1 - y0 + (1 - 4 * t + 3 * t * t) * cy1 + t * (3 * t - 2) * cy2
        xdd = (6 * t - 4) * cx1 + (6 * t - 2) * cx2
        ydd = (6 * t - 4) * cy1 + (6 * t - 2) * cy2
        sd = np.maximum(np.hypot(xd, yd), 0.001 * ds)
        return np.asarray((xd * ydd - yd * xdd) / sd**3)

    def leading_edge(self) -> float:
        """XFOIL's LEFIND: the arc length where the chord from the TE is normal to the surface."""
        x, y, s = self.x, self.y, self.s
        te = 0.5 * np.array([x[0] + x[-1], y[0] + y[-1]])
        n = x.shape[0]
        i = 2
        for i in range(2, n - 2):  # first node (from the 3rd) after which the chord shortens
            if (x[i] - te[0]) * (x[i + 1] - x[i]) + (y[i] - te[1]) * (y[i + 1] - y[i]) < 0:
                break
        sle = float(s[i])
        eps = (s[-1] - s[0]) * 1e-5
        for _ in range(50):
            px, py = float(_seval(sle, x, self.xs, s)), float(_seval(sle, y, self.ys, s))
            dx, dy = float(_deval(sle, x, self.xs, s)), float(_deval(sle, y, self.ys, s))
            ddx, ddy = float(_d2val(sle, x, self.xs, s)), float(_d2val(sle, y, self.ys, s))
            cx, cy = px - te[0], py - te[1]
            res = cx * dx + cy * dy
            ress = dx * dx + dy * dy + cx * ddx + cy * ddy
            step = float(np.clip(-res / ress, -0.02 * abs(cx + cy), 0.02 * abs(cx + cy)))
            sle += step
            if abs(step) < eps:
                break
        return sle


def pangen(
    buffer: ArrayLike, npan: int = NPAN, *, cvpar: float = CVPAR, cterat: float = CTERAT
) -> NDArray[np.float64]:
    """XFOIL's ``PANE``: ``npan`` panel nodes on a buffer contour (module docstring).

    Parameters
    ----------
    buffer : array_like, shape (m, 2)
        The buffer airfoil in XFOIL's order (upper trailing edge first), without corners.
    npan : int
        Panel nodes (XFOIL's ``NPAN``; ``npan - 1`` panels).
    cvpar, cterat : float
        XFOIL's paneling parameters (``PPAR P`` and ``T``).

    Returns
    -------
    ndarray, shape (npan, 2)
        In XFOIL's order (upper trailing edge first).
    """
    c = _Curve(np.asarray(buffer, dtype=np.float64))
    sb, nb = c.s, c.s.shape[0]
    sbref = 0.5 * (sb[-1] - sb[0])
    w5 = np.abs(c.curvature(sb)) * sbref
    sble = c.leading_edge()
    cvle = float(abs(c.curvature(sble))) * sbref
    nk = 3
    sbk = sble + np.arange(-nk, nk + 1) / nk * sbref / max(cvle, 20.0)
    cvavg = float(np.mean(np.abs(c.curvature(sbk)) * sbref))
    cc = 6.0 * cvpar
    w5[0] = w5[-1] = cvavg * cterat
    # smoothed curvature: (1 - L^2 d2/ds2) k = k0, the LE value fixed
    smool = max(1.0 / max(cvavg, 20.0), 0.25 / float(npan // 2))
    smoosq = (smool * sbref) ** 2
    diag, low, up = np.ones(nb), np.zeros(nb), np.zeros(nb)
    dsm, dsp, dso = sb[1:-1] - sb[:-2], sb[2:] - sb[1:-1], 0.5 * (sb[2:] - sb[:-2])
    low[1:-1] = smoosq * (-1.0 / dsm) / dso
    diag[1:-1] = smoosq * (1.0 / dsp + 1.0 / dsm) / dso + 1.0
    up[1:-1] = smoosq * (-1.0 / dsp) / dso
    for i in range(1, nb - 1):
        if sb[i] == sble:
            low[i], diag[i], up[i], w5[i] = 0.0, 1.0, 0.0, cvle
            break
        if sb[i - 1] < sble < sb[i]:
            dsm_, dsp_, dso_ = sb[i - 1] - sb[i - 2], sble - sb[i - 1], 0.5 * (sble - sb[i - 2])
            low[i - 1] = smoosq * (-1.0 / dsm_) / dso_
            diag[i - 1] = smoosq * (1.0 / dsp_ + 1.0 / dsm_) / dso_ + 1.0
            up[i - 1] = 0.0
            w5[i - 1] += smoosq * cvle / (dsp_ * dso_)
            dsm_, dsp_, dso_ = sb[i] - sble, sb[i + 1] - sb[i], 0.5 * (sb[i + 1] - sble)
            low[i] = 0.0
            diag[i] = smoosq * (1.0 / dsp_ + 1.0 / dsm_) / dso_ + 1.0
            up[i] = smoosq * (-1.0 / dsp_) / dso_
            w5[i] += smoosq * cvle / (dsm_ * dso_)
            break
    w5 = _trisol(diag, low, up, w5)
    w5 = w5 / np.max(np.abs(w5))
    w6 = _splind(w5, sb)
    # Newton iteration for NN nodes with (1 + cc k) ds equal on both sides of each node
    nn = _IPFAC * (npan - 1) + 1
    rtf = (_RDSTE - 1.0) * 2.0 + 1.0
    dsavg = (sb[-1] - sb[0]) / (float(nn - 3) + 2.0 * rtf)
    snew = np.empty(nn)
    snew[0], snew[-1] = sb[0], sb[-1]
    snew[1:-1] = sb[0] + dsavg * (np.arange(nn - 2) + rtf)
    for _ in range(20):
        t, ds, x0, x1, c1, c2 = _piece(snew, w5, w6, sb)
        cv = t * x1 + (1 - t) * x0 + (t - t * t) * ((1 - t) * c1 - t * c2)
        cvs = (x1 - x0 + (1 - 4 * t + 3 * t * t) * c1 + t * (3 * t - 2) * c2) / ds
        cav = np.hypot(cv[:-1], cv[1:])  # per interval
        with np.errstate(invalid="ignore", divide="ignore"):
            cav_l = np.where(cav == 0, 0.0, cvs[:-1] * cv[:-1] / cav)  # d cav / d s_left
            cav_r = np.where(cav == 0, 0.0, cvs[1:] * cv[1:] / cav)  # d cav / d s_right
        dsm_n = snew[1:-1] - snew[:-2]
        dsp_n = snew[1:-1] - snew[2:]
        fm, fp = cc * cav[:-1] + 1.0, cc * cav[1:] + 1.0
        d, lo, hi, r = np.ones(nn), np.zeros(nn), np.zeros(nn), np.zeros(nn)
        lo[1:-1] = -fm + cc * dsm_n * cav_l[:-1]
        d[1:-1] = fp + fm + cc * (dsp_n * cav_l[1:] + dsm_n * cav_r[:-1])
        hi[1:-1] = -fp + cc * dsp_n * cav_r[1:]
        r[1:-1] = -(dsp_n * fp + dsm_n * fm)
        i = 1  # the panels next to the trailing edge: rtf times their neighbours
        r[i] = -((snew[i] - snew[i - 1]) + rtf * (snew[i] - snew[i + 1]))
        lo[i], d[i], hi[i] = -1.0, 1.0 + rtf, -rtf
        i = nn - 2
        r[i] = -((snew[i] - snew[i + 1]) + rtf * (snew[i] - snew[i - 1]))
        hi[i], d[i], lo[i] = -1.0, 1.0 + rtf, -rtf
        delta = _trisol(d, lo, hi, r)
        ds, dds = np.diff(snew), np.diff(delta)
        with np.errstate(divide="ignore"):
            limit = np.where(dds > 0, 3.0 * ds / dds, np.where(dds < 0, -0.8 * ds / dds, np.inf))
        rlx = min(1.0, float(np.min(limit)))
        dmax = float(np.max(np.abs(delta[:-1])))
        snew[1:-1] += rlx * delta[1:-1]
        if dmax < 1e-3:
            break
    return c.point(snew[::_IPFAC])


def xfoil_naca_nodes(designation: str, panels: int = NPAN - 1) -> NDArray[np.float64]:
    """The nodes of XFOIL's ``NACA designation`` + ``PANE`` with ``panels + 1`` panel nodes.

    Parameters
    ----------
    designation : str
        4 digits, or 5 digits of the 210xx-250xx series ("2412", "23012", "NACA 0012").
    panels : int
        Panels (XFOIL's ``NPAN`` is ``panels + 1``; its default 160 nodes is 159 panels).

    Returns
    -------
    ndarray, shape (panels + 1, 2)
        In morphq's order (clockwise from the lower trailing edge).

    Raises
    ------
    ValueError
        For a designation XFOIL's ``NACA`` does not build.

    Examples
    --------
    >>> xfoil_naca_nodes("0012").shape
    (160, 2)
    """
    return pangen(_naca_buffer(designation), check_panels(panels) + 1)[::-1].copy()


def xfoil_naca4_nodes(sections: ArrayLike, panels: int) -> NDArray[np.float64]:
    """XFOIL-style nodes of many real-valued NACA 4-digit sections (vertical thickness, PANE).

    Parameters
    ----------
    sections : array_like, shape (B, 3)
        Rows (t, m, p), fractions of chord (validated by the caller).
    panels : int
        Panels per section (``panels + 1`` nodes).

    Returns
    -------
    ndarray, shape (B, panels + 1, 2)
        Clockwise from the lower trailing edge (morphq's order).
    """
    sec = np.asarray(sections, dtype=np.float64).reshape(-1, 3)
    x = _stations(NSIDE)
    out = np.empty((sec.shape[0], panels + 1, 2))
    for k, (t, m, p) in enumerate(sec):
        zc = naca4_camber(x, m, p if m > 0 else 0.5)[0]
        out[k] = pangen(xfoil_buffer(float(t), (x, zc)), panels + 1)[::-1]
    return out
