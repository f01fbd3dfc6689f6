"""The numba kernels of Q-learning: episodes, greedy policies, greedy rollouts and the Monte
Carlo count of successes (conventions: :mod:`morphq.learn.qlearning`, which wraps them).

Each kernel has a plain-Python twin in :mod:`morphq.learn.qlearning_python`, tested equal.

Compile time (the first run on a machine compiles these, :mod:`morphq.experiment.compiling`):
numba compiles every jitted function it reaches as a module of its own (its own passes, LLVM
optimisation and machine code), and a kernel's first compile on a machine is part of the
first command's wait. So only four functions are compiled on their own: the kernels
:func:`run_episodes_jit`, :func:`greedy_policy_into`, :func:`rollouts_into` and
:func:`policy_successes_into`. The helpers (``_draw``, ``_explores``, ``_greedy``, ``_choose``,
``_rollout``) are ``inline="always"``, spliced into their callers before type inference (the
same operations, so the same bits); the kernels allocate nothing and return no arrays (the
typed entries of :mod:`morphq.learn.qlearning` allocate their outputs and call them), and use no NumPy feature that numba compiles as a
function of its own where a loop does (``np.full``, ``int(float)``:
:func:`~morphq.learn.qlearning_python.draw_index` uses ``math.floor``). The group compiles in
about two thirds of the CPU time it took with every helper compiled on its own
(docs/startup.md), with the same results and no loss of speed.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from morphq._lapack import load_blas_lapack
from morphq.learn.qlearning_python import Agent, Episodes, draw_index, explores

#: numba's first kernel load imports SciPy's Cython BLAS: load it without ``scipy.linalg``'s
#: package (a third of a second at each start; :mod:`morphq._lapack`)
load_blas_lapack()

#: The uniform index in [0, k) and the exploration coin (:mod:`morphq.learn.qlearning`),
#: compiled from their one definitions (inlined into each caller, as the other helpers below).
_draw = numba.njit(inline="always")(draw_index)
_explores = numba.njit(inline="always")(explores)


@numba.njit(inline="always")
def _greedy(q: NDArray, noted: NDArray, s: int) -> int:  # pragma: no cover - compiled
    best = -1
    best_q = -np.inf
    for a in range(q.shape[1]):
        if not noted[s, a] and (best < 0 or q[s, a] > best_q):
            best = a
            best_q = q[s, a]
    return best


@numba.njit(inline="always")
def _choose(
    agent: Agent, s: int, epsilon: float, rng: np.random.Generator
) -> int:  # pragma: no cover - compiled
    q, noted, neighbors, _ = agent
    n_act = q.shape[1]
    while True:
        if _explores(rng, epsilon):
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
def run_episodes_jit(
    agent: Agent, batch: Episodes, rng: np.random.Generator
) -> int:  # pragma: no cover - compiled
    q, _, neighbors, goal = agent
    rewards, starts, episodes, lc = batch
    learning_rate, discount, epsilon, max_steps, _ = lc
    n_act = q.shape[1]
    updates = 0
    for _ in range(episodes):
        s = starts[_draw(rng, starts.shape[0])]
        for _step in range(max_steps):
            a = _choose(agent, s, epsilon, rng)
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
def greedy_policy_into(
    q: NDArray, noted: NDArray, out: NDArray
) -> None:  # pragma: no cover - compiled
    for s in range(q.shape[0]):
        out[s] = _greedy(q, noted, s)


@numba.njit(inline="always")
def _rollout(agent: Agent, s: int, max_steps: int) -> tuple[int, int, int]:  # pragma: no cover
    q, noted, neighbors, goal = agent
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
def rollouts_into(
    agent: Agent, starts: NDArray, max_steps: int, out: NDArray
) -> None:  # pragma: no cover - compiled
    for i in range(starts.shape[0]):
        o, k, e = _rollout(agent, starts[i], max_steps)
        out[0, i] = o
        out[1, i] = k
        out[2, i] = e


@numba.njit(cache=True, nogil=True)
def policy_successes_into(
    agent: Agent,
    starts: NDArray,
    rollouts: int,
    max_steps: int,
    rng: np.random.Generator,
    work: NDArray,
) -> int:  # pragma: no cover - compiled
    # The greedy policy into work[0], then greedy rollouts of it. A rollout that comes back to
    # a node it has visited (work[1], the rollout that last visited each node) is in a cycle
    # without a pseudogoal (the policy is deterministic), so it would only end at the step
    # limit: it is stopped there as a failure. Same outcomes as _rollout, fewer steps.
    q, noted, neighbors, goal = agent
    policy = work[0]
    stamp = work[1]
    for s in range(q.shape[0]):
        policy[s] = _greedy(q, noted, s)
        stamp[s] = -1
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
