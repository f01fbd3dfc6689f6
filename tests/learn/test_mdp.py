"""Tests of morphq.learn.mdp: reward eq. (10), pseudogoals, the reward table and parameter arrays."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from morphq.airfoil.config import ProblemConfig
from morphq.airfoil.problem import full_parameters
from morphq.learn.mdp import make_mdp, pseudogoal_mask, reward, reward_table

finite = st.floats(-10, 10, allow_nan=False)


def test_reward_by_hand() -> None:
    # |0.3 - 0.2| - |0.3 - 0.25| = 0.1 - 0.05
    assert reward(0.2, 0.25, 0.3) == pytest.approx(0.05, abs=1e-15)
    assert reward(0.25, 0.2, 0.3) == pytest.approx(-0.05, abs=1e-15)
    # overshooting past the goal counts the distance, not the direction
    assert reward(0.2, 0.4, 0.3) == pytest.approx(0.0, abs=1e-15)


@given(a=finite, b=finite, g=finite)
def test_reward_is_antisymmetric(a: float, b: float, g: float) -> None:
    assert reward(a, b, g) == -reward(b, a, g)


@given(path=st.lists(finite, min_size=2, max_size=8), g=finite)
def test_rewards_telescope_along_a_path(path: list[float], g: float) -> None:
    total = sum(reward(a, b, g) for a, b in itertools.pairwise(path))
    assert total == pytest.approx(abs(g - path[0]) - abs(g - path[-1]), abs=1e-9)


def test_reward_table_matches_loop_and_is_zero_at_boundaries() -> None:
    rng = np.random.default_rng(0)
    values = rng.random(7)
    nb = np.array([[1, -1], [0, 2], [1, 3], [2, 4], [3, 5], [4, 6], [5, -1]])
    table = reward_table(values, nb, 0.4)
    for s in range(7):
        for a in range(2):
            want = 0.0 if nb[s, a] < 0 else reward(values[s], values[nb[s, a]], 0.4)
            assert table[s, a] == want


def test_pseudogoal_band_is_closed() -> None:
    # dyadic numbers: the band edges are exact
    values = np.array([0.25, 0.2499, 0.5, 0.75, 0.7501])
    assert pseudogoal_mask(values, 0.5, 0.25).tolist() == [True, False, True, True, False]


def test_full_parameters_orders_columns_and_fills_fixed_values() -> None:
    prob = ProblemConfig(
        state=("incidence", "camber"), lower=(-2.0, 0.0), upper=(4.0, 5.0), thickness=15.0
    )
    out = full_parameters(np.array([[1.0, 2.5], [3.0, 0.5]]), prob)
    # columns: thickness, camber, camber_pos, incidence
    assert out.tolist() == [[15.0, 2.5, 40.0, 1.0], [15.0, 0.5, 40.0, 3.0]]
    with pytest.raises(ValueError, match="one column per state axis"):
        full_parameters(np.zeros((2, 3)), prob)


def test_make_mdp_builds_goal_and_start_sets() -> None:
    nb = np.array([[-1, 1], [0, 2], [1, -1]])
    mdp = make_mdp([0.0, 0.5, 1.0], nb, 1.0, 0.1)
    assert mdp.goal.tolist() == [False, False, True]
    assert mdp.nongoal.tolist() == [0, 1]
    assert mdp.n == 3 and mdp.n_actions == 2
    assert mdp.rewards.tolist() == [[0.0, 0.5], [-0.5, 0.5], [-0.5, 0.0]]


@pytest.mark.parametrize(
    ("nb", "match"),
    [
        (np.array([[1, 1], [0, 5]]), r"neighbors entries must be -1 or a node index in \[0, 1\]"),
        (np.array([[0, 1], [0, -1]]), "self-loop"),
        (np.array([[1], [0]]), r"neighbors must be an \(n, 2N\) table"),
        (np.array([[1.0, -1.0], [0.0, -1.0]]), "neighbors must hold integers"),
    ],
)
def test_make_mdp_rejects_bad_tables(nb: np.ndarray, match: str) -> None:
    with pytest.raises((ValueError, TypeError), match=match):
        make_mdp([0.0, 1.0], nb, 0.5, 0.1)


def test_make_mdp_rejects_bad_values_and_range() -> None:
    nb = np.array([[1, -1], [-1, 0]])
    with pytest.raises(ValueError, match="values must contain only finite"):
        make_mdp([0.0, np.nan], nb, 0.5, 0.1)
    with pytest.raises(ValueError, match=r"goal_range must be > 0"):
        make_mdp([0.0, 1.0], nb, 0.5, 0.0)
