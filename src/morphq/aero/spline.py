"""A not-a-knot cubic spline and a Gaussian smoothing in NumPy, for repanelling without SciPy.

:mod:`morphq.aero.repanel` needs a parametric cubic spline of a contour (SciPy's
``CubicSpline(s, xy, axis=0, bc_type="not-a-knot")``) and a Gaussian filter of the curvature
(``scipy.ndimage.gaussian_filter1d(f, sigma, mode="nearest")``). Importing those two SciPy
subpackages costs about a second of CPU on this machine, more than the rest of one
``morphq aero --coords`` run, so both are written here: the same definitions, the same
numbers to rounding (tested against SciPy in tests/aero/test_spline.py).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["CubicSpline", "gaussian_filter1d"]


class CubicSpline:
    """Cubic spline through (s_k, y_k) with not-a-knot ends, y of shape (n + 1, d).

    The second derivatives M_k solve the usual continuity equations
    ``h_{k-1} M_{k-1} + 2 (h_{k-1} + h_k) M_k + h_k M_{k+1} = 6 (slope_k - slope_{k-1})``
    with a continuous third derivative at s_1 and s_{n-1} (not-a-knot); those two conditions
    are eliminated into the first and last rows, which leaves a diagonally dominant
    tridiagonal system for M_1 .. M_{n-1} (solved by the Thomas algorithm, O(n)).

    Parameters
    ----------
    s : array_like, shape (n + 1,)
        Strictly increasing parameter values, n >= 3.
    y : array_like, shape (n + 1, d)

    Examples
    --------
    >>> s = np.array([0.0, 1.0, 2.0, 3.0])
    >>> spline = CubicSpline(s, np.column_stack([s**3, s]))  # a cubic is reproduced exactly
    >>> [round(float(v), 12) for v in spline(np.array([1.5]))[0]]
    [3.375, 1.5]
    """

    def __init__(self, s: ArrayLike, y: ArrayLike) -> None:
        x = np.asarray(s, dtype=np.float64)
        v = np.asarray(y, dtype=np.float64)
        n = x.shape[0] - 1
        if n < 3 or v.shape[0] != n + 1 or np.any(np.diff(x) <= 0):
            raise ValueError("CubicSpline needs n + 1 >= 4 strictly increasing parameters")
        h = np.diff(x)
        slope = np.diff(v, axis=0) / h[:, None]
        rhs = 6.0 * (slope[1:] - slope[:-1])  # rows k = 1 .. n - 1
        lower = h[:-1].copy()  # coefficient of M_{k-1} in row k
        diag = 2.0 * (h[:-1] + h[1:])
        upper = h[1:].copy()  # coefficient of M_{k+1}
        # not-a-knot at s_1: M_0 = ((h0 + h1) M_1 - h0 M_2) / h1, into row 1
        h0, h1 = h[0], h[1]
        diag[0] += h0 * (h0 + h1) / h1
        upper[0] -= h0 * h0 / h1
        # not-a-knot at s_{n-1}: M_n = ((h_{n-2} + h_{n-1}) M_{n-1} - h_{n-1} M_{n-2}) / h_{n-2}
        ha, hb = h[-2], h[-1]
        diag[-1] += hb * (ha + hb) / ha
        lower[-1] -= hb * hb / ha
        inner = _thomas(lower, diag, upper, rhs)
        m = np.empty_like(v)
        m[1:n] = inner
        m[0] = ((h0 + h1) * inner[0] - h0 * inner[1]) / h1
        m[n] = ((ha + hb) * inner[-1] - hb * inner[-2]) / ha
        # per interval: y = c0 + c1 u + c2 u^2 + c3 u^3, u = t - s_k
        self._s = x
        self._c = np.stack(
            [
                v[:-1],
                slope - h[:, None] * (2.0 * m[:-1] + m[1:]) / 6.0,
                0.5 * m[:-1],
                (m[1:] - m[:-1]) / (6.0 * h[:, None]),
            ]
        )

    def __call__(self, t: ArrayLike, nu: int = 0) -> NDArray[np.float64]:
        """Values (nu = 0) or the first or second derivatives (nu = 1, 2), shape (len(t), d).

        Outside [s_0, s_n] the end intervals' cubics are extended.
        """
        tt = np.atleast_1d(np.asarray(t, dtype=np.float64))
        k = np.clip(np.searchsorted(self._s, tt, side="right") - 1, 0, self._s.shape[0] - 2)
        u = (tt - self._s[k])[:, None]
        c0, c1, c2, c3 = (c[k] for c in self._c)
        if nu == 0:
            out = c0 + u * (c1 + u * (c2 + u * c3))
        elif nu == 1:
            out = c1 + u * (2.0 * c2 + 3.0 * u * c3)
        elif nu == 2:
            out = 2.0 * c2 + 6.0 * u * c3
        else:
            raise ValueError(f"nu must be 0, 1 or 2, got {nu!r}")
        return np.asarray(out, dtype=np.float64)


def _thomas(
    lower: NDArray[np.float64],
    diag: NDArray[np.float64],
    upper: NDArray[np.float64],
    rhs: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Solve the tridiagonal system (lower[k] x_{k-1} + diag[k] x_k + upper[k] x_{k+1} = rhs[k])."""
    n = diag.shape[0]
    c = np.empty(n)
    d = np.empty_like(rhs)
    c[0] = upper[0] / diag[0]
    d[0] = rhs[0] / diag[0]
    for k in range(1, n):
        den = diag[k] - lower[k] * c[k - 1]
        c[k] = upper[k] / den
        d[k] = (rhs[k] - lower[k] * d[k - 1]) / den
    x = np.empty_like(rhs)
    x[-1] = d[-1]
    for k in range(n - 2, -1, -1):
        x[k] = d[k] - c[k] * x[k + 1]
    return x


def gaussian_filter1d(f: ArrayLike, sigma: float, truncate: float = 4.0) -> NDArray[np.float64]:
    """Gaussian smoothing of f with the edge values repeated (SciPy's ``mode="nearest"``).

    The kernel is SciPy's: weights exp(-k^2 / (2 sigma^2)), k = -r .. r with
    r = int(truncate sigma + 0.5), normalised to sum 1.
    """
    x = np.asarray(f, dtype=np.float64)
    radius = int(truncate * float(sigma) + 0.5)
    k = np.arange(-radius, radius + 1, dtype=np.float64)
    w = np.exp(-0.5 * (k / sigma) ** 2)
    w /= w.sum()
    return np.asarray(np.convolve(np.pad(x, radius, mode="edge"), w, mode="valid"))
