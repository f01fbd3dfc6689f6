"""Tests of morphq.learn.stopping: delta_pi, the Wilson interval, Monte Carlo and exact success."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from morphq.learn import qlearning as ql
from morphq.learn import qlearning_python as qp
from morphq.learn.config import StoppingConfig
from morphq.learn.mdp import make_mdp
from morphq.learn.qlearning_python import Agent
from morphq.learn.stopping import (
    exact_success,
    level_converged,
    monte_carlo_success,
    policy_change,
    policy_change_met,
    success_met,
    wilson_interval,
)


def test_policy_change_counts_nongoal_nodes_only() -> None:
    prev = np.array([0, 1, 2, 3, 0])
    cur = np.array([0, 2, 2, 0, 1])
    # nodes 1, 3, 4 changed; node 4 is a goal and does not count
    assert policy_change(prev, cur, np.array([0, 1, 2, 3])) == 0.5
    assert policy_change(prev, cur, np.array([], dtype=np.int64)) == 0.0
    with pytest.raises(ValueError, match="same shape"):
        policy_change(prev, cur[:3], np.array([0]))


def wilson_by_roots(k: int, n: int, z: float) -> tuple[float, float]:
    """Independent reference: the roots in p of (k/n - p)**2 = z**2 p (1 - p) / n."""
    ph = k / n
    a = 1 + z * z / n
    b = -(2 * ph + z * z / n)
    c = ph * ph
    roots = np.sort(np.roots([a, b, c]).real)
    return float(roots[0]), float(roots[-1])


@given(n=st.integers(1, 2000), frac=st.floats(0, 1))
def test_wilson_interval_solves_its_quadratic(n: int, frac: float) -> None:
    k = round(frac * n)
    low, high = wilson_interval(k, n)
    ref = wilson_by_roots(k, n, 1.959963984540054)
    assert low == pytest.approx(max(0.0, ref[0]), abs=1e-7)
    assert high == pytest.approx(min(1.0, ref[1]), abs=1e-7)
    assert low <= k / n <= high


def test_wilson_known_values() -> None:
    # 500 of 500: the lower end is n / (n + z**2)
    low, high = wilson_interval(500, 500)
    assert high == 1.0 and low == pytest.approx(500 / (500 + 1.959963984540054**2), abs=1e-12)
    with pytest.raises(ValueError, match=r"successes must be an integer in \[0, 10\]"):
        wilson_interval(11, 10)


def graph() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Chain 0-1-2-3-4, goal at 4; Q sends 0..2 right, 3 left into 2 (so 0..3 loop/fail)."""
    nb = np.array([[-1, 1], [0, 2], [1, 3], [2, 4], [3, -1]], dtype=np.int64)
    values = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
    q = np.array([[0, 1], [0, 1], [0, 1], [1, 0], [0, 0]], dtype=np.float64)
    return values, nb, q


def test_exact_success_by_hand() -> None:
    values, nb, q = graph()
    mdp = make_mdp(values, nb, 1.0, 0.1)
    # 2 -> 3 -> 2 -> ... loops: every start fails
    est = exact_success(Agent(q, np.zeros(q.shape, bool), nb, mdp.goal), mdp.nongoal, 20)
    assert est.success == 0.0 and est.method == "exact" and est.trials == 4
    q[3] = [0, 1]
    est = exact_success(Agent(q, np.zeros(q.shape, bool), nb, mdp.goal), mdp.nongoal, 20)
    assert (est.success, est.low, est.high) == (1.0, 1.0, 1.0)
    # a step limit of 3 moves: only starts 1, 2, 3 reach node 4
    est = exact_success(Agent(q, np.zeros(q.shape, bool), nb, mdp.goal), mdp.nongoal, 3)
    assert est.success == 0.75


def test_monte_carlo_equals_mean_of_exact_outcomes_at_drawn_starts() -> None:
    values, nb, q = graph()
    q[1] = [1, 0]  # 0 <-> 1 loop: 0 and 1 fail, 2 and 3 succeed
    q[3] = [0, 1]
    mdp = make_mdp(values, nb, 1.0, 0.1)
    noted = np.zeros(q.shape, bool)
    est = monte_carlo_success(
        Agent(q, noted, nb, mdp.goal), mdp.nongoal, 400, 20, np.random.default_rng(9)
    )
    # replay the draws: start index floor(4 u), u = rng.random()
    u = np.random.default_rng(9).random(400)
    starts = mdp.nongoal[np.minimum((u * 4).astype(int), 3)]
    ok = np.isin(starts, [2, 3])
    assert est.success == ok.mean() and est.trials == 400 and est.method == "monte_carlo"
    assert (est.low, est.high) == wilson_interval(int(ok.sum()), 400)
    exact = exact_success(Agent(q, noted, nb, mdp.goal), mdp.nongoal, 20)
    assert exact.success == 0.5
    assert est.low <= exact.success <= est.high


def test_unnoted_boundary_fails_a_rollout() -> None:
    values, nb, q = graph()
    q[0] = [1, 0]  # the greedy move at 0 is the boundary, not yet noted
    q[3] = [0, 1]
    mdp = make_mdp(values, nb, 1.0, 0.1)
    o, _, _ = ql.rollout_outcomes(
        Agent(q, np.zeros(q.shape, bool), nb, mdp.goal), np.array([0]), 20
    )
    assert o[0] == qp.BOUNDARY
    noted = np.zeros(q.shape, bool)
    noted[0, 0] = True  # once noted, the greedy move is the other one
    assert exact_success(Agent(q, noted, nb, mdp.goal), mdp.nongoal, 20).success == 1.0


def test_criteria_as_defined() -> None:
    cfg = StoppingConfig()
    assert not policy_change_met(math.nan, 0.05)  # the first pause only stores pi_1
    assert policy_change_met(0.0499, 0.05) and not policy_change_met(0.05, 0.05)
    assert success_met(0.98, 0.98) and not success_met(0.979, 0.98)
    assert level_converged(0.01, 0.99, cfg)
    assert not level_converged(math.nan, 1.0, cfg)
    assert not level_converged(0.01, 0.97, cfg)
    assert not level_converged(0.06, 1.0, cfg)
