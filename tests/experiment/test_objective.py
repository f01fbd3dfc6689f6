"""Tests of learn(objective, LearnerConfig(...)) and run_experiment(objective=...): learning against analytic
objectives whose answer is known (pseudogoal bands, value iteration, monotone 1-D policies),
equality with the aerodynamic path, determinism, resume, run directories, processes, errors."""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import functools
import math
import multiprocessing
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from doubles import LinearAero, linear_cl, objective_config, small_config
from morphq.airfoil.config import ProblemConfig
from morphq.airfoil.problem import full_parameters, run_experiment
from morphq.experiment.config import config_from_dict, config_to_dict, load_config, with_overrides
from morphq.experiment.results import load_result
from morphq.experiment.store.write import write_run
from morphq.learn.config import BoxConfig, LearnerConfig, LearningConfig, StoppingConfig
from morphq.learn.driver import learn
from morphq.learn.objective import evaluate_objective, objective_name
from morphq.learn.records import NullObserver, RunState
from morphq.learn.value_iteration import value_iteration

#: c(x) = x0 + x1 (+ ...): picklable, so it also runs in another process
coordinate_sum = functools.partial(np.sum, axis=1)

FAST = LearningConfig(learning_rate=0.2, discount=0.7, max_steps=60, episodes=600)
PAUSES = StoppingConfig(pause_every=20, rollouts=200)


def learn_objective(objective, lower, upper, target, *, seed=0, observer=None, resume=None,
                    end_to_end_trials=3000, **tables):  # type: ignore[no-untyped-def]  # fmt: skip
    """learn() on the problem objective_config(lower, upper, target, **tables) describes."""
    config = objective_config(lower, upper, target, **tables)
    return learn(objective, config, seed, observer=observer, resume=resume,
                 end_to_end_trials=end_to_end_trials)  # fmt: skip


def cube(x: np.ndarray) -> np.ndarray:
    """A monotone, nonlinear 1-D objective."""
    return x[:, 0] ** 3


def halton_2d(n: int) -> np.ndarray:
    """First n unscrambled Halton points in bases 2 and 3, index 0 first (radical inverses)."""

    def radical_inverse(i: int, base: int) -> float:
        out, f = 0.0, 1.0 / base
        while i > 0:
            out += f * (i % base)
            i //= base
            f /= base
        return out

    return np.array([[radical_inverse(i, 2), radical_inverse(i, 3)] for i in range(n)])


def eq10_rewards(values: np.ndarray, neighbors: np.ndarray, target: float) -> np.ndarray:
    """Eq. (10) pair by pair, written out independently of morphq.learn.mdp."""
    r = np.zeros(neighbors.shape)
    for s in range(neighbors.shape[0]):
        for a in range(neighbors.shape[1]):
            t = neighbors[s, a]
            if t >= 0:
                r[s, a] = abs(target - values[s]) - abs(target - values[t])
    return r


# --------------------------------------------------------------------------- known answers


def test_diagonal_band_pseudogoals() -> None:
    """c = x0 + x1 on the unit square, g = 1: the pseudogoals are the band |x0 + x1 - 1| <= gr_j."""
    res = learn_objective(
        coordinate_sum,
        [0, 0],
        [1, 1],
        1.0,
        initial_range=0.1,
        nodes=(60, 120, 120),
        learning=FAST,
        stopping=PAUSES,
        end_to_end_trials=500,
    )
    assert type(res.config) is LearnerConfig
    assert res.config.problem.state == ("x0", "x1")
    # level 1 covers the square with the Halton points themselves (start index 0)
    np.testing.assert_allclose(res.levels[0].nodes, halton_2d(60), rtol=0, atol=1e-15)
    for j, lev in enumerate(res.levels):
        gr = 0.1 * 0.2**j
        assert lev.goal_range == pytest.approx(gr, rel=1e-15)
        x = lev.nodes
        np.testing.assert_array_equal(lev.values, x[:, 0] + x[:, 1])
        np.testing.assert_array_equal(lev.goal, np.abs(x[:, 0] + x[:, 1] - 1.0) <= gr)
        assert lev.pseudogoals == int(lev.goal.sum()) > 0
        assert lev.aero_evaluations == x.shape[0]  # one objective evaluation per node
        if j > 0:  # the region holds the previous level's pseudogoals and lies in D
            prev = res.levels[j - 1]
            pg = prev.nodes[prev.goal]
            assert np.all(pg >= lev.region[0]) and np.all(pg <= lev.region[1])
            assert np.all(lev.region[0] >= 0) and np.all(lev.region[1] <= 1)
    assert res.total_nodes == 300
    assert res.aero_evaluations == 300


