"""Using a learned run: morph from a shape to a requirement, and fly a schedule of them.

:class:`MorphController` holds what a run directory learned, one goal (``morphq learn``) or a
goal set (``morphq learn --goals``, :mod:`morphq.experiment.goalset`), and :func:`control` runs it from a
start shape to a requirement; :func:`fly` runs a sequence of requirements, each segment
starting where the previous one ended.

The controller of one learned goal is the hierarchical controller of METHOD.md section 7
(:class:`morphq.learn.controller.HierarchicalController`, whose :meth:`trajectory` it reproduces node
for node): from the start shape, go to the nearest level-1 node, follow level 1's greedy policy
(eq. 6) to a level-1 pseudogoal, hand over to the nearest level-2 node, and so on, until a node
within the final goal range gr_M.

A commanded requirement need not be a learned one. The design (docs/control.md, measured
there):

1. **Nearest learned goal.** Follow the controller of the learned requirement nearest to the
   commanded one (distance of eq. 10 generalised, :mod:`morphq.airfoil.requirements`; ties to the
   first learned). If the path it plans (step 2 included) does not meet the requirement, the
   next nearest are tried, up to :data:`CANDIDATES` in all, and the first that meets it is
   taken (else the one that ends nearest): the path is planned on the learned tables before
   the airfoil moves, so a try costs no move. With goals spaced a few final ranges apart, its end lies a fraction of the
   spacing from the commanded value, on the finest level, whose region contains the band
   around both.
2. **Final search on the finest level.** From where the policy ends (on the finest level;
   if it ended early, at a coarser node already within the learned goal's final range, from
   the finest level's node nearest to it), a breadth-first search over that level's
   neighbour graph (the same 2N directional moves) to the nearest node, in
   moves, whose coefficients are within gr_M of the *commanded* requirement. The coefficient
   of every node of the level is known (no aerodynamic evaluation, no learning): this is exact
   planning on the learned discretization, and it finds such a node whenever one is connected.
   Ties between equally short paths go to the lowest action index, move by move.

The same search also rescues a learned goal's policy where it fails (a greedy move into a
boundary, or a return to a node already visited on the level: the greedy policy is
deterministic, so it would cycle there until the step limit): from the node where it stopped, the search goes to the nearest
pseudogoal of that level and the hierarchy continues. A path records which moves came from the
policy, from a hand-over, or from the search, so the learned policy's own share is measured.

References
----------
Lampton, Valasek & Kumar, J. Control Theory Appl. 9(3):431-439, 2011.
"""

from __future__ import annotations

import json
import math
import re
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq.aero.config import PARAMETERS
from morphq.airfoil.config import ExperimentConfig
from morphq.airfoil.requirements import requirement_distance

__all__ = [
    "Flight",
    "GoalPolicy",
    "MorphController",
    "MorphPath",
    "control",
    "fly",
    "hierarchical_controller",
    "parse_start",
]

#: Short names accepted for the state parameters in ``--start`` (besides the full names).
ALIASES: dict[str, str] = {
    "t": "thickness",
    "m": "camber",
    "p": "camber_pos",
    "alpha": "incidence",
    "a": "incidence",
    "aoa": "incidence",
}

Kind = Literal["start", "policy", "handover", "search"]


def parse_start(text: str, state: Sequence[str], *, option: str = "--start") -> dict[str, float]:
    """Parse ``"t=12,m=1.0"`` into ``{"thickness": 12.0, "camber": 1.0}``.

    Every state axis must be given; names are the full parameter names or the aliases
    t, m, p, alpha.

    Raises
    ------
    ValueError
        For an unknown name, a parameter that is not a state axis of the run, a missing axis or
        a value that is not a finite number.
    """
    out: dict[str, float] = {}
    for item in str(text).split(","):
        key, sep, raw = item.partition("=")
        key = key.strip().lower()
        if not sep or not key:
            raise ValueError(f"{option} takes NAME=VALUE items such as t=12,m=1.0, got {text!r}")
        name = ALIASES.get(key, key)
        if name not in PARAMETERS:
            raise ValueError(
                f"{option}: unknown parameter {key!r}; allowed: {', '.join(PARAMETERS)} "
                f"(or t, m, p, alpha)"
            )
        if name not in state:
            raise ValueError(
                f"{option}: {name} is not a state axis of this run (state: {', '.join(state)})"
            )
        try:
            value = float(raw)
        except ValueError:
            raise ValueError(f"{option}: {key} must be a number, got {raw.strip()!r}") from None
        if not math.isfinite(value):
            raise ValueError(f"{option}: {key} must be a finite number, got {raw.strip()!r}")
        out[name] = value
    missing = [a for a in state if a not in out]
    if missing:
        raise ValueError(f"{option} must give every state axis; missing: {', '.join(missing)}")
    return {a: out[a] for a in state}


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

    def __getitem__(self, index: Any) -> Any:
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(len(self)))]
        i = range(len(self))[index]
        if i not in self._loaded:
            self._loaded[i] = self._loaders[i]()
        return self._loaded[i]


