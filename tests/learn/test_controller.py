"""Tests of the greedy policy and value function (morphq.learn.qlearning) and of the
hierarchical controller on a hand-made two-level case (METHOD.md section 7)."""

from __future__ import annotations

import numpy as np
import pytest

from doubles import Level, chain_level
from morphq.learn.controller import HierarchicalController, end_to_end_success, level_success
from morphq.learn.qlearning import greedy_policy, value_function

L, R = 0, 1  # the two actions of a 1-D state: left, right


def two_levels() -> tuple[Level, Level]:
    g = 0.6
    # level 1 on D = [0, 1]: goal band 0.6 +- 0.2 holds 0.5 and 0.75
    lev1 = chain_level([0.0, 0.25, 0.5, 0.75, 1.0], [R, R, R, L, L], 0.2, g)
    # level 2 in [0.45, 0.8]: final band 0.6 +- 0.02 holds 0.6 only; 0.75 and 0.8 walk right,
    # and the right move at 0.8 has no neighbour: a failure
    xs2 = [0.45, 0.5, 0.55, 0.6, 0.65, 0.7, 0.75, 0.8]
    lev2 = chain_level(xs2, [R, R, R, L, L, L, R, R], 0.02, g)
    return lev1, lev2


def test_greedy_policy_and_value_function_by_hand() -> None:
    q = np.array([[0.5, 0.5, -1.0, 2.0], [3.0, 1.0, 1.0, 1.0], [0.0, 0.0, 0.0, 0.0]])
    noted = np.zeros((3, 4), bool)
    noted[0, 3] = True
    noted[2] = True
    assert greedy_policy(q, noted).tolist() == [0, 0, -1]
    assert greedy_policy(q).tolist() == [3, 0, 0]
    v = value_function(q, noted, goal=np.array([False, True, False]))
    assert v[0] == 0.5 and v[1] == 0.0 and np.isnan(v[2])


def test_controller_on_two_levels_by_hand() -> None:
    lev1, lev2 = two_levels()
    ctl = HierarchicalController([lev1, lev2], [0.0], [1.0], 0.6, 0.02, max_steps=10)
    # level-1 starts 0, 0.25, 0.5 end at 0.5 -> level-2 node 0.5 -> 0.55 -> 0.6: success;
    # starts 0.75 and 1.0 end at 0.75 -> level-2 node 0.75 -> 0.8 -> boundary: failure
    assert ctl.node_success.tolist() == [True, True, True, False, False]
    assert ctl.trajectory([0.1]) == [(1, 0), (1, 1), (1, 2), (2, 1), (2, 2), (2, 3)]
    assert ctl.trajectory([0.95]) == [(1, 4), (1, 3), (2, 6), (2, 7)]
    assert ctl.succeeds(np.array([[0.1], [0.62], [0.63], [0.9]])).tolist() == [
        True,
        True,
        False,  # nearest level-1 node of 0.63 is 0.75
        False,
    ]
    # shapes in [0, 0.625) start at a successful level-1 node: the success is 0.625
    est = end_to_end_success(ctl, 20_000, np.random.default_rng(0))
    assert est.low <= 0.625 <= est.high and abs(est.success - 0.625) < 0.015
    assert est.trials == 20_000 and est.method == "monte_carlo"


def test_controller_step_limit_and_noted_boundaries() -> None:
    lev1, lev2 = two_levels()
    # with 1 step per level, the start at 0 cannot reach 0.5
    ctl = HierarchicalController([lev1, lev2], [0.0], [1.0], 0.6, 0.02, max_steps=1)
    assert ctl.node_success.tolist() == [False, False, False, False, False]
    # once the boundary at 0.8 is noted, 0.8 goes left and starts near 1 succeed too
    lev2.noted[7, R] = True
    lev2.q[6] = [1.0, 0.0]
    ctl = HierarchicalController([lev1, lev2], [0.0], [1.0], 0.6, 0.02, max_steps=10)
    assert ctl.node_success.tolist() == [True] * 5


def test_node_within_final_range_ends_the_run() -> None:
    lev1, lev2 = two_levels()
    lev1.values[2] = 0.6  # the level-1 pseudogoal 0.5 now has c = g exactly
    lev1.goal = np.abs(lev1.values - 0.6) <= 0.2
    lev2.q[:] = 0.0
    lev2.q[:, R] = 1.0  # level 2 would now fail from everywhere
    ctl = HierarchicalController([lev1, lev2], [0.0], [1.0], 0.6, 0.02, max_steps=10)
    assert ctl.node_success.tolist() == [True, True, True, False, False]


def test_level_success_and_errors() -> None:
    lev1, lev2 = two_levels()
    assert level_success(lev1, 10).success == 1.0
    # level 2: 0.45, 0.5, 0.55, 0.65, 0.7 succeed; 0.75, 0.8 fail: 5 of 7 non-goal nodes
    assert level_success(lev2, 10).success == pytest.approx(5 / 7)
    with pytest.raises(ValueError, match="at least one learned level"):
        HierarchicalController([], [0.0], [1.0], 0.6, 0.02, 10)
    with pytest.raises(ValueError, match="noted must have the shape of q"):
        greedy_policy(np.zeros((3, 2)), np.zeros((2, 2), bool))


def test_last_level_share_counts_only_successes_of_the_last_policy() -> None:
    """On a hand-made two-level chain: a start whose level-1 pseudogoal already lies within the
    final range succeeds without level 2; only the others count as reached by level 2."""
    from types import SimpleNamespace

    from morphq.learn.controller import HierarchicalController

    def level(nodes, values, neighbors, goal):  # type: ignore[no-untyped-def]
        n = len(nodes)
        q = np.zeros((n, 2))
        for i, row in enumerate(neighbors):  # greedy: move right (action 1) where possible
            q[i, 1] = 1.0 if row[1] >= 0 else 0.0
            q[i, 0] = -1.0
        return SimpleNamespace(
            nodes=np.asarray(nodes, float)[:, None],
            values=np.asarray(values, float),
            neighbors=np.asarray(neighbors, np.int64),
            q=q,
            noted=np.zeros((n, 2), bool),
            goal=np.asarray(goal, bool),
        )

    # level 1 on [0, 1]: nodes 0, 0.5, 1; node 2 is the pseudogoal, its value within gr_M
    l1 = level([0.0, 0.5, 1.0], [0.0, 0.5, 1.0], [[-1, 1], [0, 2], [1, -1]], [0, 0, 1])
    # level 2: nodes 0.9, 1.0; node 1 is the pseudogoal
    l2 = level([0.9, 1.0], [0.9, 1.0], [[-1, 1], [0, -1]], [0, 1])
    ctl = HierarchicalController([l1, l2], [0.0], [1.0], 1.0, 0.01, 10)
    pts = np.array([[0.0], [0.5], [1.0]])
    assert ctl.succeeds(pts).tolist() == [True, True, True]
    # every start ends at level-1 node 2 (value 1.0, within the final range): no level-2 credit
    assert ctl.succeeds_at_last_level(pts).tolist() == [False, False, False]
    # with a final range that node 2 misses, the chain hands over to level 2 and succeeds there
    l1_far = level([0.0, 0.5, 1.0], [0.0, 0.5, 0.97], [[-1, 1], [0, 2], [1, -1]], [0, 0, 1])
    ctl = HierarchicalController([l1_far, l2], [0.0], [1.0], 1.0, 0.01, 10)
    assert ctl.succeeds(pts).tolist() == [True, True, True]
    assert ctl.succeeds_at_last_level(pts).tolist() == [True, True, True]
