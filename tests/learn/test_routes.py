"""The one breadth-first search of the controller (learn.control.morph.breadth_first), which
serves both the final search (shortest_route) and the preferences (prefer_path), checked on
hand-made graphs against brute force."""

from __future__ import annotations

import itertools

import numpy as np

from morphq.learn.control.morph import breadth_first, route_to, shortest_route


def _line(n: int) -> np.ndarray:
    """n nodes on a line: action 0 moves left, action 1 right (-1 past an end)."""
    return np.array([[i - 1 if i > 0 else -1, i + 1 if i < n - 1 else -1] for i in range(n)])


def test_breadth_first_order_and_parents() -> None:
    nb = _line(5)
    assert list(breadth_first(nb, 2)) == [(1, 2), (3, 2), (0, 1), (4, 3)]
    parent = {2: -1, **dict(breadth_first(nb, 2))}
    assert route_to(parent, 4) == [3, 4]
    assert route_to(parent, 2) == []


def test_unconnected_nodes_are_not_reached() -> None:
    nb = np.array([[1, -1], [0, -1], [-1, -1]])
    assert dict(breadth_first(nb, 0)) == {1: 0}
    assert shortest_route(nb, 0, np.array([False, False, True])) is None


def test_shortest_route_is_shortest_and_lowest_actions_first() -> None:
    rng = np.random.default_rng(3)
    n = 9
    nb = rng.integers(-1, n, size=(n, 3))
    target = np.zeros(n, dtype=bool)
    target[[4, 7]] = True
    for start in range(n):
        route = shortest_route(nb, start, target)
        # brute force: every action sequence, shortest first, in lexicographic action order
        best = [] if target[start] else None
        for length in range(1, n):
            if best is not None:
                break
            for acts in itertools.product(range(3), repeat=length):
                s, nodes = start, []
                for a in acts:
                    s = int(nb[s, a])
                    if s < 0:
                        break
                    nodes.append(s)
                else:
                    if target[s] and not any(target[t] for t in nodes[:-1]):
                        best = nodes
                        break
        assert route == best, start
