"""The grid MDP of one level: node states, directional-neighbour moves, reward (10), pseudogoals.

A level of the multiresolution learner is a finite, deterministic MDP (Lampton, Valasek & Kumar
2011, Secs. 2-4; METHOD.md sections 1, 4 and 5):

- the states are the level's nodes ``0 .. n-1`` (points of the state box, METHOD.md section 3);
- the actions are the 2N directional moves (column ``2k``: left along axis k, column ``2k+1``:
  right along axis k, METHOD.md section 4); ``neighbors[s, a]`` is the node reached, or ``-1``
  when there is none (a *boundary*: the move is never taken, see :mod:`morphq.learn.qlearning`);
- the environment is the objective (for the airfoil, the aerodynamic model): ``values[s]`` is
  the goal's coefficient c at node s, computed once per node (no dynamics, METHOD.md section 1);
- the reward of the move s -> s' is eq. (10), ``r = |g - c(s)| - |g - c(s')|``;
- nodes with ``|c - g| <= gr`` are *pseudogoals*, terminal states.

This module holds the pure functions that build those arrays (the reward table and the
pseudogoal mask) and a small frozen container, :class:`GridMDP`, whose arrays the learning
kernels read (:meth:`GridMDP.agent`, :meth:`GridMDP.episodes`). It contains no learning.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import check_finite_array, check_range
from morphq.learn.qlearning_python import Agent, Episodes

if TYPE_CHECKING:
    from morphq.learn.config import LevelLearning

__all__ = [
    "GridMDP",
    "make_mdp",
    "pseudogoal_mask",
    "reward",
    "reward_table",
]


def reward(coef_from: float, coef_to: float, goal: float) -> float:
    """Reward for a move, positive when it brings the coefficient closer to the goal.

    Parameters
    ----------
    coef_from, coef_to : float
        Coefficient c at the node left (s) and at the node reached (s').
    goal : float
        Goal value g of the coefficient.

    Returns
    -------
    float

    Notes
    -----
    r = |g - c(s)| - |g - c(s')|, Lampton, Valasek & Kumar (2011), Eq. (10).
    """
    return abs(goal - coef_from) - abs(goal - coef_to)


def reward_table(
    values: NDArray[np.float64], neighbors: NDArray[np.int64], goal: float
) -> NDArray[np.float64]:
    """Reward of every state-action pair, eq. (10); 0 where the move does not exist.

    Parameters
    ----------
    values : ndarray, shape (n,)
        Coefficient c at each node.
    neighbors : ndarray of int64, shape (n, 2N)
        Directional neighbour table, ``-1`` for a boundary.
    goal : float
        Goal value g.

    Returns
    -------
    ndarray, shape (n, 2N)
        ``|g - c(s)| - |g - c(neighbors[s, a])|`` where ``neighbors[s, a] >= 0``, else 0 (a
        boundary move is never taken, so its entry is never read).
    """
    dist = np.abs(goal - values)
    valid = neighbors >= 0
    out = dist[:, None] - dist[np.where(valid, neighbors, 0)]
    return np.where(valid, out, 0.0)


def pseudogoal_mask(values: NDArray[np.float64], target: float, goal_range: float) -> NDArray:
    """Pseudogoals: the nodes whose coefficient lies in the goal band, ``|c - g| <= gr``.

    Notes
    -----
    Lampton, Valasek & Kumar (2011), Sec. 4 and Sec. 6.2 ("g - gr <= c <= g + gr"); the band is
    closed at both ends.
    """
    return np.abs(values - target) <= goal_range


@dataclass(frozen=True, eq=False)
class GridMDP:
    """The arrays of one level's MDP (read-only by convention; kernels never write them).

    Attributes
    ----------
    values : ndarray, shape (n,)
        Goal coefficient c at each node.
    neighbors : ndarray of int64, shape (n, 2N)
        Directional neighbour table, ``-1`` for a boundary (METHOD.md section 4).
    rewards : ndarray, shape (n, 2N)
        Eq. (10) for every existing move, 0 elsewhere (:func:`reward_table`).
    goal : ndarray of bool, shape (n,)
        Pseudogoal mask (terminal states).
    nongoal : ndarray of int64, shape (n - #goal,)
        Indices of the non-goal nodes in increasing order: episodes and rollouts start at
        ``nongoal[rng.integers(0, len(nongoal))]``.
    target : float
        Goal value g.
    goal_range : float
        Goal range gr of this level.
    """

    values: NDArray[np.float64]
    neighbors: NDArray[np.int64]
    rewards: NDArray[np.float64]
    goal: NDArray[np.bool_]
    nongoal: NDArray[np.int64]
    target: float
    goal_range: float

    @property
    def n(self) -> int:
        """Number of nodes (states)."""
        return int(self.values.shape[0])

    @property
    def n_actions(self) -> int:
        """Number of actions 2N."""
        return int(self.neighbors.shape[1])

    def agent(self, q: NDArray[np.float64], noted: NDArray[np.bool_]) -> Agent:
        """The learner with tables ``q`` and ``noted`` on this level's graph, as the kernels take it."""
        return Agent(q, noted, self.neighbors, self.goal)

    def episodes(self, size: int, learning: LevelLearning) -> Episodes:
        """``size`` episodes on this level, from its non-goal nodes, with the settings ``learning``."""
        return Episodes(self.rewards, self.nongoal, int(size), learning)


def make_mdp(values: ArrayLike, neighbors: ArrayLike, target: float, goal_range: float) -> GridMDP:
    """Build a level's MDP from node coefficients and a neighbour table.

    Parameters
    ----------
    values : array_like, shape (n,)
        Goal coefficient at each node (finite).
    neighbors : array_like of int, shape (n, 2N)
        Entries ``-1`` or the index of another node (never the node itself).
    target : float
        Goal value g.
    goal_range : float
        Goal range gr > 0.

    Raises
    ------
    ValueError
        For non-finite values, a table of the wrong shape, an entry out of ``[-1, n)``, or a
        self-loop.
    """
    c = check_finite_array("values", values, ndim=1)
    g = check_range("target", target)
    gr = check_range("goal_range", goal_range, 0.0, None, low_open=True)
    nb = np.asarray(neighbors)
    if nb.ndim != 2 or nb.shape[0] != c.shape[0] or nb.shape[1] < 2 or nb.shape[1] % 2:
        raise ValueError(
            f"neighbors must be an (n, 2N) table with n = {c.shape[0]} rows and an even number "
            f"of columns, got shape {nb.shape}"
        )
    if not np.issubdtype(nb.dtype, np.integer):
        raise TypeError(f"neighbors must hold integers, got dtype {nb.dtype}")
    nb = np.ascontiguousarray(nb, dtype=np.int64)
    n = c.shape[0]
    if nb.size and (nb.min() < -1 or nb.max() >= n):
        raise ValueError(
            f"neighbors entries must be -1 or a node index in [0, {n - 1}], "
            f"got values in [{nb.min()}, {nb.max()}]"
        )
    if np.any(nb == np.arange(n)[:, None]):
        raise ValueError("neighbors must not map a node to itself (a self-loop)")
    goal = pseudogoal_mask(c, g, gr)
    return GridMDP(
        values=c,
        neighbors=nb,
        rewards=np.ascontiguousarray(reward_table(c, nb, g)),
        goal=np.ascontiguousarray(goal),
        nongoal=np.flatnonzero(~goal).astype(np.int64),
        target=g,
        goal_range=gr,
    )
