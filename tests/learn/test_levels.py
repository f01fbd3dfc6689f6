"""morphq.learn.level: level 1's nodes outside the driver are the driver's nodes."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from morphq.learn import BoxConfig, GoalConfig, GridConfig, LearnerConfig, MultiresConfig, learn
from morphq.learn.config import StoppingConfig
from morphq.learn.level import first_level_nodes, level_node_rng


def _config(method: str) -> LearnerConfig:
    return LearnerConfig(
        problem=BoxConfig(lower=(0.0, -1.0), upper=(1.0, 1.0)),
        goal=GoalConfig(target=0.5, initial_range=0.2),
        grid=GridConfig(method=method, nodes=(40, 60)),  # type: ignore[arg-type]
        multiresolution=MultiresConfig(levels=2),
        stopping=StoppingConfig(rollouts=50),
    )


@pytest.mark.parametrize("method", ["halton", "scrambled_halton", "random"])
def test_first_level_nodes_are_the_nodes_the_driver_learns_on(method: str) -> None:
    cfg = _config(method)
    plane = functools.partial(np.sum, axis=1)
    for seed in (0, 7):
        result = learn(plane, cfg, seed=seed, end_to_end_trials=10)
        assert np.array_equal(first_level_nodes(cfg, seed), result.levels[0].nodes)
    if method != "halton":  # the randomised generators depend on the seed
        assert not np.array_equal(first_level_nodes(cfg, 0), first_level_nodes(cfg, 7))


def test_level_node_rng_is_the_child_of_the_seed_sequence_the_driver_documents() -> None:
    children = np.random.SeedSequence(5).spawn(2 + 3)
    expected = np.random.default_rng(children[1 + 2]).random(4)
    assert np.array_equal(level_node_rng(5, 3, 2).random(4), expected)
    with pytest.raises(ValueError, match="level"):
        level_node_rng(5, 3, 4)
