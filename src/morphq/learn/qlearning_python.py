"""Plain-Python twins of the Q-learning kernels (:mod:`morphq.learn.qlearning_kernels`), the
scalar pieces of the method they are written with, and the two records the kernels, the twins
and the typed entries take: :class:`Agent` (a level's tables) and :class:`Episodes` (a batch).

Written for reading: the same semantics and the same order of random draws as the kernels
(conventions: :mod:`morphq.learn.qlearning`); the tests check that each twin and its kernel
agree exactly, and consume the random generator identically.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from morphq.learn.config import LevelLearning

__all__ = [
    "BOUNDARY",
    "NO_ACTION",
    "STEP_LIMIT",
    "SUCCESS",
    "Agent",
    "Episodes",
    "draw_index",
    "explores",
    "greedy_action",
    "greedy_policy_py",
    "monte_carlo_successes_py",
    "q_update",
    "rollout_outcomes_py",
    "run_episodes_py",
    "td_target",
]

#: Outcome codes of a greedy rollout.
SUCCESS = 1  #: reached a pseudogoal within the step limit
STEP_LIMIT = 0  #: still wandering after max_steps moves ("lost")
BOUNDARY = -1  #: the greedy move has no neighbour (leaves the level's region or D)
NO_ACTION = -2  #: every move at the node is a noted boundary


class Agent(NamedTuple):
    """A learner on one level, as the kernels and their twins take it: what it has learned and
    the graph it walks (a named tuple of arrays, which numba takes as one argument).

    ``q`` is the (n, 2N) float64 action-value table and ``noted`` the (n, 2N) boolean table of
    noted boundaries, both C-contiguous and **updated in place** by learning; ``neighbors`` is
    the (n, 2N) int64 neighbour table (-1: a boundary) and ``goal`` the (n,) pseudogoal mask
    (conventions: :mod:`morphq.learn.qlearning`).
    """

    q: NDArray[np.float64]
    noted: NDArray[np.bool_]
    neighbors: NDArray[np.int64]
    goal: NDArray[np.bool_]


class Episodes(NamedTuple):
    """A batch of Q-learning episodes: ``size`` episodes from ``starts`` (int64, drawn uniformly
    per episode, the level's non-goal nodes), rewarded by ``rewards`` ((n, 2N), eq. 10), with
    the level's learning rate, discount, epsilon and step limit ``learning``."""

    rewards: NDArray[np.float64]
    starts: NDArray[np.int64]
    size: int
    learning: LevelLearning


# --------------------------------------------------------------------------- scalar pieces


def td_target(reward: float, next_value: float, terminal: bool, discount: float) -> float:
    """Target of the one-step Q-learning update.

    Parameters
    ----------
    reward : float
        Reward of the move, eq. (10).
    next_value : float
        ``max_a' Q(s', a')`` over the actions that exist at s'.
    terminal : bool
        Whether s' is a pseudogoal (then the target is the reward alone).
    discount : float
        Discount factor gamma in [0, 1).

    Notes
    -----
    ``r + gamma * max_a' Q(s', a')``, Lampton, Valasek & Kumar (2011), Eq. (1); METHOD.md
    section 5 (0 at a pseudogoal).
    """
    return reward if terminal else reward + discount * next_value


def q_update(q_sa: float, target: float, learning_rate: float) -> float:
    """One Q-learning step of ``Q(s, a)`` toward its target: ``q + lr * (target - q)``.

    Notes
    -----
    Lampton, Valasek & Kumar (2011), Eq. (1). For ``lr`` in (0, 1] the new value lies between
    the old value and the target (it reaches the target at ``lr = 1``).
    """
    return q_sa + learning_rate * (target - q_sa)


def greedy_action(q_row: NDArray[np.float64], noted_row: NDArray[np.bool_]) -> int:
    """Greedy action of one node (eq. 6): argmax of Q over the moves not noted, lowest index on ties.

    Returns -1 when every move is noted.
    """
    best, best_q = -1, -math.inf
    for a in range(q_row.shape[0]):
        if not noted_row[a] and (best < 0 or q_row[a] > best_q):
            best, best_q = a, float(q_row[a])
    return best


# --------------------------------------------------------------------------- twins


def draw_index(rng: np.random.Generator, k: int) -> int:
    """A uniform index in ``[0, k)``: ``floor(k * rng.random())`` clamped to k - 1; no draw for k <= 1.

    The one definition of the draw (the kernels compile this function; ``math.floor``, not
    ``int``, which numba compiles as a function of its own: the same value for a product >= 0).
    """
    if k <= 1:
        return 0
    j = math.floor(rng.random() * k)
    return j if j < k else k - 1


def explores(rng: np.random.Generator, epsilon: float) -> bool:
    """Whether an epsilon-greedy choice explores: always at ``epsilon >= 1`` and never at
    ``epsilon <= 0``, with no draw; otherwise ``rng.random() < epsilon``, one draw.

    The one definition of the coin (the kernels compile this function, as :func:`draw_index`).
    """
    if epsilon >= 1.0:
        return True
    if epsilon <= 0.0:
        return False
    return rng.random() < epsilon


def _choose_py(agent: Agent, s: int, epsilon: float, rng: np.random.Generator) -> int:
    q, noted, neighbors, _ = agent
    while True:
        explore = explores(rng, epsilon)
        allowed = [a for a in range(q.shape[1]) if not noted[s, a]]
        if not allowed:
            return -1
        a = allowed[draw_index(rng, len(allowed))] if explore else greedy_action(q[s], noted[s])
        if neighbors[s, a] >= 0:
            return a
        noted[s, a] = True


def run_episodes_py(agent: Agent, batch: Episodes, rng: np.random.Generator) -> int:
    """Plain-Python twin of :func:`run_episodes` (same results, same draws)."""
    q, _, neighbors, goal = agent
    lc = batch.learning
    updates = 0
    for _ in range(batch.size):
        s = int(batch.starts[draw_index(rng, len(batch.starts))])
        for _step in range(lc.max_steps):
            a = _choose_py(agent, s, lc.epsilon, rng)
            if a < 0:
                break
            s2 = int(neighbors[s, a])
            existing = [float(q[s2, b]) for b in range(q.shape[1]) if neighbors[s2, b] >= 0]
            next_value = max(existing) if existing else 0.0
            reward = float(batch.rewards[s, a])
            target = td_target(reward, next_value, bool(goal[s2]), lc.discount)
            q[s, a] = q_update(float(q[s, a]), target, lc.learning_rate)
            updates += 1
            s = s2
            if goal[s]:
                break
    return updates


def greedy_policy_py(q: NDArray[np.float64], noted: NDArray[np.bool_]) -> NDArray[np.int64]:
    """Plain-Python twin of :func:`greedy_policy`."""
    return np.array([greedy_action(q[s], noted[s]) for s in range(q.shape[0])], dtype=np.int64)


def _rollout_py(agent: Agent, s: int, max_steps: int) -> tuple[int, int, int]:
    q, noted, neighbors, goal = agent
    if goal[s]:
        return SUCCESS, 0, s
    for step in range(max_steps):
        a = greedy_action(q[s], noted[s])
        if a < 0:
            return NO_ACTION, step, s
        if neighbors[s, a] < 0:
            return BOUNDARY, step, s
        s = int(neighbors[s, a])
        if goal[s]:
            return SUCCESS, step + 1, s
    return STEP_LIMIT, max_steps, s


def rollout_outcomes_py(
    agent: Agent, starts: NDArray[np.int64], max_steps: int
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """Plain-Python twin of :func:`rollout_outcomes`."""
    rows = [_rollout_py(agent, int(s), max_steps) for s in starts]
    arr = np.array(rows, dtype=np.int64).reshape(-1, 3)
    return arr[:, 0].copy(), arr[:, 1].copy(), arr[:, 2].copy()


def monte_carlo_successes_py(
    agent: Agent, starts: NDArray[np.int64], rollouts: int, max_steps: int, rng: np.random.Generator
) -> int:
    """Plain-Python twin of :func:`monte_carlo_successes`."""
    wins = 0
    for _ in range(rollouts):
        s = int(starts[draw_index(rng, len(starts))])
        wins += _rollout_py(agent, s, max_steps)[0] == SUCCESS
    return wins
