"""Failure-driven refinement: add nodes where the verified controller fails, learn on, repeat.

(Not :mod:`morphq.learn.refine`, which builds the next level's region and carries Q over.)

Ours, not the paper's (``[refine] enabled = true``; the ``paper`` configuration keeps it off).
After the last level, :func:`refine_levels` verifies the whole hierarchical controller exactly
(:func:`morphq.learn.verify.verify_controller`). While its end-to-end success is below
``refine.target`` and budget remains, one round:

1. takes the failures, largest D-share first, and asks :func:`morphq.learn.proposals.propose_nodes` for
   new nodes of the failing level (where c crosses the goal between the two nodes of a
   straddling cycle; a Newton step onto c = g from the nodes of another cycle, a dead end or
   a path that runs out of steps; then midpoints and points around a dead end), at most
   ``refine.nodes_per_round`` per level;
2. for each such level, coarsest first: evaluates the goal coefficient at the new nodes (the
   driver's ``evaluate``), rebuilds the level's directional-neighbour table over all its nodes,
   gives the new nodes Q values as the carry-over does (``multiresolution.carry_over``, from
   this level's current Q; "zero" gives 0), keeps the old nodes' Q, keeps a noted boundary
   only where the move still has no neighbour, and continues Q-learning with the level's
   settings (from the one learning generator) in batches of ``stopping.pause_every``
   episodes until the level's exact greedy success reaches that of the optimal policy Q* on
   the new graph and the greedy policy no longer changes over a batch, or ``refine.episodes``
   are spent;
3. verifies again.

It stops at the target, or when ``refine.max_rounds``, ``refine.max_nodes`` or
``refine.max_episodes`` is spent, or when no failure yields a new node. Each round is
recorded (:class:`RefineRound`); the levels keep an ``added_round`` array (0 for the
original nodes, r for a node added in round r).

Value iteration (:func:`morphq.learn.verify.optimal_misses`) is run on every refined graph: the
record says from how many non-goal nodes the greedy policy of Q* itself fails there, so a
miss of the discounted optimum is reported and met with nodes, not with a per-seed discount.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from morphq.grid.neighbors import directional_neighbors
from morphq.learn.failures import Verification
from morphq.learn.mdp import GridMDP, make_mdp
from morphq.learn.proposals import Proposal, propose_nodes
from morphq.learn.qlearning import greedy_policy, run_episodes
from morphq.learn.refine import carry_over
from morphq.learn.stopping import policy_change
from morphq.learn.verify import optimal_misses, verify_controller

__all__ = ["RefineRound", "Refinement", "refine_levels"]


@dataclass(frozen=True)
class RefineRound:
    """One level refined in one round."""

    round: int  # 1-based
    level: int  # 1-based
    points: tuple[tuple[float, ...], ...]  # the added nodes, in the units of D
    reasons: tuple[str, ...]  # the failure kind behind each
    sources: tuple[tuple[int, ...], ...]  # the level's nodes each was derived from
    first_index: int  # index of the first added node in the level's node array
    nodes_after: int  # the level's node count after the round
    pseudogoals_after: int
    episodes: int  # learning episodes of the round on this level
    aero_evaluations: int
    optimum_misses: int  # non-goal nodes where the greedy policy of Q* fails on the new graph
    level_success: float  # exact greedy success over the level's non-goal nodes after learning
    end_to_end_before: float  # exact end-to-end success before the round


@dataclass(frozen=True)
class Refinement:
    """What :func:`refine_levels` did."""

    rounds: tuple[RefineRound, ...]
    history: tuple[float, ...]  # exact end-to-end success before round 1, after each round
    stop_reason: str  # "target" | "rounds" | "nodes" | "episodes" | "no_proposals"
    nodes_added: int
    episodes: int
    aero_evaluations: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready record (summary.json ``refinement``; see docs/results.md)."""
        return {
            "stop_reason": self.stop_reason,
            "nodes_added": self.nodes_added,
            "episodes": self.episodes,
            "aero_evaluations": self.aero_evaluations,
            "end_to_end_history": list(self.history),
            "rounds": [
                {
                    "round": r.round,
                    "level": r.level,
                    "added": len(r.points),
                    "first_index": r.first_index,
                    "points": [list(p) for p in r.points],
                    "reasons": list(r.reasons),
                    "sources": [list(s) for s in r.sources],
                    "nodes_after": r.nodes_after,
                    "pseudogoals_after": r.pseudogoals_after,
                    "episodes": r.episodes,
                    "aero_evaluations": r.aero_evaluations,
                    "optimum_misses": r.optimum_misses,
                    "level_success": r.level_success,
                    "end_to_end_before": r.end_to_end_before,
                }
                for r in self.rounds
            ],
        }


