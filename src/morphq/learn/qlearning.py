"""One-step Q-learning on a level's neighbour graph: the Q update (1), epsilon-greedy behaviour,
episodes, greedy policies and greedy rollouts: the typed public entries to the numba kernels
(:mod:`morphq.learn.qlearning_kernels`), whose plain-Python twins, the scalar pieces of the update
and the outcome codes (``SUCCESS``, ``STEP_LIMIT``, ``BOUNDARY``, ``NO_ACTION``) live in
:mod:`morphq.learn.qlearning_python`. The greedy policy, the rollouts and the Monte Carlo count
of a level of up to :data:`NUMPY_MAX_NODES` nodes run as NumPy array operations instead
(:mod:`morphq.learn.qlearning_numpy`, the same results and random draws), so that a first
run on a machine compiles only the episodes' kernel for them (issue 21).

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

The kernels, their twins and these entries take a level's tables as one
:class:`~morphq.learn.qlearning_python.Agent` (``q``, ``noted``, ``neighbors``, ``goal``) and a
batch of episodes as one :class:`~morphq.learn.qlearning_python.Episodes` (the rewards, the
starts, the number of episodes and the level's settings). The kernels update ``q`` and ``noted`` in place
and return counts, as said in each docstring.

References
----------
Lampton, Valasek & Kumar, J. Control Theory Appl. 9(3):431-439, 2011. Watkins & Dayan,
"Q-learning", Machine Learning 8:279-292, 1992. Sutton & Barto, *Reinforcement Learning: An
Introduction*, 1998, Sec. 6.5.
"""

from __future__ import annotations

from types import ModuleType

import numpy as np
from numpy.typing import NDArray

from morphq._validate import check_finite_array
from morphq.learn.qlearning_numpy import (
    greedy_policy_np,
    monte_carlo_successes_np,
    rollout_outcomes_np,
)
from morphq.learn.qlearning_python import Agent, Episodes

__all__ = [
    "NUMPY_MAX_NODES",
    "compiled_policy",
    "greedy_policy",
    "monte_carlo_successes",
    "rollout_outcomes",
    "run_episodes",
    "value_function",
]


def _kernels() -> ModuleType:
    """The compiled kernels' module, imported on first use: a level small enough for the NumPy
    paths (and reading a run, drawing its figures) never imports numba."""
    from morphq.learn import qlearning_kernels

    return qlearning_kernels


#: The greedy policy, rollouts and Monte Carlo successes of a level of up to this many nodes
#: are NumPy array operations (:mod:`morphq.learn.qlearning_numpy`, the same results and
#: draws), above it the compiled kernels. Per call on the 2-core test machine (docs/startup.md),
#: NumPy against compiled: 8-16 against 8-10 us for a greedy policy of 100-400 nodes, 80-100
#: against 80 us for 500 rollouts, 0.3 against 1.6 ms for 2003 rollouts of 200 steps; at
#: 20,000 nodes 0.8 against 0.34 ms and 1.3 against 0.44 ms (policy, 500 rollouts). So a
#: first run compiles these three kernels (about 0.8 s of CPU) only for levels above this.
NUMPY_MAX_NODES = 10_000


def compiled_policy(n: int) -> bool:
    """Whether the greedy policy, rollouts and Monte Carlo count of a level of ``n`` nodes run
    the compiled kernels (:data:`NUMPY_MAX_NODES`)."""
    return n > NUMPY_MAX_NODES


# --------------------------------------------------------------------------- public wrappers


def run_episodes(agent: Agent, batch: Episodes, rng: np.random.Generator) -> int:
    """Run ``batch.size`` episodes of one-step Q-learning (numba kernel); update ``agent.q`` and
    ``agent.noted`` in place.

    Parameters
    ----------
    agent : Agent
        ``q`` ((n, 2N) float64, C-contiguous) and ``noted`` ((n, 2N) bool) **updated in place**
        (see the module docstring), the neighbour table and the pseudogoal mask.
    batch : Episodes
        The rewards (eq. 10, :func:`morphq.learn.mdp.reward_table`), the start nodes (m >= 1,
        drawn uniformly per episode: the level's non-goal nodes), the number of episodes (>= 0)
        and the level's settings (:meth:`morphq.learn.config.LearnerConfig.level_learning`:
        learning rate in (0, 1], discount in [0, 1), epsilon in [0, 1], step limit >= 1; the
        episode budget is not read).
    rng : numpy.random.Generator
        Consumed in the order given in the module docstring.

    Returns
    -------
    int
        Number of Q updates made (moves taken).
    """
    return int(_kernels().run_episodes_jit(agent, batch._replace(size=int(batch.size)), rng))


def _noted_or_none(q: NDArray[np.float64], noted: NDArray[np.bool_] | None) -> NDArray[np.bool_]:
    if noted is None:
        return np.zeros(q.shape, dtype=np.bool_)
    if np.shape(noted) != q.shape:
        raise ValueError(f"noted must have the shape of q {q.shape}, got {np.shape(noted)}")
    return np.ascontiguousarray(noted, dtype=np.bool_)


