"""The controller of a learned goal set, and the morph: the goal choice, the walk, the search.

:class:`Controller` holds the learned goals and chooses among them; :func:`reach` morphs from
a start shape to a commanded requirement (a :class:`Command`), which need not be a learned one
(docs/control.md; :func:`morphq.learn.control.flight.control` checks a command and adds a
preference):

1. **Nearest learned goal.** Follow the controller of the learned requirement nearest to the
   commanded one (:meth:`Controller.candidate_goals`, ties to the first learned):
   :func:`walk_steps` goes to the nearest level-1 node and follows each level's greedy policy
   (eq. 6) to a pseudogoal, hands over to the nearest node of the next level, and so on
   (the hierarchical controller of METHOD.md section 7,
   :class:`morphq.learn.controller.HierarchicalController`, whose trajectory it reproduces
   node for node without the search). If the path it plans does not meet the requirement,
   the next nearest are tried, up to :data:`CANDIDATES` in all (:func:`control_from`): the
   path is planned on the learned tables before the airfoil moves, so a try costs no move.
2. **Final search on the finest level.** From where the policy ends, a breadth-first search
   (:func:`shortest_route`) over that level's neighbour graph to the nearest node, in moves,
   that meets the *commanded* requirement: every required coefficient within its own
   tolerance (:meth:`Controller.meets`). The same search rescues a learned goal's policy where
   it fails (a greedy move into a boundary, or a return to a node already visited).
   With the search on, the path also stops at its first shape that meets the commanded
   requirement: the learned goal it follows may be another value, whose walk would pass
   through the band and out of it again (``search=False`` is the learned policies' walk
   alone).
3. **Learning on demand** (:func:`reach`): where no learned goal's controller reaches the
   requirement, it is learned (:meth:`Controller.learn_goal`, supplied by the problem) or
   refused (:class:`NotCoveredError`).

A path records which moves came from the policy, from a hand-over, or from the search.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq.learn.control.goals import GoalPolicy, LazyGoals

__all__ = [
    "CANDIDATES",
    "PREFERENCES",
    "Command",
    "Controller",
    "MorphPath",
    "NotCoveredError",
    "breadth_first",
    "control_from",
    "on_demand_report",
    "plan",
    "reach",
    "route_to",
    "shortest_route",
    "walk_steps",
]

#: Learned goals tried, nearest first, before a commanded requirement is given up (module
#: docstring); the path is planned on the learned tables, so a try costs no move.
CANDIDATES = 3


#: The coefficients of an airfoil's run, in the order of a path's ``cl`` and ``cm`` slots.
AIRFOIL_COEFFICIENTS: tuple[str, ...] = ("cl", "cm")


def _coefficient_slots(names: Sequence[str]) -> tuple[tuple[str, str], ...]:
    """The (name shown, slot) of each coefficient a path or flight reports.

    An airfoil's run reports cl and cm (slots ``cl`` and ``cm``) whatever it requires; a custom
    objective's run (``morphq learn --objective``) reports only its own coefficient(s), under
    their names, from the ``cl`` (then ``cm``) slot, where they ride.

    Examples
    --------
    >>> _coefficient_slots(["cl"])
    (('cl', 'cl'), ('cm', 'cm'))
    >>> _coefficient_slots(["c"])
    (('c', 'cl'),)
    """
    if all(k in AIRFOIL_COEFFICIENTS for k in names):
        return tuple((k, k) for k in AIRFOIL_COEFFICIENTS)
    return tuple(zip(names, AIRFOIL_COEFFICIENTS, strict=False))


def on_demand_report(entry: Mapping[str, Any]) -> dict[str, Any]:
    """What a path reports of a goal learned on demand: its summary entry's ``dir``,
    ``aero_evaluations``, ``distinct_nodes``, ``wall_time_s`` and ``refined``."""
    return {
        k: entry.get(k)
        for k in ("dir", "aero_evaluations", "distinct_nodes", "wall_time_s", "refined")
    }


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
        Whether the final shape meets every required coefficient within its tolerance.
    tolerances : dict
        The tolerance on each required coefficient (default: the run's final goal range).
    errors : dict
        The final shape's coefficient minus the required value, per required coefficient.
    learned : dict
        The learned requirement whose controller was followed.
    distance : float
        Distance of the final shape's coefficients to the requirement (eq. 10 generalised;
        it ranks the candidate paths, ``reached`` is decided by ``errors``).
    learned_on_demand : dict or None
        The summary entry of the goal learned into the run for this requirement (no learned
        goal's controller reached it; ``aero_evaluations``, ``wall_time_s``, ``dir``), or None.
    preference : dict or None
        With a preference (:func:`morphq.learn.control.prefer.prefer_path`): what was
        preferred, the cost of the preferred shape and where the plain controller stopped.
    """

    requirement: dict[str, float]
    state_names: tuple[str, ...]
    states: NDArray[np.float64]
    levels: NDArray[np.int64]
    kinds: tuple[str, ...]
    cl: NDArray[np.float64]
    cm: NDArray[np.float64]
    reached: bool
    tolerances: dict[str, float]
    errors: dict[str, float]
    learned: dict[str, float]
    distance: float
    learned_on_demand: dict[str, Any] | None = None
    preference: dict[str, Any] | None = None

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
        """The JSON form printed by ``morphq control --json`` (docs/control.md).

        Each shape of the path gives its coefficients by name: ``cl`` and ``cm`` for an
        airfoil's run, a custom objective's own coefficient(s) only for its run.
        """
        slots = {"cl": self.cl, "cm": self.cm}
        return {
            "goal": dict(self.requirement),
            "reached": bool(self.reached),
            "tolerance": dict(self.tolerances),
            "error": dict(self.errors),
            "learned": dict(self.learned),
            "learned_on_demand": None
            if self.learned_on_demand is None
            else on_demand_report(self.learned_on_demand),
            "preference": None if self.preference is None else dict(self.preference),
            "moves": self.moves,
            "path": [
                {
                    "state": {n: float(v) for n, v in zip(self.state_names, row, strict=True)},
                    **{name: float(slots[slot][i]) for name, slot in self.coefficient_slots},
                    "level": int(self.levels[i]),
                }
                for i, row in enumerate(self.states)
            ],
        }

    @property
    def coefficient_slots(self) -> tuple[tuple[str, str], ...]:
        """The (name shown, slot) of each coefficient the path reports: ``(("cl", "cl"),
        ("cm", "cm"))`` for an airfoil's run, ``(("c", "cl"),)`` for a custom objective's
        coefficient ``c`` (it rides in the ``cl`` slot)."""
        return _coefficient_slots(list(self.requirement))


