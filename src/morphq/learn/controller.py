"""Using what was learned: per-level success, and the hierarchical controller over all levels
with its end-to-end success (METHOD.md section 7).

- The greedy policy and value function, eqs. (6) and (7) of Lampton, Valasek & Kumar (2011),
  are :func:`morphq.learn.qlearning.greedy_policy` and
  :func:`~morphq.learn.qlearning.value_function` (the policy's kernel and its plain twin beside it).
- :class:`HierarchicalController` is the controller METHOD.md section 7 defines: from a shape
  x in D, go to the nearest level-1 node and follow level 1's greedy policy to a level-1
  pseudogoal; hand over to the nearest level-2 node (that pseudogoal lies in R_2) and follow
  level 2; and so on. It succeeds when it stops at a node with ``|c - g| <= gr_M``, the final
  goal range. Any level's greedy rollout that chooses a move without a neighbour, finds every
  move noted, or exceeds the step limit fails the whole run.
- :func:`end_to_end_success` is that controller's success rate from shapes drawn uniformly in
  D, the figure a user of the method cares about (the paper reports only per-level success).

Details the method leaves open, settled here:

- "Nearest" is Euclidean in coordinates normalised by D's extents
  (:func:`morphq.grid.nearest.nearest_nodes`, ties to the smaller index), like the neighbours.
- A node already within the final range ends the run with success wherever it is met (every
  such node is a pseudogoal of every level, since ``gr_M <= gr_j``, so a level's rollout stops
  there). A hand-over to a node that is a pseudogoal of its level hands over again at once.
- The whole controller is deterministic given the start's nearest level-1 node, so its outcome
  is computed once per level-1 node (backwards from the last level) and a drawn shape looks
  its nearest level-1 node up.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import check_finite_array, check_int, check_range
from morphq.grid.nearest import nearest_nodes
from morphq.learn.config import LearnerConfig
from morphq.learn.qlearning import greedy_policy, rollout_outcomes
from morphq.learn.qlearning_python import SUCCESS, Agent
from morphq.learn.records import ExperimentResult, LevelResult
from morphq.learn.stopping import SuccessEstimate, exact_success, wilson_interval

__all__ = [
    "HierarchicalController",
    "end_to_end_breakdown",
    "end_to_end_success",
    "level_success",
]


def level_success(level: LevelResult, max_steps: int) -> SuccessEstimate:
    """Exact greedy success of one level over all its non-goal nodes (see :mod:`morphq.learn.stopping`)."""
    nongoal = np.flatnonzero(~level.goal).astype(np.int64)
    agent = Agent(level.q, level.noted, level.neighbors, level.goal)
    return exact_success(agent, nongoal, check_int("max_steps", max_steps, 1))


class HierarchicalController:
    """The greedy controller over all levels (METHOD.md section 7).

    Parameters
    ----------
    levels : sequence of LevelResult
        The learned levels, coarsest first (at least one): a run's
        :attr:`~morphq.learn.records.ExperimentResult.levels`.
    lower, upper : array_like, shape (N,)
        The domain D (normalises the nearest-node metric).
    target : float
        Goal value g.
    final_range : float
        Final goal range gr_M (success when ``|c - g| <= final_range``).
    max_steps : int or sequence of int
        Step limit of each level's greedy rollout: one for every level, or one per level
        (``learning.max_steps`` given per level).
    """

    def __init__(
        self,
        levels: Sequence[LevelResult],
        lower: ArrayLike,
        upper: ArrayLike,
        target: float,
        final_range: float,
        max_steps: int | Sequence[int],
    ) -> None:
        if len(levels) == 0:
            raise ValueError("levels must hold at least one learned level, got none")
        self.levels = tuple(levels)
        self.lower = check_finite_array("lower", lower, ndim=1)
        self.upper = check_finite_array("upper", upper, ndim=1)
        self.target = check_range("target", target)
        self.final_range = check_range("final_range", final_range, 0.0, None)
        if isinstance(max_steps, Sequence) and not isinstance(max_steps, str):
            if len(max_steps) != len(self.levels):
                raise ValueError(
                    f"max_steps must be one int or one per level ({len(self.levels)}), "
                    f"got {len(max_steps)}: {list(max_steps)}"
                )
            self.level_max_steps = tuple(
                check_int(f"max_steps[{j}]", m, 1) for j, m in enumerate(max_steps)
            )
            self.max_steps: int | tuple[int, ...] = self.level_max_steps
        else:
            self.max_steps = check_int("max_steps", max_steps, 1)
            self.level_max_steps = (self.max_steps,) * len(self.levels)
        self._nearest = nearest_nodes
        # per level: rollout outcome and end node from every node of the level
        self._ends: list[NDArray[np.int64]] = []
        self._ok: list[NDArray[np.bool_]] = []
        for lev, limit in zip(self.levels, self.level_max_steps, strict=True):
            starts = np.arange(lev.nodes.shape[0], dtype=np.int64)
            tables = (np.ascontiguousarray(lev.q), np.ascontiguousarray(lev.noted))
            agent = Agent(*tables, lev.neighbors, lev.goal)
            outcome, _, end = rollout_outcomes(agent, starts, limit)
            self._ok.append(outcome == SUCCESS)
            self._ends.append(end)
        # hand-over maps: level j node -> nearest level j+1 node
        self._handover = [
            np.asarray(
                nearest_nodes(b.nodes, a.nodes, self.lower, self.upper), dtype=np.int64
            ).reshape(-1)
            for a, b in zip(self.levels[:-1], self.levels[1:], strict=True)
        ]
        # success of the whole chain from every node of every level, backwards from the last
        # and (_deep) success whose final node lies on the last level, reached by its own policy
        self._chain: list[NDArray[np.bool_]] = [np.zeros(0, dtype=np.bool_)] * len(self.levels)
        self._deep: list[NDArray[np.bool_]] = [np.zeros(0, dtype=np.bool_)] * len(self.levels)
        for j in range(len(self.levels) - 1, -1, -1):
            lev = self.levels[j]
            end = self._ends[j]
            final = np.abs(lev.values[end] - self.target) <= self.final_range
            ok = self._ok[j] & final
            deep = ok.copy() if j + 1 == len(self.levels) else np.zeros_like(ok)
            if j + 1 < len(self.levels):
                nxt = self._chain[j + 1][self._handover[j][end]]
                ok = ok | (self._ok[j] & ~final & nxt)
                deep = self._ok[j] & ~final & self._deep[j + 1][self._handover[j][end]]
            self._chain[j] = ok
            self._deep[j] = deep

    @classmethod
    def from_levels(
        cls, levels: Sequence[LevelResult], config: LearnerConfig
    ) -> HierarchicalController:
        """The controller over ``levels`` learned with ``config``: its box D, goal, final range
        gr_M and each level's step limit (the controller whose success a run reports).

        Raises
        ------
        ValueError
            If ``levels`` is empty.
        """
        steps = [config.level_learning(j).max_steps for j in range(1, len(levels) + 1)]
        return cls(
            levels,
            config.problem.lower,
            config.problem.upper,
            config.goal.target,
            config.goal_ranges()[-1],
            steps[0] if len(set(steps)) == 1 else steps,
        )

    @classmethod
    def from_run(cls, run: ExperimentResult[Any]) -> HierarchicalController:
        """The controller a learning run learned, from its levels and configuration.

        Parameters
        ----------
        run : ExperimentResult
            A finished run: in memory, or read back from its directory
            (``morphq.experiment.results.load_result(path)``). For a path, or a goal set's
            directory, use ``morphq.experiment.control.hierarchical_controller(path, goal)``.

        Raises
        ------
        ValueError
            If the run has no level.
        """
        if not run.levels:
            raise ValueError("the run holds no learned level")
        return cls.from_levels(run.levels, run.config)

    @property
    def node_success(self) -> NDArray[np.bool_]:
        """Whether the controller succeeds from each level-1 node, shape (v_1,)."""
        return self._chain[0].copy()

    def start_nodes(self, points: ArrayLike) -> NDArray[np.int64]:
        """Nearest level-1 node of each shape (m, N)."""
        x = check_finite_array("points", points, ndim=2)
        return np.asarray(
            self._nearest(self.levels[0].nodes, x, self.lower, self.upper), dtype=np.int64
        ).reshape(-1)

    def succeeds(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Whether the controller reaches the final goal range from each shape (m, N)."""
        return self._chain[0][self.start_nodes(points)]

    def succeeds_at_last_level(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Whether it succeeds from each shape with the last level's own policy.

        False where it succeeds earlier, at a coarser level's node that happens to lie within
        the final range (or fails): the share of these tells how much of the end-to-end
        success the last level's learning earned.
        """
        return self._deep[0][self.start_nodes(points)]

    def trajectory(self, point: ArrayLike) -> list[tuple[int, int]]:
        """The (level, node) pairs the controller visits from one shape, levels 1-based.

        Follows the greedy policies step by step (for inspection and plotting); it stops where
        the controller stops (success or failure).
        """
        x = check_finite_array("point", point, ndim=1)
        s = int(self.start_nodes(x[None, :])[0])
        path: list[tuple[int, int]] = []
        for j, lev in enumerate(self.levels):
            pi = greedy_policy(lev.q, lev.noted)
            path.append((j + 1, s))
            steps = 0
            while not lev.goal[s] and steps < self.level_max_steps[j]:
                a = int(pi[s])
                if a < 0 or lev.neighbors[s, a] < 0:
                    return path
                s = int(lev.neighbors[s, a])
                path.append((j + 1, s))
                steps += 1
            if not lev.goal[s] or abs(lev.values[s] - self.target) <= self.final_range:
                return path
            if j + 1 < len(self.levels):
                s = int(self._handover[j][s])
        return path


def end_to_end_breakdown(
    controller: HierarchicalController, trials: int, rng: np.random.Generator
) -> tuple[SuccessEstimate, float]:
    """:func:`end_to_end_success`, and the share of the shapes whose success came through the
    last level's own policy (:meth:`HierarchicalController.succeeds_at_last_level`).

    :func:`end_to_end_success` is its first item (the same shapes, drawn from ``rng`` once).
    """
    trials = check_int("trials", trials, 1, None)
    lo, hi = controller.lower, controller.upper
    points = lo + rng.random((trials, lo.size)) * (hi - lo)
    wins = int(np.count_nonzero(controller.succeeds(points)))
    deep = int(np.count_nonzero(controller.succeeds_at_last_level(points)))
    low, high = wilson_interval(wins, trials)
    return SuccessEstimate(wins / trials, low, high, trials, "monte_carlo"), deep / trials


def end_to_end_success(
    controller: HierarchicalController, trials: int, rng: np.random.Generator
) -> SuccessEstimate:
    """Success of the hierarchical controller from ``trials`` shapes drawn uniformly in D.

    Parameters
    ----------
    controller : HierarchicalController
    trials : int
        Number of shapes, >= 1, drawn as ``lower + rng.random((trials, N)) * (upper - lower)``.
    rng : numpy.random.Generator

    Returns
    -------
    SuccessEstimate
        With its 95 % Wilson interval, method ``"monte_carlo"``.
    """
    return end_to_end_breakdown(controller, trials, rng)[0]
