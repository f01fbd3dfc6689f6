"""A preference among the shapes that meet a requirement: least drag, least |cm|, least travel.

Many shapes give cl = 0.45. :func:`prefer_path` takes the plain controller's path to a
requirement (:func:`morphq.learn.control.flight.control`) and, once it has reached the band,
moves on to the best shape within tolerance that the learned graph reaches: on the finest
level of the goal it followed, among the nodes connected to where it stopped that meet every
required coefficient within its tolerance, the one of least cost, by the shortest route
(moves of kind ``"prefer"``). With ``route="any"`` (the default) the way may leave the band
and come back: shapes on it need not meet the requirement, only the preferred one
(``preference["off_band"]`` counts those that do not). With ``route="band"`` every shape on
the way meets the requirement too, so that a requirement once met is kept while the shape
moves on: the candidates are the nodes connected to where it stopped through nodes within
tolerance. On a thin band these are few: the finest level's directional neighbours cross a
+-0.001 band of cl rather than run along it (docs/control.md, "Preferences"). Every
node's coefficients are known, so this is planning on
the learned graph; only the cost may need a model (drag: the problem supplies it,
:meth:`morphq.learn.control.morph.Controller.preference_cost`).

- ``"min-cd"``: least drag coefficient at a Reynolds number;
- ``"min-abs-cm"``: least |cm| (the tables' cm);
- ``"min-travel"``: the shortest path in the state (D normalised to the unit box): from the
  start to the finest level's nearest node, then the shortest route, in length, over its
  neighbour graph to a node within tolerance (Dijkstra); taken where it is shorter than the
  plain controller's path. It ends at the first shape within tolerance on its way, so it
  never leaves the band once in it, whatever ``route``.

With ``refined`` (``control(..., prefer_refine=True)``), the finest level of a goal learned
with more nodes along the band (:meth:`~morphq.learn.control.morph.Controller.refined_goal`)
adds its nodes within tolerance to the candidates.

The path's :attr:`~morphq.learn.control.morph.MorphPath.preference` reports the preferred
shape's cost beside the cost where the plain controller stops.
"""

from __future__ import annotations

import dataclasses
import heapq
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from morphq.learn.control.morph import (
    PREFERENCES,
    Controller,
    MorphPath,
    breadth_first,
    on_demand_report,
    route_to,
)

__all__ = ["ROUTES", "CostFunction", "check_route", "off_band", "path_travel", "prefer_path"]

#: How a preference may move once the requirement is met: ``"any"`` through any shape (the
#: default), ``"band"`` only through shapes within tolerance (:func:`prefer_path`).
ROUTES = ("any", "band")

#: ``cost(states (m, N), cl (m,), cm (m,)) -> (m,)``: the cost of shapes (lower is better).
CostFunction = Callable[[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]], Any]


def path_travel(ctl: Controller, states: NDArray[np.float64]) -> float:
    """Length of a path of shapes in D normalised to the unit box (each axis by its range)."""
    u = (np.asarray(states, dtype=np.float64) - ctl.lower) / (ctl.upper - ctl.lower)
    return float(np.sum(np.linalg.norm(np.diff(u, axis=0), axis=1)))


def check_route(route: str) -> None:
    """Refuse a ``prefer_route`` other than those of :data:`ROUTES`.

    Raises
    ------
    ValueError
        Naming the routes allowed.
    """
    if route not in ROUTES:
        raise ValueError(f"prefer_route must be one of {', '.join(ROUTES)}, got {route!r}")


def off_band(met: NDArray[np.bool_]) -> int:
    """How many shapes of a path do not meet the requirement after the first that does.

    ``met`` (m,): whether each shape of the path meets every required coefficient within its
    tolerance. A path that keeps a requirement once met gives 0.

    Examples
    --------
    >>> import numpy as np
    >>> off_band(np.array([False, True, True, False, True]))
    1
    """
    met = np.asarray(met, dtype=bool)
    first = np.flatnonzero(met)
    return 0 if not first.size else int(np.sum(~met[first[0] :]))


def _within(neighbors: NDArray[np.int64], ok: NDArray[np.bool_]) -> NDArray[np.int64]:
    """The neighbour table with every move into a node outside the band made a boundary (-1)."""
    safe = np.where(neighbors >= 0, neighbors, 0)
    return np.where((neighbors >= 0) & ok[safe], neighbors, -1)


