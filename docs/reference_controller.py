"""A dependency-free reference controller for a morphq export (plain Python, no numpy).

Reads the JSON written by ``morphq export RUN --format json`` (schema: docs/control.md) and
morphs a start shape to a requirement exactly as ``morphq control`` does:

1. take the learned goal nearest to the requirement;
2. go to the nearest level-1 node, follow each level's greedy action to one of its
   pseudogoals, hand over to the nearest node of the next level, until a node within the
   final range of the learned goal (the hierarchical controller, METHOD.md section 7);
   where a greedy action fails (a boundary, the step limit), search the level breadth-first
   for the nearest pseudogoal and go on;
3. from the end, search the finest level reached breadth-first for the nearest node that meets
   the *commanded* requirement: every required coefficient within its tolerance (default: the
   document's ``tolerance``, the run's final goal range, on each);
4. the path stops at its first shape that meets the commanded requirement (the learned goal
   it follows may be another value, whose walk would go on).

"Nearest" is Euclidean in coordinates normalised by the domain, ties to the lower index.

Usage::

    python docs/reference_controller.py controller.json 12,1.0 cl=0.45
"""

from __future__ import annotations

import json
import math
import sys
from collections import deque


def load(path):
    with open(path, encoding="utf-8") as handle:
        doc = json.load(handle)
    if doc.get("format") != "morphq-controller" or doc.get("format_version") != 1:
        raise ValueError(f"{path} is not a morphq-controller document of version 1")
    check(doc, path)
    return doc


def check(doc, path):
    """Refuse a document whose tables index outside themselves (an edited or damaged file):
    every neighbour in [-1, n), every greedy action in [-1, 2N), one row per node."""
    for k, goal in enumerate(doc["goals"]):
        for j, lev in enumerate(goal["levels"]):
            n = len(lev["nodes"])
            where = f"{path}: goal {k} level {j + 1}"
            rows = [lev[key] for key in ("neighbors", "greedy", "pseudogoal", "value", "cl", "cm")]
            if n == 0 or any(len(r) != n for r in rows):
                raise ValueError(f"{where}: the tables do not have one row per node")
            moves = len(lev["neighbors"][0])
            for s in range(n):
                nb, a = lev["neighbors"][s], lev["greedy"][s]
                bad_nb = len(nb) != moves or any(type(t) is not int or not -1 <= t < n for t in nb)
                if bad_nb or type(a) is not int or not -1 <= a < moves:
                    raise ValueError(f"{where}: node {s} has an index outside the tables")


def nearest(nodes, point, lower, upper):
    """Index of the node nearest to ``point`` (normalised by the domain; ties: lower index)."""
    if not nodes:
        raise ValueError("a level without nodes: the document is damaged")
    span = [hi - lo for lo, hi in zip(lower, upper, strict=True)]
    q = [(x - lo) / s for x, lo, s in zip(point, lower, span, strict=True)]
    best, best_d = -1, math.inf
    for i, node in enumerate(nodes):
        d = 0.0
        for x, lo, s, qk in zip(node, lower, span, q, strict=True):
            u = (x - lo) / s - qk
            d = d + u * u
        if d < best_d:
            best, best_d = i, d
    return best


def distance(cl, cm, requirement, first, weight):
    """Distance of (cl, cm) to a requirement, in the first coefficient's units."""
    c = {"cl": cl, "cm": cm}
    d1 = abs(c[first] - requirement[first])
    others = [k for k in requirement if k != first]
    if not others:
        return d1
    d2 = weight * (c[others[0]] - requirement[others[0]])
    return math.sqrt(d1 * d1 + d2 * d2)


def meets(cl, cm, requirement, tolerance):
    """Whether (cl, cm) meets every required coefficient within its own tolerance."""
    c = {"cl": cl, "cm": cm}
    return all(abs(c[k] - requirement[k]) <= tolerance[k] for k in requirement)


def bfs(neighbors, start, is_target):
    """Shortest route (moves, actions in index order) from ``start`` to a target node."""
    if is_target(start):
        return []
    parent = {start: -1}
    queue = deque([start])
    while queue:
        s = queue.popleft()
        for t in neighbors[s]:
            if t < 0 or t in parent:
                continue
            parent[t] = s
            if is_target(t):
                route = [t]
                while parent[route[-1]] != start:
                    route.append(parent[route[-1]])
                return route[::-1]
            queue.append(t)
    return None


CANDIDATES = 3  # learned goals tried, nearest first


def candidate_goals(doc, requirement, k):
    """Indices of the k learned goals nearest to the requirement (ties: the first learned)."""
    names, w = doc["requirement"], doc["weight"]
    dist = []
    for i, goal in enumerate(doc["goals"]):
        t = goal["requirement"]
        d = abs(t[names[0]] - requirement[names[0]])
        if len(names) > 1:
            e = w * (t[names[1]] - requirement[names[1]])
            d = math.sqrt(d * d + e * e)
        dist.append((d, i))
    return [i for _, i in sorted(dist)[:k]]


def control(doc, start, requirement, start_cl=None, start_cm=None, tolerance=None):
    """The morph path: a list of (level, state, kind), the start first (level 1, "start").

    ``start_cl`` and ``start_cm`` are the start shape's coefficients if known: a start that
    already meets the requirement is not moved. ``tolerance`` maps each required coefficient
    to its tolerance (default: ``doc["tolerance"]`` on each). The nearest learned goals are
    tried in turn; the first path that meets the requirement is returned, else the one that
    ends nearest to it.
    """
    tol = {k: doc["tolerance"] for k in requirement}
    tol.update(tolerance or {})
    best, best_d = None, math.inf
    for k in candidate_goals(doc, requirement, CANDIDATES):
        path, d, ok = plan(doc, doc["goals"][k], start, requirement, start_cl, start_cm, tol)
        if ok:
            return path
        if d < best_d:
            best, best_d = path, d
    return best


