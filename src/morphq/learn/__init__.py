"""The generic multiresolution learner: any objective over a box (Lampton, Valasek & Kumar 2011).

- :mod:`~morphq.learn.config`: ``LearnerConfig`` and its tables (grid, multiresolution,
  learning, stopping);
- :mod:`~morphq.learn.mdp`: one level's MDP and the eq. (10) reward;
- :mod:`~morphq.learn.qlearning`: the Q-learning kernels (numba) and their plain twins, the
  greedy policy and value function (eqs. 6-7);
- :mod:`~morphq.learn.stopping`: the policy-comparison and Monte Carlo stopping tests;
- :mod:`~morphq.learn.refine`: the next region and the carry-over of Q;
- :mod:`~morphq.learn.driver`: the per-level loop and :func:`learn`, the entry point;
- :mod:`~morphq.learn.records`: the results (``ExperimentResult``) and the resumable state;
- :mod:`~morphq.learn.controller`: the hierarchical controller over all levels;
- :mod:`~morphq.learn.value_iteration`: value iteration on a level's graph (a reference).

This layer imports only :mod:`morphq.grid` and :mod:`morphq._validate`: never the aerodynamic
model, the airfoil problem or the experiment layer (``tests/test_layers.py``). Names are
imported lazily, so that reading a configuration does not compile the kernels.

The equations, sections and tables that the modules cite ("eq. (10)", "Sec. 5.2") are the
paper's; a module names only the other works it draws on.

References
----------
Lampton, Valasek & Kumar, "Multiresolution state-space discretization for Q-Learning with
pseudorandomized discretization", J. Control Theory Appl. 9(3):431-439, 2011.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_EXPORTS: dict[str, str] = {
    "BoxConfig": "morphq.learn.config",
    "GoalConfig": "morphq.learn.config",
    "GridConfig": "morphq.learn.config",
    "LearnerConfig": "morphq.learn.config",
    "LearningConfig": "morphq.learn.config",
    "MultiresConfig": "morphq.learn.config",
    "StoppingConfig": "morphq.learn.config",
    "ExperimentResult": "morphq.learn.records",
    "LevelResult": "morphq.learn.records",
    "HierarchicalController": "morphq.learn.controller",
    "learn": "morphq.learn.driver",
    "value_iteration": "morphq.learn.value_iteration",
}

__all__ = [
    "BoxConfig",
    "ExperimentResult",
    "GoalConfig",
    "GridConfig",
    "HierarchicalController",
    "LearnerConfig",
    "LearningConfig",
    "LevelResult",
    "MultiresConfig",
    "StoppingConfig",
    "learn",
    "value_iteration",
]

if TYPE_CHECKING:  # pragma: no cover
    from morphq.learn.config import (
        BoxConfig,
        GoalConfig,
        GridConfig,
        LearnerConfig,
        LearningConfig,
        MultiresConfig,
        StoppingConfig,
    )
    from morphq.learn.controller import HierarchicalController
    from morphq.learn.driver import learn
    from morphq.learn.records import ExperimentResult, LevelResult
    from morphq.learn.value_iteration import value_iteration


def __getattr__(name: str) -> Any:
    try:
        module = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module 'morphq.learn' has no attribute {name!r}") from None
    return getattr(importlib.import_module(module), name)
