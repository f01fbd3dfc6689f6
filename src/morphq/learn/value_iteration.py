"""Value iteration on a level's graph: the optimal action values Q* with the same rewards.

A level is a finite deterministic MDP (:mod:`morphq.learn.mdp`), so the Bellman optimality equation

    Q*(s, a) = r(s, a) + gamma * max_{a' existing at s'} Q*(s', a'),   s' = neighbors[s, a],

with the last term 0 when s' is a pseudogoal, has a unique solution for gamma < 1, found by
iterating the equation (a gamma-contraction in the max norm). Q-learning with every
state-action pair visited infinitely often converges to it (Watkins & Dayan 1992), which is
what the tests check. It also answers a question METHOD.md section 9 raises: how well could
the *optimal* discounted policy do on a given graph?

Only existing moves from non-goal nodes have a value; the returned table holds 0 at boundary
moves and on pseudogoal rows, and the mask ``(neighbors >= 0) & ~goal[:, None]`` marks the
meaningful entries.

References
----------
Bellman, *Dynamic Programming*, 1957. Sutton & Barto, *Reinforcement Learning: An
Introduction*, 1998, Sec. 4.4. Watkins & Dayan, Machine Learning 8:279-292, 1992.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from morphq._validate import check_int, check_range

if TYPE_CHECKING:
    from morphq.learn.mdp import GridMDP

__all__ = ["bellman_backup", "value_iteration"]


def bellman_backup(q: NDArray[np.float64], mdp: GridMDP, discount: float) -> NDArray[np.float64]:
    """One synchronous Bellman optimality backup of the whole table (a new array).

    Parameters
    ----------
    q : ndarray, shape (n, 2N)
    mdp : GridMDP
        The level's MDP; what is read: ``neighbors`` ((n, 2N) int64, -1 for a boundary),
        ``rewards`` ((n, 2N), eq. (10)) and ``goal`` ((n,) bool).
    discount : float in [0, 1)

    Returns
    -------
    ndarray, shape (n, 2N)
        ``r + gamma * V(s')`` at existing moves of non-goal nodes, 0 elsewhere, where
        ``V(s') = max`` of ``q[s']`` over the moves that exist at s', and 0 at a pseudogoal.
    """
    neighbors, goal = mdp.neighbors, mdp.goal
    valid = neighbors >= 0
    v = np.where(valid, q, -np.inf).max(axis=1)
    v = np.where(np.isfinite(v) & ~goal, v, 0.0)
    target = mdp.rewards + discount * v[np.where(valid, neighbors, 0)]
    return np.where(valid & ~goal[:, None], target, 0.0)


def value_iteration(
    mdp: GridMDP, discount: float, *, tol: float = 1e-12, max_iter: int = 100_000
) -> NDArray[np.float64]:
    """Optimal action values Q* of a level's MDP by value iteration.

    Parameters
    ----------
    mdp : GridMDP
        The level's MDP (what is read: see :func:`bellman_backup`).
    discount : float
        gamma in [0, 1).
    tol : float
        Stop when the largest change of a sweep is at most ``tol``; the error to Q* is then at
        most ``tol * gamma / (1 - gamma)`` (contraction bound).
    max_iter : int
        Largest number of sweeps.

    Returns
    -------
    ndarray, shape (n, 2N)
        Q*, with 0 at boundary moves and on pseudogoal rows.

    Raises
    ------
    ValueError
        For a discount outside [0, 1), or if ``max_iter`` sweeps do not reach ``tol``.
    """
    gamma = check_range("discount", discount, 0.0, 1.0, high_open=True)
    check_range("tol", tol, 0.0, None, low_open=True)
    check_int("max_iter", max_iter, 1, None)
    q = np.zeros(mdp.rewards.shape)
    for _ in range(max_iter):
        new = bellman_backup(q, mdp, gamma)
        change = float(np.max(np.abs(new - q))) if q.size else 0.0
        q = new
        if change <= tol:
            return q
    raise ValueError(f"value iteration did not converge to tol = {tol:g} in {max_iter} sweeps")
