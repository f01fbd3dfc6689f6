"""The geometry checks of a coordinate contour: crossings, touching edges, spikes.

Used by :func:`morphq.aero.coords.normalise_contour` on a contour scaled to unit chord
(:func:`check_simple` raises the error naming the file lines).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def _orient(
    p: NDArray[np.float64], q: NDArray[np.float64], r: NDArray[np.float64]
) -> NDArray[np.float64]:
    return np.asarray(
        (q[:, 0] - p[:, 0]) * (r[:, 1] - p[:, 1]) - (q[:, 1] - p[:, 1]) * (r[:, 0] - p[:, 0])
    )


def _point_segment_distance(
    p: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Distance from each point p[k] to the segment a[k]-b[k]."""
    ab = b - a
    ap = p - a
    den = np.maximum(np.sum(ab * ab, axis=1), np.finfo(np.float64).tiny)
    t = np.clip(np.sum(ap * ab, axis=1) / den, 0.0, 1.0)
    d = ap - t[:, None] * ab
    return np.asarray(np.hypot(d[:, 0], d[:, 1]))


def _candidate_pairs(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.intp]:
    """Pairs (i, j), i < j, of segments a-b that may cross or touch (a superset).

    Two segments that meet have midpoints at most (l_i + l_j) / 2 <= max(l_i, l_j) apart, so
    each segment asks a k-d tree of the midpoints for those within its own length: every meeting
    pair is found by its longer segment, in about O(n log n) (one long edge does not make every
    pair a candidate, as one search radius for all would).
    """
    from scipy.spatial import cKDTree

    length = np.hypot(*(b - a).T)
    mid = 0.5 * (a + b)
    hits = cKDTree(mid).query_ball_point(mid, r=length * (1.0 + 1e-9) + 1e-15)
    counts = np.array([len(h) for h in hits], dtype=np.intp)
    if counts.sum() == 0:
        return np.zeros((0, 2), dtype=np.intp)
    first = np.repeat(np.arange(len(hits), dtype=np.intp), counts)
    second = np.concatenate([np.asarray(h, dtype=np.intp) for h in hits])
    pairs = np.sort(np.column_stack([first, second]), axis=1)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    return np.asarray(np.unique(pairs, axis=0), dtype=np.intp).reshape(-1, 2)


def _crossing_edges(closed: NDArray[np.float64]) -> tuple[int, int] | None:
    """First pair of non-adjacent edges of the closed polygon that properly cross."""
    a, b = closed[:-1], closed[1:]
    m = a.shape[0]
    pairs = _candidate_pairs(a, b)
    i, j = pairs[:, 0], pairs[:, 1]
    keep = (j - i > 1) & (j - i != m - 1)
    i, j = i[keep], j[keep]
    d1, d2 = _orient(a[i], b[i], a[j]), _orient(a[i], b[i], b[j])
    d3, d4 = _orient(a[j], b[j], a[i]), _orient(a[j], b[j], b[i])
    hit = np.flatnonzero((d1 * d2 < 0) & (d3 * d4 < 0))
    if hit.size == 0:
        return None
    k = hit[np.lexsort((j[hit], i[hit]))[0]]
    return int(i[k]), int(j[k])


def _touching_edges(u: NDArray[np.float64], rel_tol: float) -> tuple[int, int, float] | None:
    """First pair of non-adjacent edges of the open polyline ``u`` that touch or overlap.

    Edges i and j (i < j - 1) touch when their distance (for segments that do not cross, the
    least distance from an end of one to the other) is below ``rel_tol`` times the shorter of
    the two. Not tested: the first and last edges, which meet across the trailing-edge gap, and
    pairs that both lie within :data:`TE_REGION` chords (along the contour) of the trailing
    edge, since the two surfaces of a cusped trailing edge approach each other faster than the
    panels shrink (the crossing test still covers them). Returns (i, j, distance / shorter
    length) or None.
    """
    a, b = u[:-1], u[1:]
    m = a.shape[0]
    length = np.hypot(*(b - a).T)
    arc = np.concatenate([[0.0], np.cumsum(length)])
    near_start = arc[1:] <= TE_REGION
    near_end = arc[-1] - arc[:-1] <= TE_REGION
    pairs = _candidate_pairs(a, b)
    i, j = pairs[:, 0], pairs[:, 1]
    keep = (j - i > 1) & ~((i == 0) & (j == m - 1)) & ~(near_start[i] & near_end[j])
    i, j = i[keep], j[keep]
    dist = np.minimum(
        np.minimum(
            _point_segment_distance(a[i], a[j], b[j]), _point_segment_distance(b[i], a[j], b[j])
        ),
        np.minimum(
            _point_segment_distance(a[j], a[i], b[i]), _point_segment_distance(b[j], a[i], b[i])
        ),
    )
    ratio = dist / np.minimum(length[i], length[j])
    hit = np.flatnonzero(ratio < rel_tol)
    if hit.size == 0:
        return None
    k = hit[np.lexsort((j[hit], i[hit]))[0]]
    return int(i[k]), int(j[k]), float(ratio[k])


