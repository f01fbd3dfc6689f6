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

The code: the controller API here; the goal policies read from a run in
:mod:`morphq.experiment.control_goals`; the walk, the final search and the plan in
:mod:`morphq.experiment.control_search`; flights and schedules in :mod:`morphq.experiment.flights`
(every name is importable from this module too).

References
----------
Lampton, Valasek & Kumar, J. Control Theory Appl. 9(3):431-439, 2011.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import parse_finite
from morphq.aero.config import PARAMETERS
from morphq.airfoil.config import ExperimentConfig
from morphq.airfoil.requirements import requirement_distance
from morphq.experiment.control_goals import (
    GoalPolicy,
    _goal_policy,
    _LazyGoals,
    hierarchical_controller,
)
from morphq.experiment.control_goals import _check_level as _check_level
from morphq.experiment.control_goals import _Level as _Level
from morphq.experiment.control_goals import greedy_actions as greedy_actions
from morphq.experiment.control_search import CANDIDATES as CANDIDATES
from morphq.experiment.control_search import MorphPath, control, walk_steps
from morphq.experiment.flights import PATH_COLUMNS_HEAD as PATH_COLUMNS_HEAD
from morphq.experiment.flights import PATH_COLUMNS_TAIL as PATH_COLUMNS_TAIL
from morphq.experiment.flights import Flight, fly
from morphq.experiment.flights import flight_rows as flight_rows
from morphq.experiment.flights import read_schedule as read_schedule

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
        value = parse_finite(option, key, raw)
        out[name] = value
    missing = [a for a in state if a not in out]
    if missing:
        raise ValueError(f"{option} must give every state axis; missing: {', '.join(missing)}")
    return {a: out[a] for a in state}


def _goal_loader(goal_dir: Path, req: dict[str, float]) -> Any:
    """A function reading one goal of a goal set (its levels and node coefficients)."""

    def load() -> GoalPolicy:
        from morphq.experiment.goalset import node_coefficients
        from morphq.experiment.rundir import load_run

        data = load_run(goal_dir)
        try:
            coeffs = node_coefficients(goal_dir, len(data.levels))
        except (OSError, KeyError, ValueError) as exc:
            raise ValueError(f"{str(goal_dir)!r}: unreadable coefficients.npz ({exc})") from None
        return _goal_policy(data, coeffs, req, where=str(goal_dir))

    return load