def test_q_learning_matches_value_iteration_on_the_objective_graph() -> None:
    """One level run to its whole budget (a single pause) converges to Q* of the same graph."""
    gamma = 0.7
    res = learn_objective(
        coordinate_sum,
        [0, 0],
        [1, 1],
        1.0,
        initial_range=0.08,
        nodes=(40,),
        learning=LearningConfig(learning_rate=0.5, discount=gamma, max_steps=60, episodes=20000),
        stopping=StoppingConfig(pause_every=20000, rollouts=10),  # one pause: never "converged"
        end_to_end_trials=100,
    )
    lev = res.levels[0]
    assert lev.stop_reason == "budget" and lev.episodes == 20000
    rewards = eq10_rewards(lev.values, lev.neighbors, 1.0)
    graph = SimpleNamespace(
        neighbors=lev.neighbors, rewards=rewards, goal=lev.goal
    )  # eq. (10) here
    q_star = value_iteration(graph, gamma, tol=1e-14)
    mask = (lev.neighbors >= 0) & ~lev.goal[:, None]
    # deterministic MDP, constant step size: the error contracts by (1 - lr (1 - gamma)) per
    # update of a pair, and > 500 updates per pair leave it far below 1e-9 (rounding only)
    assert lev.q_updates / mask.sum() > 500
    assert np.max(np.abs(lev.q[mask] - q_star[mask])) < 1e-9
    # the optimal discounted controller from every non-goal node reaches the band here
    assert lev.success == 1.0


def test_monotone_1d_greedy_policy_points_to_the_goal() -> None:
    """c = x^3 on [-1, 2], g = 1: every non-goal node's greedy move is toward x = 1."""
    res = learn_objective(
        cube,
        [-1.0],
        [2.0],
        1.0,
        initial_range=0.1,
        nodes=(40, 40),
        learning=LearningConfig(learning_rate=0.5, max_steps=60, episodes=2000),
        stopping=StoppingConfig(pause_every=2000, rollouts=100),
        axis_names=("x",),
        end_to_end_trials=1000,
    )
    for lev in res.levels:
        x = lev.nodes[:, 0]
        mask = np.where(lev.noted, -np.inf, lev.q)
        greedy = np.argmax(mask, axis=1)
        below = ~lev.goal & (x**3 < 1.0)
        above = ~lev.goal & (x**3 > 1.0)
        assert below.any() and above.any()
        assert np.all(greedy[below] == 1)  # column 1: right along the axis
        assert np.all(greedy[above] == 0)  # column 0: left
        assert lev.success == 1.0
    assert res.end_to_end_success == 1.0


# --------------------------------------------------------------------------- same machinery