@dataclass(frozen=True, eq=False)
class MorphPath:
    """A morph from a start shape to a requirement.

    Attributes
    ----------
    requirement : dict
        The commanded requirement, e.g. ``{"cl": 0.45}``.
    state_names : tuple of str
        Names of the state axes.
    states : ndarray, shape (m, N)
        The shapes visited, the start first and the final shape last.
    levels : ndarray of int, shape (m,)
        The level (1-based) each shape belongs to (the start: 1).
    kinds : tuple of str
        How each shape was reached: "start", "policy" (a greedy move, eq. 6), "handover" (to
        the nearest node of the next level, or from the start to level 1) or "search" (the
        final search, module docstring).
    cl, cm : ndarray, shape (m,)
        The coefficients at each shape.
    reached : bool
        Whether the final shape meets the requirement within ``tolerance``.
    tolerance : float
        The final goal range gr_M of the learned goal used.
    learned : dict
        The learned requirement whose controller was followed.
    distance : float
        Distance of the final shape's coefficients to the requirement.
    """

    requirement: dict[str, float]
    state_names: tuple[str, ...]
    states: NDArray[np.float64]
    levels: NDArray[np.int64]
    kinds: tuple[str, ...]
    cl: NDArray[np.float64]
    cm: NDArray[np.float64]
    reached: bool
    tolerance: float
    learned: dict[str, float]
    distance: float

    @property
    def moves(self) -> int:
        """Number of shape changes (path entries after the start)."""
        return int(self.states.shape[0]) - 1

    @property
    def policy_moves(self) -> int:
        """Moves chosen by a learned greedy policy."""
        return sum(1 for k in self.kinds if k == "policy")

    @property
    def search_moves(self) -> int:
        """Moves chosen by the final search."""
        return sum(1 for k in self.kinds if k == "search")

    def to_dict(self) -> dict[str, Any]:
        """The JSON form printed by ``morphq control --json`` (docs/control.md)."""
        return {
            "goal": dict(self.requirement),
            "reached": bool(self.reached),
            "moves": self.moves,
            "path": [
                {
                    "state": {n: float(v) for n, v in zip(self.state_names, row, strict=True)},
                    "cl": float(cl),
                    "cm": float(cm),
                    "level": int(lv),
                }
                for row, cl, cm, lv in zip(self.states, self.cl, self.cm, self.levels, strict=True)
            ],
        }


