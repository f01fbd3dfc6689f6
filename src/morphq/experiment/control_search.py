"""The morph itself: a learned goal's walk, the final search on the finest level, the plan.

:func:`control` morphs from a start shape to a commanded requirement (the design is the
module docstring of :mod:`morphq.experiment.control`): :func:`walk_steps` follows a learned
goal's greedy policies level by level and, where they fail or end outside the commanded
requirement, the breadth-first search :func:`shortest_route` over the level's neighbour graph finds the
nearest node that meets it; :func:`control_from` tries up to :data:`CANDIDATES` learned goals,
each planned on the learned tables before the airfoil moves.
"""

from __future__ import annotations

import dataclasses
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq.experiment.control_goals import GoalPolicy

if TYPE_CHECKING:
    from morphq.experiment.control import MorphController

__all__ = [
    "CANDIDATES",
    "MorphPath",
    "NotCoveredError",
    "control",
    "control_from",
    "plan",
    "reach",
    "shortest_route",
    "walk_steps",
]

#: Learned goals tried, nearest first, before a commanded requirement is given up (module
#: docstring); the path is planned on the learned tables, so a try costs no move.
CANDIDATES = 3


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
            "tolerance": dict(self.tolerances),
            "error": dict(self.errors),
            "learned": dict(self.learned),
            "learned_on_demand": None
            if self.learned_on_demand is None
            else {
                k: self.learned_on_demand.get(k)
                for k in ("dir", "aero_evaluations", "distinct_nodes", "wall_time_s")
            },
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


def walk_steps(
    ctl: MorphController,
    goal: GoalPolicy,
    start_node: int,
    requirement: Mapping[str, float],
    *,
    search: bool = True,
    tolerances: Mapping[str, float] | None = None,
) -> list[tuple[int, int, str]]:
    """The (level 0-based, node, kind) steps from a level-1 node (:meth:`MorphController.walk`).

    With ``search=False`` it is exactly :meth:`HierarchicalController.trajectory`. The final
    search goes to the nearest node meeting every coefficient of ``requirement`` within its
    tolerance (``tolerances``, default :meth:`MorphController.tolerances`).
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


def shortest_route(
    neighbors: NDArray[np.int64], start: int, target: NDArray[np.bool_]
) -> list[int] | None:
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
    tolerance: float | Mapping[str, float] | None = None,
    learn: bool | None = None,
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
    tolerance : float or mapping, optional
        The tolerance on each required coefficient (``{"cl": 0.005, "cm": 0.01}``); default
        the run's final goal range on each (:meth:`MorphController.tolerances`).
    learn : bool, optional
        What to do where no learned goal's controller reaches the requirement (and it is not
        a learned goal itself): True learns it into the goal set's run directory and follows
        it (:meth:`MorphController.learn_goal`); False refuses (:class:`NotCoveredError`,
        naming the spacing that would cover it); None (default) returns the path that ends
        nearest, not reached.

    Returns
    -------
    MorphPath

    Raises
    ------
    ValueError
        For a start outside D, an unknown goal coefficient, a goal outside the learned
        range, or a bad tolerance; :class:`NotCoveredError` (with ``learn=False``).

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
    tol = controller.tolerances(tolerance)
    x = controller.check_start(start)
    cl0, cm0 = controller.coefficients(x[None, :])
    return reach(controller, x, float(cl0[0]), float(cm0[0]), req, tol, search=search, learn=learn)


class NotCoveredError(ValueError):
    """No learned goal's controller reaches a requirement, and learning it was not allowed."""


def reach(
    ctl: MorphController,
    x: NDArray[np.float64],
    cl0: float,
    cm0: float,
    req: dict[str, float],
    tol: dict[str, float],
    *,
    search: bool,
    learn: bool | None,
) -> MorphPath:
    """:func:`control_from`, and where no learned goal reaches ``req``, learn it (``learn``
    True), refuse (False) or return the nearest path (None); see :func:`control`."""
    path = control_from(ctl, x, cl0, cm0, req, tol, search=search)
    if path.reached or learn is None or ctl.learned(req):
        return path
    if not learn or not ctl.goal_set:
        if not ctl.goal_set:
            return path
        what = ", ".join(f"{k} = {v:g}" for k, v in req.items())
        tols = ", ".join(f"+-{tol[k]:g}" for k in req)
        spacing = ", ".join(f"{k} {v:g}" for k, v in ctl.spacing().items())
        cover = ", ".join(f"{k} {2 * tol[k]:g}" for k in req)
        raise NotCoveredError(
            f"no learned goal's controller reaches {what} within {tols} from this start "
            f"(the set is spaced {spacing}; goals spaced {cover} or closer, twice the "
            f"tolerance, put every value within the tolerance of one); drop --no-learn to "
            f"learn it into the run"
        )
    entry = ctl.learn_goal(req)
    path = control_from(ctl, x, cl0, cm0, req, tol, search=search)
    return dataclasses.replace(path, learned_on_demand=entry)


def control_from(
    ctl: MorphController,
    x: NDArray[np.float64],
    cl0: float,
    cm0: float,
    req: dict[str, float],
    tol: dict[str, float],
    *,
    search: bool,
) -> MorphPath:
    """:func:`control` from a checked start ``x`` whose coefficients are known (a flight's
    segment): the nearest learned goals' plans, the first that meets ``req`` within ``tol``,
    else the one that ends nearest."""
    best: MorphPath | None = None
    for gi in ctl.candidate_goals(req, CANDIDATES if search else 1):
        path = plan(ctl, ctl.goals[gi], x, cl0, cm0, req, tol, search=search)
        if path.reached:
            return path
        if best is None or path.distance < best.distance:
            best = path
    assert best is not None
    return best


def plan(
    ctl: MorphController,
    goal: GoalPolicy,
    x: NDArray[np.float64],
    cl0: float,
    cm0: float,
    req: dict[str, float],
    tol: dict[str, float],
    *,
    search: bool,
) -> MorphPath:
    """The path one learned goal's controller takes from ``x`` (planned on its tables)."""
    states = [x]
    levels = [1]
    kinds = ["start"]
    cls = [cl0]
    cms = [cm0]
    if not ctl.meets(np.array([cl0]), np.array([cm0]), req, tol)[0]:
        s0 = int(goal.nearest(0, x[None, :])[0])
        for j, node, kind in ctl.walk(goal, s0, req, search=search, tolerances=tol):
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