def test_objective_path_equals_the_aerodynamic_path() -> None:
    """An objective giving the model's cl reproduces the aero run exactly: nothing else changes."""
    config = small_config()

    def airfoil_cl(points: np.ndarray) -> np.ndarray:
        return linear_cl(full_parameters(points, config.problem))

    a = run_experiment(config, 3, aero=LinearAero(), end_to_end_trials=2000)
    b = run_experiment(config, 3, objective=airfoil_cl, end_to_end_trials=2000)
    assert len(a.levels) == len(b.levels) == 3
    for la, lb in zip(a.levels, b.levels, strict=True):
        for f in dataclasses.fields(la):
            if f.name == "wall_time_s":
                continue
            va, vb = getattr(la, f.name), getattr(lb, f.name)
            if isinstance(va, np.ndarray):
                np.testing.assert_array_equal(va, vb)
            elif isinstance(va, float) and math.isnan(va):
                assert math.isnan(vb)
            else:
                assert va == vb, f.name
    assert a.end_to_end_success == b.end_to_end_success
    assert a.aero_evaluations == b.aero_evaluations


def test_same_seed_same_result_and_seeds_differ() -> None:
    kwargs = dict(
        initial_range=0.1, nodes=(50, 80), method="random", learning=FAST, stopping=PAUSES
    )
    a = learn_objective(coordinate_sum, [0, 0], [1, 1], 1.0, seed=7, **kwargs)  # type: ignore[arg-type]
    b = learn_objective(coordinate_sum, [0, 0], [1, 1], 1.0, seed=7, **kwargs)  # type: ignore[arg-type]
    c = learn_objective(coordinate_sum, [0, 0], [1, 1], 1.0, seed=8, **kwargs)  # type: ignore[arg-type]
    for la, lb in zip(a.levels, b.levels, strict=True):
        np.testing.assert_array_equal(la.nodes, lb.nodes)
        np.testing.assert_array_equal(la.q, lb.q)
    assert a.end_to_end_success == b.end_to_end_success
    assert not np.array_equal(a.levels[0].nodes, c.levels[0].nodes)


class _Keep(NullObserver):
    def __init__(self) -> None:
        self.states: list[RunState] = []

    def paused(self, state: RunState, record: object) -> None:
        self.states.append(state)


def test_resume_with_the_objective_ends_as_the_uninterrupted_run() -> None:
    args = (coordinate_sum, [0, 0], [1, 1], 1.0)
    kwargs = dict(initial_range=0.1, nodes=(50, 80), learning=FAST, stopping=PAUSES)
    keep = _Keep()
    full = learn_objective(*args, observer=keep, **kwargs)  # type: ignore[arg-type]
    assert len(keep.states) > 3
    middle = keep.states[len(keep.states) // 2]
    resumed = learn_objective(*args, resume=middle, **kwargs)  # type: ignore[arg-type]
    for la, lb in zip(full.levels, resumed.levels, strict=True):
        np.testing.assert_array_equal(la.q, lb.q)
        assert la.episodes == lb.episodes
    assert full.end_to_end_success == resumed.end_to_end_success


def test_run_directory_round_trip(tmp_path) -> None:
    res = learn_objective(
        coordinate_sum,
        [-1, 0],
        [1, 2],
        1.0,
        initial_range=0.1,
        nodes=(50, 80),
        learning=FAST,
        stopping=PAUSES,
        axis_names=("span", "sweep"),
        end_to_end_trials=500,
    )
    write_run(tmp_path / "run", res)
    back = load_result(tmp_path / "run")
    assert back.config == res.config
    assert back.state == ("span", "sweep")
    np.testing.assert_array_equal(back.domain, [[-1, 0], [1, 2]])
    np.testing.assert_array_equal(back.levels[1].q, res.levels[1].q)


def test_a_partial_objective_runs_in_another_process() -> None:
    """functools.partial of a module-level function pickles; the spawned run is identical."""
    kwargs = dict(initial_range=0.1, nodes=(50,), learning=FAST, stopping=PAUSES)
    here = learn_objective(coordinate_sum, [0, 0], [1, 1], 1.0, **kwargs)  # type: ignore[arg-type]
    ctx = multiprocessing.get_context("spawn")
    with cf.ProcessPoolExecutor(max_workers=1, mp_context=ctx) as pool:
        there = pool.submit(learn_objective, coordinate_sum, [0, 0], [1, 1], 1.0, **kwargs).result()
    np.testing.assert_array_equal(here.levels[0].q, there.levels[0].q)
    assert here.end_to_end_success == there.end_to_end_success


def test_objective_gets_a_copy_of_the_nodes() -> None:
    def clobber(x: np.ndarray) -> np.ndarray:
        v = x[:, 0] + x[:, 1]
        x[:] = -1.0
        return v

    res = learn_objective(
        clobber, [0, 0], [1, 1], 1.0, initial_range=0.1, nodes=(50,), learning=FAST,
        stopping=PAUSES, end_to_end_trials=100,
    )  # fmt: skip
    np.testing.assert_allclose(res.levels[0].nodes, halton_2d(50), rtol=0, atol=1e-15)


# --------------------------------------------------------------------------- config


@settings(max_examples=40, deadline=None)
@given(
    lo=st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=4),
    width=st.lists(st.floats(1e-3, 1e6), min_size=4, max_size=4),
)
def test_objective_config_any_finite_box_round_trips(lo: list[float], width: list[float]) -> None:
    hi = [a + w for a, w in zip(lo, width, strict=False)]
    if any(not b > a for a, b in zip(lo, hi, strict=False)):
        return  # the width vanished in rounding
    cfg = objective_config(lo, hi, 0.0, initial_range=1.0, nodes=(10, 20))
    assert type(cfg) is LearnerConfig
    assert cfg.problem.lower == tuple(lo) and cfg.problem.upper == tuple(hi)
    assert cfg.multiresolution.levels == 2
    assert config_from_dict(config_to_dict(cfg)) == cfg  # TOML/JSON serialisable


