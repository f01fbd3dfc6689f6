"""What a :class:`~morphq.integrations.gym.MorphingAirfoilEnv` is built from: one level and its MDP.

- :func:`config_level`: level 1 of a configuration, built as
  :func:`morphq.airfoil.problem.run_experiment` builds it: the nodes of
  :func:`morphq.learn.level.first_level_nodes` (the same for the same ``node_seed``), the
  airfoil's coefficient (or the objective) at them, the directional-neighbour table normalised
  by D (:func:`morphq.grid.neighbors.directional_neighbors`) and the region D;
- :func:`learned_level`: a level of a learned run (an
  :class:`~morphq.learn.records.ExperimentResult`'s ``LevelResult`` or a run directory's
  ``LevelResult``), with its learned ``q`` and ``noted`` tables;
- :func:`level_mdp`: the level's MDP (:func:`morphq.learn.mdp.make_mdp`), checked so that an
  episode can start (a non-goal node) and end (a pseudogoal);
- :func:`check_env_options`: the render mode, ``observe_node`` and ``reward_scale``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import check_finite, check_int
from morphq.aero.model import make_model
from morphq.airfoil.config import ExperimentConfig
from morphq.airfoil.problem import AirfoilObjective
from morphq.grid.neighbors import directional_neighbors
from morphq.learn.config import LearnerConfig
from morphq.learn.level import first_level_nodes
from morphq.learn.mdp import GridMDP, make_mdp
from morphq.learn.objective import check_objective, evaluate_objective, goal_objective

__all__ = [
    "RENDER_MODES",
    "EnvLevel",
    "check_env_options",
    "config_level",
    "learned_level",
    "level_mdp",
]

#: The render modes of the environment.
RENDER_MODES = ("ansi", "rgb_array", "human")


#: The arrays an environment takes from a learned level: the fields of the same names of its
#: :class:`~morphq.learn.records.LevelResult` (whose ``goal`` is :attr:`EnvLevel.stored_goal`).
_LEARNED_ARRAYS = ("nodes", "values", "neighbors", "region", "q", "noted")


@dataclass(frozen=True, eq=False)
class EnvLevel:
    """One level's arrays, as the environment is built from them.

    ``nodes`` (n, N), ``values`` (n,) and ``neighbors`` (n, 2N) are the level's node set, its
    objective values and its directional-neighbour table; ``region`` (2, N) is R_j and
    ``goal_range`` gr_j; ``q`` and ``noted`` (n, 2N) the learned tables (None for a level built
    from a configuration); ``stored_goal`` (n,) a saved pseudogoal mask to check against.
    """

    config: ExperimentConfig
    level: int
    nodes: NDArray[np.float64]
    values: NDArray[np.float64]
    neighbors: NDArray[np.int64]
    region: NDArray[np.float64]
    goal_range: float
    q: NDArray[np.float64] | None = None
    noted: NDArray[np.bool_] | None = None
    stored_goal: NDArray[np.bool_] | None = None


def config_level(
    config: ExperimentConfig | None,
    level: int,
    *,
    aero: Any,
    objective: Callable[[NDArray[np.float64]], ArrayLike] | None,
    node_seed: int,
) -> EnvLevel:
    """Level 1 of ``run_experiment(config, node_seed)`` (``config`` None: the paper's).

    Raises
    ------
    TypeError
        For a config that is not an ExperimentConfig or an objective that is not callable.
    ValueError
        For ``level != 1``, both ``aero`` and ``objective``, or a missing objective for a
        LearnerConfig.
    """
    config = ExperimentConfig() if config is None else config
    if not isinstance(config, LearnerConfig):
        raise TypeError(
            f"config must be an ExperimentConfig or a LearnerConfig, got {type(config).__name__}"
        )
    level = check_int("level", level, 1, config.multiresolution.levels)
    if level != 1:
        raise ValueError(
            f"level must be 1 for an environment built from a configuration (level {level} "
            "covers a region found by learning the level before it): use "
            "MorphingAirfoilEnv.from_run(run_dir, level) or from_result(result, level)"
        )
    node_seed = check_int("node_seed", node_seed, 0, None)
    if objective is not None:
        check_objective(objective)
        if aero is not None:
            raise ValueError("pass either aero or objective, not both")
    elif not isinstance(config, ExperimentConfig):
        raise ValueError(
            "a LearnerConfig (no airfoil, no [aero]) needs an objective function: pass "
            "objective=..."
        )
    lower = np.asarray(config.problem.lower, dtype=np.float64)
    upper = np.asarray(config.problem.upper, dtype=np.float64)
    nodes = first_level_nodes(config, node_seed)
    if objective is None:
        objective = AirfoilObjective(make_model(config.aero) if aero is None else aero, config)
    values = evaluate_objective(goal_objective(objective, config.goal), nodes)
    return EnvLevel(
        config=config,
        level=1,
        nodes=nodes,
        values=values,
        neighbors=directional_neighbors(nodes, lower, upper),
        region=np.stack([lower, upper]),
        goal_range=config.goal_ranges()[0],
    )


def learned_level(config: ExperimentConfig, levels: Sequence[Any], level: int) -> EnvLevel:
    """Level ``level`` (1-based) of a learned run's ``levels`` (LevelResult).

    The goal range is the level's own, or the configuration's gr_j where a run directory's
    summary lacks it (NaN).
    """
    level = check_int("level", level, 1, len(levels))
    lev = levels[level - 1]
    goal_range = lev.goal_range
    if not np.isfinite(goal_range):  # a run directory whose summary lacks it
        goal_range = config.goal_ranges()[level - 1]
    arrays = {name: getattr(lev, name) for name in _LEARNED_ARRAYS}
    return EnvLevel(config, level, goal_range=goal_range, stored_goal=lev.goal, **arrays)


def check_env_options(render_mode: str | None, observe_node: bool, reward_scale: float) -> float:
    """Check the environment's options; returns ``reward_scale`` as a float.

    Raises
    ------
    TypeError
        For an ``observe_node`` that is not a bool.
    ValueError
        For an unknown render mode or a reward scale that is not a positive finite number.
    """
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(
            f"render_mode must be None, 'ansi', 'rgb_array' or 'human', got {render_mode!r}"
        )
    if not isinstance(observe_node, bool):
        raise TypeError(f"observe_node must be True or False, got {observe_node!r}")
    reward_scale = check_finite("reward_scale", reward_scale)
    if reward_scale <= 0:
        raise ValueError(f"reward_scale must be a number > 0, got {reward_scale:g}")
    return reward_scale


def level_mdp(spec: EnvLevel) -> GridMDP:
    """The MDP of ``spec``'s level, with eq. (10) rewards and its pseudogoals.

    Raises
    ------
    ValueError
        If the stored pseudogoals disagree with ``|c - g| <= gr``, or the level's nodes are
        all pseudogoals or hold none.
    """
    target = spec.config.goal.target
    mdp = make_mdp(spec.values, spec.neighbors, target, spec.goal_range)
    if spec.stored_goal is not None and not np.array_equal(mdp.goal, spec.stored_goal):
        raise ValueError(
            f"level {spec.level}'s stored pseudogoals disagree with |c - g| <= gr for "
            f"g = {target:g}, gr = {spec.goal_range:g}"
        )
    if not mdp.goal.any():
        raise ValueError(
            f"no node of level {spec.level} is a pseudogoal (|c - {target:g}| <= "
            f"{spec.goal_range:g}); c spans [{mdp.values.min():.6g}, {mdp.values.max():.6g}]"
        )
    if mdp.nongoal.size == 0:
        raise ValueError(f"every node of level {spec.level} is a pseudogoal: no episode can start")
    return mdp