@dataclass(frozen=True, eq=False)
class Command:
    """A checked command: the start shape, its coefficients, the requirement and the tolerance
    on each required coefficient (what :func:`reach`, :func:`control_from` and :func:`plan`
    take; :func:`morphq.learn.control.flight.control` and ``fly`` build it).

    Attributes
    ----------
    start : ndarray, shape (N,)
        The start shape, in D.
    cl, cm : float
        Its coefficients.
    requirement, tolerances : dict
        The required value and the tolerance of each required coefficient.
    """

    start: NDArray[np.float64]
    cl: float
    cm: float
    requirement: dict[str, float]
    tolerances: dict[str, float]


#: The preferences a requirement may name (:mod:`morphq.learn.control.prefer`).
PREFERENCES: tuple[str, ...] = ("min-cd", "min-abs-cm", "min-travel")


def walk_steps(
    ctl: Controller,
    goal: GoalPolicy,
    start_node: int,
    requirement: Mapping[str, float],
    *,
    search: bool = True,
    tolerances: Mapping[str, float] | None = None,
) -> list[tuple[int, int, str]]:
    """The (level 0-based, node, kind) steps of ``ctl`` following ``goal`` from a level-1 node.

    With ``search=False`` it is exactly :meth:`HierarchicalController.trajectory`. The final
    search goes to the nearest node meeting every coefficient of ``requirement`` within its
    tolerance (``tolerances``, default :meth:`Controller.tolerances`).
    """
    tol = ctl.tolerances() if tolerances is None else dict(tolerances)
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
            route = shortest_route(lev.neighbors, s, lev.goal)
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
        ok = ctl.meets(lev.cl, lev.cm, requirement, tol)
        if not ok[s] and j < last:
            # stopped early (a coarser node within the learned goal's final range): the
            # search runs on the finest level, from its node nearest to this shape
            point = lev.nodes[s][None, :]
            j, lev = last, goal.levels[last]
            s = int(goal.nearest(last, point)[0])
            steps.append((j, s, "handover"))
            ok = ctl.meets(lev.cl, lev.cm, requirement, tol)
        if not ok[s]:
            route = shortest_route(lev.neighbors, s, ok)
            for node in route or []:
                steps.append((j, node, "search"))
    return steps


