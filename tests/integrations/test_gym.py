"""Tests of morphq.integrations.gym: the Gymnasium environment over one level's node graph.

References: Gymnasium's own env checker; eq. (10) written out by hand; the learner's MDP tables
(morphq.learn.mdp.make_mdp) and its greedy rollouts (morphq.learn.qlearning.rollout_outcomes, the
HierarchicalController) on a level learned by run_experiment."""

from __future__ import annotations

import functools
import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from doubles import (  # noqa: E402
    LinearAero,
    objective_config,
    small_config,
)
from morphq.airfoil.problem import run_experiment  # noqa: E402
from morphq.experiment.config import with_overrides  # noqa: E402
from morphq.experiment.store.write import write_run  # noqa: E402
from morphq.integrations.gym import ENV_ID, MorphingAirfoilEnv  # noqa: E402
from morphq.learn.controller import HierarchicalController  # noqa: E402
from morphq.learn.mdp import make_mdp  # noqa: E402
from morphq.learn.qlearning import greedy_policy, rollout_outcomes  # noqa: E402
from morphq.learn.qlearning_python import (  # noqa: E402
    BOUNDARY,
    NO_ACTION,
    STEP_LIMIT,
    SUCCESS,
    Agent,
)
from morphq.learn.records import ExperimentResult  # noqa: E402

coordinate_sum = functools.partial(np.sum, axis=1)


@pytest.fixture(scope="module")
def learned() -> ExperimentResult:
    return run_experiment(small_config(), 0, aero=LinearAero(), end_to_end_trials=1000)


def unit_square_env(**kwargs: object) -> MorphingAirfoilEnv:
    cfg = objective_config([0, 0], [1, 1], 1.0, initial_range=0.1, nodes=(60,))
    return MorphingAirfoilEnv(cfg, objective=coordinate_sum, **kwargs)  # type: ignore[arg-type]


def checked(env: object) -> list[str]:
    """Run Gymnasium's checker and return its warnings (it warns rather than fails on some)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)  # type: ignore[arg-type]
    return [str(w.message) for w in caught]


# --------------------------------------------------------------------------- the API contract


def test_env_checker_passes_on_the_papers_level_1() -> None:
    env = MorphingAirfoilEnv()  # the paper's Table 3 and the doublet panel method
    # its only remark: without a spec (gymnasium.make) it cannot try the other render modes
    notes = checked(env)
    assert len(notes) == 1 and "Not able to test alternative render modes" in notes[0]
    assert env.action_space == gymnasium.spaces.Discrete(4)
    assert env.observation_space.shape == (2,)
    assert env.mdp.n == 181 and 0 < env.mdp.goal.sum() < 181


@pytest.mark.parametrize("observe_node", [False, True])
def test_env_checker_passes_through_make(observe_node: bool) -> None:
    cfg = objective_config([0, 0], [1, 1], 1.0, initial_range=0.1, nodes=(60,))
    env = gymnasium.make(ENV_ID, config=cfg, objective=coordinate_sum, observe_node=observe_node)
    assert checked(env.unwrapped) == []  # with a spec: the ansi render mode is checked too
    obs, info = env.reset(seed=3)
    if observe_node:
        assert set(obs) == {"state", "node"}
        np.testing.assert_array_equal(obs["state"], env.unwrapped.nodes[obs["node"]])
        assert obs["node"] == info["node"]
    else:
        np.testing.assert_array_equal(obs, env.unwrapped.nodes[info["node"]])


def test_level_1_is_run_experiments_level_1(learned: ExperimentResult) -> None:
    env = MorphingAirfoilEnv(small_config(), aero=LinearAero())
    lev = learned.levels[0]
    np.testing.assert_array_equal(env.nodes, lev.nodes)
    np.testing.assert_array_equal(env.mdp.values, lev.values)
    np.testing.assert_array_equal(env.mdp.neighbors, lev.neighbors)
    np.testing.assert_array_equal(env.mdp.goal, lev.goal)
    assert env.goal_range == lev.goal_range and env.max_steps == 60
    # a randomised generator: node_seed selects the run's nodes
    cfg = small_config("grid.method=sobol")
    run = run_experiment(
        with_overrides(cfg, ["multiresolution.levels=1", "grid.nodes=[60]"]),
        5,
        aero=LinearAero(),
        end_to_end_trials=10,
    )
    env5 = MorphingAirfoilEnv(
        with_overrides(cfg, ["multiresolution.levels=1", "grid.nodes=[60]"]),
        aero=LinearAero(),
        node_seed=5,
    )
    np.testing.assert_array_equal(env5.nodes, run.levels[0].nodes)


def test_rewards_and_transitions_match_the_mdp_tables(learned: ExperimentResult) -> None:
    """Every (node, action) pair: next node, eq. (10) by hand, termination, boundaries."""
    env = MorphingAirfoilEnv.from_result(learned, 2)
    lev = learned.levels[1]
    mdp = make_mdp(lev.values, lev.neighbors, 0.3, lev.goal_range)
    g, c = 0.3, lev.values
    boundaries = 0
    for s in np.flatnonzero(~lev.goal):
        for a in range(4):
            obs, info = env.reset(options={"node": int(s)})
            np.testing.assert_array_equal(obs, lev.nodes[s])
            obs, reward, terminated, truncated, info = env.step(a)
            t = lev.neighbors[s, a]
            assert not truncated  # max_steps = 60 > 1
            if t < 0:
                boundaries += 1
                assert info["boundary"] and info["node"] == s and reward == 0.0
                assert not terminated
                np.testing.assert_array_equal(obs, lev.nodes[s])
            else:
                assert not info["boundary"] and info["node"] == t
                np.testing.assert_array_equal(obs, lev.nodes[t])
                assert reward == mdp.rewards[s, a]  # the learner's table, bit for bit
                assert reward == pytest.approx(abs(g - c[s]) - abs(g - c[t]), abs=1e-15)
                assert terminated == bool(lev.goal[t]) == info["goal"]
            assert info["value"] == c[info["node"]]
    assert boundaries > 0  # the case was exercised


def test_greedy_rollouts_through_the_env_match_evaluation(learned: ExperimentResult) -> None:
    """The learned greedy policy, stepped through the env from every non-goal node of every
    level, ends exactly as the learner's greedy rollouts do (outcome, moves, end node)."""
    outcomes = set()
    for j, lev in enumerate(learned.levels, start=1):
        env = MorphingAirfoilEnv.from_result(learned, j)
        assert env.q is not None and env.noted is not None
        pi = greedy_policy(env.q, env.noted)
        starts = np.flatnonzero(~lev.goal).astype(np.int64)
        agent = Agent(lev.q, lev.noted, lev.neighbors, lev.goal)
        ref_out, ref_steps, ref_end = rollout_outcomes(agent, starts, 60)
        for s, o_ref, k_ref, e_ref in zip(starts, ref_out, ref_steps, ref_end, strict=True):
            env.reset(options={"node": int(s)})
            node, moves, outcome = int(s), 0, None
            while outcome is None:
                a = int(pi[node])
                if a < 0:
                    outcome = NO_ACTION
                    break
                _, _, terminated, truncated, info = env.step(a)
                if info["boundary"]:
                    outcome = BOUNDARY
                    break
                node, moves = info["node"], moves + 1
                if terminated:
                    outcome = SUCCESS
                elif truncated:
                    outcome = STEP_LIMIT
            assert (outcome, moves, node) == (o_ref, k_ref, e_ref)
            outcomes.add(outcome)
    assert SUCCESS in outcomes and len(outcomes) > 1  # both kinds of ending were compared


