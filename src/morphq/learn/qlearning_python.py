"""Plain-Python twins of the Q-learning kernels (:mod:`morphq.learn.qlearning_kernels`), and
the scalar pieces of the method they are written with.

Written for reading: the same semantics and the same order of random draws as the kernels
(conventions: :mod:`morphq.learn.qlearning`); the tests check that each twin and its kernel
agree exactly, and consume the random generator identically.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "BOUNDARY",
    "NO_ACTION",
    "STEP_LIMIT",
    "SUCCESS",
    "draw_index",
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


def _choose_py(
    q: NDArray, noted: NDArray, neighbors: NDArray, s: int, epsilon: float, rng: np.random.Generator
) -> int:
    while True:
        if epsilon >= 1.0:
            explore = True
        elif epsilon <= 0.0:
            explore = False
        else:
            explore = bool(rng.random() < epsilon)
        allowed = [a for a in range(q.shape[1]) if not noted[s, a]]
        if not allowed:
            return -1
        a = allowed[draw_index(rng, len(allowed))] if explore else greedy_action(q[s], noted[s])
        if neighbors[s, a] >= 0:
            return a
        noted[s, a] = True


def run_episodes_py(
    q: NDArray[np.float64],
    noted: NDArray[np.bool_],
    neighbors: NDArray[np.int64],
    rewards: NDArray[np.float64],
    goal: NDArray[np.bool_],
    starts: NDArray[np.int64],
    episodes: int,
    learning_rate: float,
    discount: float,
    epsilon: float,
    max_steps: int,
    rng: np.random.Generator,
) -> int:
    """Plain-Python twin of :func:`run_episodes` (same results, same draws)."""
    updates = 0
    for _ in range(episodes):
        s = int(starts[draw_index(rng, len(starts))])
        for _step in range(max_steps):
            a = _choose_py(q, noted, neighbors, s, epsilon, rng)
            if a < 0:
                break
            s2 = int(neighbors[s, a])
            existing = [float(q[s2, b]) for b in range(q.shape[1]) if neighbors[s2, b] >= 0]
            next_value = max(existing) if existing else 0.0
            target = td_target(float(rewards[s, a]), next_value, bool(goal[s2]), discount)
            q[s, a] = q_update(float(q[s, a]), target, learning_rate)
            updates += 1
            s = s2
            if goal[s]:
                break
    return updates


def greedy_policy_py(q: NDArray[np.float64], noted: NDArray[np.bool_]) -> NDArray[np.int64]:
    """Plain-Python twin of :func:`greedy_policy`."""
    return np.array([greedy_action(q[s], noted[s]) for s in range(q.shape[0])], dtype=np.int64)


def _rollout_py(
    q: NDArray, noted: NDArray, neighbors: NDArray, goal: NDArray, s: int, max_steps: int
) -> tuple[int, int, int]:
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
    q: NDArray[np.float64],
    noted: NDArray[np.bool_],
    neighbors: NDArray[np.int64],
    goal: NDArray[np.bool_],
    starts: NDArray[np.int64],
    max_steps: int,
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """Plain-Python twin of :func:`rollout_outcomes`."""
    rows = [_rollout_py(q, noted, neighbors, goal, int(s), max_steps) for s in starts]
    arr = np.array(rows, dtype=np.int64).reshape(-1, 3)
    return arr[:, 0].copy(), arr[:, 1].copy(), arr[:, 2].copy()


def monte_carlo_successes_py(
    q: NDArray[np.float64],
    noted: NDArray[np.bool_],
    neighbors: NDArray[np.int64],
    goal: NDArray[np.bool_],
    starts: NDArray[np.int64],
    rollouts: int,
    max_steps: int,
    rng: np.random.Generator,
) -> int:
    """Plain-Python twin of :func:`monte_carlo_successes`."""
    wins = 0
    for _ in range(rollouts):
        s = int(starts[draw_index(rng, len(starts))])
        wins += _rollout_py(q, noted, neighbors, goal, s, max_steps)[0] == SUCCESS
    return wins
