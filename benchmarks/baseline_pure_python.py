"""The baseline: a plain pure-Python implementation of one level's learning loop.

Lists of lists, one Python loop per step, no NumPy in the loop: what a first implementation of
METHOD.md section 5 looks like. It follows exactly the semantics and the order of random draws
of :mod:`morphq.learn.qlearning` (start, optional coin, move; a uniform index is
``floor(k * rng.random())``), so on the same graph and seed it ends with the *same* Q table as
the numba kernels, which ``bench_learning.py`` checks before it compares their speeds.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def _index(rng: np.random.Generator, k: int) -> int:
    if k <= 1:
        return 0
    j = int(rng.random() * k)
    return j if j < k else k - 1


def _greedy(qs: list[float], ns: list[bool]) -> int:
    best, best_q = -1, -math.inf
    for a, (v, blocked) in enumerate(zip(qs, ns, strict=True)):
        if not blocked and (best < 0 or v > best_q):
            best, best_q = a, v
    return best


def learn_level(
    values: list[float],
    neighbors: list[list[int]],
    target: float,
    goal_range: float,
    q0: list[list[float]],
    *,
    learning_rate: float,
    discount: float,
    epsilon: float,
    max_steps: int,
    episodes: int,
    pause_every: int,
    rollouts: int,
    policy_change: float,
    success: float,
    rng: np.random.Generator,
) -> dict[str, Any]:
    """One level: episodes in batches, and at each pause delta_pi and Monte Carlo success.

    Returns a dict with ``q``, ``noted``, ``episodes``, ``updates`` and ``history`` (a list of
    ``(episode, delta_pi, success)``).
    """
    n, n_act = len(values), len(neighbors[0])
    q = [list(row) for row in q0]
    noted = [[False] * n_act for _ in range(n)]
    dist = [abs(target - c) for c in values]
    goal = [d <= goal_range for d in dist]
    starts = [s for s in range(n) if not goal[s]]
    done, updates, history = 0, 0, []
    policy: list[int] | None = None
    while done < episodes:
        for _ in range(min(pause_every, episodes - done)):
            s = starts[_index(rng, len(starts))]
            for _step in range(max_steps):
                while True:  # epsilon-greedy among moves not noted; a boundary is noted
                    if epsilon >= 1.0:
                        explore = True
                    elif epsilon <= 0.0:
                        explore = False
                    else:
                        explore = rng.random() < epsilon
                    allowed = [a for a in range(n_act) if not noted[s][a]]
                    if not allowed:
                        a = -1
                        break
                    a = allowed[_index(rng, len(allowed))] if explore else _greedy(q[s], noted[s])
                    if neighbors[s][a] >= 0:
                        break
                    noted[s][a] = True
                if a < 0:
                    break
                s2 = neighbors[s][a]
                r = dist[s] - dist[s2]  # eq. (10)
                if goal[s2]:
                    tgt = r
                else:
                    tgt = r + discount * max(
                        q[s2][b] for b in range(n_act) if neighbors[s2][b] >= 0
                    )
                q[s][a] += learning_rate * (tgt - q[s][a])
                updates += 1
                s = s2
                if goal[s]:
                    break
        done += min(pause_every, episodes - done)
        # pause: greedy policy, delta_pi, Monte Carlo success
        new_policy = [_greedy(q[s], noted[s]) for s in range(n)]
        delta = (
            math.nan
            if policy is None
            else sum(new_policy[s] != policy[s] for s in starts) / len(starts)
        )
        policy = new_policy
        wins = 0
        for _ in range(rollouts):
            s = starts[_index(rng, len(starts))]
            for _step in range(max_steps):
                a = policy[s]
                if a < 0 or neighbors[s][a] < 0:
                    break
                s = neighbors[s][a]
                if goal[s]:
                    wins += 1
                    break
        rate = wins / rollouts
        history.append((done, delta, rate))
        if not math.isnan(delta) and delta < policy_change and rate >= success:
            break
    return {"q": q, "noted": noted, "episodes": done, "updates": updates, "history": history}
