"""One learned goal's controller: its levels, their greedy actions, its final range.

:class:`GoalPolicy` holds the levels of one learned requirement (:class:`Level`: nodes,
neighbours, Q, the pseudogoals, the required coefficients at the nodes and the greedy action of
eq. 6 at every node, :func:`morphq.learn.qlearning.greedy_policy`) that
:class:`morphq.learn.control.morph.Controller` follows; :class:`LazyGoals` reads the goals of a
goal set on first use.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["GoalPolicy", "LazyGoals", "Level"]


@dataclass(frozen=True, eq=False)
class Level:
    """One level of a learned goal, as the controller follows it."""

    nodes: NDArray[np.float64]  # (n, N)
    values: NDArray[np.float64]  # (n,) the learner's node value (the goal coefficient)
    neighbors: NDArray[np.int64]  # (n, 2N)
    q: NDArray[np.float64]  # (n, 2N)
    noted: NDArray[np.bool_]  # (n, 2N)
    goal: NDArray[np.bool_]  # (n,)
    goal_range: float
    cl: NDArray[np.float64]  # (n,)
    cm: NDArray[np.float64]  # (n,)
    greedy: NDArray[np.int64]  # (n,) greedy action (eq. 6), -1 if every move is noted


@dataclass(eq=False)
class GoalPolicy:
    """The learned controller of one requirement: its levels and final range."""

    requirement: dict[str, float]
    levels: tuple[Level, ...]
    target: float  # the learner's goal value g (node values are compared with it)
    final_range: float  # gr_M
    max_steps: tuple[int, ...]  # greedy step limit per level
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    _handover: dict[int, NDArray[np.int64]] = field(default_factory=dict, repr=False)

    def nearest(self, level: int, points: NDArray[np.float64]) -> NDArray[np.int64]:
        """Nearest node of level ``level`` (0-based) to each point (m, N), in D's normalisation."""
        from morphq.grid.nearest import nearest_nodes

        out = nearest_nodes(self.levels[level].nodes, points, self.lower, self.upper)
        return np.asarray(out, dtype=np.int64).reshape(-1)

    def handover(self, level: int, node: int) -> int:
        """The level ``level + 1`` node nearest to node ``node`` of level ``level`` (0-based)."""
        if level not in self._handover:
            self._handover[level] = self.nearest(level + 1, self.levels[level].nodes)
        return int(self._handover[level][node])

    def within_final(self, level: int, node: int) -> bool:
        lev = self.levels[level]
        return bool(abs(lev.values[node] - self.target) <= self.final_range)


class LazyGoals(Sequence[GoalPolicy]):
    """The goals of a goal set, each read from its directory the first time it is used."""

    def __init__(self, loaders: Sequence[Any]) -> None:
        self._loaders = list(loaders)
        self._loaded: dict[int, GoalPolicy] = {}

    def __len__(self) -> int:
        return len(self._loaders)

    def append(self, loader: Any) -> None:
        """One more goal, read by ``loader()`` on first use."""
        self._loaders.append(loader)

    def __getitem__(self, index: Any) -> Any:
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(len(self)))]
        i = range(len(self))[index]
        if i not in self._loaded:
            self._loaded[i] = self._loaders[i]()
        return self._loaded[i]
