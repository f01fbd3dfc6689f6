"""One learned goal's controller, read from a run directory: its levels and greedy actions.

:class:`GoalPolicy` holds the levels of one learned requirement (nodes, neighbours, Q, the
pseudogoals, the coefficients at the nodes and the greedy action of eq. 6 at every node) that
:class:`morphq.experiment.control.MorphController` follows; :func:`hierarchical_controller`
builds the learner's own :class:`~morphq.learn.controller.HierarchicalController` of a run.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["GoalPolicy", "greedy_actions", "hierarchical_controller"]


@dataclass(frozen=True, eq=False)
class _Level:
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


#: The fields of a :class:`_Level` taken as they are from the run's level.
_LEVEL_FIELDS = ("nodes", "values", "neighbors", "q", "noted", "goal", "goal_range")


def hierarchical_controller(
    run_dir: str | Path, goal: float | Mapping[str, float] | None = None
) -> Any:
    """The :class:`~morphq.learn.controller.HierarchicalController` of a run directory.

    Parameters
    ----------
    run_dir : str or Path
        A finished run directory (``morphq learn``), or a goal set's (``morphq learn --goals``).
    goal : float or mapping, optional
        For a goal set: the learned requirement whose controller to build (``0.45`` or
        ``{"cl": 0.45}``, matched to 1e-9). Not needed for a single goal's run.

    Raises
    ------
    FileNotFoundError, ValueError
        For a directory that is not a finished run, or a goal set without ``goal`` or whose
        goals do not include it (the message lists some of them).
    """
    from morphq.experiment.goalset import GOAL_SET_KIND
    from morphq.experiment.rundir import SUMMARY_NAME, load_run
    from morphq.learn.controller import HierarchicalController

    run = Path(run_dir)
    summary = run / SUMMARY_NAME
    if summary.is_file():
        try:
            doc = json.loads(summary.read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise ValueError(f"{str(summary)!r} is not valid JSON: {exc}") from None
        if doc.get("kind") == GOAL_SET_KIND:
            if goal is None:
                raise ValueError(
                    f"{str(run)!r} holds a goal set: pass goal= one of its "
                    f"{len(doc['goals'])} learned requirements"
                )
            want = dict(goal) if isinstance(goal, Mapping) else {doc["requirement"][0]: goal}
            for entry in doc["goals"]:
                req = entry["requirement"]
                if set(req) == set(want) and all(
                    abs(float(req[k]) - float(want[k])) <= 1e-9 for k in req
                ):
                    return HierarchicalController.from_run(load_run(run / str(entry["dir"])))
            shown = ", ".join(str(e["requirement"]) for e in doc["goals"][:5])
            raise ValueError(
                f"goal {want} was not learned in {str(run)!r} (learned: {shown}"
                f"{', ...' if len(doc['goals']) > 5 else ''})"
            )
    return HierarchicalController.from_run(load_run(run))


def greedy_actions(q: NDArray[np.float64], noted: NDArray[np.bool_]) -> NDArray[np.int64]:
    """Greedy action of every node (eq. 6): largest Q among the moves not noted, lowest index
    on ties, -1 where every move is noted (the rule of :func:`morphq.learn.qlearning.greedy_policy`)."""
    masked = np.where(noted, -np.inf, q)
    action = np.argmax(masked, axis=1).astype(np.int64)
    out: NDArray[np.int64] = np.where((~noted).any(axis=1), action, -1)
    return out


@dataclass(eq=False)
class GoalPolicy:
    """The learned controller of one requirement: its levels and final range."""

    requirement: dict[str, float]
    levels: tuple[_Level, ...]
    target: float  # the learner's goal value g (node values are compared with it)
    final_range: float  # gr_M
    max_steps: tuple[int, ...]  # greedy step limit per level
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    _handover: dict[int, NDArray[np.int64]] = field(default_factory=dict, repr=False)

    def nearest(self, level: int, points: NDArray[np.float64]) -> NDArray[np.int64]:
        """Nearest node of level ``level`` (0-based) to each point (m, N), in D's normalisation."""
        from morphq.grid.neighbors import nearest_nodes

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


class _LazyGoals(Sequence[GoalPolicy]):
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


def _check_level(lev: Any, coeffs: dict[str, Any] | None, where: str, j: int) -> None:
    """Shapes and index ranges of one level's arrays, before any of them is followed."""
    n = lev.nodes.shape[0] if lev.nodes.ndim == 2 else -1
    ndim = lev.nodes.shape[1] if lev.nodes.ndim == 2 else -1
    nb = lev.neighbors
    ok = (
        n > 0
        and nb.shape == (n, 2 * ndim)
        and lev.q.shape == nb.shape
        and lev.noted.shape == nb.shape
        and lev.values.shape == (n,)
        and lev.goal.shape == (n,)
        and bool(np.all((nb >= -1) & (nb < n)))
        and bool(np.all(np.isfinite(lev.nodes)))
    )
    if ok and coeffs is not None:
        ok = coeffs["cl"].shape == (n,) and coeffs["cm"].shape == (n,)
    if not ok:
        raise ValueError(
            f"{where}: level {j + 1}'s arrays are inconsistent (shapes, or neighbour indices "
            f"outside [-1, n)); the run directory is damaged"
        )


def _goal_policy(
    data: Any,
    coeffs: list[dict[str, NDArray[np.float64]]] | None,
    requirement: dict[str, float],
    *,
    where: str = "run",
) -> GoalPolicy:
    config = data.config
    levels = []
    for j, lev in enumerate(data.levels):
        _check_level(lev, None if coeffs is None else coeffs[j], where, j)
        cl = coeffs[j]["cl"] if coeffs is not None else np.zeros(0)
        cm = coeffs[j]["cm"] if coeffs is not None else np.zeros(0)
        levels.append(
            _Level(
                **{name: getattr(lev, name) for name in _LEVEL_FIELDS},
                cl=cl,
                cm=cm,
                greedy=greedy_actions(lev.q, lev.noted),
            )
        )
    ranges = config.goal_ranges()
    return GoalPolicy(
        requirement=requirement,
        levels=tuple(levels),
        target=float(config.goal.target),
        final_range=float(ranges[len(levels) - 1]),
        max_steps=tuple(config.level_learning(j).max_steps for j in range(1, len(levels) + 1)),
        lower=np.asarray(config.problem.lower, dtype=np.float64),
        upper=np.asarray(config.problem.upper, dtype=np.float64),
    )
