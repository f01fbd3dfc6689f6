"""Tests of morphq.learn.value_iteration: value iteration against a chain solved by hand."""

from __future__ import annotations

import numpy as np
import pytest

from morphq.learn.mdp import make_mdp
from morphq.learn.value_iteration import bellman_backup, value_iteration


def chain4() -> tuple[np.ndarray, np.ndarray]:
    """Nodes 0..3 on a line with c = 0, 0.1, 0.2, 0.3; the goal is node 3 (g = 0.3)."""
    nb = np.array([[-1, 1], [0, 2], [1, 3], [2, -1]], dtype=np.int64)
    return np.array([0.0, 0.1, 0.2, 0.3]), nb


@pytest.mark.parametrize("gamma", [0.0, 0.5, 0.7, 0.95])
def test_chain_solved_by_hand(gamma: float) -> None:
    values, nb = chain4()
    mdp = make_mdp(values, nb, 0.3, 0.01)
    q = value_iteration(mdp, gamma, tol=1e-15)
    # moving right earns 0.1 per move; from node s the best is to walk right to the goal
    v2 = 0.1
    v1 = 0.1 + gamma * v2
    v0 = 0.1 + gamma * v1
    expected = {
        (0, 1): v0,
        (1, 1): v1,
        (2, 1): v2,
        (1, 0): -0.1 + gamma * v0,
        (2, 0): -0.1 + gamma * v1,
    }
    for (s, a), want in expected.items():
        assert q[s, a] == pytest.approx(want, abs=1e-12)
    assert q[0, 0] == 0.0 and q[3].tolist() == [0.0, 0.0]  # boundary and goal row


def test_solution_is_a_fixed_point_of_the_backup() -> None:
    rng = np.random.default_rng(2)
    n = 30
    nb = rng.integers(0, n - 1, size=(n, 4))
    nb = nb + (nb >= np.arange(n)[:, None])
    nb[rng.random((n, 4)) < 0.3] = -1
    nb[np.all(nb < 0, axis=1), 0] = (np.flatnonzero(np.all(nb < 0, axis=1)) + 1) % n
    mdp = make_mdp(rng.random(n), nb, 0.5, 0.05)
    q = value_iteration(mdp, 0.8, tol=1e-14)
    back = bellman_backup(q, mdp, 0.8)
    assert np.max(np.abs(back - q)) < 1e-13
    # an independent loop of the Bellman equation at every existing move
    for s in range(n):
        if mdp.goal[s]:
            continue
        for a in range(4):
            s2 = nb[s, a]
            if s2 < 0:
                continue
            nxt = 0.0 if mdp.goal[s2] else max(q[s2, b] for b in range(4) if nb[s2, b] >= 0)
            assert q[s, a] == pytest.approx(mdp.rewards[s, a] + 0.8 * nxt, abs=1e-12)


def test_value_iteration_rejects_bad_input() -> None:
    values, nb = chain4()
    mdp = make_mdp(values, nb, 0.3, 0.01)
    with pytest.raises(ValueError, match=r"discount must be in \[0, 1\)"):
        value_iteration(mdp, 1.0)
    with pytest.raises(ValueError, match="did not converge"):
        value_iteration(mdp, 0.9, tol=1e-15, max_iter=2)
