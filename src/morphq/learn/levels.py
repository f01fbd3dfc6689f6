"""Level 1's node set outside the driver: the nodes that ``learn(objective, config, seed)`` starts on.

Level 1 covers the whole box D, so its nodes depend only on the configuration and the seed (not
on any learning): :func:`first_level_nodes` rebuilds them, for the tools that need them
without learning a run (the Gymnasium environment of level 1, the goal-set targets that read
the coefficients on level 1's nodes). They are the driver's nodes exactly:
:func:`level_node_rng` is the node generator that :func:`morphq.learn.driver.learn` gives
level j, child ``1 + j`` of ``np.random.SeedSequence(seed).spawn(2 + M)`` for M levels (the
driver's module docstring, "Randomness"), and level 1's region is D.

References
----------
Lampton, Valasek & Kumar, J. Control Theory Appl. 9(3):431-439, 2011, Sec. 4.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from morphq._validate import check_int
from morphq.grid.points import sample_nodes
from morphq.learn.config import LearnerConfig

__all__ = ["first_level_nodes", "level_node_rng"]


def level_node_rng(seed: int, levels: int, level: int) -> np.random.Generator:
    """The generator of level ``level``'s nodes in a run of ``levels`` levels and seed ``seed``.

    Parameters
    ----------
    seed : int
        The experiment seed (>= 0).
    levels : int
        M, the run's number of levels (``config.multiresolution.levels``).
    level : int
        j, 1 .. M.

    Returns
    -------
    numpy.random.Generator
        ``default_rng(SeedSequence(seed).spawn(2 + M)[1 + j])``, a fresh generator each call.
    """
    seed = check_int("seed", seed, 0, None)
    levels = check_int("levels", levels, 1, None)
    level = check_int("level", level, 1, levels)
    children = np.random.SeedSequence(seed).spawn(2 + levels)
    return np.random.default_rng(children[1 + level])


def first_level_nodes(config: LearnerConfig, seed: int) -> NDArray[np.float64]:
    """The ``grid.nodes[0]`` nodes of level 1 of ``learn(objective, config, seed)``.

    Parameters
    ----------
    config : LearnerConfig
        A :class:`~morphq.learn.config.LearnerConfig` or an experiment configuration: its box
        ``problem.lower``/``upper``, ``grid.method``, ``grid.nodes[0]`` and
        ``multiresolution.levels`` are read.
    seed : int
        The experiment seed; only the randomised generators (``scrambled_halton``, ``sobol``,
        ``random``) depend on it.

    Returns
    -------
    ndarray, shape (grid.nodes[0], N)
        The nodes in D, in the units of the box, in the driver's order.

    Examples
    --------
    >>> from morphq.learn.config import BoxConfig, GoalConfig, GridConfig, LearnerConfig
    >>> from morphq.learn.config import MultiresConfig
    >>> cfg = LearnerConfig(problem=BoxConfig(lower=(0.0, 0.0), upper=(1.0, 2.0)),
    ...                     goal=GoalConfig(target=1.0, initial_range=0.1),
    ...                     grid=GridConfig(nodes=(5, 9)), multiresolution=MultiresConfig(levels=2))
    >>> first_level_nodes(cfg, seed=0).shape
    (5, 2)
    """
    lower = np.asarray(config.problem.lower, dtype=np.float64)
    upper = np.asarray(config.problem.upper, dtype=np.float64)
    rng = level_node_rng(seed, config.multiresolution.levels, 1)
    return sample_nodes(config.grid.method, config.grid.nodes[0], lower, upper, seed=rng)
