"""Where to add nodes when the controller fails (failure-driven refinement).

:func:`propose_nodes` turns the failures of :func:`morphq.learn.verify.verify_controller` into
new node positions: between the two nodes of a cycle, around a dead end, along a path that runs
out of steps, and (given the goal value) where the level's values predict the goal. The driver
(:mod:`morphq.learn.driver`, :mod:`morphq.learn.repair`) adds them, rebuilds the level's graph,
continues learning and verifies again (``[refine]`` in the configuration).

Everything here is a pure function of level arrays: no aerodynamics, no files.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import pairwise
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import check_finite_array, check_int
from morphq.learn.cells import unit_coordinates
from morphq.learn.failures import Failure

__all__ = ["Proposal", "propose_nodes"]


@dataclass(frozen=True)
class Proposal:
    """A node to add to a level, and why."""

    level: int  # 1-based
    point: tuple[float, ...]  # coordinates in the units of D
    reason: str  # the failure kind that asked for it
    source: tuple[int, ...]  # the level's nodes it was derived from
    share: float  # D-share of the failure it addresses

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {
            "level": self.level,
            "point": list(self.point),
            "reason": self.reason,
            "source": list(self.source),
            "share": self.share,
        }


def _around(
    u: NDArray[np.float64], s: int, region_u: NDArray[np.float64]
) -> list[NDArray[np.float64]]:
    """Points half the nearest-node distance from node s along each axis, inside the region."""
    d = np.sqrt(((u - u[s]) ** 2).sum(axis=1))
    d[s] = np.inf
    h = 0.5 * float(d.min()) if np.isfinite(d.min()) else 0.05
    out = []
    for k in range(u.shape[1]):
        for sign in (-1.0, 1.0):
            p = u[s].copy()
            p[k] = np.clip(p[k] + sign * h, region_u[0, k], region_u[1, k])
            out.append(p)
    return out


def _band_point(
    u: NDArray[np.float64],
    values: NDArray[np.float64],
    s: int,
    target: float,
    region_u: NDArray[np.float64],
) -> NDArray[np.float64] | None:
    """One Newton step from node s onto the goal c = target, with the local gradient of c fitted
    by least squares to the node's nearest neighbours (normalised coordinates), in the region."""
    n, ndim = u.shape
    k = min(n - 1, 3 * ndim + 1)
    if k < ndim:
        return None
    d = ((u - u[s]) ** 2).sum(axis=1)
    d[s] = np.inf
    near = np.argsort(d, kind="stable")[:k]
    grad, *_ = np.linalg.lstsq(u[near] - u[s], values[near] - values[s], rcond=None)
    g2 = float(grad @ grad)
    if not np.isfinite(g2) or g2 <= 0.0:
        return None
    p = u[s] - (values[s] - target) * grad / g2
    out: NDArray[np.float64] = np.clip(p, region_u[0], region_u[1])
    return out


Candidate = tuple[NDArray[np.float64], tuple[int, ...]]


def _newton(
    u: NDArray[np.float64],
    vals: NDArray[np.float64],
    reg: NDArray[np.float64],
    target: float | None,
    nodes: Sequence[int],
) -> list[Candidate]:
    """:func:`_band_point` from each of ``nodes`` (none without a target), with its source."""
    if target is None:
        return []
    pts = [(_band_point(u, vals, int(i), target, reg), (int(i),)) for i in nodes]
    return [(p, src) for p, src in pts if p is not None]