def _dijkstra(
    ctl: Controller, nodes: NDArray[np.float64], neighbors: NDArray[np.int64], start: int
) -> tuple[NDArray[np.float64], dict[int, int]]:
    """Shortest normalised lengths from ``start`` over the neighbour graph, and the parents."""
    u = (nodes - ctl.lower) / (ctl.upper - ctl.lower)
    dist = np.full(nodes.shape[0], np.inf)
    dist[start] = 0.0
    parent = {start: -1}
    heap = [(0.0, start)]
    nb = neighbors.tolist()
    while heap:
        d, s = heapq.heappop(heap)
        if d > dist[s]:
            continue
        for t in nb[s]:
            if t < 0:
                continue
            nd = d + float(np.linalg.norm(u[t] - u[s]))
            if nd < dist[t]:
                dist[t] = nd
                parent[t] = s
                heapq.heappush(heap, (nd, t))
    return dist, parent


def _with_steps(
    ctl: Controller,
    path: MorphPath,
    lev: Any,
    level: int,
    route: list[int],
    kind: str,
    *,
    keep: int | None = None,
) -> MorphPath:
    """``path`` (its first ``keep`` shapes; all by default) followed by the nodes ``route``."""
    k = path.states.shape[0] if keep is None else keep
    states = [*path.states[:k], *(lev.nodes[t] for t in route)]
    cl = [*path.cl[:k], *(float(lev.cl[t]) for t in route)]
    cm = [*path.cm[:k], *(float(lev.cm[t]) for t in route)]
    levels = [*path.levels[:k], *([level] * len(route))]
    kinds = [*path.kinds[:k], *([kind] * len(route))]
    end_cl, end_cm = np.array(cl[-1:]), np.array(cm[-1:])
    req = path.requirement
    return dataclasses.replace(
        path,
        states=np.array(states, dtype=np.float64),
        levels=np.array(levels, dtype=np.int64),
        kinds=tuple(kinds),
        cl=np.array(cl, dtype=np.float64),
        cm=np.array(cm, dtype=np.float64),
        reached=bool(ctl.meets(end_cl, end_cm, req, path.tolerances)[0]),
        errors={k: float(v[0]) for k, v in ctl.errors(end_cl, end_cm, req).items()},
        distance=float(ctl.distance(end_cl, end_cm, req)[0]),
    )


def _option(
    ctl: Controller, path: MorphPath, gi: int, ok_of: Callable[[Any], Any], band: bool
) -> tuple[Any, int, int, dict[int, int], NDArray[np.int64], bool]:
    """On goal ``gi``'s finest level: (level, its index, the node where the plain path stopped
    or its nearest, the breadth-first parents from it, the connected nodes within tolerance,
    whether the plain end is that node). With ``band``, connected through nodes within
    tolerance only (none if the hand-over node itself is outside it)."""
    goal = ctl.goals[gi]
    last = len(goal.levels) - 1
    lev = goal.levels[last]
    end = path.states[-1]
    on = np.flatnonzero(np.all(lev.nodes == end, axis=1))
    s = int(on[0]) if on.size else int(goal.nearest(last, end[None, :])[0])
    ok = ok_of(lev)
    if band and not ok[s]:
        return lev, last, s, {s: -1}, np.zeros(0, dtype=np.int64), bool(on.size)
    neighbors = _within(lev.neighbors, ok) if band else lev.neighbors
    parent = {s: -1, **dict(breadth_first(neighbors, s))}
    idx = np.array(sorted(t for t in parent if ok[t]), dtype=np.int64)
    return lev, last, s, parent, idx, bool(on.size)


