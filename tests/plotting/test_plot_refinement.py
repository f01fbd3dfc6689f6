"""Fig. 3: one refinement per level transition, its nodes and pseudogoals from the run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.collections import PathCollection

from morphq.plotting._common import inside
from morphq.plotting.refinement import figure_refinement, refinement_figures
from morphq.plotting.source import as_run


def test_refinement_panels_hold_the_levels_nodes(run2: Path) -> None:
    run = as_run(run2)
    figures = refinement_figures(run)
    assert list(figures) == [f"fig3_refinement_{j}to{j + 1}" for j in range(1, len(run.levels))]
    lv, nxt = run.levels
    a, b = figures["fig3_refinement_1to2"].axes
    coarse, goals = [c.get_offsets() for c in a.collections if isinstance(c, PathCollection)]
    assert len(coarse) + len(goals) == lv.nodes.shape[0]
    np.testing.assert_array_equal(goals, lv.nodes[lv.goal])
    fine, fine_goals, rings = [c.get_offsets() for c in b.collections
                               if isinstance(c, PathCollection)]  # fmt: skip
    assert len(fine) + len(fine_goals) == nxt.nodes.shape[0]
    np.testing.assert_array_equal(fine_goals, nxt.nodes[nxt.goal])
    np.testing.assert_array_equal(rings, lv.nodes[inside(lv.nodes, nxt.region)])
    lo, hi = nxt.region
    assert b.get_xlim()[0] < lo[0] < hi[0] < b.get_xlim()[1]


def test_no_refinement_after_the_last_level(run2: Path) -> None:
    with pytest.raises(ValueError, match="no refinement after level 2"):
        figure_refinement(as_run(run2), 2)
