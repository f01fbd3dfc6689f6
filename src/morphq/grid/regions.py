"""Regions of the multiresolution levels: node spacing, the box around a set of points, and
the full-domain node count a region's density stands for (Lampton, Valasek & Kumar 2011,
Sec. 4; METHOD.md section 6).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import check_finite_array, check_int
from morphq.grid.box import check_box, check_points

__all__ = ["equivalent_full_domain_nodes", "node_spacing", "region_around"]


def node_spacing(n: int, lower: ArrayLike, upper: ArrayLike) -> NDArray[np.float64]:
    """Typical spacing of n nodes spread evenly over the box, per axis.

    Each of n evenly spread nodes owns a cell of volume vol/n; with sides proportional to the
    box's extents, the cell's side along axis k is ``(upper_k - lower_k) * n**(-1/N)``. That is
    the spacing returned (a lattice of m**N = n nodes with cell-centred nodes has exactly this
    spacing; one with nodes on both faces has ``extent / (m - 1)``, slightly more).

    Returns
    -------
    ndarray, shape (N,)
        Spacing along each axis, in the box's units. Used for the margin of the next region,
        "about one node spacing" (METHOD.md section 6).
    """
    lo, hi = check_box(lower, upper)
    n = check_int("n", n, 1, None)
    spacing: NDArray[np.float64] = (hi - lo) * float(n) ** (-1.0 / lo.size)
    return spacing


def region_around(
    points: ArrayLike, lower: ArrayLike, upper: ArrayLike, margin: ArrayLike
) -> NDArray[np.float64]:
    """The bounding box of the points, widened by ``margin`` and clipped to ``[lower, upper]``.

    Parameters
    ----------
    points : array_like, shape (m, N)
        At least one point (for instance a level's pseudogoals); they must lie in the domain.
    lower, upper : array_like, shape (N,)
        The domain D.
    margin : float or array_like, shape (N,)
        Widening on each side, absolute (in the domain's units), >= 0; a scalar applies to every
        axis. ``node_spacing(n_level, *region_of_level)`` gives "one node spacing".

    Returns
    -------
    ndarray, shape (2, N)
        ``[new_lower, new_upper]`` with ``lower <= new_lower < new_upper <= upper``.

    Raises
    ------
    ValueError
        If there are no points, a point lies outside the domain, the margin is negative, or the
        region would have zero width on some axis (all points share a coordinate and the margin
        is 0): such a box cannot hold a node set.

    Notes
    -----
    METHOD.md section 6: R_{j+1} is the bounding box of level j's pseudogoals widened by about
    one node spacing and clipped to D (Lampton, Valasek & Kumar 2011, Sec. 4).
    """
    lo, hi = check_box(lower, upper)
    x = check_points("points", points, lo.size)
    if x.shape[0] == 0:
        raise ValueError("points must hold at least one point to bound, got none")
    outside = np.flatnonzero(np.any((x < lo) | (x > hi), axis=1))
    if outside.size:
        raise ValueError(
            f"points must lie in the domain [lower, upper], got {outside.size} outside "
            f"(first: row {int(outside[0])}, {x[outside[0]].tolist()})"
        )
    marg = np.broadcast_to(check_finite_array("margin", margin), lo.shape).astype(np.float64)
    if np.any(marg < 0):
        raise ValueError(f"margin must be >= 0 on every axis, got {marg.tolist()}")
    new_lo = np.maximum(x.min(axis=0) - marg, lo)
    new_hi = np.minimum(x.max(axis=0) + marg, hi)
    flat = np.flatnonzero(~(new_lo < new_hi))
    if flat.size:
        k = int(flat[0])
        raise ValueError(
            f"the region has zero width along axis {k} (all points at {new_lo[k]:g} and "
            f"margin {marg[k]:g}); use a margin > 0"
        )
    return np.stack([new_lo, new_hi])


def equivalent_full_domain_nodes(n_region: int, region: ArrayLike, domain: ArrayLike) -> float:
    """Nodes a set of the same density as ``n_region`` nodes in ``region`` needs over ``domain``.

    ``n_region * vol(domain) / vol(region)``: the count of a lattice or quasi-random set with
    the local density of the region spread over the whole domain. This is the paper's
    comparison "discretizing the entire domain to the density in this area would result in ...
    over 19000 nodes" (Lampton, Valasek & Kumar 2011, Sec. 7.1). Returned unrounded.

    Parameters
    ----------
    n_region : int
        Nodes in the region, >= 1.
    region, domain : array_like, shape (2, N)
        ``[lower, upper]`` of each box; the region must lie inside the domain.
    """
    n_region = check_int("n_region", n_region, 1, None)
    d = check_finite_array("domain", domain, ndim=2)
    r = check_finite_array("region", region, ndim=2)
    if d.shape[0] != 2 or r.shape != d.shape:
        raise ValueError(
            f"region and domain must both be (2, N) [lower, upper] arrays, got shapes "
            f"{r.shape} and {d.shape}"
        )
    dlo, dhi = check_box(d[0], d[1], names=("domain lower", "domain upper"))
    rlo, rhi = check_box(r[0], r[1], names=("region lower", "region upper"))
    if np.any(rlo < dlo) or np.any(rhi > dhi):
        raise ValueError(
            f"region must lie inside the domain, got region {r.tolist()} and domain {d.tolist()}"
        )
    return float(n_region * np.prod((dhi - dlo) / (rhi - rlo)))