def breadth_first(neighbors: NDArray[np.int64], start: int) -> Iterator[tuple[int, int]]:
    """Every node connected to ``start``, with its parent, in breadth-first order.

    Over the directional moves of the neighbour table (-1: a boundary), actions tried in index
    order, so that each node's parent lies on the shortest route (in moves) whose moves have the
    lowest action indices, first move first. ``start`` itself is not yielded.
    """
    seen = {start}
    queue = deque([start])
    nb = neighbors.tolist()
    while queue:
        s = queue.popleft()
        for t in nb[s]:
            if t >= 0 and t not in seen:
                seen.add(t)
                yield t, s
                queue.append(t)


def route_to(parent: Mapping[int, int], node: int) -> list[int]:
    """The route from the root of ``parent`` (the node whose parent is -1) to ``node``, the
    root excluded."""
    route = []
    while parent[node] != -1:
        route.append(node)
        node = parent[node]
    return route[::-1]


def shortest_route(
    neighbors: NDArray[np.int64], start: int, target: NDArray[np.bool_]
) -> list[int] | None:
    """Shortest route (in moves) from ``start`` to a node where ``target`` holds.

    Breadth-first over the directional moves (:func:`breadth_first`), so that among equally
    short routes the one whose moves have the lowest action indices, first move first, is
    returned. The route excludes ``start``; [] if ``start`` itself is a target; None if no
    target node is connected.
    """
    if target[start]:
        return []
    parent = {start: -1}
    for t, s in breadth_first(neighbors, start):
        parent[t] = s
        if target[t]:
            return route_to(parent, t)
    return None


class NotCoveredError(ValueError):
    """No learned goal's controller reaches a requirement, and learning it was not allowed."""


def reach(ctl: Controller, command: Command, *, search: bool, learn: bool | None) -> MorphPath:
    """:func:`control_from`, and where no learned goal reaches the command's requirement,
    learn it (``learn`` True), refuse (False) or return the nearest path (None); see
    :func:`morphq.learn.control.flight.control`."""
    req, tol = command.requirement, command.tolerances
    path = control_from(ctl, command, search=search)
    if path.reached or learn is None or ctl.learned(req):
        return path
    if not learn or not ctl.goal_set:
        if not ctl.goal_set:
            return path
        what = ", ".join(f"{k} = {v:g}" for k, v in req.items())
        tols = ", ".join(f"+-{tol[k]:g}" for k in req)
        spacing = ", ".join(f"{k} {v:g}" for k, v in ctl.spacing().items())
        cover = ", ".join(f"{k} {2 * tol[k]:g}" for k in req)
        refined = ctl.refinement(tol)
        region = (
            ", at a goal region within each tolerance ("
            + ", ".join(f"{k} {v:g}" for k, v in refined.items())
            + ", as far as the level-1 nodes allow)"
            if refined
            else ""
        )
        raise NotCoveredError(
            f"no learned goal's controller reaches {what} within {tols} from this start "
            f"(the set is spaced {spacing}; goals spaced {cover} or closer, twice the "
            f"tolerance, put every value within the tolerance of one); drop --no-learn to "
            f"learn it into the run{region}"
        )
    entry = ctl.learn_goal(req, tol)
    path = control_from(ctl, command, search=search)
    return dataclasses.replace(path, learned_on_demand=entry)


def control_from(ctl: Controller, command: Command, *, search: bool) -> MorphPath:
    """The nearest learned goals' plans for ``command`` (a flight's segment starts where the
    previous one ended, its coefficients known): the first that meets the requirement within
    the tolerances, else the one that ends nearest."""
    best: MorphPath | None = None
    for gi in ctl.candidate_goals(command.requirement, CANDIDATES if search else 1):
        path = plan(ctl, ctl.goals[gi], command, search=search)
        if path.reached:
            return path
        if best is None or path.distance < best.distance:
            best = path
    assert best is not None
    return best


