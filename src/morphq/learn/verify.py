"""Exact verification of the hierarchical controller, and where to add nodes when it fails.

The learned controller (METHOD.md section 7, :class:`morphq.learn.controller.HierarchicalController`)
is deterministic given the level-1 node nearest to the start shape, and every level's node
graph is finite, so its end-to-end success needs no sampling: it is

    sum over level-1 nodes i of  share(i) * [the controller succeeds from node i],

where ``share(i)`` is the fraction of D whose nearest level-1 node is i: the volume of i's
Voronoi cell (in the controller's metric, coordinates normalised by D's extents) clipped to D.
:func:`cell_shares` (:mod:`morphq.learn.cells`) computes those volumes (half-space intersection
and convex hull with Qhull, any dimension >= 2; interval lengths in 1-D), :func:`verify_controller` follows the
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

:func:`propose_nodes` (:mod:`morphq.learn.proposals`) turns failures into new node positions (between the two nodes of a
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
from itertools import pairwise
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import check_finite_array, check_int, check_range
from morphq.learn.cells import cell_shares
from morphq.learn.failures import Failure, Verification
from morphq.learn.qlearning_python import BOUNDARY, NO_ACTION, STEP_LIMIT, SUCCESS

if TYPE_CHECKING:
    from morphq.learn.mdp import GridMDP
    from morphq.learn.records import LevelResult

__all__ = [
    "CYCLE",
    "greedy_trace",
    "optimal_misses",
    "verify_controller",
]

#: A greedy trace's outcome beside a rollout's four (:mod:`morphq.learn.qlearning_python`): it
#: came back to a node before a pseudogoal, so it never reaches one.
CYCLE = 2


# --------------------------------------------------------------------------- greedy traces


def greedy_trace(
    policy: NDArray[np.int64], level: LevelResult | GridMDP, start: int, max_steps: int
) -> tuple[int, list[int]]:
    """Follow a greedy policy on a level from ``start``: the outcome and the nodes visited.

    What is read of ``level`` is its neighbour table and pseudogoal mask (``neighbors``,
    ``goal``).

    Returns
    -------
    outcome : int
        ``SUCCESS`` (1) reached a pseudogoal within ``max_steps`` moves; :data:`CYCLE` (2)
        entered a cycle (it revisits a node before a pseudogoal, so it never reaches one);
        ``BOUNDARY`` (-1) chose a move with no neighbour; ``NO_ACTION`` (-2) every move noted
        (policy -1); ``STEP_LIMIT`` (0) made ``max_steps`` moves on new nodes.
    path : list of int
        The nodes visited, ``start`` first. For a cycle it ends with the first repeated node.
    """
    neighbors, goal = level.neighbors, level.goal
    s = int(start)
    path = [s]
    seen = {s}
    steps = 0
    while not goal[s]:
        if steps >= max_steps:
            return STEP_LIMIT, path
        a = int(policy[s])
        if a < 0:
            return NO_ACTION, path
        t = int(neighbors[s, a])
        if t < 0:
            return BOUNDARY, path
        s = t
        path.append(s)
        steps += 1
        if s in seen and not goal[s]:
            return CYCLE, path
        seen.add(s)
    return SUCCESS, path


def _level_traces(
    lev: Any, max_steps: int, target: float
) -> tuple[NDArray[np.int64], NDArray[np.int64], list[list[int]]]:
    from morphq.learn.qlearning import greedy_policy

    policy = greedy_policy(lev.q, lev.noted)
    n = lev.nodes.shape[0]
    outcome = np.zeros(n, dtype=np.int64)
    end = np.zeros(n, dtype=np.int64)
    paths: list[list[int]] = []
    for s in range(n):
        o, path = greedy_trace(policy, lev, s, max_steps)
        outcome[s] = o
        end[s] = path[-1]
        paths.append(path)
    return outcome, end, paths


def _classify(
    outcome: int, path: list[int], values: NDArray[np.float64], target: float, goal_range: float
) -> tuple[str, tuple[int, ...]]:
    if outcome == CYCLE:
        first = path.index(path[-1])
        cycle = tuple(path[first:-1])
        if len(cycle) == 2:
            lo_side = values[list(cycle)] < target - goal_range
            hi_side = values[list(cycle)] > target + goal_range
            if lo_side.any() and hi_side.any():
                return "straddling_cycle", cycle
        return "cycle", cycle
    if outcome == BOUNDARY:
        return "dead_end", (path[-1],)
    if outcome == NO_ACTION:
        return "no_action", (path[-1],)
    return "step_limit", (path[-1],)


def _step_limits(max_steps: int | Sequence[int], m: int) -> list[int]:
    """One checked step limit per level, from one int or a sequence of ``m``."""
    if isinstance(max_steps, Sequence):
        steps = [check_int(f"max_steps[{j}]", s, 1) for j, s in enumerate(max_steps)]
        if len(steps) != m:
            raise ValueError(f"max_steps must be one int or one per level ({m}), got {steps}")
        return steps
    return [check_int("max_steps", max_steps, 1)] * m


Traces = tuple[NDArray[np.int64], NDArray[np.int64], list[list[int]]]


def _entry_outcomes(
    levels: Sequence[Any],
    traces: Sequence[Traces],
    handover: Sequence[NDArray[np.int64]],
    g: float,
    fr: float,
    big: int,
) -> tuple[list[NDArray[np.bool_]], list[NDArray[np.bool_]], list[NDArray[np.int64]]]:
    """Per level and entry node: success, success through the last level, and where it fails.

    Where it fails is encoded ``j * big + entry`` of the failing level (-1 when it succeeds);
    the levels are followed from the last one back, each handing over to the next.
    """
    m = len(levels)
    ok_last: list[NDArray[np.bool_]] = [np.zeros(0, bool)] * m
    ok_any: list[NDArray[np.bool_]] = [np.zeros(0, bool)] * m
    fail_at: list[NDArray[np.int64]] = [np.zeros(0, np.int64)] * m
    for j in range(m - 1, -1, -1):
        lev = levels[j]
        outcome, end, _ = traces[j]
        n = lev.nodes.shape[0]
        ok = np.zeros(n, bool)
        deep = np.zeros(n, bool)
        where = np.full(n, -1, dtype=np.int64)
        for s in range(n):
            if outcome[s] != SUCCESS:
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
    return ok_any, ok_last, fail_at


def _failures(
    levels: Sequence[Any],
    traces: Sequence[Traces],
    ok_first: NDArray[np.bool_],
    fail_first: NDArray[np.int64],
    big: int,
    shares: NDArray[np.float64],
    g: float,
    ranges: Sequence[float],
) -> list[Failure]:
    """The failing level-1 starts grouped by where they fail, classified, largest share first."""
    groups: dict[tuple[int, int], list[int]] = {}
    for i in np.flatnonzero(~ok_first):
        code = int(fail_first[i])
        groups.setdefault((code // big, code % big), []).append(int(i))
    failures = []
    for (j, entry), starts in groups.items():
        where_nodes: tuple[int, ...]
        outcome, end, paths = traces[j]
        path = paths[entry]
        if outcome[entry] == SUCCESS:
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
    return failures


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
        (:class:`morphq.learn.records.LevelResult`), coarsest first.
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
    from morphq.grid.nearest import nearest_nodes

    if len(levels) == 0:
        raise ValueError("levels must hold at least one learned level, got none")
    lo = check_finite_array("lower", lower, ndim=1)
    hi = check_finite_array("upper", upper, ndim=1)
    g = check_range("target", target)
    fr = check_range("final_range", final_range, 0.0, None)
    m = len(levels)
    steps = _step_limits(max_steps, m)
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
    big = max(int(x.nodes.shape[0]) for x in levels) + 1
    ok_any, ok_last, fail_at = _entry_outcomes(levels, traces, handover, g, fr, big)
    if shares is None:
        shares = cell_shares(levels[0].nodes, lo, hi)
    elif shares.shape != (levels[0].nodes.shape[0],):
        raise ValueError(
            f"shares must hold one value per level-1 node ({levels[0].nodes.shape[0]}), "
            f"got shape {shares.shape}"
        )
    failures = _failures(levels, traces, ok_any[0], fail_at[0], big, shares, g, ranges)
    level_succ = []
    for lev, (outcome, _, _) in zip(levels, traces, strict=True):
        nongoal = ~np.asarray(lev.goal, bool)
        level_succ.append(float(np.mean(outcome[nongoal] == SUCCESS)) if nongoal.any() else 1.0)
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


def optimal_misses(mdp: GridMDP, discount: float, max_steps: int) -> NDArray[np.int64]:
    """Non-goal nodes of a level's MDP from which the greedy policy of Q* (value iteration) fails.

    Q* is computed with the level's rewards (eq. 10) and discount (:func:`morphq.learn.value_iteration.value_iteration`);
    its greedy policy over the moves that exist (nothing noted) is followed from every non-goal
    node for at most ``max_steps`` moves.
    """
    from morphq.learn.value_iteration import value_iteration

    neighbors, goal = mdp.neighbors, mdp.goal
    qstar = value_iteration(mdp, discount, tol=1e-10)
    masked = np.where(neighbors >= 0, qstar, -np.inf)
    policy = np.argmax(masked, axis=1).astype(np.int64)
    policy = np.where((neighbors >= 0).any(axis=1), policy, -1)
    out = []
    for s in np.flatnonzero(~goal):
        o, _ = greedy_trace(policy, mdp, int(s), max_steps)
        if o != SUCCESS:
            out.append(int(s))
    return np.asarray(out, dtype=np.int64)
