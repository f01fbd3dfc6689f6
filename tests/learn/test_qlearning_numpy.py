"""The NumPy paths of the greedy policy, the rollouts and the Monte Carlo count
(morphq.learn.qlearning_numpy) against the compiled kernels and the plain twins: the same
integers, the same random draws, whichever path a level's size picks (issue 21)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphq.learn import qlearning as ql
from morphq.learn import qlearning_kernels as qk
from morphq.learn import qlearning_numpy as qn
from morphq.learn import qlearning_python as qp
from morphq.learn.config import LevelLearning


@contextmanager
def compiled_paths(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """The public entries with the kernels chosen at every size."""
    with monkeypatch.context() as m:
        m.setattr(ql, "NUMPY_MAX_NODES", 0)
        yield


def graph(n: int, n_act: int, seed: int) -> tuple[np.ndarray, ...]:
    """A random level: neighbours (a third missing), Q with ties, noted moves, goal nodes."""
    rng = np.random.default_rng(seed)
    nb = rng.integers(0, n, size=(n, n_act)).astype(np.int64)
    nb[rng.random((n, n_act)) < 0.33] = -1
    q = np.round(rng.normal(size=(n, n_act)), 1)  # many equal values: the ties
    noted = rng.random((n, n_act)) < 0.15
    noted[rng.random(n) < 0.05] = True  # some nodes with every move noted
    goal = rng.random(n) < 0.1
    return q, noted, nb, goal


def test_the_numpy_path_is_chosen_by_size_and_the_kernels_above(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    assert not ql.compiled_policy(ql.NUMPY_MAX_NODES)
    assert ql.compiled_policy(ql.NUMPY_MAX_NODES + 1)
    q, noted, nb, goal = graph(50, 4, 0)
    starts = np.arange(50, dtype=np.int64)
    calls: list[str] = []
    for name in ("greedy_policy_into", "rollouts_into", "policy_successes_into"):
        kernel = getattr(qk, name)
        monkeypatch.setattr(qk, name, lambda *a, _k=kernel, _n=name: calls.append(_n) or _k(*a))
    ql.greedy_policy(q, noted)
    ql.rollout_outcomes(qp.Agent(q, noted, nb, goal), starts, 20)
    ql.monte_carlo_successes(qp.Agent(q, noted, nb, goal), starts, 20, 20, np.random.default_rng(0))
    assert calls == []  # 50 nodes: NumPy
    with compiled_paths(monkeypatch):
        ql.greedy_policy(q, noted)
        ql.rollout_outcomes(qp.Agent(q, noted, nb, goal), starts, 20)
        ql.monte_carlo_successes(
            qp.Agent(q, noted, nb, goal), starts, 20, 20, np.random.default_rng(0)
        )
    assert calls == ["greedy_policy_into", "rollouts_into", "policy_successes_into"]


@settings(max_examples=80, deadline=None)
@given(
    n=st.integers(1, 60),
    n_act=st.sampled_from([2, 4, 6]),
    seed=st.integers(0, 2**31),
    max_steps=st.sampled_from([0, 1, 2, 3, 5, 8, 40, 200]),
    rollouts=st.sampled_from([0, 1, 7, 300]),
    one_start=st.booleans(),
)
def test_numpy_kernel_and_twin_agree(
    n: int, n_act: int, seed: int, max_steps: int, rollouts: int, one_start: bool
) -> None:
    q, noted, nb, goal = graph(n, n_act, seed)
    policy = qn.greedy_policy_np(q, noted)
    out = np.empty(n, dtype=np.int64)
    qk.greedy_policy_into(q, noted, out)
    assert np.array_equal(policy, out)
    assert np.array_equal(policy, qp.greedy_policy_py(q, noted))
    rng = np.random.default_rng(seed)
    starts = rng.integers(0, n, size=1 if one_start else 2 * n).astype(np.int64)  # repeats
    agent = qp.Agent(q, noted, nb, goal)
    got = qn.rollout_outcomes_np(agent, starts, max_steps)
    want = np.empty((3, starts.size), dtype=np.int64)
    qk.rollouts_into(agent, starts, max_steps, want)
    twin = qp.rollout_outcomes_py(agent, starts, max_steps)
    for a, b, c in zip(got, want, twin, strict=True):
        assert a.dtype == np.int64
        assert np.array_equal(a, b) and np.array_equal(a, c)
    r1, r2, r3 = (np.random.default_rng(seed + 1) for _ in range(3))
    k1 = qn.monte_carlo_successes_np(agent, starts, rollouts, max_steps, r1)
    work = np.empty((2, n), dtype=np.int64)
    k2 = qk.policy_successes_into(agent, starts, rollouts, max_steps, r2, work)
    k3 = qp.monte_carlo_successes_py(agent, starts, rollouts, max_steps, r3)
    assert k1 == k2 == k3
    assert r1.bit_generator.state == r2.bit_generator.state == r3.bit_generator.state


@pytest.mark.parametrize("n", [400, 2003])
def test_the_entries_agree_on_learned_levels_of_run_sizes(
    n: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    # a partly learned Q (successes and failures), the sizes of the tuned and the paper's levels
    from morphq.grid.neighbors import directional_neighbors
    from morphq.grid.points import sample_nodes
    from morphq.learn.mdp import make_mdp

    x = sample_nodes("halton", n, np.zeros(2), np.ones(2))
    nb = directional_neighbors(x, np.zeros(2), np.ones(2))
    mdp = make_mdp(x[:, 0] + 0.3 * x[:, 1], nb, 0.6, 0.02)
    q, noted = np.zeros(nb.shape), np.zeros(nb.shape, dtype=bool)
    lc = LevelLearning(learning_rate=1.0, discount=0.9, epsilon=1.0, max_steps=60, episodes=40)
    agent = mdp.agent(q, noted)
    ql.run_episodes(agent, mdp.episodes(40, lc), np.random.default_rng(n))
    starts = np.arange(n, dtype=np.int64)
    results = []
    for compiled in (False, True):
        with monkeypatch.context() as m:
            if compiled:
                m.setattr(ql, "NUMPY_MAX_NODES", 0)
            rng = np.random.default_rng(7)
            results.append(
                (
                    ql.greedy_policy(q, noted),
                    ql.rollout_outcomes(agent, starts, 200),
                    ql.monte_carlo_successes(agent, mdp.nongoal, 500, 200, rng),
                    rng.bit_generator.state,
                )
            )
    (p1, o1, k1, s1), (p2, o2, k2, s2) = results
    assert np.array_equal(p1, p2) and k1 == k2 and s1 == s2
    for a, b in zip(o1, o2, strict=True):
        assert np.array_equal(a, b)
    assert len(np.unique(o1[0])) >= 2  # not a trivial policy
