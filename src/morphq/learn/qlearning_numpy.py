"""The greedy policy, greedy rollouts and the Monte Carlo count of successes as NumPy array
operations: the path :mod:`morphq.learn.qlearning` takes for levels small enough that it is as
fast as the compiled kernels (:mod:`morphq.learn.qlearning_kernels`), so that a first run
need not compile those (issue 21; :mod:`morphq.experiment.compiling`).

The same results as the kernels, exactly (integers; tested against them and against the
plain twins of :mod:`morphq.learn.qlearning_python`), and the same random draws:

- the greedy action is the first maximum of Q over the moves not noted (``np.argmax`` of Q
  with the noted moves at ``-inf``: Q is finite), -1 where every move is noted;
- a greedy rollout is a walk on the policy's graph: each node has one successor (its greedy
  move's neighbour), and the nodes where the walk stops (pseudogoals, and the nodes whose
  greedy move is noted or has no neighbour) are made their own successor. The node reached
  after t moves is then the t-th power of the successor map, computed by repeated squaring
  for every start at once (:func:`_powers`), and the number of moves to the first stop by
  binary lifting over those powers, in O(m log max_steps) array operations for m starts;
- the Monte Carlo count draws its starts as ``floor(k * rng.random())`` clamped to k - 1,
  ``rollouts`` draws in one ``rng.random(rollouts)`` (the same numbers, one after another,
  as the kernel's one-at-a-time draws; none for one start).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from morphq.learn.qlearning_python import Agent

__all__ = ["greedy_policy_np", "monte_carlo_successes_np", "rollout_outcomes_np"]

#: Outcome codes (those of :mod:`morphq.learn.qlearning_python`)
_SUCCESS, _STEP_LIMIT, _BOUNDARY, _NO_ACTION = 1, 0, -1, -2


def greedy_policy_np(q: NDArray[np.float64], noted: NDArray[np.bool_]) -> NDArray[np.int64]:
    """The greedy action of every node (finite ``q``): the lowest index among the largest Q
    of the moves not noted; -1 where every move is noted."""
    out: NDArray[np.int64] = np.where(noted, -np.inf, q).argmax(axis=1).astype(np.int64)
    out[noted.all(axis=1)] = -1
    return out


def _successors(agent: Agent) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_]]:
    """(policy, successor, stop): the greedy policy, each node's greedy neighbour (itself at a
    stop) and the stops (a pseudogoal, a greedy move noted or without a neighbour)."""
    q, noted, neighbors, goal = agent
    n = q.shape[0]
    policy = greedy_policy_np(q, noted)
    nodes = np.arange(n, dtype=np.int64)
    nxt = neighbors[nodes, np.maximum(policy, 0)].astype(np.int64)
    stop = goal | (policy < 0) | (nxt < 0)
    nxt[stop] = nodes[stop]
    return policy, nxt, stop


def _powers(nxt: NDArray[np.int64], steps: int) -> list[NDArray[np.int64]]:
    """The successor map to the powers 1, 2, 4, ... up to the largest not above ``steps``."""
    out = [nxt]
    while 2 ** len(out) <= steps:
        out.append(out[-1][out[-1]])
    return out


def _after(
    powers: list[NDArray[np.int64]], start: NDArray[np.int64], steps: int
) -> NDArray[np.int64]:
    """The node each walk from ``start`` is at after ``steps`` moves."""
    pos = start.copy()
    for b, power in enumerate(powers):
        if steps >> b & 1:
            pos = power[pos]
    return pos


def rollout_outcomes_np(
    agent: Agent, starts: NDArray[np.int64], max_steps: int
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """Outcome, moves and end node of a greedy rollout from each start (as
    :func:`morphq.learn.qlearning.rollout_outcomes`)."""
    policy, nxt, stop = _successors(agent)
    goal = agent.goal
    starts = np.asarray(starts, dtype=np.int64)
    steps = max(int(max_steps), 0)
    powers = _powers(nxt, steps)
    end = _after(powers, starts, steps)
    stopped = stop[end]  # the walk reached a stop within max_steps moves
    # moves to the first stop: the longest walk of moves that has not reached one, plus one
    pos = starts.copy()
    moves = np.zeros(starts.shape[0], dtype=np.int64)
    for b in range(len(powers) - 1, -1, -1):
        cand = powers[b][pos]
        go = ~stop[cand]
        pos = np.where(go, cand, pos)
        moves += go.astype(np.int64) << b
    moves = np.where(stop[starts], 0, moves + 1)
    at_goal = goal[end]
    failed = stopped & ~at_goal & (moves < steps)  # a stop that fails, reached before the limit
    outcome = np.full(starts.shape[0], _STEP_LIMIT, dtype=np.int64)
    outcome[stopped & at_goal] = _SUCCESS
    outcome[failed] = np.where(policy[end[failed]] < 0, _NO_ACTION, _BOUNDARY)
    done = outcome != _STEP_LIMIT
    return outcome, np.where(done, moves, steps), end


def monte_carlo_successes_np(
    agent: Agent,
    starts: NDArray[np.int64],
    rollouts: int,
    max_steps: int,
    rng: np.random.Generator,
) -> int:
    """Successes of ``rollouts`` greedy rollouts from starts drawn uniformly (as
    :func:`morphq.learn.qlearning.monte_carlo_successes`, the same draws)."""
    _, nxt, _ = _successors(agent)
    steps = max(int(max_steps), 0)
    every = np.arange(agent.q.shape[0], dtype=np.int64)
    wins = agent.goal[_after(_powers(nxt, steps), every, steps)]
    k = starts.shape[0]
    rollouts = int(rollouts)
    if rollouts <= 0:
        return 0
    if k <= 1:
        return int(wins[starts[0]]) * rollouts
    j = np.floor(rng.random(rollouts) * k).astype(np.int64)
    np.minimum(j, k - 1, out=j)
    return int(np.count_nonzero(wins[starts[j]]))