def _candidates(
    f: Failure,
    u: NDArray[np.float64],
    vals: NDArray[np.float64],
    reg: NDArray[np.float64],
    target: float | None,
) -> list[Candidate]:
    """Candidate points (normalised) for one failure, best first, with their source nodes."""
    cands: list[Candidate] = []
    if f.kind == "straddling_cycle" and target is not None:
        a, b = f.nodes
        t = float(np.clip((target - vals[a]) / (vals[b] - vals[a]), 0.0, 1.0))
        cands = [(u[a] + t * (u[b] - u[a]), (a, b))]
    elif f.kind in ("straddling_cycle", "cycle"):
        cyc = list(f.nodes)
        pairs = [(cyc[i], cyc[(i + 1) % len(cyc)]) for i in range(len(cyc))]
        if len(cyc) == 2:
            pairs = pairs[:1]
        cands = _newton(u, vals, reg, target, cyc) + [
            (0.5 * (u[a] + u[b]), (a, b)) for a, b in pairs
        ]
    elif f.kind in ("dead_end", "no_action"):
        s = f.nodes[0]
        cands = _newton(u, vals, reg, target, [s]) + [(p, (s,)) for p in _around(u, s, reg)]
    elif f.kind == "step_limit":
        path = list(f.path[-4:])
        cands = _newton(u, vals, reg, target, path[-1:]) + [
            (0.5 * (u[a] + u[b]), (a, b)) for a, b in pairwise(path)
        ]
    return cands


def propose_nodes(
    failures: Sequence[Failure],
    levels: Sequence[Any],
    regions: Sequence[ArrayLike],
    lower: ArrayLike,
    upper: ArrayLike,
    limit: int,
    *,
    target: float | None = None,
    min_distance: float = 1e-6,
) -> list[Proposal]:
    """New node positions where the controller fails, largest failure share first.

    Parameters
    ----------
    failures : sequence of Failure
        From :func:`verify_controller`.
    levels : sequence of level data
        The levels (``nodes`` in the units of D).
    regions : sequence of (2, N) arrays
        Each level's region R_j; new nodes stay inside it.
    lower, upper : array_like
        The domain D (distances are measured in its normalised coordinates).
    limit : int
        At most this many proposals per level.
    target : float, optional
        The goal value g. With it, a node is also put where the level's values predict the
        goal: on the segment of a straddling 2-cycle where c crosses g (linear interpolation),
        and one Newton step onto c = g from each node of another cycle, a dead end or the end
        of a path that runs out of steps (local gradient fitted to the nearest nodes).
    min_distance : float
        A point closer than this (normalised) to a node of its level or to an earlier
        proposal is dropped.

    Returns
    -------
    list of Proposal

    Notes
    -----
    - a cycle (straddling the band or not): the midpoint of each pair of consecutive cycle
      nodes, so that bisection eventually puts a node inside the band between them;
    - a dead end or a node with every move noted: four (2N) points around it at half its
      nearest-node distance, along the axes, clipped to the region;
    - a step limit: the midpoints of the last few moves of the path;
    - ``short`` (only for levels built outside the driver, which always runs a level after a
      level with pseudogoals): nothing.
    """
    lo = check_finite_array("lower", lower, ndim=1)
    hi = check_finite_array("upper", upper, ndim=1)
    limit = check_int("limit", limit, 0, None)
    per_level: dict[int, list[Proposal]] = {}
    kept: dict[int, list[NDArray[np.float64]]] = {}
    for f in failures:
        lev = levels[f.level - 1]
        u = unit_coordinates(np.asarray(lev.nodes, dtype=np.float64), lo, hi)
        reg = unit_coordinates(np.asarray(regions[f.level - 1], dtype=np.float64), lo, hi)
        vals = np.asarray(lev.values, dtype=np.float64)
        cands = _candidates(f, u, vals, reg, target)
        out = per_level.setdefault(f.level, [])
        have = kept.setdefault(f.level, [])
        for p, src in cands:
            if len(out) >= limit:
                break
            if np.min(np.sqrt(((u - p) ** 2).sum(axis=1))) < min_distance:
                continue
            if any(np.sqrt(((q - p) ** 2).sum()) < min_distance for q in have):
                continue
            have.append(p)
            point = tuple(float(v) for v in lo + p * (hi - lo))
            out.append(Proposal(f.level, point, f.kind, tuple(int(x) for x in src), f.share))
    return [p for j in sorted(per_level) for p in per_level[j]]
