"""The regular lattice of the earlier uniform method (Lampton, Valasek & Kumar's ref. [6]).

m nodes per axis, equally spaced including both faces; :func:`lattice_counts` picks the m whose
m**N is closest to the nodes asked for. The ``"lattice"`` method of
:func:`morphq.grid.points.sample_nodes` (which re-exports both functions).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import check_int
from morphq.grid.box import check_box

__all__ = ["lattice_counts", "lattice_nodes"]


def lattice_counts(n: int, lower: ArrayLike, upper: ArrayLike) -> tuple[int, ...]:
    """Nodes per axis of the regular lattice closest to ``n`` nodes in the box.

    The spacing is proportional to the box's extents (equal in normalised coordinates), so every
    axis gets the same count m >= 2, and the lattice has m**N nodes. m is the integer, among
    ``floor(n**(1/N))`` and ``ceil(n**(1/N))`` (and at least 2), whose m**N is closest to n; a
    tie goes to the larger m.

    Examples: n = 181 in 2-D gives m = 13 (169 nodes; 14**2 = 196 is farther), n = 2003 in 2-D
    gives m = 45 (2025 nodes), n = 20000 in 4-D gives m = 12 (20736 nodes).

    Returns
    -------
    tuple of int, length N
        The count along each axis (all equal).
    """
    lo, _hi = check_box(lower, upper)
    n = check_int("n", n, 2, None)
    ndim = lo.size
    root = n ** (1.0 / ndim)
    best: tuple[int, int] | None = None  # (|m**N - n|, -m)
    for m in {max(2, math.floor(root) + d) for d in (-1, 0, 1, 2)}:
        key = (abs(m**ndim - n), -m)
        if best is None or key < best:
            best = key
    assert best is not None
    return (-best[1],) * ndim


def lattice_nodes(counts: ArrayLike, lower: ArrayLike, upper: ArrayLike) -> NDArray[np.float64]:
    """The regular lattice with ``counts[k]`` equally spaced nodes along axis k, faces included.

    Node coordinates along axis k are ``lower_k + i * (upper_k - lower_k) / (counts[k] - 1)``,
    i = 0..counts[k]-1 (the last one is exactly ``upper_k``). Rows are in C order: the last axis
    varies fastest.

    Returns
    -------
    ndarray, shape (prod(counts), N)
    """
    lo, hi = check_box(lower, upper)
    c = np.atleast_1d(np.asarray(counts))
    if c.shape != lo.shape:
        raise ValueError(f"counts must have one entry per axis ({lo.size}), got shape {c.shape}")
    ms = [check_int(f"counts[{k}]", v, 2, None) for k, v in enumerate(c.tolist())]
    axes = [
        np.concatenate([lo[k] + np.arange(m - 1) * ((hi[k] - lo[k]) / (m - 1)), [hi[k]]])
        for k, m in enumerate(ms)
    ]
    grids = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grids], axis=1)