def test_configs_serialise_every_key_and_read_back_as_their_class() -> None:
    """Every key of every table is written (summary.json schema 2); a record with [aero] reads
    back as the airfoil's ExperimentConfig, one without as a LearnerConfig."""
    import tomllib
    from importlib import resources

    shipped = tomllib.loads(
        resources.files("morphq.configs").joinpath("paper.toml").read_text("utf-8")
    )
    paper = config_to_dict(load_config())
    for table, keys in shipped.items():
        if isinstance(keys, dict):
            assert set(keys) <= set(paper[table])
    assert config_from_dict(paper) == load_config()
    general = objective_config([0], [1], 0.5, initial_range=0.1, nodes=(10,))
    record = config_to_dict(general)
    assert "aero" not in record and "kind" not in record["problem"]
    assert config_from_dict(record) == general
    old = {**record, "problem": {**record["problem"], "kind": "objective"}, "aero": paper["aero"]}
    assert config_from_dict(old) == general  # a schema-1 record of an objective


def test_overrides_of_a_learner_config_and_airfoil_checks_kept() -> None:
    general = objective_config([0], [1], 0.5, initial_range=0.1, nodes=(10,))
    c = with_overrides(general, ["problem.state=['a']", "problem.lower=[-5]", "problem.upper=[5]"])
    assert type(c) is LearnerConfig and c.problem.lower == (-5.0,)
    with pytest.raises(ValueError, match=r"unknown table\(s\) in configuration: aero"):
        with_overrides(general, ["aero.panels=100"])
    with pytest.raises(ValueError, match=r"problem.lower for thickness must be in \[0.01, 40\]"):
        with_overrides(load_config(), ["problem.lower=[0, 0]"])
    with pytest.raises(ValueError, match=r"problem.state entries must be one of"):
        with_overrides(load_config(), ["problem.state=['a', 'camber']"])


# --------------------------------------------------------------------------- errors


def two_columns(x: np.ndarray) -> np.ndarray:
    return x


def scalar(x: np.ndarray) -> float:
    return 1.0


def with_nan(x: np.ndarray) -> np.ndarray:
    out = x.sum(axis=1)
    out[3] = np.nan
    return out


def as_text(x: np.ndarray) -> np.ndarray:
    return np.array(["a"] * len(x))


def as_complex(x: np.ndarray) -> np.ndarray:
    return x.sum(axis=1) + 1j