class MorphController:
    """What a run directory learned, ready to morph a shape to a requirement.

    Build it with :meth:`from_run`. It holds one :class:`GoalPolicy` per learned requirement
    (one for ``morphq learn``, many for ``morphq learn --goals``).
    """

    def __init__(
        self,
        config: ExperimentConfig,
        goals: Sequence[GoalPolicy],
        *,
        path: Path | None = None,
        requirements: Sequence[Mapping[str, float]] | None = None,
    ) -> None:
        if len(goals) == 0:
            raise ValueError("a controller needs at least one learned goal")
        self.config = config
        # a goal set's goals load on first use (_LazyGoals): a flight reads only the few it
        # follows; `requirements` then gives what was learned without loading them
        self.goals: Sequence[GoalPolicy] = goals if isinstance(goals, _LazyGoals) else tuple(goals)
        self.path = path
        reqs = [dict(r) for r in requirements] if requirements is not None else None
        self.state_names: tuple[str, ...] = tuple(config.problem.state)
        self.lower = np.asarray(config.problem.lower, dtype=np.float64)
        self.upper = np.asarray(config.problem.upper, dtype=np.float64)
        goal = config.goal
        self.first = goal.coefficient
        self.weight = float(goal.second_weight)
        if reqs is None:
            reqs = [dict(g.requirement) for g in self.goals]
        self.names: tuple[str, ...] = tuple(reqs[0])
        self._aero: Any = None
        self._targets = np.array([[r[k] for k in self.names] for r in reqs], dtype=np.float64)

    # ---------------------------------------------------------------- construction

    @classmethod
    def from_run(cls, run_dir: str | Path) -> MorphController:
        """Read a run directory (one goal, or a goal set) into a controller.

        Raises
        ------
        FileNotFoundError, ValueError
            If the directory is not a finished run (see :func:`morphq.experiment.rundir.load_run`).
        """
        from morphq.experiment.goalset import GOAL_SET_KIND, node_coefficients
        from morphq.experiment.rundir import SUMMARY_NAME, load_run

        run = Path(run_dir)
        if not run.is_dir():
            raise FileNotFoundError(f"run directory {str(run)!r} not found")
        summary_path = run / SUMMARY_NAME
        kind = None
        if summary_path.is_file():
            try:
                kind = json.loads(summary_path.read_text(encoding="utf-8")).get("kind")
            except json.JSONDecodeError as exc:
                raise ValueError(f"{str(summary_path)!r} is not valid JSON: {exc}") from None
        if kind == GOAL_SET_KIND:
            from morphq.experiment.config import config_from_dict

            summary = json.loads(summary_path.read_text(encoding="utf-8"))
            config = config_from_dict(summary["config"])
            loaders = []
            reqs = []
            for entry in summary.get("goals", []):
                name = str(entry.get("dir", ""))
                if re.fullmatch(r"goal_\d{3,}", name) is None:
                    raise ValueError(
                        f"{str(summary_path)!r} lists a goal directory {name!r}; goal "
                        "directories are named goal_<k> (three digits or more)"
                    )
                if not (run / name / SUMMARY_NAME).is_file():
                    raise FileNotFoundError(
                        f"{str(run / name)!r} (listed in {str(summary_path)!r}) holds no "
                        "finished run"
                    )
                req = {str(k): float(v) for k, v in dict(entry["requirement"]).items()}
                reqs.append(req)

                def load(goal_dir: Path = run / name, req: dict[str, float] = req) -> GoalPolicy:
                    data = load_run(goal_dir)
                    try:
                        coeffs = node_coefficients(goal_dir, len(data.levels))
                    except (OSError, KeyError, ValueError) as exc:
                        raise ValueError(
                            f"{str(goal_dir)!r}: unreadable coefficients.npz ({exc})"
                        ) from None
                    return _goal_policy(data, coeffs, req, where=str(goal_dir))

                loaders.append(load)
            if not loaders:
                raise ValueError(f"{str(summary_path)!r} lists no goal")
            return cls(config, _LazyGoals(loaders), path=run, requirements=reqs)
        data = load_run(run)
        ctl = cls(
            data.config,
            [_goal_policy(data, None, data.config.goal.requirement, where=str(run))],
            path=run,
        )
        ctl._fill_coefficients()
        return ctl

    def _model(self) -> Any:
        if self._aero is None:
            from morphq.aero import make_model

            self._aero = make_model(self.config.aero)
        return self._aero

    def _fill_coefficients(self) -> None:
        """cl and cm at the nodes of a run that did not store them (one goal's run)."""
        for g in self.goals:
            levels = []
            for lev in g.levels:
                if lev.cl.size == lev.values.size:
                    levels.append(lev)
                    continue
                c = self.coefficients(lev.nodes)
                levels.append(_replace_level(lev, c[0], c[1]))
            g.levels = tuple(levels)

    # ---------------------------------------------------------------- queries

    def coefficients(self, states: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """cl and cm of shapes (m, N) from the run's aerodynamic model (``[aero]``)."""
        from morphq.airfoil.problem import full_parameters

        x = np.atleast_2d(np.asarray(states, dtype=np.float64))
        c = self._model().coefficients(full_parameters(x, self.config.problem))
        return np.asarray(c.cl), np.asarray(c.cm)

    @property
    def learned_range(self) -> dict[str, tuple[float, float]]:
        """Lowest and highest learned value of each required coefficient."""
        return {
            k: (float(self._targets[:, i].min()), float(self._targets[:, i].max()))
            for i, k in enumerate(self.names)
        }

    @property
    def tolerance(self) -> float:
        """The final goal range gr_M (the same for every learned goal)."""
        return float(self.goals[0].final_range)

    def check_start(self, start: ArrayLike | Mapping[str, float]) -> NDArray[np.float64]:
        """The start shape as an (N,) array, checked to lie in D.

        Raises
        ------
        ValueError
            For a shape of the wrong length or outside D (naming the axis and D's bounds).
        """
        if isinstance(start, Mapping):
            missing = [a for a in self.state_names if a not in start]
            if missing:
                raise ValueError(f"start must give every state axis; missing {missing}")
            x = np.array([float(start[a]) for a in self.state_names])
        else:
            x = np.asarray(start, dtype=np.float64).reshape(-1)
        if x.size != len(self.state_names):
            raise ValueError(
                f"start must have one value per state axis ({', '.join(self.state_names)}), "
                f"got {x.size}"
            )
        for k, name in enumerate(self.state_names):
            if not (math.isfinite(x[k]) and self.lower[k] <= x[k] <= self.upper[k]):
                raise ValueError(
                    f"start {name} = {x[k]:g} is outside the domain D of this run: {name} in "
                    f"[{self.lower[k]:g}, {self.upper[k]:g}]"
                )
        return x

    def check_requirement(self, requirement: Mapping[str, float]) -> dict[str, float]:
        """A requirement checked against what was learned.

        Raises
        ------
        ValueError
            For a coefficient the run did not learn, a missing one, or a value outside the
            learned range (widened by the final goal range).
        """
        req = {str(k): float(v) for k, v in requirement.items()}
        unknown = [k for k in req if k not in self.names]
        if unknown:
            raise ValueError(
                f"goal {unknown[0]!r} was not learned by this run; it learned requirements on "
                f"{', '.join(self.names)}"
            )
        missing = [k for k in self.names if k not in req]
        if missing:
            raise ValueError(
                f"goal must give {', '.join(self.names)} (this run learned requirements on "
                f"them together); missing {', '.join(missing)}"
            )
        tol = self.tolerance
        for k, (lo, hi) in self.learned_range.items():
            if not (lo - tol <= req[k] <= hi + tol):
                where = f"{lo:g}" if lo == hi else f"[{lo:g}, {hi:g}]"
                raise ValueError(
                    f"goal {k} = {req[k]:g} is outside the learned range: this run learned "
                    f"{k} = {where} (+-{tol:g}); learn a goal set that covers it "
                    f"(morphq learn --goals)"
                )
        return {k: req[k] for k in self.names}

    def nearest_goal(self, requirement: Mapping[str, float]) -> int:
        """Index of the learned requirement nearest to ``requirement`` (ties: the first)."""
        return self.candidate_goals(requirement, 1)[0]

    def candidate_goals(self, requirement: Mapping[str, float], k: int) -> list[int]:
        """Indices of the ``k`` learned requirements nearest to ``requirement``, nearest first
        (ties: the first learned)."""
        t = self._targets
        d = np.abs(t[:, 0] - float(requirement[self.names[0]]))
        if len(self.names) > 1:
            e = self.weight * (t[:, 1] - float(requirement[self.names[1]]))
            d = np.sqrt(d * d + e * e)
        return [int(i) for i in np.argsort(d, kind="stable")[:k]]

    def distance(
        self, cl: ArrayLike, cm: ArrayLike, requirement: Mapping[str, float]
    ) -> NDArray[np.float64]:
        """Distance of coefficients to a requirement (:func:`morphq.airfoil.requirements.requirement_distance`)."""
        return requirement_distance(cl, cm, requirement, first=self.first, weight=self.weight)

    # ---------------------------------------------------------------- the walk

    def walk(
        self,
        goal: GoalPolicy,
        start_node: int,
        requirement: Mapping[str, float],
        *,
        search: bool = True,
    ) -> list[tuple[int, int, str]]:
        """The (level 0-based, node, kind) steps from a level-1 node; see the module docstring.

        With ``search=False`` it is exactly :meth:`HierarchicalController.trajectory`.
        """
        steps: list[tuple[int, int, str]] = [(0, start_node, "handover")]
        s = start_node
        last = len(goal.levels) - 1
        for j, lev in enumerate(goal.levels):
            count = 0
            seen = {s}
            while not lev.goal[s] and count < goal.max_steps[j]:
                a = int(lev.greedy[s])
                if a < 0 or lev.neighbors[s, a] < 0:
                    break
                nxt = int(lev.neighbors[s, a])
                if search and nxt in seen:
                    break  # the greedy policy is deterministic: it would cycle until the limit
                seen.add(nxt)
                s = nxt
                steps.append((j, s, "policy"))
                count += 1
            if not lev.goal[s]:
                if not search:
                    return steps
                route = _bfs(lev.neighbors, s, lev.goal)
                if route is None:
                    break  # no pseudogoal connected: the final search below tries the finest
                for node in route:
                    steps.append((j, node, "search"))
                s = route[-1] if route else s
            if goal.within_final(j, s) or j == last:
                break
            s = goal.handover(j, s)
            steps.append((j + 1, s, "handover"))
        if search:
            j, s, _ = steps[-1]
            lev = goal.levels[j]
            ok = self.distance(lev.cl, lev.cm, requirement) <= goal.final_range
            if not ok[s] and j < last:
                # stopped early (a coarser node within the learned goal's final range): the
                # search runs on the finest level, from its node nearest to this shape
                point = lev.nodes[s][None, :]
                j, lev = last, goal.levels[last]
                s = int(goal.nearest(last, point)[0])
                steps.append((j, s, "handover"))
                ok = self.distance(lev.cl, lev.cm, requirement) <= goal.final_range
            if not ok[s]:
                route = _bfs(lev.neighbors, s, ok)
                for node in route or []:
                    steps.append((j, node, "search"))
        return steps


def _replace_level(lev: _Level, cl: NDArray[np.float64], cm: NDArray[np.float64]) -> _Level:
    return _Level(
        nodes=lev.nodes,
        values=lev.values,
        neighbors=lev.neighbors,
        q=lev.q,
        noted=lev.noted,
        goal=lev.goal,
        goal_range=lev.goal_range,
        cl=cl,
        cm=cm,
        greedy=lev.greedy,
    )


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
                nodes=lev.nodes,
                values=lev.values,
                neighbors=lev.neighbors,
                q=lev.q,
                noted=lev.noted,
                goal=lev.goal,
                goal_range=lev.goal_range,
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


def _bfs(neighbors: NDArray[np.int64], start: int, target: NDArray[np.bool_]) -> list[int] | None:
    """Shortest route (in moves) from ``start`` to a node where ``target`` holds.

    Breadth-first over the directional moves, actions tried in index order, so that among
    equally short routes the one whose moves have the lowest action indices, first move first,
    is returned. The route excludes ``start``; [] if ``start`` itself is a target; None if no
    target node is connected.
    """
    if target[start]:
        return []
    parent = {start: -1}
    queue = deque([start])
    nb = neighbors.tolist()
    while queue:
        s = queue.popleft()
        for t in nb[s]:
            if t < 0 or t in parent:
                continue
            parent[t] = s
            if target[t]:
                route = [t]
                while parent[route[-1]] != start:
                    route.append(parent[route[-1]])
                return route[::-1]
            queue.append(t)
    return None


def control(
    controller: MorphController,
    start: ArrayLike | Mapping[str, float],
    goal: Mapping[str, float] | float,
    *,
    search: bool = True,
) -> MorphPath:
    """Morph from ``start`` to the requirement ``goal``.

    Parameters
    ----------
    controller : MorphController
        From :meth:`MorphController.from_run`.
    start : array_like, shape (N,), or mapping
        The start shape, in D (e.g. ``{"thickness": 12, "camber": 1}``).
    goal : mapping or float
        The requirement (``{"cl": 0.45}``); a float is a value of the run's goal coefficient.
    search : bool
        Use the final search (module docstring); False follows the learned policies only.

    Returns
    -------
    MorphPath

    Raises
    ------
    ValueError
        For a start outside D, an unknown goal coefficient, or a goal outside the learned
        range.

    Examples
    --------
    >>> ctl = MorphController.from_run("runs/goals")  # doctest: +SKIP
    >>> path = control(ctl, {"thickness": 12, "camber": 1}, {"cl": 0.45})  # doctest: +SKIP
    >>> path.reached, path.moves  # doctest: +SKIP
    (True, 17)
    """
    if not isinstance(goal, Mapping):
        goal = {controller.first: float(goal)}
    req = controller.check_requirement(goal)
    x = controller.check_start(start)
    cl0, cm0 = controller.coefficients(x[None, :])
    return _control_from(controller, x, float(cl0[0]), float(cm0[0]), req, search=search)


def _control_from(
    ctl: MorphController,
    x: NDArray[np.float64],
    cl0: float,
    cm0: float,
    req: dict[str, float],
    *,
    search: bool,
) -> MorphPath:
    d0 = float(ctl.distance(np.array([cl0]), np.array([cm0]), req)[0])
    best: MorphPath | None = None
    for gi in ctl.candidate_goals(req, CANDIDATES if search else 1):
        path = _plan(ctl, ctl.goals[gi], x, cl0, cm0, d0, req, search=search)
        if path.reached:
            return path
        if best is None or path.distance < best.distance:
            best = path
    assert best is not None
    return best


#: Learned goals tried, nearest first, before a commanded requirement is given up (module
#: docstring); the path is planned on the learned tables, so a try costs no move.
CANDIDATES = 3


def _plan(
    ctl: MorphController,
    goal: GoalPolicy,
    x: NDArray[np.float64],
    cl0: float,
    cm0: float,
    d0: float,
    req: dict[str, float],
    *,
    search: bool,
) -> MorphPath:
    tol = goal.final_range
    states = [x]
    levels = [1]
    kinds = ["start"]
    cls = [cl0]
    cms = [cm0]
    if d0 > tol:
        s0 = int(goal.nearest(0, x[None, :])[0])
        for j, node, kind in ctl.walk(goal, s0, req, search=search):
            lev = goal.levels[j]
            if np.array_equal(lev.nodes[node], states[-1]):
                # the same shape (a hand-over to a node that coincides, or a start on a
                # node): no move; the entry now belongs to the finer level
                levels[-1] = j + 1
                continue
            states.append(lev.nodes[node])
            levels.append(j + 1)
            kinds.append(kind)
            cls.append(float(lev.cl[node]))
            cms.append(float(lev.cm[node]))
    d = float(ctl.distance(np.array([cls[-1]]), np.array([cms[-1]]), req)[0])
    return MorphPath(
        requirement=dict(req),
        state_names=ctl.state_names,
        states=np.array(states, dtype=np.float64),
        levels=np.array(levels, dtype=np.int64),
        kinds=tuple(kinds),
        cl=np.array(cls),
        cm=np.array(cms),
        reached=bool(d <= tol),
        tolerance=tol,
        learned=dict(goal.requirement),
        distance=d,
    )


@dataclass(frozen=True, eq=False)
class Flight:
    """A flight through a schedule of requirements: the segments and the whole path as arrays.

    Attributes
    ----------
    segments : tuple of MorphPath
        One per requirement; each starts at the previous one's final shape.
    segment, level : ndarray of int, shape (m,)
        Segment (0-based) and level of every shape of the whole path (the start is segment 0).
    states : ndarray, shape (m, N)
    cl, cm : ndarray, shape (m,)
    kinds : tuple of str, length m
    target_cl, target_cm : ndarray, shape (m,)
        The requirement in force at each shape (NaN where a coefficient is not required).
    """

    state_names: tuple[str, ...]
    segments: tuple[MorphPath, ...]
    segment: NDArray[np.int64]
    states: NDArray[np.float64]
    level: NDArray[np.int64]
    kinds: tuple[str, ...]
    cl: NDArray[np.float64]
    cm: NDArray[np.float64]
    target_cl: NDArray[np.float64]
    target_cm: NDArray[np.float64]

    @property
    def reached(self) -> NDArray[np.bool_]:
        """Whether each segment met its requirement."""
        return np.array([s.reached for s in self.segments], dtype=bool)

    @property
    def moves(self) -> NDArray[np.int64]:
        """Moves of each segment."""
        return np.array([s.moves for s in self.segments], dtype=np.int64)


def fly(
    controller: MorphController,
    schedule: Sequence[Mapping[str, float] | float],
    start: ArrayLike | Mapping[str, float] | None = None,
    *,
    search: bool = True,
) -> Flight:
    """Fly a schedule of requirements: morph to each in turn from the previous end shape.

    Parameters
    ----------
    controller : MorphController
    schedule : sequence of requirements
        ``[{"cl": 0.4}, {"cl": 0.7}, ...]`` (floats: values of the goal coefficient).
    start : shape, optional
        The first segment's start (default: the centre of D).
    search : bool
        As for :func:`control`.

    Returns
    -------
    Flight

    Raises
    ------
    ValueError
        For an empty schedule, or any bad requirement or start (checked before flying).
    """
    if len(schedule) == 0:
        raise ValueError("schedule must hold at least one requirement, got none")
    reqs = [
        controller.check_requirement(r if isinstance(r, Mapping) else {controller.first: float(r)})
        for r in schedule
    ]
    if start is None:
        x = 0.5 * (controller.lower + controller.upper)
    else:
        x = controller.check_start(start)
    cl0, cm0 = (float(v[0]) for v in controller.coefficients(x[None, :]))
    segments = []
    for req in reqs:
        seg = _control_from(controller, x, cl0, cm0, req, search=search)
        segments.append(seg)
        x, cl0, cm0 = seg.states[-1], float(seg.cl[-1]), float(seg.cm[-1])
    rows: list[tuple[int, int, int, str]] = []  # (segment, index in segment, level, kind)
    for k, seg in enumerate(segments):
        for i in range(0 if k == 0 else 1, seg.states.shape[0]):
            rows.append((k, i, int(seg.levels[i]), seg.kinds[i]))
    states = np.array([segments[k].states[i] for k, i, _, _ in rows])
    cl = np.array([segments[k].cl[i] for k, i, _, _ in rows])
    cm = np.array([segments[k].cm[i] for k, i, _, _ in rows])
    tcl = np.array([segments[k].requirement.get("cl", math.nan) for k, _, _, _ in rows])
    tcm = np.array([segments[k].requirement.get("cm", math.nan) for k, _, _, _ in rows])
    return Flight(
        state_names=controller.state_names,
        segments=tuple(segments),
        segment=np.array([r[0] for r in rows], dtype=np.int64),
        states=states,
        level=np.array([r[2] for r in rows], dtype=np.int64),
        kinds=tuple(r[3] for r in rows),
        cl=cl,
        cm=cm,
        target_cl=tcl,
        target_cm=tcm,
    )


def read_schedule(path: str | Path, names: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """Read a flight schedule: a CSV with header ``segment,cl[,cm]`` or a TOML file.

    CSV: one row per segment, in flight order; ``segment`` is a label (any text, unique). TOML:
    an array of tables ``[[segment]]`` with ``cl`` and/or ``cm`` (and an optional ``name``).

    Parameters
    ----------
    path : str or Path
    names : sequence of str, optional
        The coefficients the run learned; every segment must give exactly these.

    Returns
    -------
    list of dict
        ``{"segment": label, "requirement": {"cl": ...}}`` per segment.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        For another suffix than .csv or .toml, a bad header, an unknown or missing coefficient,
        a value that is not a finite number, a repeated label or no segment at all (naming the
        line or table).
    """
    import csv
    import tomllib

    from morphq.airfoil.requirements import COEFFICIENTS

    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"schedule file {str(p)!r} not found")
    suffix = p.suffix.lower()
    rows: list[tuple[str, dict[str, Any], str]] = []  # (label, values, where)
    if suffix == ".csv":
        try:
            text = p.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            raise ValueError(f"schedule {str(p)!r} is not UTF-8 text") from None
        reader = csv.reader(text.splitlines())
        header = [h.strip().lower() for h in next(reader, [])]
        if not header or header[0] != "segment" or len(header) < 2:
            raise ValueError(
                f"schedule {str(p)!r} must start with the header segment,cl (or segment,cl,cm, "
                f"segment,cm), got {','.join(header) or 'an empty file'}"
            )
        bad = [h for h in header[1:] if h not in COEFFICIENTS]
        if bad or len(set(header)) != len(header):
            raise ValueError(
                f"schedule {str(p)!r}: header columns after segment must be distinct names of "
                f"{', '.join(COEFFICIENTS)}, got {','.join(header[1:])}"
            )
        for line, cells in enumerate(reader, start=2):
            if not cells or all(not c.strip() for c in cells):
                continue
            if len(cells) != len(header):
                raise ValueError(
                    f"schedule {str(p)!r} line {line}: {len(cells)} values for the "
                    f"{len(header)} columns {','.join(header)}"
                )
            rows.append(
                (cells[0].strip(), dict(zip(header[1:], cells[1:], strict=True)), f"line {line}")
            )
    elif suffix == ".toml":
        try:
            data = tomllib.loads(p.read_text(encoding="utf-8"))
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ValueError(f"schedule {str(p)!r} is not valid TOML: {exc}") from None
        unknown = sorted(set(data) - {"segment"})
        segs = data.get("segment")
        if unknown or not isinstance(segs, list):
            raise ValueError(
                f"schedule {str(p)!r} must hold an array of tables [[segment]] with cl and/or "
                f"cm, got {', '.join(unknown) or 'no [[segment]]'}"
            )
        for k, seg in enumerate(segs, start=1):
            if not isinstance(seg, dict):
                raise ValueError(f"schedule {str(p)!r}: segment {k} is not a table")
            extra = sorted(set(seg) - {"name", *COEFFICIENTS})
            if extra:
                raise ValueError(
                    f"schedule {str(p)!r} segment {k}: unknown key(s) {', '.join(extra)}; "
                    f"allowed: name, {', '.join(COEFFICIENTS)}"
                )
            label = str(seg.get("name", k))
            rows.append((label, {c: seg[c] for c in COEFFICIENTS if c in seg}, f"segment {k}"))
    else:
        raise ValueError(
            f"schedule {str(p)!r} must be a .csv (header segment,cl[,cm]) or a .toml file"
        )
    if not rows:
        raise ValueError(f"schedule {str(p)!r} holds no segment")
    out: list[dict[str, Any]] = []
    seen: set[str] = set()
    for label, values, where in rows:
        if not label:
            raise ValueError(f"schedule {str(p)!r} {where}: the segment label is empty")
        if label in seen:
            raise ValueError(f"schedule {str(p)!r} {where}: segment {label!r} repeats")
        seen.add(label)
        req: dict[str, float] = {}
        for name, raw in values.items():
            try:
                if isinstance(raw, bool):
                    raise ValueError
                value = float(raw.strip() if isinstance(raw, str) else raw)
            except (TypeError, ValueError):
                raise ValueError(
                    f"schedule {str(p)!r} {where}: {name} must be a number, got {raw!r}"
                ) from None
            if not math.isfinite(value):
                raise ValueError(f"schedule {str(p)!r} {where}: {name} must be finite, got {raw!r}")
            req[name] = value
        if names is not None and set(req) != set(names):
            raise ValueError(
                f"schedule {str(p)!r} {where}: the run learned requirements on "
                f"{', '.join(names)}, the segment gives {', '.join(req) or 'none'}"
            )
        out.append({"segment": label, "requirement": req})
    return out


#: Columns of the path CSV written by ``morphq fly --csv`` (state axes after ``kind``).
PATH_COLUMNS_HEAD: tuple[str, ...] = ("segment", "move", "level", "kind")
PATH_COLUMNS_TAIL: tuple[str, ...] = ("cl", "cm", "target_cl", "target_cm", "reached")


def flight_rows(flight: Flight, labels: Sequence[str] | None = None) -> list[list[Any]]:
    """Rows of the path CSV (header first): one per shape of the whole flight."""
    header = [*PATH_COLUMNS_HEAD, *flight.state_names, *PATH_COLUMNS_TAIL]
    rows: list[list[Any]] = [header]
    counts: dict[int, int] = {}
    for i in range(flight.states.shape[0]):
        k = int(flight.segment[i])
        move = counts.get(k, 0 if k == 0 else 1)
        counts[k] = move + 1
        label = labels[k] if labels is not None else str(k + 1)
        rows.append(
            [
                label,
                move,
                int(flight.level[i]),
                flight.kinds[i],
                *(f"{v:.10g}" for v in flight.states[i]),
                f"{flight.cl[i]:.10g}",
                f"{flight.cm[i]:.10g}",
                "" if math.isnan(flight.target_cl[i]) else f"{flight.target_cl[i]:.10g}",
                "" if math.isnan(flight.target_cm[i]) else f"{flight.target_cm[i]:.10g}",
                int(flight.segments[k].reached),
            ]
        )
    return rows
