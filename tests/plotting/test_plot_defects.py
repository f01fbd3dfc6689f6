"""The figure and report defects a newcomer met (issue 21): counts printed as ``1.03e+04``,
percentages wrapping in narrow cells, legends on data, an empty panel for a level no run
reached. Each figure is drawn and its artists' boxes compared on the canvas."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from morphq.plotting.html import cell, pct


def test_counts_print_as_integers_and_percent_signs_do_not_wrap() -> None:
    assert cell(10300.0) == "10300" and cell(10172.0) == "10172"
    assert cell(10171.5) == "10171.5" and cell(0.12345) == "0.1235" and cell(7) == "7"
    assert pct(1.0) == "100.00\u00a0%" and " " not in pct(0.99875, 3)


def _drawn(fig: Figure) -> Any:
    FigureCanvasAgg(fig)
    fig.draw_without_rendering()
    return fig.canvas.get_renderer()  # type: ignore[attr-defined]


def _overlap(a: Any, b: Any) -> float:
    w = min(a.x1, b.x1) - max(a.x0, b.x0)
    h = min(a.y1, b.y1) - max(a.y0, b.y0)
    return max(w, 0.0) * max(h, 0.0)


def test_the_refinement_legends_sit_below_their_panels(run2: Path) -> None:
    from morphq.plotting.refinement import figure_refinement

    fig = figure_refinement(run2, 1)
    renderer = _drawn(fig)
    for ax in fig.axes:
        legend = ax.get_legend()
        assert legend is not None
        box = legend.get_window_extent(renderer)
        assert _overlap(box, ax.get_window_extent(renderer)) == 0.0
        assert box.y1 <= ax.get_window_extent(renderer).y0


def test_the_value_panels_legends_sit_below_their_panels_and_labels(run2: Path) -> None:
    from morphq.plotting.values import figure_levels, figure_paper_view, figure_values

    for make in (figure_values, figure_levels, figure_paper_view):
        fig = make(run2)
        renderer = _drawn(fig)
        page = fig.bbox
        found = 0
        for ax in fig.axes:
            legend = ax.get_legend()
            if legend is None or "V = 0" not in legend.get_texts()[0].get_text():
                continue
            found += 1
            box = legend.get_window_extent(renderer)
            panel = ax.get_window_extent(renderer)
            label = ax.xaxis.label.get_window_extent(renderer)
            assert _overlap(box, panel) == 0.0 and box.y1 <= panel.y0, make.__name__
            assert _overlap(box, label) == 0.0, make.__name__  # below the axis label
            assert page.x0 <= box.x0 and box.x1 <= page.x1 and page.y0 <= box.y0, make.__name__
        assert found == (2 if make is figure_levels else 1), make.__name__


def test_the_render_legend_is_outside_the_graph_and_the_airfoil_at_equal_aspect() -> None:
    pytest.importorskip("gymnasium")
    from morphq.integrations.gym_env import MorphingAirfoilEnv
    from morphq.integrations.gym_render import Renderer

    env = MorphingAirfoilEnv(render_mode="rgb_array")
    env.reset(seed=0)
    renderer = Renderer(env)
    renderer.rgb_array()
    fig = renderer.fig
    r = _drawn(fig)
    graph = fig.axes[1]
    legend = graph.get_legend()
    assert legend is not None
    assert _overlap(legend.get_window_extent(r), graph.get_window_extent(r)) == 0.0
    foil = fig.axes[0]
    (x0, y0), (x1, y1) = foil.transData.transform([(0.0, 0.0), (1.0, 0.2)])
    assert abs((x1 - x0) / 1.0 - (y1 - y0) / 0.2) < 0.01 * (x1 - x0)


def test_a_level_no_run_reached_says_so_instead_of_an_empty_slot() -> None:
    from morphq.plotting.study import _per_level_box

    study = SimpleNamespace(
        seeds=[0, 1, 2],
        summaries=[
            {"levels": [{"first_success_episode": 100.0 + s}, {"first_success_episode": None}]}
            for s in range(3)
        ],
    )
    fig = Figure()
    ax = fig.add_subplot()
    _per_level_box(study, ax, "first_success_episode", None)  # type: ignore[arg-type]
    texts = [t.get_text() for t in ax.texts]
    assert "never\n(all 3 runs)" in texts
    assert len(ax.patches) == 1  # the grey band where the box would be


@pytest.fixture(scope="module")
def run3(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A two-level run of three shape parameters (thickness, camber, incidence)."""
    from plotting_runs import make_run

    problem = '[problem]\nstate = ["thickness", "camber", "incidence"]\n'
    problem += "lower = [10.0, 0.0, 0.0]\nupper = [18.0, 5.0, 4.0]\n"
    return make_run(tmp_path_factory.mktemp("plot3"), "three", problem)


