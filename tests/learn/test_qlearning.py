"""Tests of morphq.learn.qlearning: the Q update against hand computations, boundaries, tie-breaking,
kernel/twin agreement, and convergence to value iteration's Q* on small deterministic graphs."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphq.learn import qlearning as ql
from morphq.learn import qlearning_python as qp
from morphq.learn.config import LevelLearning
from morphq.learn.mdp import make_mdp
from morphq.learn.qlearning_python import Agent, Episodes
from morphq.learn.value_iteration import value_iteration


def chain3() -> tuple[np.ndarray, np.ndarray]:
    """Three nodes on a line, c = 0, 0.5, 1; node 2 is the goal for g = 1, gr = 0.1."""
    nb = np.array([[-1, 1], [0, 2], [1, -1]], dtype=np.int64)
    return np.array([0.0, 0.5, 1.0]), nb


def lattice(side: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A side x side 4-neighbour lattice with random coefficients (2-D, actions L/R per axis)."""
    idx = np.arange(side * side).reshape(side, side)
    nb = -np.ones((side * side, 4), dtype=np.int64)
    for i in range(side):
        for j in range(side):
            s = idx[i, j]
            nb[s] = [
                idx[i - 1, j] if i > 0 else -1,
                idx[i + 1, j] if i < side - 1 else -1,
                idx[i, j - 1] if j > 0 else -1,
                idx[i, j + 1] if j < side - 1 else -1,
            ]
    rng = np.random.default_rng(seed)
    return rng.random(side * side), nb