def greedy_policy(
    q: NDArray[np.float64], noted: NDArray[np.bool_] | None = None
) -> NDArray[np.int64]:
    """Greedy policy pi(s) = argmax_a Q(s, a), eq. (6) (NumPy, or the numba kernel above
    :data:`NUMPY_MAX_NODES` nodes).

    The one greedy policy of the package: learning's pauses, the verification, the repair, the
    controllers and a level's :meth:`~morphq.learn.records.LevelResult.greedy_action` call it.
    Its kernel is :func:`~morphq.learn.qlearning_kernels.greedy_policy_into`, its NumPy path
    :func:`~morphq.learn.qlearning_numpy.greedy_policy_np`, its plain twin
    :func:`~morphq.learn.qlearning_python.greedy_policy_py` (all three tested equal).

    Parameters
    ----------
    q : ndarray, shape (n, 2N)
        Action values (finite).
    noted : ndarray of bool, shape (n, 2N), optional
        Moves excluded as noted boundaries (none when omitted).

    Returns
    -------
    ndarray of int64, shape (n,)
        The action of largest Q among the moves not noted, the lowest index on ties; -1 when
        every move at a node is noted.

    Examples
    --------
    >>> import numpy as np
    >>> q = np.array([[0.0, 2.0], [3.0, 3.0]])
    >>> greedy_policy(q).tolist()
    [1, 0]
    >>> greedy_policy(q, np.array([[False, True], [True, True]])).tolist()
    [0, -1]
    """
    q = np.ascontiguousarray(check_finite_array("q", q, ndim=2))
    if not compiled_policy(q.shape[0]):
        return greedy_policy_np(q, _noted_or_none(q, noted))
    out = np.empty(q.shape[0], dtype=np.int64)
    _kernels().greedy_policy_into(q, _noted_or_none(q, noted), out)
    return out


def value_function(
    q: NDArray[np.float64],
    noted: NDArray[np.bool_] | None = None,
    goal: NDArray[np.bool_] | None = None,
) -> NDArray[np.float64]:
    """Value function V(s) = max_a Q(s, a), eq. (7), over the moves not noted; 0 at pseudogoals.

    The moves are those :func:`greedy_policy` chooses among. A node whose every move is noted
    gets NaN.
    """
    q = check_finite_array("q", q, ndim=2)
    v = np.where(_noted_or_none(q, noted), -np.inf, q).max(axis=1)
    v = np.where(np.isfinite(v), v, np.nan)
    if goal is not None:
        v = np.where(goal, 0.0, v)
    return v


def rollout_outcomes(
    agent: Agent, starts: NDArray[np.int64], max_steps: int
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """Greedy rollouts from given start nodes (NumPy, or the numba kernel above
    :data:`NUMPY_MAX_NODES` nodes).

    A rollout follows the greedy action (eq. 6) until it reaches a pseudogoal (``SUCCESS``),
    chooses a move with no neighbour (``BOUNDARY``), finds every move noted (``NO_ACTION``) or
    has made ``max_steps`` moves (``STEP_LIMIT``). A start that is a pseudogoal succeeds in 0
    moves. Nothing is learned or noted.

    Returns
    -------
    outcome, steps, end : ndarray of int64, shape (m,)
        Outcome code, moves made, and the node where the rollout stopped.
    """
    if not compiled_policy(agent.q.shape[0]):
        return rollout_outcomes_np(agent, starts, int(max_steps))
    out = np.empty((3, starts.shape[0]), dtype=np.int64)
    _kernels().rollouts_into(agent, starts, int(max_steps), out)
    return out[0], out[1], out[2]


def monte_carlo_successes(
    agent: Agent, starts: NDArray[np.int64], rollouts: int, max_steps: int, rng: np.random.Generator
) -> int:
    """Successes of ``rollouts`` greedy rollouts from start nodes drawn uniformly (NumPy, or
    the numba kernel above :data:`NUMPY_MAX_NODES` nodes).

    Each rollout draws its start uniformly from ``starts`` (one ``rng.random()``, none for
    one start) and counts as a success when :func:`rollout_outcomes` gives ``SUCCESS``
    (Lampton, Valasek & Kumar 2011, Sec. 5.2, eq. (8)). The kernel follows the greedy policy
    extracted once, and stops a rollout that revisits a node (a cycle of a deterministic
    policy never reaches a pseudogoal) instead of walking it to the step limit: the outcome
    is the same, the twin walks every step.
    """
    if not compiled_policy(agent.q.shape[0]):
        return monte_carlo_successes_np(agent, starts, int(rollouts), int(max_steps), rng)
    work = np.empty((2, agent.q.shape[0]), dtype=np.int64)  # the policy, each node's last visit
    kernel = _kernels().policy_successes_into
    return int(kernel(agent, starts, int(rollouts), int(max_steps), rng, work))