def _unlearned(run: Path) -> Any:
    """The run read back with its last level marked as not learned (no pseudogoals), the
    longest title a level panel gets."""
    import dataclasses

    from morphq.plotting.source import as_run

    r = as_run(run)
    last = dataclasses.replace(r.levels[-1], stop_reason="no_pseudogoals")
    return dataclasses.replace(r, levels=(*r.levels[:-1], last))


def _assert_titles_apart_and_on_the_page(fig: Figure, renderer: Any) -> None:
    boxes = [ax.title.get_window_extent(renderer) for ax in fig.axes if ax.get_title()]
    assert len(boxes) >= 2
    page = fig.bbox
    for k, a in enumerate(boxes):  # the panel letter is the title's first characters
        assert page.x0 <= a.x0 and a.x1 <= page.x1 and a.y1 <= page.y1, (a, page)
        for b in boxes[k + 1 :]:
            assert _overlap(a, b) == 0.0, (a, b)


def _assert_legends_off_the_data(fig: Figure, renderer: Any) -> int:
    found = 0
    for ax in fig.axes:
        legend = ax.get_legend()
        if legend is None:
            continue
        found += 1
        box = legend.get_window_extent(renderer)
        assert _overlap(box, ax.get_window_extent(renderer)) == 0.0, ax.get_title()
        assert _overlap(box, ax.xaxis.label.get_window_extent(renderer)) == 0.0, ax.get_title()
        assert fig.bbox.x0 <= box.x0 and box.x1 <= fig.bbox.x1 and fig.bbox.y0 <= box.y0
    return found


@pytest.mark.parametrize("unlearned", [False, True], ids=["learned", "not-learned"])
def test_the_3d_value_and_policy_panels_keep_legends_and_titles_apart(
    run3: Path, unlearned: bool
) -> None:
    from morphq.plotting.values import figure_levels, figure_values

    run = _unlearned(run3) if unlearned else run3
    for make in (figure_values, figure_levels):
        fig = make(run)
        renderer = _drawn(fig)
        _assert_titles_apart_and_on_the_page(fig, renderer)
        panels = 6 if make is figure_values else 4  # 3 projections, or 2 levels, x V and pi
        assert _assert_legends_off_the_data(fig, renderer) == panels, make.__name__
        titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
        assert all(t[:4] in {f"({c}) " for c in "abcdef"} for t in titles), titles


def test_the_coefficient_legend_sits_below_its_panel(run2: Path) -> None:
    from morphq.plotting.coefficient import figure_coefficient

    fig = figure_coefficient(run2)
    renderer = _drawn(fig)
    assert _assert_legends_off_the_data(fig, renderer) == 1


