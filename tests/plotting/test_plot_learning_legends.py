"""The stopping-test legends of fig5_learning and convergence lie below their panels' axis
labels, off every panel and title, for runs of 1, 2 and 3 levels of 1, 2 and 3 state axes, and
for a run whose success stays low (inside a panel's lower right corner a legend covers it)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.legend import Legend
from test_plot_defects import _drawn, _overlap

from morphq.cli import main
from morphq.plotting.learning import figure_convergence, figure_learning, level_lines
from morphq.plotting.source import as_run, history

#: Each state's problem table (N = 1, 2 and 3 axes); N = 2 is the paper's (the default).
_PROBLEMS = {
    1: '[problem]\nstate = ["camber"]\nlower = [0.0]\nupper = [5.0]\n',
    2: "",
    3: '[problem]\nstate = ["thickness", "camber", "incidence"]\n'
    "lower = [10.0, 0.0, 0.0]\nupper = [18.0, 5.0, 4.0]\n",
}


def _learn(tmp: Path, name: str, text: str) -> Path:
    cfg = tmp / f"{name}.toml"
    cfg.write_text(f'name = "{name}"\n{text}')
    out = tmp / name
    assert main(["learn", "--config", str(cfg), "--out", str(out), "--seed", "0", "-q"]) == 0
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """A tiny run of ``levels`` levels and ``ndim`` state axes, learned once when first asked."""
    tmp = tmp_path_factory.mktemp("legends")
    made: dict[tuple[int, int], Path] = {}

    def get(levels: int, ndim: int) -> Path:
        if (levels, ndim) not in made:
            nodes = [40, 60, 80][:levels]
            text = _PROBLEMS[ndim] + f"[grid]\nnodes = {nodes}\n[multiresolution]\n"
            text += f"levels = {levels}\n[learning]\nepisodes = 100\n"
            text += "[stopping]\npause_every = 25\nrollouts = 100\n[aero]\npanels = 40\n"
            made[levels, ndim] = _learn(tmp, f"l{levels}n{ndim}", text)
        return made[levels, ndim]

    return get


@pytest.fixture(scope="module")
def low(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A run whose success stays low: 5 steps an episode, 40 episodes a level (level 1 at
    10-18 % at every pause, level 2 at 26-54 %): the curve runs along the panel's foot."""
    text = "[grid]\nnodes = [200, 60]\n[multiresolution]\nlevels = 2\n[learning]\n"
    text += "episodes = 40\nmax_steps = 5\n[stopping]\npause_every = 4\nrollouts = 100\n"
    text += "[aero]\npanels = 40\n"
    return _learn(tmp_path_factory.mktemp("low"), "low", text)


def _legends(fig: Figure) -> list[Legend]:
    """Every legend of the figure: the panels', the subfigures' and the figure's own."""
    out = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    out += [lg for sub in fig.subfigs for lg in sub.legends] + list(fig.legends)
    return out  # type: ignore[return-value]


def _assert_clear(fig: Figure, renderer: Any) -> None:
    """No legend covers a panel, a title or an axis label, and every legend is on the page."""
    page = fig.bbox
    for legend in _legends(fig):
        box = legend.get_window_extent(renderer)
        assert page.x0 <= box.x0 and box.x1 <= page.x1 and page.y0 <= box.y0, box
        for ax in fig.axes:
            what = ax.get_title() or ax.get_xlabel()
            assert _overlap(box, ax.get_window_extent(renderer)) == 0.0, what
            for text in (ax.title, ax.xaxis.label, ax.yaxis.label):
                if text.get_text():
                    assert _overlap(box, text.get_window_extent(renderer)) == 0.0, what


def _assert_success_legends_below(fig: Figure, renderer: Any, levels: int) -> None:
    """One legend under the first success panel (its four entries, or three without a star),
    and one under each other panel with a star, each below its own panel's axis label."""
    panels = [ax for ax in fig.axes if level_lines(ax)]
    assert len(panels) == levels
    first = panels[0].get_legend()
    assert first is not None
    texts = [t.get_text() for t in first.get_texts()]
    assert texts[:2] == ["95 % interval", "greedy success"] and texts[-1].startswith("threshold")
    with_legend = [ax for ax in panels if ax.get_legend() is not None]
    stars = [ax for ax in panels[1:] if any(ln.get_marker() == "*" for ln in ax.get_lines())]
    assert with_legend == [panels[0], *stars]
    for ax in with_legend:
        box = ax.get_legend().get_window_extent(renderer)  # type: ignore[union-attr]
        assert box.y1 <= ax.xaxis.label.get_window_extent(renderer).y0, ax.get_title()


@pytest.mark.parametrize("ndim", [1, 2, 3])
@pytest.mark.parametrize("levels", [1, 2, 3])
def test_the_stopping_test_legends_sit_below_their_panels(
    runs: Any, levels: int, ndim: int
) -> None:
    run = as_run(runs(levels, ndim))
    assert len(run.levels) == levels and len(run.state) == ndim
    fig = figure_learning(run)
    renderer = _drawn(fig)
    _assert_clear(fig, renderer)
    _assert_success_legends_below(fig, renderer, levels)
    fig = figure_convergence(run)
    renderer = _drawn(fig)
    _assert_clear(fig, renderer)
    _assert_success_legends_below(fig, renderer, levels)
    change = [ax for ax in fig.axes if ax.get_title().endswith("direct policy comparison")]
    assert len(change) == levels
    legend = change[0].get_legend()  # the first delta_pi panel's, below its axis label
    assert legend is not None and [ax.get_legend() for ax in change[1:]] == [None] * (levels - 1)
    box = legend.get_window_extent(renderer)
    assert box.y1 <= change[0].xaxis.label.get_window_extent(renderer).y0


@pytest.mark.parametrize("make", [figure_learning, figure_convergence])
def test_a_low_success_curve_is_not_under_a_legend(low: Path, make: Any) -> None:
    run = as_run(low)
    h = history(run)
    assert max(h["success"][h["level"] == 1]) < 0.3  # the fixture: success stays low
    fig = make(run)
    renderer = _drawn(fig)
    for ax in fig.axes:
        for line in level_lines(ax):  # every pause's point, in pixels, outside every legend
            points = ax.transData.transform(np.column_stack(line.get_data()))
            for legend in _legends(fig):
                box = legend.get_window_extent(renderer)
                inside = (
                    (points[:, 0] >= box.x0)
                    & (points[:, 0] <= box.x1)
                    & (points[:, 1] >= box.y0)
                    & (points[:, 1] <= box.y1)
                )
                assert not inside.any(), ax.get_title()
    _assert_clear(fig, renderer)
