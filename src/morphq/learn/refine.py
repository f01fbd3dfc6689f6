"""Refinement between levels: the next region R_{j+1} and the carry-over of Q to its nodes.

Lampton, Valasek & Kumar (2011), Sec. 4, as restated by METHOD.md section 6: R_{j+1} is the
bounding box of level j's pseudogoals widened by ``margin`` node spacings of level j and
clipped to D (:func:`next_region`); the new nodes' Q values are carried over from level j
action by action (:func:`carry_over`: inverse-distance weighting, zero, or weighting scaled by
the ratio of node spacings, :func:`spacing_ratio`).

References
----------
Shepard, "A two-dimensional interpolation function for irregularly-spaced data", ACM 1968
(inverse-distance weighting).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from morphq._validate import check_int
from morphq.grid.nearest import k_nearest
from morphq.grid.regions import node_spacing, region_around

if TYPE_CHECKING:
    from morphq.learn.records import LevelResult

__all__ = ["carry_over", "idw_interpolate", "next_region", "spacing_ratio"]


def next_region(
    level: LevelResult, lower: NDArray[np.float64], upper: NDArray[np.float64], margin: float
) -> NDArray[np.float64]:
    """R_{j+1}: the bounding box of level j's pseudogoals, widened, clipped to D.

    Parameters
    ----------
    level : LevelResult
        Level j (what is read: its ``nodes``, v_j of them, its pseudogoal mask ``goal``, at
        least one pseudogoal, and its region R_j, ``region`` (2, N)).
    lower, upper : ndarray, shape (N,)
        The domain D.
    margin : float
        Widening in node spacings of level j (``margin * node_spacing(v_j, R_j)`` per axis).

    Returns
    -------
    ndarray, shape (2, N)

    Notes
    -----
    Lampton, Valasek & Kumar (2011), Sec. 4; METHOD.md section 6 ("widened by a margin of about
    one node spacing of level j, clipped to D").
    """

    spacing = node_spacing(level.nodes.shape[0], level.region[0], level.region[1])
    return region_around(level.nodes[level.goal], lower, upper, margin * spacing)


def spacing_ratio(
    n_old: int, region_old: NDArray[np.float64], n_new: int, region_new: NDArray[np.float64]
) -> float:
    """Ratio of typical node spacings, new over old: ``(vol_new / n_new / (vol_old / n_old))**(1/N)``.

    The geometric mean over the axes of :func:`morphq.grid.regions.node_spacing`'s per-axis ratios.
    The reward of a move (eq. 10) is about the coefficient's gradient times the move's length,
    so Q values learned on level j are on a reward scale this ratio times larger than level
    j+1's (METHOD.md section 9); ``carry_over="scaled"`` multiplies by it.
    """
    ndim = region_old.shape[1]
    vol_old = float(np.prod(region_old[1] - region_old[0]))
    vol_new = float(np.prod(region_new[1] - region_new[0]))
    return float((vol_new / n_new / (vol_old / n_old)) ** (1.0 / ndim))


def idw_interpolate(
    old_points: NDArray[np.float64],
    old_values: NDArray[np.float64],
    old_mask: NDArray[np.bool_],
    new_points: NDArray[np.float64],
    k: int,
    power: float = 2.0,
) -> NDArray[np.float64]:
    """Inverse-distance weighting of a table of values, column by column.

    Parameters
    ----------
    old_points : ndarray, shape (n, N)
        Where the values are known (already normalised coordinates).
    old_values : ndarray, shape (n, A)
    old_mask : ndarray of bool, shape (n, A)
        Which entries are known; the others take no part.
    new_points : ndarray, shape (m, N)
    k : int
        Number of nearest old points (by Euclidean distance) considered for each new point.
    power : float
        Weights ``1 / d**power`` (Shepard 1968).

    Returns
    -------
    ndarray, shape (m, A)
        For each new point and column, the weighted mean over those of its k nearest old
        points whose entry is known; an old point at distance 0 with a known entry gives its
        value exactly (the nearest such one if several); 0 when none of the k is known.
    """

    k = min(check_int("k", k, 1, None), old_points.shape[0])
    idx, dist = k_nearest(old_points, new_points, k)
    vals = old_values[idx]  # (m, k, A)
    known = old_mask[idx]  # (m, k, A)
    exact = dist == 0.0
    with np.errstate(divide="ignore"):
        w = np.where(exact, 0.0, dist ** (-power))[:, :, None] * known
    wsum = w.sum(axis=1)
    out = np.where(wsum > 0, (w * vals).sum(axis=1) / np.where(wsum > 0, wsum, 1.0), 0.0)
    # a coincident old point with a known entry is reproduced exactly
    hit = exact[:, :, None] & known  # (m, k, A)
    any_hit = hit.any(axis=1)
    if np.any(any_hit):
        first = hit.argmax(axis=1)  # nearest coincident known point (query is sorted by d)
        picked = np.take_along_axis(vals, first[:, None, :], axis=1)[:, 0, :]
        out = np.where(any_hit, picked, out)
    result: NDArray[np.float64] = out
    return result


def carry_over(
    scheme: str,
    old: LevelResult,
    new_nodes: NDArray[np.float64],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    *,
    k: int = 4,
    ratio: float = 1.0,
) -> NDArray[np.float64]:
    """Initial Q table of level j+1 from level j's, action by action (METHOD.md section 6).

    Parameters
    ----------
    scheme : {"idw", "zero", "scaled"}
        ``"idw"``: inverse-distance weighting (power 2) over the ``k`` nearest level-j nodes in
        coordinates normalised by D; ``"zero"``: start from Q = 0 (no carry-over);
        ``"scaled"``: idw times ``ratio`` (:func:`spacing_ratio`, new over old).
    old : LevelResult
        Level j (what is read: its ``nodes``, ``q``, ``neighbors`` and pseudogoal mask ``goal``).
    new_nodes : ndarray, shape (m, N)
    lower, upper : ndarray, shape (N,)
        The domain D.
    k : int
        Nearest level-j nodes used by idw.
    ratio : float
        Scale factor of ``"scaled"``.

    Returns
    -------
    ndarray, shape (m, 2N), float64, C-contiguous

    Notes
    -----
    What is interpolated is level j's *learned* table: ``Q(s, a)`` at every move that exists
    at a non-goal node, and 0 for every action of a pseudogoal (a terminal state has value 0;
    its Q row is never updated). A move without a neighbour at an old node was never learned
    and takes no part. The paper (Sec. 7.1) says only that "the action-values for the new
    states are interpolated from the previous discretization".
    """
    m, n_act = new_nodes.shape[0], old.q.shape[1]
    if scheme == "zero":
        return np.zeros((m, n_act))
    if scheme not in ("idw", "scaled"):
        raise ValueError(f"scheme must be one of 'idw', 'zero', 'scaled', got {scheme!r}")
    span = upper - lower
    learned = np.where(old.goal[:, None], 0.0, old.q)
    known = (old.neighbors >= 0) | old.goal[:, None]
    out = idw_interpolate((old.nodes - lower) / span, learned, known, (new_nodes - lower) / span, k)
    if scheme == "scaled":
        out = out * ratio
    return np.ascontiguousarray(out)
