"""Repanelling: respline a contour and redistribute its panel nodes (like XFOIL's ``PANE``).

Coordinate files come with any number of points and any spacing (35 evenly spread points,
200 clustered ones, a surface printed in two halves), and a panel method's accuracy depends
on the nodes far more than on the shape's description. :func:`repanel` fits the contour once
and places a chosen number of nodes on it, refined where the solution needs them:

1. **Spline.** x(s) and z(s) are cubic splines (``scipy.interpolate.CubicSpline``, not-a-knot
   ends) in the chord-length parameter s of the given points: the parametric spline of XFOIL
   (Drela 1989). The trailing-edge points are the two ends, so a blunt or cusped trailing
   edge is kept as it is.
2. **Leading edge.** The contour is normalised first
   (:func:`morphq.aero.coords.normalise_contour`: the point farthest from the trailing-edge
   midpoint, XFOIL's leading edge, is at (0, 0), the trailing-edge midpoint at (1, 0)); the
   surfaces are split at that point, which stays a node, and the frame is kept, so the angle
   of attack is measured from the same chord line with or without repanelling.
3. **Spacing.** Each surface gets the node count of :func:`morphq.aero.naca.naca4_nodes`
   (``panels // 2`` on the lower surface). Along each surface, from the leading edge
   (tau = 0) to the trailing edge (tau = 1) in arc length, the nodes are uniform in the
   variable ``Phi(theta) = integral of (1 + w kappa_hat) d theta`` with ``tau = sin(theta)``,
   theta in [0, pi/2]. With ``w = 0`` the nodes cluster at the trailing edge only, as the
   cosine spacing in x of the NACA generator does there (panels shrinking quadratically); the
   curvature term adds nodes where the contour bends, ``kappa_hat = (kappa / kappa_max)**(1/3)``
   with kappa the curvature of the spline smoothed over half a mean panel length (XFOIL's
   ``CVPAR`` plays the same part). The cube root gives panels growing as the square root of
   the distance from a round leading edge, as cosine spacing in x does. The weight
   (:data:`CURVATURE_WEIGHT` = 4) was chosen on six NACA 4-digit sections repanelled from 60
   to 160 panels against the 2000-panel analytic solution: mean |cl error| 0.0007 (doublet,
   alpha -4, 2, 8 deg), against 0.0014 for the analytic cosine-spaced nodes at 160 panels
   and 0.0021 for cosine spacing in arc length.
4. **Ends.** The two trailing-edge points are kept exactly.

References
----------
Drela, "XFOIL: An Analysis and Design System for Low Reynolds Number Airfoils", in *Low
Reynolds Number Aerodynamics*, Lecture Notes in Engineering 54, Springer, 1989 (the parametric
spline and curvature-based panel distribution, ``PANE``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import check_range
from morphq.aero.naca import check_panels

__all__ = ["CURVATURE_WEIGHT", "repanel"]

#: Default weight w of the curvature refinement (see the module docstring).
CURVATURE_WEIGHT = 4.0

_FINE = 8000  # samples of the spline per surface for the spacing integral


def _spline(nodes: NDArray[np.float64]) -> tuple[Any, NDArray[np.float64]]:
    from scipy.interpolate import CubicSpline

    step = np.hypot(*np.diff(nodes, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(step)])
    return CubicSpline(s, nodes, axis=0, bc_type="not-a-knot"), s


def _leading_edge(spline: Any, s: NDArray[np.float64], nodes: NDArray[np.float64]) -> float:
    """Spline parameter of the leading edge: the point nearest the origin.

    The contours morphq repanels are normalised, with their leading edge at (0, 0) (a node of
    the contour, see :func:`morphq.aero.coords.normalise_contour`), so this is that node.
    """
    from scipy.optimize import minimize_scalar

    k = int(np.argmin(np.hypot(*nodes.T)))
    if np.hypot(*nodes[k]) == 0.0:
        return float(s[k])
    lo, hi = s[max(k - 1, 0)], s[min(k + 1, len(s) - 1)]

    def distance(t: float) -> float:
        return float(np.hypot(*spline(t)))

    res = minimize_scalar(
        distance, bounds=(lo, hi), method="bounded", options={"xatol": 1e-13 * (s[-1] - s[0])}
    )
    return float(res.x)


def _curvature(spline: Any, t: NDArray[np.float64]) -> NDArray[np.float64]:
    d1, d2 = spline(t, 1), spline(t, 2)
    num = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
    return np.asarray(num / np.maximum(np.hypot(d1[:, 0], d1[:, 1]) ** 3, 1e-300))


def _surface_stations(
    spline: Any,
    s_le: float,
    s_te: float,
    n: int,
    weight: float,
    kappa_max: float,
    smooth: float,
) -> NDArray[np.float64]:
    """Spline parameters of the n + 1 nodes of one surface, from the LE to the TE."""
    from scipy.ndimage import gaussian_filter1d

    theta = np.linspace(0.0, 0.5 * np.pi, _FINE + 1)
    tau = np.sin(theta)
    t = s_le + (s_te - s_le) * tau
    kappa = _curvature(spline, t)
    # smooth over ``smooth`` arc length, expressed in samples of theta (uneven in arc length:
    # use a uniform arc-length resampling for the filter)
    uniform = np.linspace(0.0, 1.0, _FINE + 1)
    k_uniform = np.interp(uniform, tau, kappa)
    sigma = max(smooth / abs(s_te - s_le) * _FINE, 1.0)
    k_uniform = gaussian_filter1d(k_uniform, sigma, mode="nearest")
    kappa = np.interp(tau, uniform, k_uniform)
    density = 1.0 + weight * np.cbrt(np.clip(kappa / kappa_max, 0.0, 1.0))
    phi = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(theta))])
    target = np.linspace(0.0, phi[-1], n + 1)
    theta_k = np.interp(target, phi, theta)
    tau_k = np.sin(theta_k)
    tau_k[0], tau_k[-1] = 0.0, 1.0
    return np.asarray(s_le + (s_te - s_le) * tau_k)


def repanel(
    nodes: ArrayLike, panels: int = 160, *, curvature_weight: float = CURVATURE_WEIGHT
) -> NDArray[np.float64]:
    """Respline a contour and place ``panels`` panels on it (see the module docstring).

    Parameters
    ----------
    nodes : array_like, shape (m + 1, 2)
        A checked, normalised contour in morphq's order (clockwise from the lower trailing
        edge, leading edge at the origin), such as :attr:`morphq.aero.coords.Airfoil.nodes`;
        at least 4 points.
    panels : int
        Panels wanted, in [20, 2000]; ``panels // 2`` on the lower surface.
    curvature_weight : float
        Weight w of the curvature refinement, in [0, 10]; 0 clusters the nodes at the
        trailing edge only.

    Returns
    -------
    ndarray, shape (panels + 1, 2)
        Clockwise from the lower trailing edge, in the frame of ``nodes``: node
        ``panels // 2`` is the leading edge, the end nodes are the trailing-edge points given.

    Raises
    ------
    ValueError
        For a panel count or weight out of range, or fewer than 4 points.

    Examples
    --------
    >>> from morphq.aero.naca import naca4_coordinates
    >>> fine = repanel(naca4_coordinates(12, 2, 40, panels=40), panels=160)
    >>> fine.shape
    (161, 2)
    """
    panels = check_panels(panels)
    weight = check_range("curvature_weight", curvature_weight, 0.0, 10.0)
    pts = np.asarray(nodes, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 4:
        raise ValueError(f"repanel needs an (m + 1, 2) contour with m >= 3, got {pts.shape}")
    spline, s = _spline(pts)
    s_le = _leading_edge(spline, s, pts)
    if not s[0] < s_le < s[-1]:
        raise ValueError("repanel: the leading edge is at an end of the contour")
    total = float(s[-1])
    # curvature scale: the largest curvature of the whole contour (at the leading edge for a
    # round-nosed section), from a fine sampling clustered like the nodes will be
    probe = np.concatenate(
        [
            s_le * (1 - 0.5 * (1 - np.cos(np.linspace(0, np.pi, _FINE + 1)))),
            s_le + (total - s_le) * 0.5 * (1 - np.cos(np.linspace(0, np.pi, _FINE + 1))),
        ]
    )
    kappa_max = max(float(np.max(_curvature(spline, probe))), 1e-12)
    smooth = 0.5 * total / panels  # half a mean panel length
    n_low = panels // 2
    lower = _surface_stations(spline, s_le, 0.0, n_low, weight, kappa_max, smooth)[::-1]
    upper = _surface_stations(spline, s_le, total, panels - n_low, weight, kappa_max, smooth)
    t = np.concatenate([lower, upper[1:]])
    out = spline(t)
    out[0], out[-1] = pts[0], pts[-1]  # the trailing-edge points exactly
    return np.asarray(out)