@pytest.mark.parametrize(
    ("objective", "exc", "match"),
    [
        (3, TypeError, r"objective must be a callable \(n, N\) -> \(n,\), got int"),
        (
            two_columns,
            ValueError,
            r"objective 'two_columns' must return one value per state, shape \(50,\) for states "
            r"of shape \(50, 2\), got shape \(50, 2\)",
        ),
        (scalar, ValueError, r"objective 'scalar' must return one value .* got shape \(\)"),
        (
            with_nan,
            ValueError,
            r"objective 'with_nan' must return finite values, got 1 NaN or infinite value\(s\) "
            r"\(first: nan at state \[",
        ),
        (as_text, TypeError, r"objective 'as_text' must return real numbers, got .*dtype <U1"),
        (as_complex, TypeError, r"objective 'as_complex' must return real numbers.*complex"),
    ],
)
def test_bad_objectives(objective: object, exc: type, match: str) -> None:
    with pytest.raises(exc, match=match):
        learn_objective(objective, [0, 0], [1, 1], 1.0, initial_range=0.1, nodes=(50,))  # type: ignore[arg-type]


def test_unreachable_goal_names_the_objective() -> None:
    with pytest.raises(
        ValueError,
        match=r"no level-1 node reaches the goal: goal.target = 5 \+- goal.initial_range = 0.1, "
        r"but the objective 'functools.partial\(sum\)' on the 50 level-1 nodes spans \[0, ",
    ):
        learn_objective(coordinate_sum, [0, 0], [1, 1], 5.0, initial_range=0.1, nodes=(50,))


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        (dict(lower=[0, 0, 0]), ValueError, r"problem.upper must have one value per state axis"),
        (dict(lower=[0, 1]), ValueError, r"problem.lower must be below problem.upper for x1"),
        (dict(upper=[1, np.inf]), ValueError, "problem.upper for x1 must be a finite number"),
        (dict(target=math.nan), ValueError, "goal.target must be a finite number"),
        (dict(initial_range=0.0), ValueError, r"goal.initial_range must be > 0, got 0"),
        (dict(shrink=1.0), ValueError, r"multiresolution.shrink must be in \(0, 1\), got 1"),
        (dict(nodes=()), ValueError, r"grid.nodes must list the node count of every level"),
        (dict(nodes=(50, 1)), ValueError, r"grid.nodes entries must be an integer in \[2, "),
        (dict(method="grid"), ValueError, r"grid.method must be one of 'halton', .*got 'grid'"),
        (dict(axis_names=("a",)), ValueError, r"problem.lower must have one value per state axis"),
        (dict(axis_names="ab"), TypeError, "problem.state must be a list"),
        (dict(axis_names=("a", 1)), ValueError, "problem.state entries must be a non-empty name"),
        (dict(axis_names=("a", "a")), ValueError, "problem.state must not repeat an axis"),
        (dict(axis_names=("a", " ")), ValueError, "problem.state entries must be a non-empty"),
        (dict(seed=-1), ValueError, r"seed must be an integer >= 0, got -1"),
    ],
)
def test_bad_arguments(kwargs: dict[str, object], exc: type, match: str) -> None:
    args: dict[str, object] = dict(lower=[0, 0], upper=[1, 1], target=1.0, initial_range=0.1)
    args.update(kwargs)
    with pytest.raises(exc, match=match):
        learn_objective(coordinate_sum, nodes=args.pop("nodes", (50,)), **args)


def test_run_experiment_objective_errors() -> None:
    general = objective_config([0, 0], [1, 1], 1.0, initial_range=0.1, nodes=(50,))
    with pytest.raises(
        ValueError, match=r"a LearnerConfig \(no airfoil, no \[aero\]\) needs an objective"
    ):
        run_experiment(general)
    with pytest.raises(ValueError, match="pass either aero or objective to run_experiment"):
        run_experiment(general, aero=LinearAero(), objective=coordinate_sum)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="objective must be a callable"):
        run_experiment(general, objective="x0 + x1")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"problem.state entries must be one of"):
        ProblemConfig(state=("a",), lower=(0,), upper=(1,))
    with pytest.raises(ValueError, match=r"problem.lower for b must be a finite number"):
        BoxConfig(state=("a", "b"), lower=(0, math.nan), upper=(1, 1))