def _verify(
    levels: Sequence[Any],
    config: Any,
    lower: Any,
    upper: Any,
    cache: dict[int, NDArray[np.float64]],
) -> Verification:
    """Verify; the level-1 shares are kept in ``cache`` by node count (nodes are only added)."""
    from morphq.learn.cells import cell_shares

    ranges = config.goal_ranges()
    steps = [config.level_learning(j).max_steps for j in range(1, len(levels) + 1)]
    n1 = int(levels[0].nodes.shape[0])
    if n1 not in cache:
        cache.clear()
        cache[n1] = cell_shares(levels[0].nodes, lower, upper)
    return verify_controller(
        levels,
        lower,
        upper,
        config.goal.target,
        ranges[-1],
        steps,
        goal_ranges=[lev.goal_range for lev in levels],
        shares=cache[n1],
    )


def _exact_level_success(
    q: NDArray[np.float64], noted: NDArray[np.bool_], mdp: Any, max_steps: int
) -> float:
    from morphq.learn.stopping import exact_success

    return exact_success(mdp.agent(q, noted), mdp.nongoal, max_steps).success


def _grown_arrays(
    lev: Any,
    pts: NDArray[np.float64],
    values_new: NDArray[np.float64],
    config: Any,
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
) -> tuple[
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.int64],
    NDArray[np.float64],
    NDArray[np.bool_],
]:
    """A level's nodes, values, neighbour table, Q (carried over to ``pts``) and noted moves,
    with the new nodes ``pts`` appended."""
    nodes = np.vstack([lev.nodes, pts])
    values = np.concatenate([lev.values, np.asarray(values_new, dtype=np.float64)])
    neighbors = np.ascontiguousarray(directional_neighbors(nodes, lower, upper), dtype=np.int64)
    q_new = carry_over(
        config.multiresolution.carry_over,
        lev,
        pts,
        lower,
        upper,
        k=config.multiresolution.idw_neighbors,
        ratio=1.0,
    )
    q = np.ascontiguousarray(np.vstack([lev.q, q_new]))
    noted = np.vstack([lev.noted, np.zeros((pts.shape[0], q.shape[1]), dtype=np.bool_)])
    noted = np.ascontiguousarray(noted & (neighbors < 0))
    return nodes, values, neighbors, q, noted


def _relearn(
    q: NDArray[np.float64],
    noted: NDArray[np.bool_],
    mdp: GridMDP,
    lc: Any,
    config: Any,
    optimum: float,
    spent: int,
    rng: np.random.Generator,
) -> tuple[int, float]:
    """Continue learning a grown level (``q``, ``noted`` in place) until its exact greedy
    success matches ``optimum`` with a settled policy, or the episode budgets run out
    (``spent`` episodes of the refinement already used); the episodes run and the success."""
    rc, st = config.refine, config.stopping
    policy = greedy_policy(q, noted)
    episodes = 0
    success = _exact_level_success(q, noted, mdp, lc.max_steps)
    if mdp.nongoal.size:
        while episodes < rc.episodes and spent + episodes < rc.max_episodes:
            batch = min(st.pause_every, rc.episodes - episodes)
            run_episodes(mdp.agent(q, noted), mdp.episodes(batch, lc), rng)
            new_policy = greedy_policy(q, noted)
            episodes += batch
            delta = policy_change(policy, new_policy, mdp.nongoal)
            policy = new_policy
            success = _exact_level_success(q, noted, mdp, lc.max_steps)
            # learned as well as the optimum on the new graph, and settled
            if success >= optimum - 1e-12 and delta == 0.0:
                break
    return episodes, success