class KnownCoefficients:
    """An aerodynamic model that first looks up the coefficients already known at a shape.

    Wraps the run's model (``coefficients(params) -> (.cl, .cm)``, ``evaluations``): the cl
    and cm stored in a goal set's ``coefficients.npz`` at the nodes of its goals are served
    without an evaluation, so a goal learned on demand evaluates only the shapes no learned
    goal has. ``evaluations`` counts the shapes the wrapped model evaluated through it.
    """

    def __init__(self, model: Any) -> None:
        self.model = model
        self._known: dict[tuple[float, ...], tuple[float, float]] = {}
        self.evaluations = 0

    @staticmethod
    def _key(row: Sequence[float]) -> tuple[float, ...]:
        return tuple(round(float(v), 9) + 0.0 for v in row)

    def remember(self, params: ArrayLike, cl: ArrayLike, cm: ArrayLike) -> None:
        """Record the coefficients at shapes ``params`` (n, 4)."""
        rows = np.atleast_2d(np.asarray(params, dtype=np.float64))
        for row, a, b in zip(rows.tolist(), np.ravel(cl), np.ravel(cm), strict=True):
            self._known.setdefault(self._key(row), (float(a), float(b)))

    @property
    def known(self) -> int:
        """Number of shapes whose coefficients are known."""
        return len(self._known)

    def coefficients(self, params: ArrayLike) -> Any:
        """cl and cm at shapes ``params`` (n, 4): known ones looked up, the rest evaluated."""
        from types import SimpleNamespace

        rows = np.atleast_2d(np.asarray(params, dtype=np.float64))
        keys = [self._key(r) for r in rows.tolist()]
        missing = [i for i, k in enumerate(keys) if k not in self._known]
        if missing:
            before = int(self.model.evaluations)
            c = self.model.coefficients(rows[missing])
            self.evaluations += int(self.model.evaluations) - before
            self.remember(rows[missing], c.cl, c.cm)
        cl = np.array([self._known[k][0] for k in keys], dtype=np.float64)
        cm = np.array([self._known[k][1] for k in keys], dtype=np.float64)
        return SimpleNamespace(cl=cl, cm=cm)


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
        self._known: KnownCoefficients | None = None
        self.goal_set = isinstance(goals, _LazyGoals)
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
        from morphq.experiment.goalset import GOAL_SET_KIND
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
                loaders.append(_goal_loader(run / name, req))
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
                levels.append(dataclasses.replace(lev, cl=c[0], cm=c[1]))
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
        """The default tolerance on each required coefficient: the run's final goal range.

        That is gr_M of the configuration's last level (``summary.json``'s
        ``final_goal_range``), whatever level each learned goal stopped at.
        """
        return float(self.config.goal_ranges()[-1])

    def tolerances(self, tolerance: float | Mapping[str, float] | None = None) -> dict[str, float]:
        """The tolerance on each required coefficient, e.g. ``{"cl": 0.005, "cm": 0.01}``.

        Parameters
        ----------
        tolerance : float or mapping, optional
            One tolerance for every coefficient, or some coefficients' own (the others keep
            the default, :attr:`tolerance`).

        Raises
        ------
        ValueError
            For a coefficient the run did not learn, or a tolerance that is not a finite
            number > 0.
        """
        out = {k: self.tolerance for k in self.names}
        if tolerance is None:
            return out
        given = (
            dict(tolerance)
            if isinstance(tolerance, Mapping)
            else dict.fromkeys(self.names, tolerance)
        )
        for k, v in given.items():
            if k not in out:
                raise ValueError(
                    f"tolerance on {k!r}: this run learned requirements on "
                    f"{', '.join(self.names)} only"
                )
            value = float(v)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"tolerance on {k} must be a finite number > 0, got {v!r}")
            out[k] = value
        return out

    def errors(
        self, cl: ArrayLike, cm: ArrayLike, requirement: Mapping[str, float]
    ) -> dict[str, NDArray[np.float64]]:
        """Coefficient minus required value, for each required coefficient."""
        c = {"cl": np.asarray(cl, dtype=np.float64), "cm": np.asarray(cm, dtype=np.float64)}
        return {k: c[k] - float(requirement[k]) for k in self.names}

    def meets(
        self,
        cl: ArrayLike,
        cm: ArrayLike,
        requirement: Mapping[str, float],
        tolerances: Mapping[str, float],
    ) -> NDArray[np.bool_]:
        """Whether each shape meets every required coefficient within its own tolerance."""
        ok = np.ones(np.shape(cl), dtype=bool)
        for k, e in self.errors(cl, cm, requirement).items():
            ok &= np.abs(e) <= tolerances[k]
        return ok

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

    #: The (level 0-based, node, kind) steps from a level-1 node (:func:`walk_steps`).
    walk = walk_steps

    # ---------------------------------------------------------------- learning on demand

    def spacing(self) -> dict[str, float]:
        """The smallest spacing between learned values of each required coefficient."""
        out = {}
        for i, k in enumerate(self.names):
            values = np.unique(self._targets[:, i])
            out[k] = float(np.min(np.diff(values))) if values.size > 1 else math.inf
        return out

    def learned(self, requirement: Mapping[str, float]) -> bool:
        """Whether ``requirement`` is one of the learned goals (to 1e-9)."""
        want = np.array([float(requirement[k]) for k in self.names])
        return bool(np.any(np.all(np.abs(self._targets - want) <= 1e-9, axis=1)))

    def learn_goal(self, requirement: Mapping[str, float]) -> dict[str, Any]:
        """Learn ``requirement`` into this goal set's run directory and follow it from now on.

        The level-1 nodes and every node of the nearest learned goals are known already
        (:class:`KnownCoefficients`), so the goal evaluates only the shapes none of them has
        (:func:`morphq.experiment.goalset.add_goal`, which records it in the directory).

        Returns
        -------
        dict
            The new goal's summary entry (``aero_evaluations``, ``wall_time_s``, ...).

        Raises
        ------
        ValueError
            For a run that is not a goal set, a directory in use or not writable, or a
            requirement the box cannot meet.
        """
        from morphq.airfoil.problem import full_parameters
        from morphq.experiment.goalset import add_goal

        if not self.goal_set or self.path is None:
            raise ValueError("only a goal set (morphq learn --goals) can learn a goal on demand")
        if self._known is None:
            self._known = KnownCoefficients(self._model())
        for i in self.candidate_goals(requirement, 2 * CANDIDATES):
            for lev in self.goals[i].levels:
                params = full_parameters(lev.nodes, self.config.problem)
                self._known.remember(params, lev.cl, lev.cm)
        entry = add_goal(self.path, dict(requirement), aero=self._known)
        req = {k: float(entry["requirement"][k]) for k in self.names}
        assert isinstance(self.goals, _LazyGoals)
        self.goals.append(_goal_loader(self.path / str(entry["dir"]), req))
        self._targets = np.vstack([self._targets, [[req[k] for k in self.names]]])
        return entry
