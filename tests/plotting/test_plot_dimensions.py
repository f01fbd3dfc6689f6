"""States of one axis and of three: every figure is drawn, with the right axes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.collections import PathCollection

from morphq.plotting.figures import FIGURES, run_figures
from morphq.plotting.learning import figure_learning
from morphq.plotting.source import as_run
from morphq.plotting.values import plot_policy
from plotting_runs import make_run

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


@pytest.mark.parametrize(("extra", "ndim"), [(ONE_D, 1), (THREE_D, 3)], ids=["1d", "3d"])
def test_other_dimensions(tmp_path: Path, extra: str, ndim: int) -> None:
    run = as_run(make_run(tmp_path, f"d{ndim}", extra))
    figures = run_figures(run)
    assert {s for s in figures if not s.startswith("fig3_")} == {
        s for s in FIGURES if not s.startswith("fig3_")
    }
    if ndim == 3:
        fig = figure_learning(run)
        labelled = [ax.get_xlabel() for ax in fig.get_axes() if ax.get_ylabel()]
        assert labelled[-3:] == [
            "thickness t (% chord)",
            "thickness t (% chord)",
            "maximum camber m (% chord)",
        ]
    else:
        ax = plot_policy(run).axes[0]
        assert ax.get_xlabel() == "maximum camber m (% chord)"
        markers = [c for c in ax.collections if isinstance(c, PathCollection)]
        drawn = sum(len(c.get_offsets()) for c in markers)
        want = sum(int(np.sum(~lv.goal & (lv.greedy_action() >= 0))) for lv in run.levels)
        squares = sum(int(lv.greedy_into_boundary().sum()) for lv in run.levels)
        assert drawn == want + squares


def _plane(x):  # type: ignore[no-untyped-def]  # module level: picklable objectives only
    return x[:, 0] + x[:, 1]


def test_objective_run_labels(tmp_path: Path) -> None:
    """A run of a user's objective is labelled as such, not as an airfoil coefficient."""
    from doubles import objective_config
    from morphq.experiment.store.write import write_run
    from morphq.learn.driver import learn
    from morphq.plotting.coefficient import plot_coefficient

    config = objective_config([0, 0], [1, 1], 1.0, initial_range=0.1, nodes=(40, 40))
    result = learn(_plane, config, seed=0)
    write_run(tmp_path, result)
    fig = plot_coefficient(as_run(tmp_path))
    title = fig.axes[0].get_title()
    assert title.startswith("objective value") and "t =" not in title