def _grow_level(
    lev: Any,
    j: int,
    mine: Sequence[Proposal],
    rnd: int,
    before: float,
    config: Any,
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    evaluate: Callable[[NDArray[np.float64]], tuple[NDArray[np.float64], int]],
    spent: int,
    rng: np.random.Generator,
) -> tuple[Any, RefineRound]:
    """Level ``j`` with the proposed nodes ``mine`` added and learned again, and the round's record."""
    target = config.goal.target
    lc = config.level_learning(j)
    pts = np.array([p.point for p in mine], dtype=np.float64)
    values_new, evals = evaluate(pts)
    n_old = lev.nodes.shape[0]
    nodes, values, neighbors, q, noted = _grown_arrays(lev, pts, values_new, config, lower, upper)
    mdp = make_mdp(values, neighbors, target, lev.goal_range)
    misses = optimal_misses(mdp, lc.discount, lc.max_steps)
    optimum = 1.0 - misses.size / max(int(mdp.nongoal.size), 1)
    episodes, success = _relearn(q, noted, mdp, lc, config, optimum, spent, rng)
    prev_round = getattr(lev, "added_round", None)
    if prev_round is None:
        prev_round = np.zeros(n_old, dtype=np.int64)
    added_round = np.concatenate([prev_round, np.full(pts.shape[0], rnd, np.int64)])
    grown = dataclasses.replace(
        lev,
        nodes=nodes,
        values=values,
        neighbors=neighbors,
        q=q.copy(),
        noted=noted.copy(),
        goal=mdp.goal.copy(),
        pseudogoals=int(np.count_nonzero(mdp.goal)),
        added_round=added_round,
        refine_episodes=int(getattr(lev, "refine_episodes", 0)) + episodes,
        refine_aero_evaluations=int(getattr(lev, "refine_aero_evaluations", 0)) + evals,
    )
    record = RefineRound(
        round=rnd,
        level=j,
        points=tuple(tuple(float(v) for v in p) for p in pts),
        reasons=tuple(p.reason for p in mine),
        sources=tuple(p.source for p in mine),
        first_index=n_old,
        nodes_after=int(nodes.shape[0]),
        pseudogoals_after=int(np.count_nonzero(mdp.goal)),
        episodes=episodes,
        aero_evaluations=int(evals),
        optimum_misses=int(misses.size),
        level_success=float(success),
        end_to_end_before=before,
    )
    return grown, record


def refine_levels(
    levels: Sequence[Any],
    config: Any,
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    evaluate: Callable[[NDArray[np.float64]], tuple[NDArray[np.float64], int]],
    rng: np.random.Generator,
    progress: Callable[[RefineRound, float], None] | None = None,
) -> tuple[tuple[Any, ...], Refinement, Verification]:
    """Refine the learned levels until the verified controller reaches ``config.refine.target``.

    Parameters
    ----------
    levels : sequence of LevelResult
        The learned levels (:mod:`morphq.learn.records`); not modified (new results are returned).
    config : ExperimentConfig
    lower, upper : ndarray, shape (N,)
        The domain D.
    evaluate : callable
        ``evaluate(points (m, N)) -> (values (m,), evaluations)``: the goal coefficient at new
        nodes and the number of model evaluations it cost.
    rng : numpy.random.Generator
        The learning generator (episodes of the refined levels).
    progress : callable, optional
        Called after each refined level with the round's record and the exact end-to-end
        success before the round.

    Returns
    -------
    levels : tuple of LevelResult
        With the added nodes (``added_round``, ``refine_episodes``, ``refine_aero_evaluations``).
    refinement : Refinement
    verification : Verification
        Of the returned levels.
    """
    rc = config.refine
    target = config.goal.target
    work = list(levels)
    rounds: list[RefineRound] = []
    shares_cache: dict[int, NDArray[np.float64]] = {}
    ver = _verify(work, config, lower, upper, shares_cache)
    history = [ver.end_to_end]
    added_total = episodes_total = evals_total = 0
    stop = "rounds"
    for rnd in range(1, rc.max_rounds + 1):
        if ver.end_to_end >= rc.target:
            stop = "target"
            break
        if added_total >= rc.max_nodes:
            stop = "nodes"
            break
        if episodes_total >= rc.max_episodes:
            stop = "episodes"
            break
        limit = min(rc.nodes_per_round, rc.max_nodes - added_total)
        proposals = propose_nodes(
            ver.failures, work, [lev.region for lev in work], lower, upper, limit, target=target
        )
        if not proposals:
            stop = "no_proposals"
            break
        before = ver.end_to_end
        for j in sorted({p.level for p in proposals}):
            mine = [p for p in proposals if p.level == j][: rc.max_nodes - added_total]
            if not mine:
                continue
            work[j - 1], record = _grow_level(
                work[j - 1],
                j,
                mine,
                rnd,
                before,
                config,
                lower,
                upper,
                evaluate,
                episodes_total,
                rng,
            )
            rounds.append(record)
            added_total += len(mine)
            episodes_total += record.episodes
            evals_total += record.aero_evaluations
            if progress is not None:
                progress(record, before)
        ver = _verify(work, config, lower, upper, shares_cache)
        history.append(ver.end_to_end)
    else:
        stop = "target" if ver.end_to_end >= rc.target else "rounds"
    if stop == "rounds" and ver.end_to_end >= rc.target:
        stop = "target"
    if math.isnan(ver.end_to_end):  # pragma: no cover - shares always sum to 1
        stop = "no_proposals"
    refinement = Refinement(
        rounds=tuple(rounds),
        history=tuple(history),
        stop_reason=stop,
        nodes_added=added_total,
        episodes=episodes_total,
        aero_evaluations=evals_total,
    )
    return tuple(work), refinement, ver