def plan(ctl: Controller, goal: GoalPolicy, command: Command, *, search: bool) -> MorphPath:
    """The path one learned goal's controller takes from the command's start (planned on
    its tables)."""
    x, cl0, cm0 = command.start, command.cl, command.cm
    req, tol = command.requirement, command.tolerances
    states = [x]
    levels = [1]
    kinds = ["start"]
    cls = [cl0]
    cms = [cm0]
    if not ctl.meets(np.array([cl0]), np.array([cm0]), req, tol)[0]:
        s0 = int(goal.nearest(0, x[None, :])[0])
        for j, node, kind in walk_steps(ctl, goal, s0, req, search=search, tolerances=tol):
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
            if search and ctl.meets(lev.cl[node : node + 1], lev.cm[node : node + 1], req, tol)[0]:
                # the commanded requirement is met: the shape stops here, even where the
                # learned goal it follows (another value) would walk on
                break
    end_cl, end_cm = np.array([cls[-1]]), np.array([cms[-1]])
    d = float(ctl.distance(end_cl, end_cm, req)[0])
    errors = {k: float(v[0]) for k, v in ctl.errors(end_cl, end_cm, req).items()}
    return MorphPath(
        requirement=dict(req),
        state_names=ctl.state_names,
        states=np.array(states, dtype=np.float64),
        levels=np.array(levels, dtype=np.int64),
        kinds=tuple(kinds),
        cl=np.array(cls),
        cm=np.array(cms),
        reached=bool(ctl.meets(end_cl, end_cm, req, tol)[0]),
        tolerances=dict(tol),
        errors=errors,
        learned=dict(goal.requirement),
        distance=d,
    )


