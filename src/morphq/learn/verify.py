"""Exact verification of the hierarchical controller, and where to add nodes when it fails.

The learned controller (METHOD.md section 7, :class:`morphq.learn.controller.HierarchicalController`)
is deterministic given the level-1 node nearest to the start shape, and every level's node
graph is finite, so its end-to-end success needs no sampling: it is

    sum over level-1 nodes i of  share(i) * [the controller succeeds from node i],

where ``share(i)`` is the fraction of D whose nearest level-1 node is i: the volume of i's
Voronoi cell (in the controller's metric, coordinates normalised by D's extents) clipped to D.
:func:`cell_shares` computes those volumes (half-space intersection and convex hull with
Qhull, any dimension >= 2; interval lengths in 1-D), :func:`verify_controller` follows the
controller from every level-1 node and every entry node of the later levels and classifies
every failure:

- ``"straddling_cycle"``: the greedy policy alternates between two neighbours whose values
  lie on either side of the level's goal band (the failure METHOD.md section 9 describes);
- ``"cycle"``: any other cycle of the greedy policy (it never reaches a pseudogoal);
- ``"dead_end"``: the greedy move has no neighbour (it leaves the level's region or D);
- ``"no_action"``: every move at the node was noted as a boundary while learning;
- ``"step_limit"``: the rollout is still on new nodes after the level's step limit;
- ``"short"``: the last level that ran ended at one of its pseudogoals outside the final goal
  range (a later level found no pseudogoal, so the run stopped early).

:func:`propose_nodes` turns failures into new node positions (between the two nodes of a
cycle, around a dead end, along a path that runs out of steps); the driver
(:mod:`morphq.learn.driver`, :mod:`morphq.learn.repair`) adds them, rebuilds the level's graph, continues learning and
verifies again (failure-driven refinement, ``[refine]`` in the configuration).

:func:`optimal_misses` asks the question METHOD.md section 9 raises of a graph: from which
non-goal nodes does the greedy policy of the *optimal* discounted values Q* (value iteration,
:mod:`morphq.learn.value_iteration`) fail? Where it does, more learning cannot help; the graph needs nodes.

Everything here is a pure function of level arrays: no aerodynamics, no files.

References
----------
Lampton, Valasek & Kumar, J. Control Theory Appl. 9(3):431-439, 2011. Barber, Dobkin &
Huhdanpaa, "The Quickhull algorithm for convex hulls", ACM TOMS 22(4):469-483, 1996 (Qhull).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import pairwise
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import check_finite_array, check_int, check_range

__all__ = [
    "FAILURE_KINDS",
    "Failure",
    "Proposal",
    "Verification",
    "cell_shares",
    "cell_shares_sampled",
    "greedy_trace",
    "optimal_misses",
    "propose_nodes",
    "verify_controller",
]

#: Failure classes of :func:`verify_controller`, in the order they are reported.
FAILURE_KINDS: tuple[str, ...] = (
    "straddling_cycle",
    "cycle",
    "dead_end",
    "no_action",
    "step_limit",
    "short",
)

_SUCCESS, _CYCLE, _DEAD_END, _NO_ACTION, _STEP_LIMIT = 1, 2, -1, -2, 0


# --------------------------------------------------------------------------- Voronoi shares


def _unit(
    points: NDArray[np.float64], lower: NDArray[np.float64], upper: NDArray[np.float64]
) -> NDArray[np.float64]:
    out: NDArray[np.float64] = (points - lower) / (upper - lower)
    return out


def _interior_point(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """Chebyshev centre of {x : a x + b <= 0}, or None when it has no interior."""
    from scipy.optimize import linprog

    norms = np.linalg.norm(a, axis=1)
    ndim = a.shape[1]
    c = np.zeros(ndim + 1)
    c[-1] = -1.0
    res = linprog(
        c,
        A_ub=np.hstack([a, norms[:, None]]),
        b_ub=-b,
        bounds=[(None, None)] * ndim + [(0.0, None)],
        method="highs",
    )
    if res.status != 0 or res.x[-1] <= 1e-13:
        return None
    out: NDArray[np.float64] = res.x[:-1]
    return out


def cell_shares(nodes: ArrayLike, lower: ArrayLike, upper: ArrayLike) -> NDArray[np.float64]:
    """Fraction of the box D whose nearest node (normalised metric) is each node.

    Parameters
    ----------
    nodes : array_like, shape (n, N)
        Node coordinates in the units of D.
    lower, upper : array_like, shape (N,)
        The box D; distances are Euclidean in coordinates scaled to the unit cube, the metric
        of :func:`morphq.grid.neighbors.nearest_nodes`.

    Returns
    -------
    ndarray, shape (n,)
        The volume of each node's Voronoi cell clipped to D, over D's volume; the shares sum
        to 1 (to rounding). A node that repeats an earlier one gets 0 (ties go to the smaller
        index, as in the controller).

    Notes
    -----
    A cell is the intersection of the half-spaces ``(u_j - u_i) . x <= (|u_j|^2 - |u_i|^2)/2``
    over the node's Delaunay neighbours j (all other nodes when the triangulation is
    degenerate) with the unit cube; Qhull intersects them
    (:class:`scipy.spatial.HalfspaceIntersection`) and the convex hull of the vertices gives
    the volume. In 1-D the cells are intervals between midpoints.

    Examples
    --------
    >>> cell_shares([[0.25], [0.5]], [0.0], [1.0]).tolist()
    [0.375, 0.625]
    """
    from scipy.spatial import ConvexHull, HalfspaceIntersection, QhullError

    lo = check_finite_array("lower", lower, ndim=1)
    hi = check_finite_array("upper", upper, ndim=1)
    pts = check_finite_array("nodes", nodes, ndim=2)
    if pts.shape[1] != lo.size or hi.size != lo.size or np.any(hi <= lo):
        raise ValueError(
            f"nodes must be (n, {lo.size}) with lower < upper of size {lo.size}, got nodes "
            f"{pts.shape}, lower {lo.shape}, upper {hi.shape}"
        )
    n, ndim = pts.shape
    u = _unit(pts, lo, hi)
    shares = np.zeros(n)
    if n == 0:
        return shares
    _, first = np.unique(u, axis=0, return_index=True)
    keep = np.sort(first)  # the first of each group of equal nodes
    if keep.size == 1:
        shares[keep[0]] = 1.0
        return shares
    uk = u[keep]
    if ndim == 1:
        order = np.argsort(uk[:, 0], kind="stable")
        x = uk[order, 0]
        mids = np.concatenate([[0.0], 0.5 * (x[1:] + x[:-1]), [1.0]])
        mids = np.clip(mids, 0.0, 1.0)
        shares[keep[order]] = np.diff(mids)
        return shares
    eye = np.eye(ndim)
    box_a = np.vstack([-eye, eye])
    box_b = np.concatenate([np.zeros(ndim), -np.ones(ndim)])
    sq = np.einsum("ij,ij->i", uk, uk)
    m = uk.shape[0]
    neighbours: list[NDArray[np.int64]] | None = None
    if m >= ndim + 2:
        from scipy.spatial import Delaunay

        try:  # a cell is bounded by its Delaunay neighbours' bisectors (and the cube)
            indptr, indices = Delaunay(uk).vertex_neighbor_vertices
            neighbours = [indices[indptr[k] : indptr[k + 1]] for k in range(m)]
        except QhullError:  # degenerate (e.g. every node on one hyperplane): all nodes
            neighbours = None
    for k in range(m):
        others = np.arange(m) != k if neighbours is None else neighbours[k]
        a = np.vstack([uk[others] - uk[k], box_a])
        b = np.concatenate([-(sq[others] - sq[k]) / 2.0, box_b])
        inner = uk[k] + 1e-9 * (0.5 - uk[k])  # inside its own cell and inside the cube
        if not np.all(a @ inner + b < 0.0):
            found = _interior_point(a, b)
            if found is None:
                continue  # a cell without interior (measure zero)
            inner = found
        try:
            hs = HalfspaceIntersection(np.hstack([a, b[:, None]]), inner)
            shares[keep[k]] = ConvexHull(hs.intersections).volume
        except QhullError:
            found = _interior_point(a, b)
            if found is None:
                continue
            hs = HalfspaceIntersection(np.hstack([a, b[:, None]]), found)
            shares[keep[k]] = ConvexHull(hs.intersections).volume
    return shares


def cell_shares_sampled(
    nodes: ArrayLike, lower: ArrayLike, upper: ArrayLike, samples: int, rng: np.random.Generator
) -> NDArray[np.float64]:
    """Brute-force reference of :func:`cell_shares`: the fraction of ``samples`` uniform points
    of D whose nearest node (:func:`morphq.grid.neighbors.nearest_nodes`) is each node."""
    from morphq.grid.neighbors import nearest_nodes

    lo = check_finite_array("lower", lower, ndim=1)
    hi = check_finite_array("upper", upper, ndim=1)
    pts = check_finite_array("nodes", nodes, ndim=2)
    samples = check_int("samples", samples, 1, None)
    x = lo + rng.random((samples, lo.size)) * (hi - lo)
    idx = np.asarray(nearest_nodes(pts, x, lo, hi), dtype=np.int64).reshape(-1)
    return np.bincount(idx, minlength=pts.shape[0]) / samples


# --------------------------------------------------------------------------- greedy traces


def greedy_trace(
    policy: NDArray[np.int64],
    neighbors: NDArray[np.int64],
    goal: NDArray[np.bool_],
    start: int,
    max_steps: int,
) -> tuple[int, list[int]]:
    """Follow a greedy policy from ``start``: the outcome and the nodes visited.

    Returns
    -------
    outcome : int
        1 reached a pseudogoal within ``max_steps`` moves; 2 entered a cycle (it revisits a
        node before a pseudogoal, so it never reaches one); -1 chose a move with no neighbour;
        -2 every move noted (policy -1); 0 made ``max_steps`` moves on new nodes.
    path : list of int
        The nodes visited, ``start`` first. For a cycle it ends with the first repeated node.
    """
    s = int(start)
    path = [s]
    seen = {s}
    steps = 0
    while not goal[s]:
        if steps >= max_steps:
            return _STEP_LIMIT, path
        a = int(policy[s])
        if a < 0:
            return _NO_ACTION, path
        t = int(neighbors[s, a])
        if t < 0:
            return _DEAD_END, path
        s = t
        path.append(s)
        steps += 1
        if s in seen and not goal[s]:
            return _CYCLE, path
        seen.add(s)
    return _SUCCESS, path


# --------------------------------------------------------------------------- verification


@dataclass(frozen=True)
class Failure:
    """One way the controller fails, with the share of D that ends in it."""

    kind: str  # one of FAILURE_KINDS
    level: int  # 1-based level whose greedy rollout fails
    nodes: tuple[int, ...]  # where: the cycle's nodes, the dead-end node, or the last node
    entry: int  # node of that level where its rollout started
    share: float  # fraction of D (uniform shapes) whose controller run ends here
    starts: tuple[int, ...]  # the level-1 start nodes of those runs
    path: tuple[int, ...] = ()  # the failing level's rollout from ``entry``

    def to_dict(
        self, levels: Sequence[Any] | None = None, target: float | None = None
    ) -> dict[str, Any]:
        """JSON-ready fields; with the levels, also the coordinates and values of ``nodes``."""
        out: dict[str, Any] = {
            "kind": self.kind,
            "level": self.level,
            "nodes": list(self.nodes),
            "entry": self.entry,
            "share": self.share,
            "starts": len(self.starts),
        }
        if levels is not None:
            lev = levels[self.level - 1]
            out["coords"] = [[float(v) for v in lev.nodes[i]] for i in self.nodes]
            out["values"] = [float(lev.values[i]) for i in self.nodes]
        return out


@dataclass(frozen=True, eq=False)
class Verification:
    """The exact end-to-end figures of a controller (:func:`verify_controller`)."""

    end_to_end: float  # exact success from uniform shapes in D
    last_level: float  # exact share that succeeds through the last level's own policy
    shares: NDArray[np.float64]  # (v_1,) D-share of each level-1 node
    start_success: NDArray[np.bool_]  # (v_1,) controller succeeds from level-1 node i
    start_last_level: NDArray[np.bool_]  # (v_1,) ... and through the last level's policy
    failures: tuple[Failure, ...]  # largest share first
    level_success: tuple[float, ...]  # exact greedy success of each level over its non-goal nodes
    shares_sum: float = 1.0  # sum of the shares (1 to rounding; a check)
    extra: dict[str, Any] = field(default_factory=dict)

    def by_kind(self) -> dict[str, float]:
        """D-share of the failures of each kind (every kind of FAILURE_KINDS, 0 if none)."""
        out = dict.fromkeys(FAILURE_KINDS, 0.0)
        for f in self.failures:
            out[f.kind] += f.share
        return out

    def to_dict(
        self, levels: Sequence[Any] | None = None, max_failures: int = 20
    ) -> dict[str, Any]:
        """JSON-ready summary: the figures, the share per failure kind, the largest failures."""
        return {
            "end_to_end": self.end_to_end,
            "last_level": self.last_level,
            "failed_share": float(1.0 - self.end_to_end),
            "failing_starts": int(np.count_nonzero(~self.start_success)),
            "level_success": list(self.level_success),
            "failure_share": self.by_kind(),
            "failures": [f.to_dict(levels) for f in self.failures[:max_failures]],
            "failures_listed": min(len(self.failures), max_failures),
            "failures_total": len(self.failures),
        }


def _level_traces(
    lev: Any, max_steps: int, target: float
) -> tuple[NDArray[np.int64], NDArray[np.int64], list[list[int]]]:
    from morphq.learn.qlearning import greedy_policy

    policy = greedy_policy(np.ascontiguousarray(lev.q), np.ascontiguousarray(lev.noted))
    n = lev.nodes.shape[0]
    outcome = np.zeros(n, dtype=np.int64)
    end = np.zeros(n, dtype=np.int64)
    paths: list[list[int]] = []
    for s in range(n):
        o, path = greedy_trace(policy, lev.neighbors, lev.goal, s, max_steps)
        outcome[s] = o
        end[s] = path[-1]
        paths.append(path)
    return outcome, end, paths


def _classify(
    outcome: int, path: list[int], values: NDArray[np.float64], target: float, goal_range: float
) -> tuple[str, tuple[int, ...]]:
    if outcome == _CYCLE:
        first = path.index(path[-1])
        cycle = tuple(path[first:-1])
        if len(cycle) == 2:
            lo_side = values[list(cycle)] < target - goal_range
            hi_side = values[list(cycle)] > target + goal_range
            if lo_side.any() and hi_side.any():
                return "straddling_cycle", cycle
        return "cycle", cycle
    if outcome == _DEAD_END:
        return "dead_end", (path[-1],)
    if outcome == _NO_ACTION:
        return "no_action", (path[-1],)
    return "step_limit", (path[-1],)


def verify_controller(
    levels: Sequence[Any],
    lower: ArrayLike,
    upper: ArrayLike,
    target: float,
    final_range: float,
    max_steps: int | Sequence[int],
    goal_ranges: Sequence[float] | None = None,
    shares: NDArray[np.float64] | None = None,
) -> Verification:
    """Exact end-to-end success of the hierarchical controller, with its failures.

    Parameters
    ----------
    levels : sequence of level data
        Objects with ``nodes``, ``values``, ``neighbors``, ``q``, ``noted`` and ``goal``
        (:class:`morphq.learn.records.LevelResult`, :class:`morphq.experiment.rundir.LevelData`), coarsest first.
    lower, upper : array_like, shape (N,)
        The domain D.
    target, final_range : float
        Goal value g and final goal range gr_M.
    max_steps : int or sequence of int
        Step limit of each level's greedy rollout (one for all, or one per level).
    goal_ranges : sequence of float, optional
        Each level's goal range (to tell a cycle that straddles the level's band); by default
        read from each level's ``goal_range`` attribute.
    shares : ndarray, optional
        :func:`cell_shares` of the level-1 nodes, when already known (they depend only on
        the level-1 nodes and D).

    Returns
    -------
    Verification
        Its ``start_success`` equals :attr:`morphq.learn.controller.HierarchicalController.node_success`
        (the same controller, followed in plain Python with cycle detection).
    """
    from morphq.grid.neighbors import nearest_nodes

    if len(levels) == 0:
        raise ValueError("levels must hold at least one learned level, got none")
    lo = check_finite_array("lower", lower, ndim=1)
    hi = check_finite_array("upper", upper, ndim=1)
    g = check_range("target", target)
    fr = check_range("final_range", final_range, 0.0, None)
    m = len(levels)
    if isinstance(max_steps, Sequence):
        steps = [check_int(f"max_steps[{j}]", s, 1) for j, s in enumerate(max_steps)]
        if len(steps) != m:
            raise ValueError(f"max_steps must be one int or one per level ({m}), got {steps}")
    else:
        steps = [check_int("max_steps", max_steps, 1)] * m
    ranges = (
        [float(r) for r in goal_ranges]
        if goal_ranges is not None
        else [float(getattr(lev, "goal_range", fr)) for lev in levels]
    )
    traces = [_level_traces(lev, s, g) for lev, s in zip(levels, steps, strict=True)]
    handover = [
        np.asarray(nearest_nodes(b.nodes, a.nodes, lo, hi), dtype=np.int64).reshape(-1)
        for a, b in pairwise(levels)
    ]
    # per level and entry node: success, success through the last level, and where it fails
    ok_last: list[NDArray[np.bool_]] = [np.zeros(0, bool)] * m
    ok_any: list[NDArray[np.bool_]] = [np.zeros(0, bool)] * m
    fail_at: list[NDArray[np.int64]] = [np.zeros(0, np.int64)] * m  # (level index, entry) encoded
    for j in range(m - 1, -1, -1):
        lev = levels[j]
        outcome, end, _ = traces[j]
        n = lev.nodes.shape[0]
        ok = np.zeros(n, bool)
        deep = np.zeros(n, bool)
        where = np.full(n, -1, dtype=np.int64)  # encoded j * BIG + entry of the failing level
        big = max(int(x.nodes.shape[0]) for x in levels) + 1
        for s in range(n):
            if outcome[s] != _SUCCESS:
                where[s] = j * big + s
                continue
            e = int(end[s])
            if abs(lev.values[e] - g) <= fr:
                ok[s] = True
                deep[s] = j == m - 1
            elif j == m - 1:
                where[s] = j * big + s  # "short"
            else:
                t = int(handover[j][e])
                ok[s] = ok_any[j + 1][t]
                deep[s] = ok_last[j + 1][t]
                where[s] = fail_at[j + 1][t]
        ok_any[j], ok_last[j], fail_at[j] = ok, deep, where
    if shares is None:
        shares = cell_shares(levels[0].nodes, lo, hi)
    elif shares.shape != (levels[0].nodes.shape[0],):
        raise ValueError(
            f"shares must hold one value per level-1 node ({levels[0].nodes.shape[0]}), "
            f"got shape {shares.shape}"
        )
    big = max(int(x.nodes.shape[0]) for x in levels) + 1
    groups: dict[tuple[int, int], list[int]] = {}
    for i in np.flatnonzero(~ok_any[0]):
        code = int(fail_at[0][i])
        groups.setdefault((code // big, code % big), []).append(int(i))
    failures = []
    for (j, entry), starts in groups.items():
        where_nodes: tuple[int, ...]
        outcome, end, paths = traces[j]
        path = paths[entry]
        if outcome[entry] == _SUCCESS:
            kind, where_nodes = "short", (int(end[entry]),)
        else:
            kind, where_nodes = _classify(int(outcome[entry]), path, levels[j].values, g, ranges[j])
        failures.append(
            Failure(
                kind=kind,
                level=j + 1,
                nodes=tuple(int(x) for x in where_nodes),
                entry=int(entry),
                share=float(shares[starts].sum()),
                starts=tuple(starts),
                path=tuple(int(x) for x in path),
            )
        )
    failures.sort(key=lambda f: (-f.share, f.level, f.entry))
    level_succ = []
    for lev, (outcome, _, _) in zip(levels, traces, strict=True):
        nongoal = ~np.asarray(lev.goal, bool)
        level_succ.append(float(np.mean(outcome[nongoal] == _SUCCESS)) if nongoal.any() else 1.0)
    total = float(shares.sum())
    return Verification(
        end_to_end=float(np.clip(shares[ok_any[0]].sum() / total, 0.0, 1.0)),
        last_level=float(np.clip(shares[ok_last[0]].sum() / total, 0.0, 1.0)),
        shares=shares,
        start_success=ok_any[0].copy(),
        start_last_level=ok_last[0].copy(),
        failures=tuple(failures),
        level_success=tuple(level_succ),
        shares_sum=total,
    )


# --------------------------------------------------------------------------- the optimum


def optimal_misses(
    values: NDArray[np.float64],
    neighbors: NDArray[np.int64],
    goal: NDArray[np.bool_],
    target: float,
    discount: float,
    max_steps: int,
) -> NDArray[np.int64]:
    """Non-goal nodes from which the greedy policy of Q* (value iteration) fails.

    Q* is computed with the level's rewards (eq. 10) and discount (:func:`morphq.learn.value_iteration.value_iteration`);
    its greedy policy over the moves that exist (nothing noted) is followed from every non-goal
    node for at most ``max_steps`` moves.
    """
    from morphq.learn.mdp import reward_table
    from morphq.learn.value_iteration import value_iteration

    rewards = reward_table(values, neighbors, target)
    qstar = value_iteration(neighbors, rewards, goal, discount, tol=1e-10)
    masked = np.where(neighbors >= 0, qstar, -np.inf)
    policy = np.argmax(masked, axis=1).astype(np.int64)
    policy = np.where((neighbors >= 0).any(axis=1), policy, -1)
    out = []
    for s in np.flatnonzero(~goal):
        o, _ = greedy_trace(policy, neighbors, goal, int(s), max_steps)
        if o != _SUCCESS:
            out.append(int(s))
    return np.asarray(out, dtype=np.int64)


# --------------------------------------------------------------------------- where to add nodes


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
        u = _unit(np.asarray(lev.nodes, dtype=np.float64), lo, hi)
        reg = _unit(np.asarray(regions[f.level - 1], dtype=np.float64), lo, hi)
        vals = np.asarray(lev.values, dtype=np.float64)
        cands: list[tuple[NDArray[np.float64], tuple[int, ...]]] = []

        def newton(nodes: Sequence[int]) -> list[tuple[NDArray[np.float64], tuple[int, ...]]]:
            if target is None:
                return []
            pts = [(_band_point(u, vals, int(i), target, reg), (int(i),)) for i in nodes]  # noqa: B023
            return [(p, src) for p, src in pts if p is not None]

        if f.kind == "straddling_cycle" and target is not None:
            a, b = f.nodes
            t = float(np.clip((target - vals[a]) / (vals[b] - vals[a]), 0.0, 1.0))
            cands = [(u[a] + t * (u[b] - u[a]), (a, b))]
        elif f.kind in ("straddling_cycle", "cycle"):
            cyc = list(f.nodes)
            pairs = [(cyc[i], cyc[(i + 1) % len(cyc)]) for i in range(len(cyc))]
            if len(cyc) == 2:
                pairs = pairs[:1]
            cands = newton(cyc) + [(0.5 * (u[a] + u[b]), (a, b)) for a, b in pairs]
        elif f.kind in ("dead_end", "no_action"):
            s = f.nodes[0]
            cands = newton([s]) + [(p, (s,)) for p in _around(u, s, reg)]
        elif f.kind == "step_limit":
            path = list(f.path[-4:])
            cands = newton(path[-1:]) + [(0.5 * (u[a] + u[b]), (a, b)) for a, b in pairwise(path)]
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