def test_evaluate_objective_and_names() -> None:
    x = np.array([[0.0, 1.0], [2.0, 3.0]])
    np.testing.assert_array_equal(evaluate_objective(coordinate_sum, x), [1.0, 5.0])
    assert evaluate_objective(lambda p: p[:, 0] > 1, x).dtype == np.float64  # bools are 0/1
    assert objective_name(cube) == "'cube'"
    assert objective_name(lambda p: p) == "'test_evaluate_objective_and_names.<locals>.<lambda>'"
    assert objective_name(coordinate_sum) == "'functools.partial(sum)'"
    assert objective_name(LinearAero()) == "'LinearAero instance'"
    with pytest.raises(ValueError, match="points must be a 2-D array"):
        evaluate_objective(coordinate_sum, [1.0, 2.0])


def two_coefficients(x: np.ndarray) -> np.ndarray:
    """(c1, c2) = (x0 + x1, x0 - x1): a requirement on both reaches one point of the square."""
    return np.column_stack((x[:, 0] + x[:, 1], x[:, 0] - x[:, 1]))


def test_a_goal_of_two_coefficients_for_any_objective() -> None:
    """goal.second_coefficient works for a LearnerConfig as for the airfoil: the objective
    returns (n, 2) and the learner drives target + distance to the requirement (eq. (10))."""
    base = objective_config([0, 0], [1, 1], 1.0, initial_range=0.2, nodes=(80, 160),
                            learning=FAST, stopping=PAUSES)  # fmt: skip
    goal = dataclasses.replace(
        base.goal, coefficient="c1", second_coefficient="c2", second_target=0.2, second_weight=2.0
    )
    config = dataclasses.replace(base, goal=goal)
    res = learn(two_coefficients, config, seed=0, end_to_end_trials=200)
    lev = res.levels[0]
    c = two_coefficients(lev.nodes)
    expected = 1.0 + np.sqrt((c[:, 0] - 1.0) ** 2 + (2.0 * (c[:, 1] - 0.2)) ** 2)
    np.testing.assert_allclose(lev.values, expected, rtol=0, atol=1e-15)
    pseudo = lev.nodes[lev.goal]
    assert pseudo.size and np.all(np.abs(pseudo[:, 0] - 0.6) < 0.2)  # near (0.6, 0.4)
    with pytest.raises(ValueError, match=r"must return two values per state, \(80, 2\)"):
        learn(coordinate_sum, config, seed=0)


def test_an_objective_named_by_its_path_runs_and_resumes() -> None:
    """config.objective = "doubles:plane": run_experiment imports it, also to resume from a
    snapshot, and ends as the run given the function itself."""
    from doubles import plane

    named = dataclasses.replace(
        objective_config([0, 0], [1, 1], 1.0, initial_range=0.1, nodes=(50, 80), learning=FAST,
                         stopping=PAUSES),
        objective="doubles:plane",
    )  # fmt: skip
    keep = _Keep()
    full = run_experiment(named, 0, observer=keep, end_to_end_trials=300)
    given = learn(plane, named, 0, end_to_end_trials=300)
    middle = keep.states[len(keep.states) // 2]
    resumed = run_experiment(named, 0, resume=middle, end_to_end_trials=300)
    for a, b, c in zip(full.levels, given.levels, resumed.levels, strict=True):
        np.testing.assert_array_equal(a.q, b.q)
        np.testing.assert_array_equal(a.q, c.q)
    with pytest.raises(ValueError, match=r"an objective is named pkg\.module:function"):
        dataclasses.replace(named, objective="plane")