def prefer_path(
    ctl: Controller,
    path: MorphPath,
    prefer: str,
    cost: CostFunction,
    model: str,
    *,
    refined: tuple[int, dict[str, Any] | None] | None = None,
    route: str = "any",
) -> MorphPath:
    """The plain controller's ``path``, moved on to the preferred shape within tolerance.

    Parameters
    ----------
    ctl : Controller
    path : MorphPath
        The plain controller's path (:func:`morphq.learn.control.flight.control`); a path that
        did not reach its requirement is returned as it is.
    prefer : {"min-cd", "min-abs-cm", "min-travel"}
    cost : callable
        ``cost(states, cl, cm)``: the cost of shapes (:data:`CostFunction`); for
        ``"min-travel"`` it is not called (the cost is the path's length).
    model : str
        What computed the cost, for the report (e.g. ``"NeuralFoil at Re 1e+06"``).
    refined : (int, dict or None), optional
        A goal learned with more nodes along the band (:meth:`Controller.refined_goal`: its
        index and, if it was learned for this command, its summary entry): its finest level's
        nodes within tolerance are candidates too, beside the followed goal's (reached from
        where the plain path stopped by a hand-over to that level's nearest node), so the
        preferred shape is never worse than without it.
    route : {"any", "band"}
        ``"any"`` (default): the way may leave the band; ``"band"``: every shape on the way to
        the preferred one meets the requirement too (the candidates are the shapes within
        tolerance connected to where the plain path stopped through shapes within tolerance)
        (:data:`ROUTES`).

    Returns
    -------
    MorphPath
        With ``preference`` set: ``prefer``, ``model``, ``cost`` (the preferred shape's),
        ``plain_cost`` (where the plain controller stopped), ``plain_moves``, ``plain_travel``,
        ``travel``, ``candidates`` (shapes within tolerance it chose among), ``route``,
        ``off_band`` (shapes of the path outside the tolerance after the first within it,
        :func:`off_band`: 0 with ``route="band"``) and, with
        ``refined``, ``refined`` (``learned``: the refined goal's requirement,
        ``learned_on_demand``: its entry if learned now, ``candidates``: its shapes among
        them, ``chosen``: whether the preferred shape is one of its nodes).

    Raises
    ------
    ValueError
        For an unknown preference or route.
    """
    if prefer not in PREFERENCES:
        raise ValueError(f"unknown preference {prefer!r}; allowed: {', '.join(PREFERENCES)}")
    check_route(route)
    if not path.reached:
        return path
    goals = [ctl.candidate_goals(path.learned, 1)[0]]
    if refined is not None and refined[0] != goals[0]:
        goals.append(int(refined[0]))

    def ok_of(lev: Any) -> Any:
        return ctl.meets(lev.cl, lev.cm, path.requirement, path.tolerances)

    plain_travel = path_travel(ctl, path.states)
    end = path.states[-1]
    report: dict[str, Any] = {"prefer": prefer, "model": model, "plain_moves": path.moves}
    report["route"] = route
    report["plain_travel"] = plain_travel
    counts: list[int] = []
    chosen = -1  # the option (index into goals) the preferred shape comes from
    out = path
    if prefer == "min-travel":
        x = path.states[0]
        best_total = plain_travel - 1e-12
        for k, gi in enumerate(goals):
            goal = ctl.goals[gi]
            last = len(goal.levels) - 1
            lev = goal.levels[last]
            s0 = int(goal.nearest(last, x[None, :])[0])
            dist, parent = _dijkstra(ctl, lev.nodes, lev.neighbors, s0)
            u = (lev.nodes[s0] - ctl.lower) / (ctl.upper - ctl.lower)
            jump = float(np.linalg.norm(u - (x - ctl.lower) / (ctl.upper - ctl.lower)))
            total = np.where(ok_of(lev), dist + jump, np.inf)
            best = int(np.argmin(total))
            counts.append(int(np.sum(np.isfinite(total))))
            if np.isfinite(total[best]) and total[best] < best_total:
                best_total, chosen = float(total[best]), k
                first = [s0] if not np.array_equal(lev.nodes[s0], x) else []
                out = _with_steps(
                    ctl, path, lev, last + 1, first + route_to(parent, best), "prefer", keep=1
                )
        report["cost"] = report["travel"] = path_travel(ctl, out.states)
        report["plain_cost"] = plain_travel
    else:
        plain = float(np.asarray(cost(end[None, :], path.cl[-1:], path.cm[-1:]))[0])
        report["plain_cost"] = plain
        best_cost = plain
        for k, gi in enumerate(goals):
            lev, last, s, parent, idx, on = _option(ctl, path, gi, ok_of, route == "band")
            counts.append(int(idx.size))
            if not idx.size:
                continue
            c = np.asarray(cost(lev.nodes[idx], lev.cl[idx], lev.cm[idx]), dtype=np.float64)
            c = np.where(np.isfinite(c), c, np.inf)
            j = int(np.argmin(c))
            if np.isfinite(c[j]) and c[j] < best_cost:
                best_cost, chosen = float(c[j]), k
                prefix = [] if on else [s]
                way = prefix + route_to(parent, int(idx[j]))
                out = _with_steps(ctl, path, lev, last + 1, way, "prefer")
        report["cost"] = best_cost
        report["travel"] = path_travel(ctl, out.states)
    report["candidates"] = int(sum(counts))
    met = ctl.meets(out.cl, out.cm, path.requirement, path.tolerances)
    report["off_band"] = off_band(met)
    if refined is not None:
        gi = int(refined[0])
        report["refined"] = {
            "learned": {k: float(v) for k, v in zip(ctl.names, ctl.targets[gi], strict=True)},
            "learned_on_demand": None if refined[1] is None else on_demand_report(refined[1]),
            "candidates": counts[-1] if len(goals) > 1 else counts[0],
            "chosen": chosen == len(goals) - 1 and chosen >= 0 and goals[chosen] == gi,
        }
    return dataclasses.replace(out, preference=report)
