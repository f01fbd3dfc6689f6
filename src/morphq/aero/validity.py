"""Where each inviscid method is right: the doublet method's validated range, checked.

The constant-strength doublet method (:mod:`morphq.aero.panels`) is validated on NACA 4-digit
sections from morphq's generator (against XFOIL, docs/aero.md) but not on arbitrary
coordinates: near thin, cambered trailing edges its Dirichlet formulation converges slowly and
on some coordinate files it is several per cent off (issue 9). The linear-strength vortex
method (:mod:`morphq.aero.vortex`) is right on all of them. This module says when a doublet
answer on given coordinates should not be trusted.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["DOUBLET_MIN_TE_ANGLE_DEG", "AeroAccuracyWarning", "doublet_geometry_warning"]

#: Trailing-edge angle (deg, over the last 2 % of the chord) below which the doublet method is
#: outside its validated range on arbitrary coordinates: on cambered Karman-Trefftz sections at
#: 160 panels its cl error passes 1 % there (docs/aero.md, "Where the doublet method is right").
DOUBLET_MIN_TE_ANGLE_DEG = 14.0


class AeroAccuracyWarning(UserWarning):
    """A model is used outside the range it has been validated on; the result may be wrong."""


def doublet_geometry_warning(
    nodes: ArrayLike, alphas: ArrayLike, cl_doublet: ArrayLike
) -> str | None:
    """Why the doublet method's answer on these coordinates may be wrong, or None.

    The doublet method is validated on NACA 4-digit sections from morphq's generator and on
    coordinates whose trailing-edge angle is at least :data:`DOUBLET_MIN_TE_ANGLE_DEG`. The
    angle alone does not catch everything (on the Clark Y file's own nodes, at 15 deg, its cl is
    5.6 % low), so its lift is also checked against the vortex method's on the same nodes.

    Parameters
    ----------
    nodes : array_like, shape (n + 1, 2)
        The coordinates (morphq's order).
    alphas : array_like, shape (k,)
        Incidences (deg) at which the doublet method was solved.
    cl_doublet : array_like, shape (k,)
        Its lift from the circulation at those incidences.

    Returns
    -------
    str or None
        One line naming what is outside the validated range and by how much.
    """
    from morphq.aero.vortex import solve_vortex, trailing_edge_angle_deg

    x = np.asarray(nodes, dtype=np.float64)
    cl_d = np.asarray(cl_doublet, dtype=np.float64)
    reasons = []
    angle = float(trailing_edge_angle_deg(x))
    if angle < DOUBLET_MIN_TE_ANGLE_DEG:
        reasons.append(
            f"trailing-edge angle {angle:.1f} deg, validated from {DOUBLET_MIN_TE_ANGLE_DEG:g} deg"
        )
    cl_v = solve_vortex(x, alphas).cl
    diff = cl_d - cl_v
    bad = np.abs(diff) > np.maximum(0.01 * np.abs(cl_v), 0.005)
    if np.any(bad):
        k = int(np.argmax(np.abs(diff)))
        reasons.append(
            f"cl {cl_d[k]:.4f} against the vortex method's {cl_v[k]:.4f} at "
            f"{float(np.atleast_1d(alphas)[k]):g} deg"
        )
    if not reasons:
        return None
    return (
        "the doublet method is outside its validated range on this geometry ("
        + "; ".join(reasons)
        + "): use the vortex method (--model vortex, aero.model = 'vortex')"
    )
