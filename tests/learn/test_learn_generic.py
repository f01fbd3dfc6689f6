"""The generic learner on its own: any objective over a box, without the airfoil."""

from __future__ import annotations

import functools
import subprocess
import sys

import numpy as np
import pytest

from morphq.learn import BoxConfig, GoalConfig, GridConfig, LearnerConfig, MultiresConfig, learn
from morphq.learn.config import StoppingConfig


def _config() -> LearnerConfig:
    return LearnerConfig(
        problem=BoxConfig(lower=(0.0, 0.0), upper=(1.0, 1.0)),
        goal=GoalConfig(target=1.0, initial_range=0.1),
        grid=GridConfig(nodes=(60, 120)),
        multiresolution=MultiresConfig(levels=2),
        stopping=StoppingConfig(rollouts=200),
    )


def test_learn_drives_a_plane_to_its_target_and_is_reproducible() -> None:
    plane = functools.partial(np.sum, axis=1)  # c(x) = x0 + x1, goal 1 +- 0.1, then +- 0.02
    a = learn(plane, _config(), seed=3, end_to_end_trials=500)
    b = learn(plane, _config(), seed=3, end_to_end_trials=500)
    assert a.config == _config() and len(a.levels) == 2
    for la, lb in zip(a.levels, b.levels, strict=True):
        assert np.array_equal(la.q, lb.q) and la.episodes == lb.episodes
        # the values are the objective at the nodes; pseudogoals are the band around the target
        assert np.array_equal(la.values, la.nodes.sum(axis=1))
        assert np.array_equal(la.goal, np.abs(la.values - 1.0) <= la.goal_range)
        assert la.aero_evaluations == la.nodes.shape[0]  # one evaluation per node
    # level 2's region holds level 1's pseudogoals
    l1, l2 = a.levels
    inside = (l1.nodes[l1.goal] >= l2.region[0]) & (l1.nodes[l1.goal] <= l2.region[1])
    assert inside.all()
    assert a.end_to_end_success > 0.9


def test_learn_names_an_unreachable_goal_and_a_bad_objective() -> None:
    far = LearnerConfig(
        problem=BoxConfig(lower=(0.0,), upper=(1.0,)),
        goal=GoalConfig(target=5.0, initial_range=0.1),
        grid=GridConfig(nodes=(20,)),
        multiresolution=MultiresConfig(levels=1),
    )
    with pytest.raises(
        ValueError, match=r"no level-1 node reaches the goal.*functools.partial\(sum\)"
    ):
        learn(functools.partial(np.sum, axis=1), far, seed=0)
    with pytest.raises(TypeError, match="objective must be a callable"):
        learn(42, far)  # type: ignore[arg-type]


def test_learner_config_checks_its_tables() -> None:
    with pytest.raises(ValueError, match=r"grid\.nodes must list one node count per level"):
        LearnerConfig(
            problem=BoxConfig(lower=(0.0,), upper=(1.0,)),
            goal=GoalConfig(target=0.5, initial_range=0.1),
            grid=GridConfig(nodes=(20, 40)),
            multiresolution=MultiresConfig(levels=3),
        )
    with pytest.raises(ValueError, match=r"problem.lower must be below problem.upper for x0"):
        BoxConfig(lower=(1.0,), upper=(1.0,))


def test_the_learner_loads_without_the_physics_or_the_experiment_layer() -> None:
    code = (
        "import sys, morphq.learn.driver; "
        "bad = [m for m in sys.modules if m.startswith(('morphq.aero', 'morphq.airfoil', "
        "'morphq.experiment'))]; assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