def plan(doc, goal, start, requirement, start_cl, start_cm, tol):
    """One learned goal's path; returns (path, final distance, whether it meets the goal)."""
    lower, upper = doc["domain"]["lower"], doc["domain"]["upper"]
    first, weight = doc["first"], doc["weight"]
    levels, target, final = goal["levels"], goal["target"], goal["final_range"]
    path = [[1, list(start), "start"]]
    if start_cl is not None:
        d0 = distance(start_cl, start_cm, requirement, first, weight)
        if meets(start_cl, start_cm, requirement, tol):
            return path, d0, True
    else:
        d0 = math.inf
    steps = []  # (level index, node, kind)
    s = nearest(levels[0]["nodes"], start, lower, upper)
    steps.append((0, s, "handover"))
    for j, lev in enumerate(levels):
        count = 0
        seen = {s}
        while not lev["pseudogoal"][s] and count < lev["max_steps"]:
            a = lev["greedy"][s]
            if a < 0 or lev["neighbors"][s][a] < 0:
                break
            if lev["neighbors"][s][a] in seen:
                break  # a deterministic policy back at a node it visited: a cycle
            s = lev["neighbors"][s][a]
            seen.add(s)
            steps.append((j, s, "policy"))
            count += 1
        if not lev["pseudogoal"][s]:
            route = bfs(lev["neighbors"], s, lambda t, lev=lev: lev["pseudogoal"][t])
            if route is None:
                break  # no pseudogoal connected: the final search tries the finest level
            steps.extend((j, t, "search") for t in route)
            s = route[-1] if route else s
        if abs(lev["value"][s] - target) <= final or j == len(levels) - 1:
            break
        s = nearest(levels[j + 1]["nodes"], lev["nodes"][s], lower, upper)
        steps.append((j + 1, s, "handover"))
    j, s, _ = steps[-1]
    lev = levels[j]

    def node_meets(t, lev=lev):
        return meets(lev["cl"][t], lev["cm"][t], requirement, tol)

    if not node_meets(s) and j < len(levels) - 1:
        # stopped early on a coarser level: search the finest, from its node nearest here
        point, j = lev["nodes"][s], len(levels) - 1
        lev = levels[j]
        s = nearest(lev["nodes"], point, lower, upper)
        steps.append((j, s, "handover"))

        def node_meets(t, lev=lev):
            return meets(lev["cl"][t], lev["cm"][t], requirement, tol)

    route = bfs(lev["neighbors"], s, node_meets)
    steps.extend((j, t, "search") for t in route or [])
    for j, s, kind in steps:
        state = levels[j]["nodes"][s]
        if state == path[-1][1]:
            path[-1][0] = j + 1  # the same shape: no move, now on the finer level
            continue
        path.append([j + 1, state, kind])
        if meets(levels[j]["cl"][s], levels[j]["cm"][s], requirement, tol):
            break  # the commanded requirement is met: stop, whatever the goal followed
    if len(path) == 1 and start_cl is not None:
        return path, d0, False  # the start is not moved, and it does not meet the goal
    end = levels[j]
    d = distance(end["cl"][s], end["cm"][s], requirement, first, weight)
    return path, d, meets(end["cl"][s], end["cm"][s], requirement, tol)


USAGE = (
    "usage: python docs/reference_controller.py CONTROLLER.json START REQUIREMENT\n"
    "  e.g. python docs/reference_controller.py controller.json 12,1.0 cl=0.45"
)


def main(argv):
    """Print the path of START to REQUIREMENT, one shape a line; 0 done, 2 bad input."""
    if len(argv) == 2 and argv[1] in ("-h", "--help"):
        print(__doc__.strip() + "\n\n" + USAGE)
        return 0
    if len(argv) != 4:
        print(USAGE, file=sys.stderr)
        return 2
    try:
        doc = load(argv[1])
        try:
            start = [float(v) for v in argv[2].split(",")]
        except ValueError:
            raise ValueError(f"START must be numbers such as 12,1.0, got {argv[2]!r}") from None
        requirement = {}
        for item in argv[3].split(","):
            key, _, value = item.partition("=")
            try:
                requirement[key.strip()] = float(value)
            except ValueError:
                raise ValueError(
                    f"REQUIREMENT must be NAME=VALUE items such as cl=0.45, got {argv[3]!r}"
                ) from None
        if len(start) != len(doc["state"]):
            raise ValueError(
                f"START gives {len(start)} values; this controller's state is "
                f"{len(doc['state'])}: {', '.join(doc['state'])}"
            )
        unknown = sorted(set(requirement) - set(doc["requirement"]))
        if unknown:
            raise ValueError(
                f"REQUIREMENT names {', '.join(unknown)}; this controller learned "
                f"{', '.join(doc['requirement'])}"
            )
        path = control(doc, start, requirement)
    except (OSError, ValueError, KeyError, IndexError) as exc:
        print(f"reference_controller: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    for level, state, kind in path:
        print(level, kind, " ".join(f"{v:.4f}" for v in state))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
