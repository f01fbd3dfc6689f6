"""How well a node set covers its box: discrepancy, nearest-neighbour spacing, and a summary
(:class:`Coverage`) printed by ``morphq nodes`` and tabled in docs/grids.md.

The discrepancy is SciPy's (``scipy.stats.qmc.discrepancy``): its compiled module
``scipy.stats._qmc_cy`` is loaded from SciPy's own file without the ``scipy.stats`` package,
whose import (its distributions) takes about 0.8 s of CPU, most of what drawing Fig. 1 cost;
where SciPy is laid out differently, ``qmc.discrepancy`` itself is called.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._lapack import load_extension
from morphq._validate import check_int
from morphq.grid.box import normalize
from morphq.grid.points import scipy_qmc

__all__ = ["Coverage", "coverage", "discrepancy", "min_spacing"]


#: ``qmc.discrepancy``'s methods and the functions of SciPy's compiled module that compute them
_KERNELS = {
    "CD": "_cy_wrapper_centered_discrepancy",
    "WD": "_cy_wrapper_wrap_around_discrepancy",
    "MD": "_cy_wrapper_mixture_discrepancy",
    "L2-star": "_cy_wrapper_l2_star_discrepancy",
}


def discrepancy(
    points: ArrayLike,
    lower: ArrayLike,
    upper: ArrayLike,
    *,
    method: Literal["CD", "WD", "MD", "L2-star"] = "CD",
) -> float:
    """Discrepancy of the points after scaling the box to the unit cube (lower is more uniform).

    ``scipy.stats.qmc.discrepancy`` (centred L2 discrepancy by default) of
    :func:`normalize`'s output, clipped to [0, 1] against rounding: the function it calls,
    from SciPy's compiled module (see the module docstring), with its defaults (not iterative,
    one worker). Its cost is O(n**2 N).
    """
    z = np.ascontiguousarray(np.clip(normalize(points, lower, upper), 0.0, 1.0), dtype=np.float64)
    kernel = getattr(_qmc_kernels(), _KERNELS.get(method, ""), None)
    if kernel is not None:
        return float(kernel(z, False, workers=1))
    return float(scipy_qmc().discrepancy(z, method=method))


def _qmc_kernels() -> Any:
    """SciPy's ``scipy.stats._qmc_cy``, without the ``scipy.stats`` package where that is not
    imported yet (:func:`morphq._lapack.load_extension`); None where it does not load."""
    return load_extension("scipy.stats", "_qmc_cy")


def min_spacing(points: ArrayLike, lower: ArrayLike, upper: ArrayLike) -> NDArray[np.float64]:
    """Distance from each node to its nearest other node, in normalised coordinates.

    Euclidean distance in :func:`normalize`'s coordinates (the metric of
    :func:`morphq.grid.nearest.nearest_nodes`), from a ``scipy.spatial.cKDTree``. Coincident nodes
    give 0.

    Returns
    -------
    ndarray, shape (n,)
    """
    z = normalize(points, lower, upper)
    if z.shape[0] < 2:
        raise ValueError(f"points must hold at least 2 nodes, got {z.shape[0]}")
    from scipy.spatial import cKDTree  # imported where it is used (a quarter of a second)

    dist, _ = cKDTree(z).query(z, k=2)
    out: NDArray[np.float64] = dist[:, 1]
    return out


@dataclass(frozen=True)
class Coverage:
    """Coverage diagnostics of a node set in its box (all distances normalised by the extents)."""

    n: int  # number of nodes
    ndim: int  # dimension N
    discrepancy: float  # centred L2 discrepancy in the unit cube (nan when skipped for large n)
    min_spacing: float  # smallest distance between two nodes
    mean_spacing: float  # mean distance from a node to its nearest other node
    max_spacing: float  # largest nearest-node distance
    ideal_spacing: float  # n**(-1/N), the side of the cell each node owns when evenly spread
    duplicates: int  # number of nodes that coincide with an earlier node

    def as_dict(self) -> dict[str, float | int]:
        """The diagnostics as a plain dict (JSON serialisable)."""
        return asdict(self)


def coverage(
    points: ArrayLike,
    lower: ArrayLike,
    upper: ArrayLike,
    *,
    discrepancy_max_n: int = 20_000,
) -> Coverage:
    """Coverage diagnostics of a node set in ``[lower, upper]``.

    Parameters
    ----------
    points : array_like, shape (n, N)
    lower, upper : array_like, shape (N,)
    discrepancy_max_n : int
        The discrepancy costs O(n**2 N); above this n it is skipped and reported as nan.

    Returns
    -------
    Coverage
    """
    z = normalize(points, lower, upper)
    n, ndim = z.shape
    if n < 2:
        raise ValueError(f"points must hold at least 2 nodes, got {n}")
    discrepancy_max_n = check_int("discrepancy_max_n", discrepancy_max_n, 0, None)
    nn = min_spacing(points, lower, upper)
    disc = discrepancy(points, lower, upper) if n <= discrepancy_max_n else math.nan
    dup = n - np.unique(z, axis=0).shape[0]
    return Coverage(
        n=int(n),
        ndim=int(ndim),
        discrepancy=disc,
        min_spacing=float(nn.min()),
        mean_spacing=float(nn.mean()),
        max_spacing=float(nn.max()),
        ideal_spacing=float(n ** (-1.0 / ndim)),
        duplicates=int(dup),
    )