class Controller:
    """The controller of a set of learned goals: which goal to follow, and the checks.

    It holds one :class:`~morphq.learn.control.goals.GoalPolicy` per learned requirement and
    knows the state axes, the domain D, the required coefficients and their default tolerance;
    :func:`morphq.learn.control.flight.control` and :func:`~morphq.learn.control.flight.fly`
    run it. Evaluating a shape
    (:meth:`coefficients`) and learning a goal on demand (:meth:`learn_goal`) belong to the
    problem: ``morphq.experiment.control.MorphController`` supplies both for a run directory.

    Parameters
    ----------
    state_names : sequence of str
        The state axes.
    lower, upper : array_like, shape (N,)
        The domain D.
    goals : sequence of GoalPolicy
        The learned goals (a :class:`~morphq.learn.control.goals.LazyGoals` reads them on first
        use; ``requirements`` then gives what was learned without reading them).
    first : str
        The first required coefficient (the learner's goal coefficient).
    weight : float
        Scale of the second coefficient into the first's units (eq. 10 generalised).
    tolerance : float
        The default tolerance on each required coefficient.
    requirements : sequence of mapping, optional
        The learned requirements, in the order of ``goals``.
    """

    def __init__(
        self,
        state_names: Sequence[str],
        lower: ArrayLike,
        upper: ArrayLike,
        goals: Sequence[GoalPolicy],
        *,
        first: str,
        weight: float,
        tolerance: float,
        requirements: Sequence[Mapping[str, float]] | None = None,
    ) -> None:
        if len(goals) == 0:
            raise ValueError("a controller needs at least one learned goal")
        self.goals: Sequence[GoalPolicy] = goals if isinstance(goals, LazyGoals) else tuple(goals)
        self.goal_set = isinstance(goals, LazyGoals)
        self.state_names: tuple[str, ...] = tuple(state_names)
        self.lower = np.asarray(lower, dtype=np.float64)
        self.upper = np.asarray(upper, dtype=np.float64)
        self.first = first
        self.weight = float(weight)
        self.tolerance = float(tolerance)
        reqs = [dict(r) for r in (requirements or [g.requirement for g in self.goals])]
        self.names: tuple[str, ...] = tuple(reqs[0])
        self.targets = np.array([[r[k] for k in self.names] for r in reqs], dtype=np.float64)

    def coefficients(self, states: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """cl and cm at shapes (m, N); the problem supplies them (this class has no model)."""
        raise NotImplementedError("this controller has no model to evaluate a shape")

    def learn_goal(
        self, requirement: Mapping[str, float], tolerances: Mapping[str, float] | None = None
    ) -> dict[str, Any]:
        """Learn ``requirement`` (to be met within ``tolerances``, default
        :meth:`tolerances`) and follow it from now on; the problem supplies it.

        Raises
        ------
        ValueError
            Always here: a controller without a problem cannot learn.
        """
        raise ValueError("only a goal set (morphq learn --goals) can learn a goal on demand")

    def refinement(self, tolerances: Mapping[str, float]) -> dict[str, Any] | None:
        """What a goal learned on demand at ``tolerances`` would change of the learned goals'
        configuration to honour them (None: nothing); the problem supplies it."""
        return None

    def refined_goal(
        self, requirement: Mapping[str, float], tolerances: Mapping[str, float]
    ) -> tuple[int, dict[str, Any] | None]:
        """A goal learned with more nodes along the band of ``requirement`` (for a preference
        to choose among): its index, and its summary entry if it was learned now (None: one
        learned before was reused); the problem supplies it.

        Raises
        ------
        ValueError
            Always here: a controller without a problem cannot learn.
        """
        raise ValueError("only a goal set (morphq learn --goals) can refine a preference's band")

    def preference_cost(self, prefer: str, reynolds: float | None = None) -> tuple[Any, str]:
        """The cost function of a preference and what computes it (``(cost, model)``).

        ``"min-abs-cm"`` is |cm| from the tables, ``"min-travel"`` the path's length; the
        drag of ``"min-cd"`` needs a model, which the problem supplies.

        Raises
        ------
        ValueError
            For an unknown preference, or ``"min-cd"`` here (no model).
        """
        if prefer == "min-abs-cm":
            return (lambda states, cl, cm: np.abs(cm)), "cm of the learned tables"
        if prefer == "min-travel":
            return (lambda states, cl, cm: np.zeros(len(cl))), "path length in normalised D"
        if prefer == "min-cd":
            raise ValueError("prefer = min-cd needs a drag model; this controller has none")
        raise ValueError(f"unknown preference {prefer!r}; allowed: {', '.join(PREFERENCES)}")

    def add_goal(self, loader: Any, requirement: Mapping[str, float]) -> None:
        """Follow one more learned goal (``loader()`` reads it on first use)."""
        if not isinstance(self.goals, LazyGoals):
            self.goals = LazyGoals([lambda g=g: g for g in self.goals])
        self.goals.append(loader)
        self.targets = np.vstack([self.targets, [[float(requirement[k]) for k in self.names]]])

    @property
    def learned_range(self) -> dict[str, tuple[float, float]]:
        """Lowest and highest learned value of each required coefficient."""
        return {
            k: (float(self.targets[:, i].min()), float(self.targets[:, i].max()))
            for i, k in enumerate(self.names)
        }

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
        # a custom objective's one coefficient (its own name, e.g. "c") rides in the cl slot
        return {k: c.get(k, c["cl"]) - float(requirement[k]) for k in self.names}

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
        t = self.targets
        d = np.abs(t[:, 0] - float(requirement[self.names[0]]))
        if len(self.names) > 1:
            e = self.weight * (t[:, 1] - float(requirement[self.names[1]]))
            d = np.sqrt(d * d + e * e)
        return [int(i) for i in np.argsort(d, kind="stable")[:k]]

    def distance(
        self, cl: ArrayLike, cm: ArrayLike, requirement: Mapping[str, float]
    ) -> NDArray[np.float64]:
        """Distance of coefficients to a requirement (eq. 10 generalised): ``|c1 - g1|``, or
        ``sqrt((c1 - g1)**2 + (w (c2 - g2))**2)`` for two, in the first coefficient's units."""
        errors = self.errors(cl, cm, requirement)
        total = np.zeros(np.shape(errors[self.names[0]]), dtype=np.float64)
        for k, e in errors.items():
            w = 1.0 if k == self.first else self.weight
            total += (w * e) ** 2
        out: NDArray[np.float64] = np.sqrt(total)
        return out

    def spacing(self) -> dict[str, float]:
        """The smallest spacing between learned values of each required coefficient."""
        out = {}
        for i, k in enumerate(self.names):
            values = np.unique(self.targets[:, i])
            out[k] = float(np.min(np.diff(values))) if values.size > 1 else math.inf
        return out

    def learned(self, requirement: Mapping[str, float]) -> bool:
        """Whether ``requirement`` is one of the learned goals (to 1e-9)."""
        want = np.array([float(requirement[k]) for k in self.names])
        return bool(np.any(np.all(np.abs(self.targets - want) <= 1e-9, axis=1)))