def test_greedy_path_is_the_controllers_level_1_trajectory(learned: ExperimentResult) -> None:
    lower, upper = np.array([10.0, 0.0]), np.array([18.0, 5.0])
    ctl = HierarchicalController(learned.levels, lower, upper, 0.3, 0.001, 60)
    env = MorphingAirfoilEnv.from_result(learned, 1)
    assert env.q is not None and env.noted is not None
    pi = greedy_policy(env.q, env.noted)
    compared = 0
    for s in np.flatnonzero(~learned.levels[0].goal)[:20]:
        path = [n for lv, n in ctl.trajectory(learned.levels[0].nodes[s]) if lv == 1]
        env.reset(options={"node": int(s)})
        ours, done = [int(s)], False
        while not done:
            _, _, terminated, truncated, info = env.step(int(pi[ours[-1]]))
            if info["boundary"]:
                break
            ours.append(info["node"])
            done = terminated or truncated
        assert ours == path
        compared += len(path)
    assert compared > 20


def test_from_run_reads_the_saved_level(tmp_path, learned: ExperimentResult) -> None:
    write_run(tmp_path / "run", learned)
    for j, lev in enumerate(learned.levels, start=1):
        env = MorphingAirfoilEnv.from_run(tmp_path / "run", j)
        assert env.level == j and env.goal_range == lev.goal_range
        np.testing.assert_array_equal(env.nodes, lev.nodes)
        np.testing.assert_array_equal(env.mdp.rewards, make_mdp(
            lev.values, lev.neighbors, 0.3, lev.goal_range).rewards)  # fmt: skip
        np.testing.assert_array_equal(env.q, lev.q)
        np.testing.assert_array_equal(env.region, lev.region)
        assert env.observation_space.contains(env.reset(seed=j)[0])
    notes = checked(MorphingAirfoilEnv.from_run(tmp_path / "run", 3))
    assert len(notes) == 1 and "Not able to test alternative render modes" in notes[0]


# --------------------------------------------------------------------------- episodes