def random_graph(n: int, n_act: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Random neighbour table with about a third of the moves missing (no self-loops)."""
    rng = np.random.default_rng(seed)
    nb = rng.integers(0, n - 1, size=(n, n_act))
    nb = nb + (nb >= np.arange(n)[:, None])  # skip the node itself
    nb[rng.random((n, n_act)) < 0.33] = -1
    nb[np.all(nb < 0, axis=1), 0] = (np.flatnonzero(np.all(nb < 0, axis=1)) + 1) % n
    return rng.random(n), nb.astype(np.int64)


def _run(fn, q, noted, mdp, starts, count, settings, rng) -> int:
    """``fn`` (the entry or its twin) on ``mdp`` from ``starts``; ``settings``: (learning rate,
    discount, epsilon, step limit)."""
    lr, gamma, eps, steps = settings
    lc = LevelLearning(learning_rate=lr, discount=gamma, epsilon=eps, max_steps=steps, episodes=0)
    return int(fn(mdp.agent(q, noted), Episodes(mdp.rewards, starts, count, lc), rng))


def _rollouts(fn, q, noted, nb, goal, starts, steps):
    return fn(Agent(q, noted, nb, goal), starts, steps)


def _mc(fn, q, noted, nb, goal, starts, rollouts, steps, rng) -> int:
    return int(fn(Agent(q, noted, nb, goal), starts, rollouts, steps, rng))


# --------------------------------------------------------------------------- hand computations


def test_one_update_matches_hand_computation() -> None:
    values, nb = chain3()
    mdp = make_mdp(values, nb, 1.0, 0.1)
    q = np.array([[0.0, 0.2], [0.3, 0.7], [0.0, 0.0]])
    noted = np.zeros(q.shape, dtype=bool)
    rng = np.random.default_rng(0)
    n = _run(ql.run_episodes, q, noted, mdp, np.array([0]), 1, (0.5, 0.9, 0.0, 1), rng)
    # greedy at node 0 is "right" (0.2 > 0); r = |1 - 0| - |1 - 0.5| = 0.5;
    # target = 0.5 + 0.9 * max(0.3, 0.7) = 1.13; Q = 0.2 + 0.5 * (1.13 - 0.2) = 0.665
    assert n == 1
    assert q[0, 1] == pytest.approx(0.665, abs=1e-15)
    assert q[0, 0] == 0.0 and q[1].tolist() == [0.3, 0.7]


def test_boundary_is_noted_costs_no_step_and_greedy_picks_another() -> None:
    values, nb = chain3()
    mdp = make_mdp(values, nb, 1.0, 0.1)
    q = np.array([[5.0, 0.2], [0.3, 0.7], [0.0, 0.0]])  # greedy would pick the boundary
    noted = np.zeros(q.shape, dtype=bool)
    rng = np.random.default_rng(0)
    n = _run(ql.run_episodes, q, noted, mdp, np.array([0]), 1, (0.5, 0.9, 0.0, 1), rng)
    assert noted[0, 0] and noted.sum() == 1
    assert n == 1  # the one allowed step was still taken
    assert q[0, 0] == 5.0  # a boundary's Q is never updated
    assert q[0, 1] == pytest.approx(0.665, abs=1e-15)


def test_terminal_update_uses_reward_only() -> None:
    values, nb = chain3()
    mdp = make_mdp(values, nb, 1.0, 0.1)
    q = np.array([[0.0, 0.0], [0.0, 0.4], [9.0, 9.0]])  # values at the goal must be ignored
    noted = np.zeros(q.shape, dtype=bool)
    rng = np.random.default_rng(0)
    _run(ql.run_episodes, q, noted, mdp, np.array([1]), 1, (0.25, 0.9, 0.0, 5), rng)
    # r = |1 - 0.5| - |1 - 1| = 0.5, terminal: Q = 0.4 + 0.25 * (0.5 - 0.4) = 0.425
    assert q[1, 1] == pytest.approx(0.425, abs=1e-15)


def test_target_maximises_over_existing_moves_only() -> None:
    values, nb = chain3()
    mdp = make_mdp(values, nb, 1.0, 0.1)
    # node 0's left move does not exist; its large Q must not enter the target from node 1
    q = np.array([[100.0, 0.3], [0.6, 0.0], [0.0, 0.0]])
    noted = np.zeros(q.shape, dtype=bool)
    rng = np.random.default_rng(0)
    _run(ql.run_episodes, q, noted, mdp, np.array([1]), 1, (1.0, 0.5, 0.0, 1), rng)
    # greedy at 1 is left (0.6); r = 0.5 - 1.0 = -0.5; target = -0.5 + 0.5 * 0.3 = -0.35
    assert q[1, 0] == pytest.approx(-0.35, abs=1e-15)


def test_exploration_coin_draws_only_strictly_between_0_and_1() -> None:
    cases = [(1.0, True, 0), (0.0, False, 0), (0.95, True, 1), (0.9, False, 1)]
    for epsilon, expected, draws in cases:
        rng, ref = np.random.default_rng(4), np.random.default_rng(4)  # seed 4 draws 0.943...
        assert qp.explores(rng, epsilon) is expected
        for _ in range(draws):
            ref.random()
        assert rng.bit_generator.state == ref.bit_generator.state


def test_greedy_ties_go_to_lowest_index_excluding_noted() -> None:
    q = np.array([[1.0, 1.0, 1.0, 0.0], [0.0, 2.0, 2.0, 2.0], [0.0, 0.0, 0.0, 0.0]])
    noted = np.array([[True, False, False, False], [False] * 4, [True] * 4])
    assert ql.greedy_policy(q, noted).tolist() == [1, 1, -1]
    assert qp.greedy_policy_py(q, noted).tolist() == [1, 1, -1]
    assert qp.greedy_action(q[0], np.zeros(4, dtype=bool)) == 0


# --------------------------------------------------------------------------- invariants


@given(
    q=st.floats(-1e6, 1e6), target=st.floats(-1e6, 1e6), lr=st.floats(1e-6, 1.0, exclude_min=False)
)
def test_update_moves_toward_target_without_overshoot(q: float, target: float, lr: float) -> None:
    new = qp.q_update(q, target, lr)
    assert abs(new - target) <= abs(q - target) * (1 + 1e-12) + 1e-9
    assert min(q, target) - 1e-9 <= new <= max(q, target) + 1e-9


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), lr=st.floats(0.01, 1.0))
def test_kernel_update_never_overshoots(seed: int, lr: float) -> None:
    values, nb = random_graph(12, 4, seed % 1000)
    mdp = make_mdp(values, nb, 0.5, 0.05)
    if mdp.nongoal.size == 0:
        return
    rng = np.random.default_rng(seed)
    q = rng.normal(size=nb.shape)
    noted = np.zeros(nb.shape, dtype=bool)
    before = q.copy()
    # one step from one start: exactly one entry moves, toward its target
    start = mdp.nongoal[:1]
    _run(ql.run_episodes, q, noted, mdp, start, 1, (lr, 0.7, 1.0, 1), rng)
    changed = np.argwhere(q != before)
    assert len(changed) <= 1
    for s, a in changed:
        s2 = nb[s, a]
        nxt = 0.0 if mdp.goal[s2] else before[s2][nb[s2] >= 0].max()
        target = mdp.rewards[s, a] + 0.7 * nxt
        assert abs(q[s, a] - target) <= abs(before[s, a] - target) + 1e-12


@pytest.mark.parametrize("epsilon", [1.0, 0.3, 0.0])
def test_boundary_moves_never_taken(epsilon: float) -> None:
    values, nb = random_graph(40, 6, 7)
    mdp = make_mdp(values, nb, 0.5, 0.02)
    rng = np.random.default_rng(3)
    q0 = rng.normal(size=nb.shape)  # random initial Q, also at boundaries
    q = q0.copy()
    noted = np.zeros(nb.shape, dtype=bool)
    _run(ql.run_episodes, q, noted, mdp, mdp.nongoal, 300, (0.3, 0.7, epsilon, 30), rng)
    assert np.all(nb[noted] < 0)  # only boundaries are noted
    assert np.array_equal(q[nb < 0], q0[nb < 0])  # a boundary's Q never changes
    pi = ql.greedy_policy(q, noted)
    assert not np.any(noted[np.arange(len(pi))[pi >= 0], pi[pi >= 0]])
    # with every boundary noted, no greedy rollout can choose one
    o, _, _ = _rollouts(ql.rollout_outcomes, q, nb < 0, nb, mdp.goal, np.arange(40), 50)
    assert not np.any(o == qp.BOUNDARY)


# --------------------------------------------------------------------------- twins


@pytest.mark.parametrize(("epsilon", "seed"), [(1.0, 0), (0.5, 1), (0.0, 2), (0.9, 3)])
def test_kernel_and_twin_agree(epsilon: float, seed: int) -> None:
    values, nb = random_graph(30, 4, seed)
    mdp = make_mdp(values, nb, 0.5, 0.03)
    init = np.random.default_rng(seed).normal(scale=0.1, size=nb.shape)
    out = []
    for fn in (ql.run_episodes, qp.run_episodes_py):
        q, noted = init.copy(), np.zeros(nb.shape, dtype=bool)
        rng = np.random.default_rng(100 + seed)
        n = _run(fn, q, noted, mdp, mdp.nongoal, 60, (0.2, 0.8, epsilon, 25), rng)
        out.append((q, noted, n, rng.bit_generator.state))
    (q1, m1, n1, s1), (q2, m2, n2, s2) = out
    assert n1 == n2 and n1 > 0
    assert np.array_equal(q1, q2) and np.array_equal(m1, m2)
    assert s1 == s2  # the generator was consumed identically
    assert np.array_equal(ql.greedy_policy(q1, m1), qp.greedy_policy_py(q1, m1))
    starts = np.arange(30, dtype=np.int64)
    for a, b in zip(
        _rollouts(ql.rollout_outcomes, q1, m1, nb, mdp.goal, starts, 40),
        _rollouts(qp.rollout_outcomes_py, q1, m1, nb, mdp.goal, starts, 40),
        strict=True,
    ):
        assert np.array_equal(a, b)
    r1, r2 = np.random.default_rng(5), np.random.default_rng(5)
    k1 = _mc(ql.monte_carlo_successes, q1, m1, nb, mdp.goal, mdp.nongoal, 200, 40, r1)
    k2 = _mc(qp.monte_carlo_successes_py, q1, m1, nb, mdp.goal, mdp.nongoal, 200, 40, r2)
    assert k1 == k2 and r1.bit_generator.state == r2.bit_generator.state


@pytest.mark.parametrize("seed", [0, 2, 3])
def test_cycle_aware_rollouts_agree_with_full_walks(seed: int) -> None:
    # random Q on a random graph: greedy policies full of cycles and boundary picks
    values, nb = random_graph(60, 4, seed)
    mdp = make_mdp(values, nb, float(np.median(values)), 0.03)
    q = np.random.default_rng(seed).normal(size=nb.shape)
    noted = (nb < 0) & (np.random.default_rng(seed + 1).random(nb.shape) < 0.9)
    o, _, _ = _rollouts(qp.rollout_outcomes_py, q, noted, nb, mdp.goal, mdp.nongoal, 30)
    assert np.any(o == qp.STEP_LIMIT) and np.any(o == qp.SUCCESS)  # both kinds occur
    r1, r2 = np.random.default_rng(seed), np.random.default_rng(seed)
    k1 = _mc(ql.monte_carlo_successes, q, noted, nb, mdp.goal, mdp.nongoal, 1000, 30, r1)
    k2 = _mc(qp.monte_carlo_successes_py, q, noted, nb, mdp.goal, mdp.nongoal, 1000, 30, r2)
    assert k1 == k2


def test_same_seed_same_result_and_rollout_outcomes_by_hand() -> None:
    values, nb = chain3()
    mdp = make_mdp(values, nb, 1.0, 0.1)
    q = np.array([[0.0, 1.0], [0.0, 1.0], [0.0, 0.0]])
    o, k, e = _rollouts(
        ql.rollout_outcomes, q, np.zeros((3, 2), bool), nb, mdp.goal, np.array([0, 1, 2]), 5
    )
    assert o.tolist() == [qp.SUCCESS] * 3 and k.tolist() == [2, 1, 0] and e.tolist() == [2, 2, 2]
    q[1] = [1.0, 0.0]  # 0 -> 1 -> 0 -> ... oscillates
    o, k, _ = _rollouts(
        ql.rollout_outcomes, q, np.zeros((3, 2), bool), nb, mdp.goal, np.array([0]), 5
    )
    assert o.tolist() == [qp.STEP_LIMIT] and k.tolist() == [5]
    q[0] = [1.0, 0.0]  # greedy picks the (un-noted) boundary at node 0
    o, k, _ = _rollouts(
        ql.rollout_outcomes, q, np.zeros((3, 2), bool), nb, mdp.goal, np.array([0]), 5
    )
    assert o.tolist() == [qp.BOUNDARY] and k.tolist() == [0]
    runs = []
    for _ in range(2):
        v, g = lattice(6, 1)
        m = make_mdp(v, g, 0.5, 0.05)
        qq, nn = np.zeros(g.shape), np.zeros(g.shape, bool)
        rng = np.random.default_rng(11)
        _run(ql.run_episodes, qq, nn, m, m.nongoal, 50, (0.1, 0.7, 1.0, 50), rng)
        runs.append(qq)
    assert np.array_equal(runs[0], runs[1])


# --------------------------------------------------------------------------- convergence to Q*


@pytest.mark.parametrize(("side", "seed", "gamma", "lr"), [(5, 0, 0.7, 0.5), (6, 4, 0.9, 0.3)])
def test_q_learning_converges_to_value_iteration(
    side: int, seed: int, gamma: float, lr: float
) -> None:
    values, nb = lattice(side, seed)
    mdp = make_mdp(values, nb, 0.5, 0.08)
    assert 0 < mdp.goal.sum() < side * side
    q_star = value_iteration(mdp, gamma, tol=1e-14)
    q = np.zeros(nb.shape)
    noted = np.zeros(nb.shape, dtype=bool)
    rng = np.random.default_rng(seed)
    n = _run(ql.run_episodes, q, noted, mdp, mdp.nongoal, 20000, (lr, gamma, 1.0, 60), rng)
    mask = (nb >= 0) & ~mdp.goal[:, None]
    # The MDP and rewards are deterministic, so the targets carry no noise: with a constant
    # step size the error contracts by at least (1 - lr (1 - gamma)) each time a pair is
    # updated (after its successors), and the n / #pairs > 500 updates per pair leave it
    # far below 1e-9; the tolerance only has to cover rounding.
    assert n / mask.sum() > 500
    assert np.max(np.abs(q[mask] - q_star[mask])) < 1e-9
    # the learned greedy policy's values equal the optimal ones
    v_learn = np.where(nb >= 0, q, -np.inf).max(axis=1)
    v_star = np.where(nb >= 0, q_star, -np.inf).max(axis=1)
    assert np.allclose(v_learn[~mdp.goal], v_star[~mdp.goal], atol=1e-9)
