"""Fig. 5 and the run figures: the drawn data read back from the artists, against the files."""

from __future__ import annotations

import string
from pathlib import Path

import numpy as np
from matplotlib.collections import PathCollection

from morphq.plotting.figures import FIGURES, run_figures
from morphq.plotting.learning import (
    figure_learning,
    level_lines,
    plot_level_success,
    plot_nodes,
)
from morphq.plotting.source import as_run, history


def test_one_success_panel_and_line_per_level(run2: Path) -> None:
    run = as_run(run2)
    fig = figure_learning(run)
    panels = [ax for ax in fig.get_axes() if level_lines(ax)]
    assert len(panels) == len(run.levels)
    h = history(run)
    for ax, lv in zip(panels, run.levels, strict=True):
        (line,) = level_lines(ax)
        x, y = line.get_data()
        m = h["level"] == lv.level
        np.testing.assert_array_equal(x, h["episode"][m])  # the level's own episodes
        np.testing.assert_allclose(y, 100 * h["success"][m])
        assert ax.get_xlim()[1] >= lv.episodes
        assert ax.get_xlim()[1] <= 1.05 * lv.episodes  # not squeezed into a run axis


def test_threshold_drawn_above_the_data(run2: Path) -> None:
    run = as_run(run2)
    ax = plot_level_success(run, run.levels[0]).axes[0]
    threshold = 100 * run.config.stopping.success
    (ref,) = [ln for ln in ax.get_lines() if ln.get_label().startswith("threshold")]
    assert ref.get_ydata()[0] == threshold
    others = [a for a in (*ax.get_lines(), *ax.collections) if a is not ref]
    assert all(ref.get_zorder() > a.get_zorder() for a in others)


def test_nodes_panel_plots_every_node_of_the_run(run2: Path) -> None:
    run = as_run(run2)
    ax = plot_nodes(run).axes[0]
    offsets = [c.get_offsets() for c in ax.collections if isinstance(c, PathCollection)]
    assert sum(len(o) for o in offsets[::2]) == sum(lv.nodes.shape[0] for lv in run.levels)
    for k, lv in enumerate(run.levels):
        np.testing.assert_array_equal(offsets[2 * k], lv.nodes)
        np.testing.assert_array_equal(offsets[2 * k + 1], lv.nodes[lv.goal])


def _letters(fig) -> list[str]:  # type: ignore[no-untyped-def]
    out = []
    for ax in fig.get_axes():
        t = ax.get_title()
        if len(t) >= 3 and t[0] == "(" and t[2] == ")" and t[1] in string.ascii_lowercase:
            out.append(t[1])
    return out


def test_every_figure_has_unique_panel_letters(run2: Path) -> None:
    run = as_run(run2)
    figures = run_figures(run)
    stems = [s for s in FIGURES if not s.startswith("fig3_")]
    assert [s for s in figures if not s.startswith("fig3_")] == stems
    assert [s for s in figures if s.startswith("fig3_")] == ["fig3_refinement_1to2"]
    for stem, fig in figures.items():
        letters = _letters(fig)
        assert len(letters) == len(set(letters)), (stem, letters)
        assert letters == sorted(letters), (stem, letters)
        if stem not in ("coefficient", "fig2_neighbors"):  # single-panel figures
            assert letters, stem