def test_same_seed_same_episode() -> None:
    def episode(env: MorphingAirfoilEnv, seed: int) -> list[tuple[int, float, bool, bool]]:
        _, info = env.reset(seed=seed)
        actions = np.random.default_rng(seed).integers(0, 4, size=60)
        out = [(info["node"], 0.0, False, False)]
        for a in actions:
            _, r, term, trunc, info = env.step(int(a))
            out.append((info["node"], float(r), term, trunc))
            if term or trunc:
                break
        return out

    a, b = unit_square_env(), unit_square_env()
    assert episode(a, 11) == episode(b, 11)
    assert episode(a, 11) == episode(a, 11)  # reseeding restarts the stream
    starts = {episode(a, s)[0][0] for s in range(20)}
    assert len(starts) > 5  # the seed matters
    # starts are drawn among the non-goal nodes only
    a.reset(seed=0)
    seen = {a.reset()[1]["node"] for _ in range(500)}
    assert seen <= set(a.mdp.nongoal.tolist()) and len(seen) > 0.8 * a.mdp.nongoal.size


def test_truncated_after_max_steps_with_boundaries_counted() -> None:
    cfg = objective_config([0, 0], [1, 1], 1.0, initial_range=0.1, nodes=(60,))
    cfg = with_overrides(cfg, ["learning.max_steps=5"])
    env = MorphingAirfoilEnv(cfg, objective=coordinate_sum)
    start = 0  # the Halton point (0, 0): no left neighbour along either axis
    assert env.mdp.neighbors[start, 0] < 0 and not env.mdp.goal[start]
    env.reset(options={"node": start})
    for k in range(1, 6):
        _, r, term, trunc, info = env.step(0)
        assert info["boundary"] and r == 0.0 and not term and info["steps"] == k
        assert trunc == (k == 5)
    with pytest.raises(gymnasium.error.ResetNeeded, match=r"call reset\(\) before step\(\)"):
        env.step(0)


def test_render_ansi() -> None:
    env = unit_square_env(render_mode="ansi")
    assert env.render() == "level 1: not reset"
    env.reset(options={"node": 1})
    x = env.nodes[1]
    assert env.render() == (
        f"level 1 step 0: node 1 (x0={x[0]:.6g}, x1={x[1]:.6g}) c = {x.sum():.6g}, goal 1 +- 0.1\n"
    )
    assert unit_square_env().render() is None


# --------------------------------------------------------------------------- errors


def test_errors(learned: ExperimentResult) -> None:
    cfg = small_config()
    with pytest.raises(ValueError, match=r"level must be 1 for an environment built from a conf"):
        MorphingAirfoilEnv(cfg, 2, aero=LinearAero())
    with pytest.raises(ValueError, match=r"level must be an integer in \[1, 3\], got 4"):
        MorphingAirfoilEnv(cfg, 4, aero=LinearAero())
    with pytest.raises(ValueError, match=r"level must be an integer in \[1, 3\], got 0"):
        MorphingAirfoilEnv.from_result(learned, 0)
    with pytest.raises(
        TypeError, match="config must be an ExperimentConfig or a LearnerConfig, got dict"
    ):
        MorphingAirfoilEnv({})  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="pass either aero or objective, not both"):
        MorphingAirfoilEnv(cfg, aero=LinearAero(), objective=coordinate_sum)
    general = objective_config([0, 0], [1, 1], 1.0, initial_range=0.1, nodes=(60,))
    with pytest.raises(
        ValueError, match=r"a LearnerConfig \(no airfoil, no \[aero\]\) needs an objective"
    ):
        MorphingAirfoilEnv(general)
    with pytest.raises(ValueError, match="no node of level 1 is a pseudogoal"):
        MorphingAirfoilEnv(with_overrides(general, ["goal.target=5"]), objective=coordinate_sum)
    with pytest.raises(ValueError, match="every node of level 1 is a pseudogoal"):
        MorphingAirfoilEnv(
            with_overrides(general, ["goal.initial_range=5"]), objective=coordinate_sum
        )
    with pytest.raises(ValueError, match="render_mode must be None, 'ansi', 'rgb_array' or 'hu"):
        unit_square_env(render_mode="rgb")
    with pytest.raises(FileNotFoundError, match="not found"):
        MorphingAirfoilEnv.from_run("/nonexistent/run", 1)
    env = unit_square_env()
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.step(0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must be an integer in \[0, 3\], got 4"):
        env.step(4)
    with pytest.raises(TypeError, match=r"action must be an integer, got 1.0"):
        env.step(1.0)
    goal_node = int(np.flatnonzero(env.mdp.goal)[0])
    with pytest.raises(
        ValueError, match=rf"options\['node'\] must be a non-goal node, got {goal_node}"
    ):
        env.reset(options={"node": goal_node})
    with pytest.raises(ValueError, match=r"options\['node'\] must be an integer in \[0, 59\]"):
        env.reset(options={"node": 60})
    with pytest.raises(ValueError, match="reset options must be among 'node', got start"):
        env.reset(options={"start": 1})


def test_import_morphq_does_not_import_gymnasium() -> None:
    import subprocess
    import sys

    code = (
        "import sys, morphq; morphq.learn; "
        "assert 'gymnasium' not in sys.modules and 'morphq.integrations.gym' not in sys.modules; "
        "morphq.MorphingAirfoilEnv; assert 'gymnasium' in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