@pytest.fixture(scope="module")
def run1(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A two-level run of one shape parameter (camber)."""
    from plotting_runs import make_run

    problem = '[problem]\nstate = ["camber"]\nlower = [0.0]\nupper = [5.0]\n'
    return make_run(tmp_path_factory.mktemp("plot1"), "one", problem)


def _assert_legends_clear_of_every_panel_and_title(fig: Figure, renderer: Any) -> None:
    """No legend covers any panel or any title of the figure (not only its own panel)."""
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    for legend in legends:
        box = legend.get_window_extent(renderer)
        for ax in fig.axes:
            assert _overlap(box, ax.get_window_extent(renderer)) == 0.0, ax.get_title()
            if ax.get_title():
                assert _overlap(box, ax.title.get_window_extent(renderer)) == 0.0, ax.get_title()


@pytest.mark.parametrize(
    ("name", "legends"),
    # fig6: V of all levels and the policy of all levels ((c), one level, is named by its
    # title); levels: each level's policy; paper view: -V of all levels; coefficient: one
    [("figure_values", 2), ("figure_levels", 2), ("figure_paper_view", 1), ("coefficient", 1)],
)
def test_the_1d_legends_sit_below_their_panels(run1: Path, name: str, legends: int) -> None:
    from morphq.plotting import values
    from morphq.plotting.coefficient import figure_coefficient

    make = figure_coefficient if name == "coefficient" else getattr(values, name)
    fig = make(run1)
    renderer = _drawn(fig)
    assert _assert_legends_off_the_data(fig, renderer) == legends
    _assert_legends_clear_of_every_panel_and_title(fig, renderer)
    for ax in fig.axes:
        legend = ax.get_legend()
        if legend is not None:  # below the panel, not beside it
            assert legend.get_window_extent(renderer).y1 <= ax.get_window_extent(renderer).y0


def _white_edged(ax: Any) -> bool:
    import numpy as np

    return any(
        len(c.get_edgecolor()) and np.allclose(c.get_edgecolor()[:, :3], 1.0)
        for c in ax.collections
    )


def _rings(ax: Any) -> list[Any]:
    """The hollow, black-edged markers of a panel, as their centres."""
    import numpy as np

    return [
        c.get_offsets()
        for c in ax.collections
        if len(c.get_facecolor()) == 0
        and len(c.get_edgecolor())
        and np.allclose(c.get_edgecolor()[:, :3], 0.0)
    ]


@pytest.mark.parametrize("ndim", [1, 2, 3])
def test_the_paper_view_ridge_title_names_what_is_drawn(
    ndim: int, run1: Path, run2: Path, run3: Path
) -> None:
    """Panel (b) says "white" only where a white ridge line is drawn, "ringed" only where the
    nodes on the ridge (within the last level's goal range) are ringed, all of them."""
    import numpy as np

    from morphq.plotting.source import as_run
    from morphq.plotting.values import figure_paper_view

    run = as_run({1: run1, 2: run2, 3: run3}[ndim])
    fig = figure_paper_view(run)
    renderer = _drawn(fig)
    assert _assert_legends_off_the_data(fig, renderer) == (1 if ndim <= 2 else 2)
    _assert_titles_apart_and_on_the_page(fig, renderer)
    (b,) = [ax for ax in fig.axes if ax.get_title().startswith("(b)")]
    title = b.get_title()
    assert ("white" in title) == _white_edged(b) == (ndim == 2), title
    rings = _rings(b)
    assert ("ringed" in title) == bool(rings) == (ndim >= 3), title
    if ndim >= 3:  # every node within the final range once, from the levels' stored values
        gr = run.levels[-1].goal_range
        on = {
            tuple(p)
            for lv in run.levels
            for p, c in zip(lv.nodes, lv.values, strict=True)
            if abs(c - run.config.goal.target) <= gr
        }
        drawn = {tuple(p) for p in np.concatenate(rings)}
        assert on and drawn == {p[:2] for p in on} and len(np.concatenate(rings)) == len(on)
        legend = b.get_legend()
        assert legend is not None and legend.get_texts()[0].get_text().startswith(f"{len(on)} ")


def test_the_3d_coefficient_titles_stay_apart_and_on_the_page(run3: Path) -> None:
    from morphq.plotting.coefficient import figure_coefficient

    fig = figure_coefficient(run3)
    _assert_titles_apart_and_on_the_page(fig, _drawn(fig))
    assert fig.get_suptitle().startswith("lift coefficient")


def test_the_3d_pseudogoal_crosses_are_larger_than_the_value_dots_they_sit_on(run3: Path) -> None:
    import numpy as np

    from morphq.plotting.values import figure_values

    for ax in figure_values(run3).axes[:3]:  # the V panels; the policy's crosses are black
        crosses = [c for c in ax.collections if np.allclose(c.get_edgecolor()[:, :3], (1, 0, 0))]
        dots = [c for c in ax.collections if c.get_array() is not None]
        assert crosses and dots
        assert min(c.get_sizes().min() for c in crosses) > 2 * max(
            d.get_sizes().max() for d in dots
        )
