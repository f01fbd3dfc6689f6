"""Fig. 6: arrows per node that never overlap, the trough of V and the paper's ridge."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.collections import PathCollection
from matplotlib.figure import Figure
from matplotlib.quiver import Quiver

from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.config import config_from_dict
from morphq.learn.records import ExperimentResult, LevelResult
from morphq.plotting.source import as_run
from morphq.plotting.values import (
    arrow_lengths,
    figure_paper_view,
    figure_values,
    move_angles,
    plot_policy,
    values_at,
)


def _moves(lv: LevelResult) -> int:
    """Non-goal nodes whose greedy move (over moves not noted) leads to a neighbour, by a loop."""
    count = 0
    for s in range(lv.nodes.shape[0]):
        allowed = [a for a in range(lv.q.shape[1]) if not lv.noted[s, a]]
        if lv.goal[s] or not allowed:
            continue
        best = max(allowed, key=lambda a: (lv.q[s, a], -a))  # lowest index on ties
        count += lv.neighbors[s, best] >= 0
    return count


def _drawn(ax) -> tuple[list[Quiver], list[PathCollection]]:  # type: ignore[no-untyped-def]
    quivers = [c for c in ax.collections if isinstance(c, Quiver)]
    dots = [
        c for c in ax.collections if isinstance(c, PathCollection) and c.get_array() is not None
    ]
    return quivers, dots


def test_one_arrow_or_dot_per_node_with_a_move(run2: Path) -> None:
    run = as_run(run2)
    for lv in run.levels:
        ax = plot_policy(run, level=lv.level).axes[0]
        quivers, dots = _drawn(ax)
        drawn = sum(q.N for q in quivers) + sum(len(d.get_offsets()) for d in dots)
        assert drawn == _moves(lv)
        _, angles = move_angles(run, lv)
        colours = np.concatenate([q.get_array() for q in quivers] + [d.get_array() for d in dots])
        np.testing.assert_allclose(np.sort(colours), np.sort(angles))


def test_arrows_never_overlap_on_the_page(run2: Path) -> None:
    """Every pair of arrows: centre distance on the page > half the sum of their lengths."""
    run = as_run(run2)
    fig = figure_values(run)
    fig.canvas.draw()  # the final layout
    checked = 0
    for ax in fig.get_axes():
        for q in _drawn(ax)[0]:
            to_px = ax.transData.transform
            centre = to_px(q.XY)
            tip = to_px(q.XY + np.column_stack([q.U, q.V]) / 2)
            half = np.linalg.norm(tip - centre, axis=1)
            d = np.linalg.norm(centre[:, None] - centre[None], axis=2)
            np.fill_diagonal(d, np.inf)
            # centred arrows no longer than 0.9 x the nearest-node distance: disjoint discs
            assert np.all(half[:, None] + half[None] <= 0.905 * d)
            checked += q.N
    assert checked > 0


def test_arrow_lengths_by_hand() -> None:
    page = np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 0.0]])
    np.testing.assert_allclose(arrow_lengths(page, 2.0), [0.9, 0.9, 2.0])


def test_value_is_a_trough_at_the_goal(run2: Path) -> None:
    """V grows with the distance |g - c| to the goal (eq. (10)'s potential): a trough, not a ridge."""
    run = as_run(run2)
    lv = run.levels[0]
    v = values_at(lv)
    gap = np.abs(run.config.goal.target - lv.values)
    ok = np.isfinite(v) & ~lv.goal
    rank = lambda a: np.argsort(np.argsort(a))  # noqa: E731
    rho = np.corrcoef(rank(v[ok]), rank(gap[ok]))[0, 1]
    assert rho > 0.5
    assert np.all(v[lv.goal] == 0)


def test_paper_view_flips_the_sign(run2: Path) -> None:
    run = as_run(run2)
    fig = figure_paper_view(run)
    a = fig.axes[0]
    (cs, *_) = [c for c in a.collections if hasattr(c, "levels")]
    vs = np.concatenate([values_at(lv) for lv in run.levels])
    assert cs.norm.vmax == -np.nanmin(vs) and cs.norm.vmin == -np.nanmax(vs)
    assert "sign flipped" in "".join(ax.get_ylabel() for ax in fig.axes)


def test_move_angles_by_hand() -> None:
    config = config_from_dict(
        {"grid": {"nodes": [3]}, "multiresolution": {"levels": 1}}, base=ExperimentConfig()
    )
    # domain 8 x 5; node 0 moves to node 1 (+2 t, +5 m), node 1 to node 2 (-4 t, 0 m)
    nodes = np.array([[10.0, 0.0], [12.0, 5.0], [8.0, 5.0]])
    level = LevelResult(
        level=1,
        nodes=nodes,
        values=np.zeros(3),
        neighbors=np.array([[-1, 1, 2, -1], [2, -1, -1, 0], [-1, -1, -1, -1]]),
        q=np.array([[9.0, 1.0, 0.5, 0.0], [2.0, 0.0, 0.0, 1.0], [0.0] * 4]),
        goal=np.array([False, False, True]),
        region=np.array([[10.0, 0.0], [18.0, 5.0]]),
        noted=np.array([[True, False, False, True], [False, True, True, False], [True] * 4]),
        goal_range=0.025, pseudogoals=1, episodes=0, first_success_episode=None,
        success=math.nan, success_low=math.nan, success_high=math.nan,
        success_method="exact", policy_change=math.nan, stop_reason="budget", q_updates=0,
        aero_evaluations=3, wall_time_s=0.0, history=(),
    )  # fmt: skip
    run = ExperimentResult(
        config=config, seed=0, levels=(level,), end_to_end_success=math.nan,
        end_to_end_low=math.nan, end_to_end_high=math.nan, end_to_end_trials=0, total_nodes=3,
        total_state_action_pairs=12, total_episodes=0, aero_evaluations=3, q_updates=0,
        wall_time_s=0.0, version="test",
    )  # fmt: skip
    index, angle = move_angles(run, level)
    np.testing.assert_array_equal(index, [0, 1])
    np.testing.assert_allclose(angle, [math.degrees(math.atan2(1.0, 0.25)), 180.0])
    assert isinstance(plot_policy(run, level=1), Figure)


def test_greedy_and_values_are_the_learning_cores(run2: Path) -> None:
    """The figures' greedy policy (cached per level) and V are the plain twin's, also where
    moves are noted, Q ties and every move of a node is noted; drawing needs no numba."""
    from dataclasses import replace

    from morphq.learn.qlearning_python import greedy_policy_py
    from morphq.plotting.source import greedy

    levels = list(as_run(run2).levels)
    lv = levels[0]
    q, noted = lv.q.copy(), lv.noted.copy()
    q[0], noted[0] = 1.5, False  # a four-way tie: the lowest index
    q[1, :2] = q[1, 2:].max() + 1.0
    noted[1] = [True, False, False, False]  # the best move noted: the second best
    noted[2] = True  # every move noted: -1 and NaN
    levels.append(replace(lv, q=q, noted=noted))
    for level in levels:
        want = greedy_policy_py(level.q, level.noted)
        assert np.array_equal(greedy(level), want)
        assert greedy(level) is greedy(level) and not greedy(level).flags.writeable
        rows = np.arange(want.size)
        v = np.where(want >= 0, level.q[rows, np.maximum(want, 0)], np.nan)
        assert np.array_equal(values_at(level), np.where(level.goal, 0.0, v), equal_nan=True)
    assert greedy(levels[-1])[:3].tolist() == [0, 1, -1] and np.isnan(values_at(levels[-1])[2])