def _spike(u: NDArray[np.float64]) -> tuple[int, float, bool] | None:
    """First node (not a trailing-edge node) where the contour spikes or folds back.

    A spike: the contour turns by more than 90 deg at a node whose two edges are both more than
    :data:`SPIKE_RATIO` times longer than the edges next to them (a point far off the curve
    through its neighbours), or it turns back by more than :data:`MAX_TURN_DEG` (folds back
    on itself). Returns (node index, turn in degrees, whether it folds back) or None.
    """
    d = np.diff(u, axis=0)
    length = np.hypot(*d.T)
    d1, d2 = d[:-1], d[1:]
    cos = np.sum(d1 * d2, axis=1) / (length[:-1] * length[1:])
    turn = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))  # turn[k] at node k + 1
    before = np.concatenate([[0.0], length[:-2]])  # edge before the node's incoming edge
    after = np.concatenate([length[2:], [0.0]])  # edge after its outgoing edge
    long_edges = np.minimum(length[:-1], length[1:]) > SPIKE_RATIO * np.maximum(before, after)
    bad = np.flatnonzero((turn > MAX_TURN_DEG) | ((turn > 90.0) & long_edges))
    if bad.size == 0:
        return None
    k = int(bad[0])
    return k + 1, float(turn[k]), bool(turn[k] > MAX_TURN_DEG)


#: Accepted chord length, in the file's units (a file in metres, millimetres or inches passes;
#: one scaled by 1e-200 or 1e160 is a degenerate file, not an airfoil).
CHORD_RANGE = (1e-6, 1e6)
#: Non-adjacent edges closer than this fraction of the shorter one touch (a contour listed
#: twice, a repeated point, a spike that comes back along itself).
TOUCH_TOL = 1e-4
#: Arc length from the trailing edge, in chords, within which the two surfaces may come
#: arbitrarily close (cusped trailing edges); see :func:`_touching_edges`.
TE_REGION = 0.02
#: Largest turn of the contour at one node, degrees, away from the trailing edge (a fold-back).
MAX_TURN_DEG = 179.9
#: A node where the contour turns by more than 90 deg is a spike when both its edges are this
#: many times longer than the edges beyond them.
SPIKE_RATIO = 4.0
#: Consecutive points closer than this (chords) are repeated points.
MIN_STEP = 1e-10


def check_simple(u: NDArray[np.float64], source: str, where: list[int]) -> None:
    """Raise ValueError naming the lines where the unit-chord contour u (N, 2) is not simple.

    It must not cross itself (the trailing-edge gap's edge included), touch itself (non-adjacent
    edges closer than :data:`TOUCH_TOL` of their length) or spike (:func:`_spike`); ``where``
    holds the file line of each point.
    """
    n = u.shape[0]
    # simple polygon: no crossing between non-adjacent edges, the TE-gap edge included
    crossing = _crossing_edges(np.concatenate([u, u[:1]]))
    if crossing is not None:
        i, j = crossing
        raise ValueError(
            f"{source} is self-intersecting: the edge from line {where[i]} crosses the edge "
            f"from line {where[j % n]}"
        )
    touch = _touching_edges(u, TOUCH_TOL)
    if touch is not None:
        i, j, ratio = touch
        raise ValueError(
            f"{source} touches itself: the edge from line {where[i]} to {where[i + 1]} and the "
            f"edge from line {where[j]} to {where[j + 1]} are {ratio:.2g} of their length apart "
            f"(at least {TOUCH_TOL:g} allowed; a contour listed twice, a repeated point or a "
            "spike)"
        )
    spike = _spike(u)
    if spike is not None:
        k, turn, folds = spike
        what = (
            f"folds back on itself (turns by {turn:.3f} deg, at most {MAX_TURN_DEG:g} allowed)"
            if folds
            else f"turns by {turn:.1f} deg to and from a point off the curve through its "
            f"neighbours (a turn above 90 deg only between edges at most {SPIKE_RATIO:g} times "
            "longer than the ones beyond)"
        )
        raise ValueError(f"{source} line {where[k]}: a spike, the contour {what}")
