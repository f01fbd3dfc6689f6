"""One-step Q-learning on a level's neighbour graph: the Q update (1), epsilon-greedy behaviour,
episodes, greedy policies and greedy rollouts, as numba kernels with plain-Python twins.

Conventions (METHOD.md section 5; Lampton, Valasek & Kumar 2011, Secs. 2, 5 and 7)
---------------------------------------------------------------------------------
- ``q`` is the (n, 2N) action-value table, ``neighbors`` the (n, 2N) directional neighbour
  table (``-1``: no neighbour, a *boundary*), ``rewards`` the (n, 2N) table of eq. (10) and
  ``goal`` the (n,) pseudogoal mask (terminal states), all from :mod:`morphq.learn.mdp`.
- ``noted`` is the (n, 2N) boolean table of **boundaries the agent has noted**. When the
  behaviour policy picks a move that has no neighbour, the move is noted, not taken, costs no
  step and no update, and the agent picks again (paper Sec. 7: "Should the agent run into a
  boundary, that boundary location is noted, and the agent chooses another action"). A noted
  move is never chosen again, neither by the behaviour nor by the greedy policy. A boundary the
  agent has not met yet is *not* known: the greedy policy may choose it, and a greedy rollout
  that does so fails (METHOD.md section 5.2: "without choosing a move that ... has no
  neighbour"). Tests may pass ``noted = neighbors < 0`` for an agent that knows its boundaries.
- **Update (eq. 1)**: ``Q(s,a) += lr * (r + gamma * max_a' Q(s',a') - Q(s,a))``, the max over
  the actions that exist at s' (``neighbors[s'] >= 0``, whether noted or not), and 0 when s'
  is a pseudogoal (terminal). An episode cut by the step limit is not terminal: its last update
  bootstraps like any other.
- **Greedy action (eq. 6)**: the action of largest Q among the moves not noted as boundaries;
  **ties go to the lowest action index** (``np.argmax`` order). -1 when every move is noted.
- **Behaviour**: with probability epsilon a move drawn uniformly among the moves not noted,
  otherwise the greedy move. ``epsilon == 1`` (the paper's 100 % exploration) and
  ``epsilon == 0`` draw no coin; otherwise one ``rng.random()`` per choice decides.
- **Episode**: starts at ``nongoal[i]`` with ``i`` drawn uniformly, ends on reaching a
  pseudogoal or after ``max_steps`` moves (or if every move at a node is noted, which cannot
  happen for n >= 2 since every node then has a neighbour).
- **Random numbers**: one ``np.random.Generator`` is passed in and consumed in a fixed order:
  per episode one draw for the start, per choice the optional coin and, for an exploring
  choice among k > 1 moves, one draw for the move. A uniform index in ``[0, k)`` is
  ``floor(k * rng.random())`` (clamped to k - 1 against rounding; its bias is below k / 2**53),
  and a draw over one item is skipped. ``rng.random()`` costs about 3 ns in numba where
  ``rng.integers`` costs about 40 ns, which would dominate a step. Numba's Generator support
  draws exactly the stream NumPy draws, so the kernel and its twin consume the generator
  identically (tested), and the generator's state after a call is the same either way.

The kernels update ``q`` and ``noted`` in place and return counts, as said in each docstring.

References
----------
Lampton, Valasek & Kumar, J. Control Theory Appl. 9(3):431-439, 2011. Watkins & Dayan,
"Q-learning", Machine Learning 8:279-292, 1992. Sutton & Barto, *Reinforcement Learning: An
Introduction*, 1998, Sec. 6.5.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = [
    "BOUNDARY",
    "NO_ACTION",
    "STEP_LIMIT",
    "SUCCESS",
    "greedy_action",
    "greedy_policy",
    "greedy_policy_py",
    "monte_carlo_successes",
    "monte_carlo_successes_py",
    "q_update",
    "rollout_outcomes",
    "rollout_outcomes_py",
    "run_episodes",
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


# --------------------------------------------------------------------------- numba kernels


@numba.njit(cache=True, nogil=True)
def _draw(rng: np.random.Generator, k: int) -> int:  # pragma: no cover - compiled
    if k <= 1:
        return 0
    j = int(rng.random() * k)
    return j if j < k else k - 1


@numba.njit(cache=True, nogil=True)
def _greedy(q: NDArray, noted: NDArray, s: int) -> int:  # pragma: no cover - compiled
    best = -1
    best_q = -np.inf
    for a in range(q.shape[1]):
        if not noted[s, a] and (best < 0 or q[s, a] > best_q):
            best = a
            best_q = q[s, a]
    return best


@numba.njit(cache=True, nogil=True)
def _choose(
    q: NDArray, noted: NDArray, neighbors: NDArray, s: int, epsilon: float, rng: np.random.Generator
) -> int:  # pragma: no cover - compiled
    n_act = q.shape[1]
    while True:
        if epsilon >= 1.0:
            explore = True
        elif epsilon <= 0.0:
            explore = False
        else:
            explore = rng.random() < epsilon
        if explore:
            k = 0
            for b in range(n_act):
                if not noted[s, b]:
                    k += 1
            if k == 0:
                return -1
            j = _draw(rng, k)
            a = -1
            for b in range(n_act):
                if not noted[s, b]:
                    if j == 0:
                        a = b
                        break
                    j -= 1
        else:
            a = _greedy(q, noted, s)
            if a < 0:
                return -1
        if neighbors[s, a] >= 0:
            return a
        noted[s, a] = True  # a boundary: note it, take no step, choose again


@numba.njit(cache=True, nogil=True)
def _run_episodes(
    q: NDArray,
    noted: NDArray,
    neighbors: NDArray,
    rewards: NDArray,
    goal: NDArray,
    starts: NDArray,
    episodes: int,
    learning_rate: float,
    discount: float,
    epsilon: float,
    max_steps: int,
    rng: np.random.Generator,
) -> int:  # pragma: no cover - compiled
    n_act = q.shape[1]
    updates = 0
    for _ in range(episodes):
        s = starts[_draw(rng, starts.shape[0])]
        for _step in range(max_steps):
            a = _choose(q, noted, neighbors, s, epsilon, rng)
            if a < 0:
                break
            s2 = neighbors[s, a]
            if goal[s2]:
                target = rewards[s, a]
            else:
                m = -np.inf
                for b in range(n_act):
                    if neighbors[s2, b] >= 0 and q[s2, b] > m:
                        m = q[s2, b]
                if m == -np.inf:
                    m = 0.0
                target = rewards[s, a] + discount * m
            q[s, a] += learning_rate * (target - q[s, a])
            updates += 1
            s = s2
            if goal[s]:
                break
    return updates


@numba.njit(cache=True, nogil=True)
def _greedy_policy(q: NDArray, noted: NDArray) -> NDArray:  # pragma: no cover - compiled
    out = np.empty(q.shape[0], dtype=np.int64)
    for s in range(q.shape[0]):
        out[s] = _greedy(q, noted, s)
    return out


@numba.njit(cache=True, nogil=True)
def _rollout(
    q: NDArray, noted: NDArray, neighbors: NDArray, goal: NDArray, s: int, max_steps: int
) -> tuple[int, int, int]:  # pragma: no cover - compiled
    if goal[s]:
        return 1, 0, s
    for step in range(max_steps):
        a = _greedy(q, noted, s)
        if a < 0:
            return -2, step, s
        s2 = neighbors[s, a]
        if s2 < 0:
            return -1, step, s
        s = s2
        if goal[s]:
            return 1, step + 1, s
    return 0, max_steps, s


@numba.njit(cache=True, nogil=True)
def _rollout_outcomes(
    q: NDArray, noted: NDArray, neighbors: NDArray, goal: NDArray, starts: NDArray, max_steps: int
) -> tuple[NDArray, NDArray, NDArray]:  # pragma: no cover - compiled
    m = starts.shape[0]
    outcome = np.empty(m, dtype=np.int64)
    steps = np.empty(m, dtype=np.int64)
    end = np.empty(m, dtype=np.int64)
    for i in range(m):
        o, k, e = _rollout(q, noted, neighbors, goal, starts[i], max_steps)
        outcome[i] = o
        steps[i] = k
        end[i] = e
    return outcome, steps, end


@numba.njit(cache=True, nogil=True)
def _policy_successes(
    policy: NDArray,
    neighbors: NDArray,
    goal: NDArray,
    starts: NDArray,
    rollouts: int,
    max_steps: int,
    rng: np.random.Generator,
) -> int:  # pragma: no cover - compiled
    # Greedy rollouts of a fixed policy. A rollout that comes back to a node it has visited is
    # in a cycle without a pseudogoal (the policy is deterministic), so it would only end at
    # the step limit: it is stopped there as a failure. Same outcomes as _rollout, fewer steps.
    stamp = np.full(policy.shape[0], -1, dtype=np.int64)
    wins = 0
    for i in range(rollouts):
        s = starts[_draw(rng, starts.shape[0])]
        if goal[s]:
            wins += 1
            continue
        for _step in range(max_steps):
            stamp[s] = i
            a = policy[s]
            if a < 0:
                break
            s2 = neighbors[s, a]
            if s2 < 0:
                break
            s = s2
            if goal[s]:
                wins += 1
                break
            if stamp[s] == i:
                break
    return wins


@numba.njit(cache=True, nogil=True)
def _monte_carlo_successes(
    q: NDArray,
    noted: NDArray,
    neighbors: NDArray,
    goal: NDArray,
    starts: NDArray,
    rollouts: int,
    max_steps: int,
    rng: np.random.Generator,
) -> int:  # pragma: no cover - compiled
    return _policy_successes(
        _greedy_policy(q, noted), neighbors, goal, starts, rollouts, max_steps, rng
    )


# --------------------------------------------------------------------------- public wrappers


def run_episodes(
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
    """Run ``episodes`` episodes of one-step Q-learning (numba kernel); update ``q``, ``noted``.

    Parameters
    ----------
    q : ndarray, shape (n, 2N), float64, C-contiguous
        Action values, **updated in place**.
    noted : ndarray, shape (n, 2N), bool
        Noted boundaries, **updated in place** (see the module docstring).
    neighbors : ndarray, shape (n, 2N), int64
        Neighbour table, -1 for a boundary.
    rewards : ndarray, shape (n, 2N), float64
        Eq. (10) for each existing move (:func:`morphq.learn.mdp.reward_table`).
    goal : ndarray, shape (n,), bool
        Pseudogoal mask.
    starts : ndarray, shape (m,), int64, m >= 1
        Start nodes, drawn uniformly per episode (the level's non-goal nodes).
    episodes : int
        Number of episodes, >= 0.
    learning_rate, discount, epsilon : float
        Step size in (0, 1], gamma in [0, 1), exploration probability in [0, 1].
    max_steps : int
        Step limit of an episode, >= 1.
    rng : numpy.random.Generator
        Consumed in the order given in the module docstring.

    Returns
    -------
    int
        Number of Q updates made (moves taken).
    """
    return int(
        _run_episodes(
            q,
            noted,
            neighbors,
            rewards,
            goal,
            starts,
            int(episodes),
            float(learning_rate),
            float(discount),
            float(epsilon),
            int(max_steps),
            rng,
        )
    )


def greedy_policy(q: NDArray[np.float64], noted: NDArray[np.bool_]) -> NDArray[np.int64]:
    """Greedy action of every node (eq. 6), lowest index on ties, -1 if every move is noted."""
    out: NDArray[np.int64] = _greedy_policy(q, noted)
    return out


def rollout_outcomes(
    q: NDArray[np.float64],
    noted: NDArray[np.bool_],
    neighbors: NDArray[np.int64],
    goal: NDArray[np.bool_],
    starts: NDArray[np.int64],
    max_steps: int,
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """Greedy rollouts from given start nodes (numba kernel).

    A rollout follows the greedy action (eq. 6) until it reaches a pseudogoal (``SUCCESS``),
    chooses a move with no neighbour (``BOUNDARY``), finds every move noted (``NO_ACTION``) or
    has made ``max_steps`` moves (``STEP_LIMIT``). A start that is a pseudogoal succeeds in 0
    moves. Nothing is learned or noted.

    Returns
    -------
    outcome, steps, end : ndarray of int64, shape (m,)
        Outcome code, moves made, and the node where the rollout stopped.
    """
    o, k, e = _rollout_outcomes(q, noted, neighbors, goal, starts, int(max_steps))
    return o, k, e


def monte_carlo_successes(
    q: NDArray[np.float64],
    noted: NDArray[np.bool_],
    neighbors: NDArray[np.int64],
    goal: NDArray[np.bool_],
    starts: NDArray[np.int64],
    rollouts: int,
    max_steps: int,
    rng: np.random.Generator,
) -> int:
    """Successes of ``rollouts`` greedy rollouts from start nodes drawn uniformly (numba kernel).

    Each rollout draws its start uniformly from ``starts`` (one ``rng.random()``, none for
    one start) and counts as a success when :func:`rollout_outcomes` gives ``SUCCESS``
    (Lampton, Valasek & Kumar 2011, Sec. 5.2, eq. (8)). The kernel follows the greedy policy
    extracted once, and stops a rollout that revisits a node (a cycle of a deterministic
    policy never reaches a pseudogoal) instead of walking it to the step limit: the outcome
    is the same, the twin walks every step.
    """
    return int(
        _monte_carlo_successes(
            q, noted, neighbors, goal, starts, int(rollouts), int(max_steps), rng
        )
    )


# --------------------------------------------------------------------------- plain-Python twins
# Written for reading: the same semantics and the same order of random draws as the kernels.


def _draw_py(rng: np.random.Generator, k: int) -> int:
    if k <= 1:
        return 0
    j = int(rng.random() * k)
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
        a = allowed[_draw_py(rng, len(allowed))] if explore else greedy_action(q[s], noted[s])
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
        s = int(starts[_draw_py(rng, len(starts))])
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
        s = int(starts[_draw_py(rng, len(starts))])
        wins += _rollout_py(q, noted, neighbors, goal, s, max_steps)[0] == SUCCESS
    return wins
