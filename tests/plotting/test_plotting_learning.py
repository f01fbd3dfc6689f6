"""Tests of morphq.plotting.learning and ``morphq plot``: figures from a run directory alone.

The drawn data are read back from the Matplotlib artists and compared with the run directory's
files (history.csv, level_<j>.npz), and the move angles with a hand computation. Tiny real runs
(two levels of 40 nodes, 40 panels) give the run directories; a 1-D and a 3-D state check that
other state dimensions give figures too.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from matplotlib.collections import PathCollection
from matplotlib.quiver import Quiver

import morphq.aero
import morphq.airfoil.problem
from morphq.cli import main
from morphq.experiment.config import ExperimentConfig, config_from_dict
from morphq.experiment.rundir import LevelData, RunData, load_run
from morphq.plotting.learning import (
    FIGURES,
    figure_nodes,
    learning_figures,
    move_angles,
    plot_nodes,
    plot_policy,
    plot_success_history,
    plot_value_function,
)

BASE = """\
[grid]
nodes = [40, 40]
[multiresolution]
levels = 2
[learning]
episodes = 200
[stopping]
pause_every = 50
rollouts = 100
[aero]
panels = 40
"""
ONE_D = """\
[problem]
state = ["camber"]
lower = [0.0]
upper = [5.0]
"""
THREE_D = """\
[problem]
state = ["thickness", "camber", "incidence"]
lower = [10.0, 0.0, 0.0]
upper = [18.0, 5.0, 4.0]
"""


def _run(tmp: Path, name: str, extra: str = "") -> Path:
    cfg = tmp / f"{name}.toml"
    cfg.write_text(f'name = "{name}"\n' + extra + BASE)
    out = tmp / name
    assert main(["learn", "--config", str(cfg), "--out", str(out), "-q"]) == 0
    return out


@pytest.fixture(scope="module")
def run2(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _run(tmp_path_factory.mktemp("plot"), "two")


def _moves(lv: LevelData) -> np.ndarray:
    """Non-goal nodes whose greedy move (over moves not noted) leads to a neighbour, by a loop."""
    out = np.zeros(lv.nodes.shape[0], dtype=bool)
    for s in range(lv.nodes.shape[0]):
        allowed = [a for a in range(lv.q.shape[1]) if not lv.noted[s, a]]
        if lv.goal[s] or not allowed:
            continue
        best = max(allowed, key=lambda a: (lv.q[s, a], -a))  # lowest index on ties
        out[s] = lv.neighbors[s, best] >= 0
    return out


# ---------------------------------------------------------------------------------------------
# the drawn data against the files


def test_success_history_draws_history_csv(run2: Path) -> None:
    run = load_run(run2)
    ax = plot_success_history(run).axes[0]
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    h = run.history
    for lv in run.levels:
        label = f"level {lv.level}: {lv.nodes.shape[0]} nodes, gr ±{lv.goal_range:g}"
        x, y = lines[label].get_data()
        m = h["level"] == lv.level
        np.testing.assert_array_equal(x, h["total_episode"][m])
        np.testing.assert_allclose(y, 100 * h["success"][m])
    assert "episodes" in ax.get_xlabel() and "(%)" in ax.get_ylabel()


def test_nodes_scatter_every_level(run2: Path) -> None:
    run = load_run(run2)
    ax = plot_nodes(run).axes[0]
    offsets = [c.get_offsets() for c in ax.collections if isinstance(c, PathCollection)]
    for k, lv in enumerate(run.levels):
        np.testing.assert_array_equal(offsets[2 * k], lv.nodes)  # all nodes
        np.testing.assert_array_equal(offsets[2 * k + 1], lv.nodes[lv.goal])  # pseudogoals
    assert ax.get_xlabel() == "thickness t (% chord)"
    assert ax.get_ylabel() == "maximum camber m (% chord)"


def test_policy_arrows_one_per_non_goal_node(run2: Path) -> None:
    run = load_run(run2)
    for j, lv in enumerate(run.levels, start=1):
        ax = plot_policy(run, level=j).axes[0]
        (quiver,) = [c for c in ax.collections if isinstance(c, Quiver)]
        arrows = quiver.N
        assert arrows == _moves(lv).sum()
        _, angles = move_angles(run, lv)
        np.testing.assert_allclose(quiver.get_array(), angles)
    # all levels: a coarse level's arrows only outside the next level's region
    ax = plot_policy(run).axes[0]
    quivers = [c for c in ax.collections if isinstance(c, Quiver)]
    lv1, lv2 = run.levels
    lo, hi = lv2.region
    outside = ~np.all((lv1.nodes >= lo) & (lv1.nodes <= hi), axis=1)
    arrows = quivers[0].N
    assert arrows == (outside & _moves(lv1)).sum()


def test_value_function_colour_range(run2: Path) -> None:
    run = load_run(run2)
    fig = plot_value_function(run, level=1)
    lv = run.levels[0]
    v = np.where(lv.goal, 0.0, lv.value_function())
    cbar_ax = fig.axes[1]
    lo, hi = cbar_ax.get_ylim()
    assert lo <= v.min() and hi >= v.max()


def test_move_angles_by_hand() -> None:
    config = config_from_dict(
        {"grid": {"nodes": [3]}, "multiresolution": {"levels": 1}}, base=ExperimentConfig()
    )
    # domain 8 x 5 (thickness 10..18, camber 0..5); node 0 moves to node 1 (+2 t, +5 m),
    # node 1 to node 2 (-4 t, 0 m); node 2 is a pseudogoal
    nodes = np.array([[10.0, 0.0], [12.0, 5.0], [8.0, 5.0]])
    level = LevelData(
        level=1,
        nodes=nodes,
        values=np.zeros(3),
        neighbors=np.array([[-1, 1, 2, -1], [2, -1, -1, 0], [-1, -1, -1, -1]]),
        q=np.array([[9.0, 1.0, 0.5, 0.0], [2.0, 0.0, 0.0, 1.0], [0.0] * 4]),
        goal=np.array([False, False, True]),
        region=np.array([[10.0, 0.0], [18.0, 5.0]]),
        noted=np.array([[True, False, False, True], [False, True, True, False], [True] * 4]),
        info={},
    )
    run = RunData(Path("."), {"seed": 0}, config, {}, (level,))
    index, angle = move_angles(run, level)
    np.testing.assert_array_equal(index, [0, 1])
    # normalised displacements (2/8, 5/5) and (-4/8, 0)
    np.testing.assert_allclose(angle, [math.degrees(math.atan2(1.0, 0.25)), 180.0])


# ---------------------------------------------------------------------------------------------
# morphq plot


def test_plot_command_writes_every_figure(
    run2: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def forbidden(*args: object, **kwargs: object) -> None:
        raise AssertionError("plotting must not learn or evaluate aerodynamics")

    monkeypatch.setattr(morphq.airfoil.problem, "run_experiment", forbidden)
    monkeypatch.setattr(morphq.aero, "make_model", forbidden)
    assert main(["plot", str(run2), "--dpi", "40"]) == 0
    printed = capsys.readouterr().out.splitlines()
    paths = [run2 / "figures" / f"{stem}.png" for stem in FIGURES]
    assert printed == [f"wrote {p}" for p in paths]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    out = tmp_path / "pdf"
    assert main(["plot", str(run2), "--out", str(out), "--format", "pdf"]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(f"{s}.pdf" for s in FIGURES)
    assert (out / "fig5_learning.pdf").read_bytes()[:5] == b"%PDF-"


def test_plot_command_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plot", str(tmp_path / "nope")]) == 2
    assert "run directory" in capsys.readouterr().err
    (tmp_path / "checkpoint.npz").write_bytes(b"x")
    assert main(["plot", str(tmp_path)]) == 2
    assert "finish it with `morphq learn --resume" in capsys.readouterr().err
    assert not (tmp_path / "figures").exists()


# ---------------------------------------------------------------------------------------------
# other state dimensions


@pytest.mark.parametrize(("extra", "ndim"), [(ONE_D, 1), (THREE_D, 3)], ids=["1d", "3d"])
def test_other_dimensions(tmp_path: Path, extra: str, ndim: int) -> None:
    run = load_run(_run(tmp_path, f"d{ndim}", extra))
    figures = learning_figures(run)
    assert set(figures) == set(FIGURES)
    if ndim == 3:
        fig = figure_nodes(run)
        # the success panel and the three pairwise projections (t, m), (t, alpha), (m, alpha)
        labelled = [ax for ax in fig.get_axes() if ax.get_xlabel()]
        assert [ax.get_xlabel() for ax in labelled][1:] == [
            "thickness t (% chord)",
            "thickness t (% chord)",
            "maximum camber m (% chord)",
        ]
        assert labelled[3].get_ylabel() == "angle of attack $\\alpha$ (deg)"
    else:
        ax = plot_policy(run).axes[0]
        assert ax.get_xlabel() == "maximum camber m (% chord)"
        markers = [c for c in ax.collections if isinstance(c, PathCollection)]
        # right and left moves of every non-goal node with an action, both levels, and a square
        # on those whose greedy move has no neighbour
        drawn = sum(len(c.get_offsets()) for c in markers)
        want = sum(int(np.sum(~lv.goal & (lv.greedy_action() >= 0))) for lv in run.levels)
        squares = sum(int(lv.greedy_into_boundary().sum()) for lv in run.levels)
        assert drawn == want + squares


def test_objective_run_labels(tmp_path) -> None:
    """A run of a user's objective is labelled as such, not as an airfoil coefficient."""
    from morphq.experiment.objective import learn_objective
    from morphq.experiment.rundir import load_run, write_run
    from morphq.plotting.learning import plot_coefficient

    result = learn_objective(_plane, [0, 0], [1, 1], 1.0, initial_range=0.1, nodes=(40, 40), seed=0)
    write_run(tmp_path, result)
    fig = plot_coefficient(load_run(tmp_path))
    title = fig.axes[0].get_title()
    assert title.startswith("objective value") and "t =" not in title


def _plane(x):  # module level: picklable objectives only
    return x[:, 0] + x[:, 1]
