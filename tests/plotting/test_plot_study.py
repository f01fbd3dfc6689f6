"""Across-seed figures: the bands against a hand computation, one panel per level, all runs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from morphq.plotting.source import read_study
from morphq.plotting.study import figure_study_distributions, figure_study_success, success_grid


def test_success_grid_carries_a_stopped_run_forward(study3: Path) -> None:
    study = read_study(study3)
    assert study.seeds == (0, 1, 2) and not study.missing
    for level in (1, 2):
        x, s, learning = success_grid(study, level)
        for r, h in enumerate(study.histories):
            m = h["level"] == level
            e, v = h["episode"][m], h["success"][m]
            for k, ep in enumerate(x):
                before = np.flatnonzero(e <= ep)
                want = v[before[-1]] if before.size else np.nan
                assert s[r, k] == pytest.approx(want, nan_ok=True)
                assert learning[r, k] == (ep <= e.max())


def test_one_panel_per_level_with_median_line(study3: Path) -> None:
    study = read_study(study3)
    fig = figure_study_success(study)
    axes = fig.get_axes()
    assert len(axes) == 2
    for level, ax in enumerate(axes, start=1):
        (median,) = [ln for ln in ax.get_lines() if ln.get_label() == "median"]
        _, s, _ = success_grid(study, level)
        np.testing.assert_allclose(median.get_ydata(), 100 * np.nanmedian(s, axis=0))


def test_distributions_count_every_run(study3: Path) -> None:
    study = read_study(study3)
    fig = figure_study_distributions(study)
    hist_ax = fig.get_axes()[0]
    assert sum(p.get_height() for p in hist_ax.patches) == len(study.seeds)
    assert "worst" in hist_ax.get_title()


def test_missing_seed_is_reported(study3: Path, tmp_path: Path) -> None:
    import shutil

    copy = tmp_path / "s"
    shutil.copytree(study3, copy)
    shutil.rmtree(copy / "seed1")
    study = read_study(copy)
    assert study.seeds == (0, 2) and study.missing == (1,)
    with pytest.raises(FileNotFoundError, match="not a study directory"):
        read_study(tmp_path)


def test_the_success_legend_lies_off_every_panel(study3: Path) -> None:
    """In panel (a)'s lower right corner it covered the runs still learning, which fall to 0."""
    from test_plot_defects import _drawn, _overlap

    fig = figure_study_success(read_study(study3))
    renderer = _drawn(fig)
    assert all(ax.get_legend() is None for ax in fig.axes)
    (legend,) = fig.legends
    box = legend.get_window_extent(renderer)
    page = fig.bbox
    assert page.x0 <= box.x0 and box.x1 <= page.x1 and page.y0 <= box.y0 and box.y1 <= page.y1
    assert {t.get_text() for t in legend.get_texts()} >= {"median", "runs still learning (%)"}
    for ax in fig.axes:
        assert _overlap(box, ax.get_tightbbox(renderer)) == 0.0
