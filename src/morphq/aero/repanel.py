"""Repanelling: respline a contour and redistribute its panel nodes (like XFOIL's ``PANE``).

Coordinate files come with any number of points and any spacing (35 evenly spread points,
200 clustered ones, a surface printed in two halves), and a panel method's accuracy depends
on the nodes far more than on the shape's description. :func:`repanel` fits the contour once
and places a chosen number of nodes on it, refined where the solution needs them:

1. **Spline.** x(s) and z(s) are cubic splines (``scipy.interpolate.CubicSpline``, not-a-knot
   ends) in the chord-length parameter s of the given points: the parametric spline of XFOIL
   (Drela 1989). The trailing-edge points are the two ends, so a blunt or cusped trailing
   edge is kept as it is.
2. **Leading edge.** The leading edge is the point of the spline farthest from the
   trailing-edge midpoint (XFOIL's leading edge, as in
   :func:`morphq.aero.coords.normalise_contour`); the surfaces are split at that point,
   which is a node, and the frame is kept, so the angle of attack is measured from the same
   axis with or without repanelling.
3. **Spacing.** Each surface gets the node count of :func:`morphq.aero.naca.naca4_nodes`
   (``panels // 2`` on the lower surface). Along each surface, from the leading edge to the
   trailing edge, the nodes are uniform in ``Phi = integral of (1 + w kappa_hat) d theta``
   where ``xi = (1 - cos theta) / 2`` and ``xi`` is an x-like variable that always grows: 0.8 of
   the distance travelled in x plus :data:`ARC_BLEND` = 0.2 of the arc length, both as
   fractions of the surface's. With ``w = 0`` this is close to the cosine spacing in x of the
   NACA generator (refined at the leading and the trailing edge), and it still places nodes on
   parts of a contour that do not advance in x (a blunt nose); the curvature term adds nodes
   where the contour bends, ``kappa_hat = (kappa / kappa_max)**(1/3)`` with kappa the
   curvature of the spline smoothed over half a mean panel length (XFOIL's ``CVPAR`` plays the
   same part). The weight (:data:`CURVATURE_WEIGHT` = 2) and the blend were chosen on six NACA
   4-digit sections repanelled from 60 to 160 panels (``experiments/repanel_accuracy.py``):
   XFOIL's inviscid cl is then within 3e-5 on average (1e-4 at most) of its 360-panel value,
   closer than on the generator's own 160 cosine nodes (8e-5), and the doublet cl as close to
   its converged value as on those nodes.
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

__all__ = ["ARC_BLEND", "CURVATURE_WEIGHT", "repanel"]

#: Default weight w of the curvature refinement (see the module docstring).
CURVATURE_WEIGHT = 2.0

#: Share of arc length in the spacing variable (the rest: distance travelled in x).
ARC_BLEND = 0.2

_FINE = 8000  # samples of the spline per surface for the spacing integral


def _spline(nodes: NDArray[np.float64]) -> tuple[Any, NDArray[np.float64]]:
    from scipy.interpolate import CubicSpline

    step = np.hypot(*np.diff(nodes, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(step)])
    return CubicSpline(s, nodes, axis=0, bc_type="not-a-knot"), s


def _leading_edge(spline: Any, s: NDArray[np.float64], nodes: NDArray[np.float64]) -> float:
    """Spline parameter of the leading edge: the point farthest from the trailing-edge midpoint.

    For a normalised contour with a node at (0, 0) this is that node.
    """
    from scipy.optimize import minimize_scalar

    te_mid = 0.5 * (nodes[0] + nodes[-1])
    dist = np.hypot(*(nodes - te_mid).T)
    k = int(np.argmax(dist))
    if np.hypot(*nodes[k]) == 0.0:
        return float(s[k])
    lo, hi = s[max(k - 1, 0)], s[min(k + 1, len(s) - 1)]

    def closeness(t: float) -> float:
        return -float(np.hypot(*(spline(t) - te_mid)))

    res = minimize_scalar(
        closeness, bounds=(lo, hi), method="bounded", options={"xatol": 1e-13 * (s[-1] - s[0])}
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

    arc = np.linspace(0.0, 1.0, _FINE + 1)  # arc-length fraction from the leading edge
    t = s_le + (s_te - s_le) * arc
    xy = spline(t)
    # an x-like variable that always grows: the distance travelled in x, blended with arc length
    travel = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(xy[:, 0])))])
    xi = (1.0 - ARC_BLEND) * travel / max(float(travel[-1]), 1e-300) + ARC_BLEND * arc
    theta = np.arccos(np.clip(1.0 - 2.0 * xi, -1.0, 1.0))  # xi = (1 - cos theta) / 2
    sigma = max(smooth / abs(s_te - s_le) * _FINE, 1.0)
    kappa = gaussian_filter1d(_curvature(spline, t), sigma, mode="nearest")
    density = 1.0 + weight * np.cbrt(np.clip(kappa / kappa_max, 0.0, 1.0))
    phi = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(theta))])
    tau_k = np.interp(np.linspace(0.0, phi[-1], n + 1), phi, arc)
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
        Weight w of the curvature refinement, in [0, 10]; 0 gives nearly cosine spacing in x.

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
