"""Helpers shared by the figure modules: labels, colours, axes, panel letters, limits, a
level's region drawn on a panel, a legend below a panel.

Nothing here calls ``pyplot``: figures are plain :class:`matplotlib.figure.Figure` objects,
built without a display and without global state.
"""

from __future__ import annotations

import itertools
import string
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from numpy.typing import NDArray

if TYPE_CHECKING:  # pragma: no cover
    from morphq.plotting.source import Level, Run

#: Axis label, with its unit, of each state parameter.
AXIS_LABELS: dict[str, str] = {
    "thickness": "thickness t (% chord)",
    "camber": "maximum camber m (% chord)",
    "camber_pos": "location of maximum camber p (% chord)",
    "incidence": "angle of attack $\\alpha$ (deg)",
}
SHORT = {"thickness": "t", "camber": "m", "camber_pos": "p", "incidence": "$\\alpha$"}
_COEFFICIENT = {"cl": "lift coefficient $c_l$", "cm": "pitching moment coefficient $c_{m,c/4}$"}
_COEF_SYMBOL = {"cl": "$c_l$", "cm": "$c_m$"}

#: Colour of the success threshold and other reference lines drawn over the data.
REFERENCE = "#d62728"


def axis_label(name: str) -> str:
    """Axis label with unit of a state parameter (e.g. ``thickness t (% chord)``)."""
    return AXIS_LABELS.get(name, name)


def level_color(level: int) -> str:
    """The colour of a level (1-based) in every figure."""
    return f"C{(level - 1) % 10}"


def new_axes(ax: Axes | None, figsize: tuple[float, float] = (6.4, 4.8)) -> tuple[Figure, Axes]:
    """``ax`` and its figure, or a new figure with one axes."""
    if ax is not None:
        return ax.get_figure(root=True), ax  # type: ignore[return-value]
    fig = Figure(figsize=figsize, layout="constrained")
    return fig, fig.add_subplot()


def coefficient_names(run: Run) -> tuple[str, str, float]:
    """(long name, symbol, target) of the run's goal coefficient."""
    c = run.config.goal.coefficient  # the airfoil's cl or cm, or a user's objective's name
    symbol = _COEF_SYMBOL.get(c, f"${c}$")
    return _COEFFICIENT.get(c, f"objective value {symbol}"), symbol, float(run.config.goal.target)


def action_names(state: Iterable[str]) -> list[str]:
    """Names of the 2N moves, column order of the neighbour table: -t, +t, -m, +m, ..."""
    return [f"{s}{SHORT.get(p, p)}" for p in state for s in ("-", "+")]


def pairs(n: int) -> list[tuple[int, int]]:
    """Every pair of state axes (projections of an N >= 3 state)."""
    return list(itertools.combinations(range(n), 2))


def inside(points: NDArray[np.float64], region: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Rows of ``points`` inside the box ``region`` (2, N), bounds included."""
    return np.all((points >= region[0]) & (points <= region[1]), axis=1)


def finest_mask(run: Run, j: int) -> NDArray[np.bool_]:
    """Nodes of level index j (0-based) not covered by the region of the next level."""
    level = run.levels[j]
    if j + 1 < len(run.levels):
        return ~inside(level.nodes, run.levels[j + 1].region)
    return np.ones(level.nodes.shape[0], dtype=bool)


def label_axes(ax: Axes, run: Run, pair: tuple[int, int]) -> None:
    """Label the two state axes ``pair``."""
    ax.set_xlabel(axis_label(run.state[pair[0]]))
    ax.set_ylabel(axis_label(run.state[pair[1]]))


def box_limits(ax: Axes, box: NDArray[np.float64], pair: tuple[int, int]) -> None:
    """Limit ``ax`` to the box (2, N) on the axes ``pair``, padded by 2 %."""
    lo, hi = box
    pad = 0.02 * (hi - lo)
    ax.set_xlim(lo[pair[0]] - pad[pair[0]], hi[pair[0]] + pad[pair[0]])
    ax.set_ylim(lo[pair[1]] - pad[pair[1]], hi[pair[1]] + pad[pair[1]])


def level_name(level: Level) -> str:
    """``level 2``, with a note on a line of its own when the level was not learned (so that
    a panel's title stays as narrow as its panel)."""
    reason = level.stop_reason
    unlearned = {"no_pseudogoals": "no pseudogoals, not learned", "all_goal": "all pseudogoals"}
    return f"level {level.level}" + (f"\n({unlearned[reason]})" if reason in unlearned else "")


def letter_panels(axes: Iterable[Axes], start: int = 0) -> None:
    """Prefix the titles of ``axes`` with (a), (b), ... in order: unique letters in a figure.

    A title that already starts with a letter in parentheses has it replaced.
    """
    for k, ax in enumerate(axes):
        title = ax.get_title()
        if len(title) >= 3 and title[0] == "(" and title[2] == ")":
            title = title[3:].lstrip()
        ax.set_title(f"({string.ascii_lowercase[(start + k) % 26]}) {title}")


def region_patch(
    ax: Axes, region: NDArray[np.float64], pair: tuple[int, int] = (0, 1), **style: object
) -> None:
    """Draw the box ``region`` (rows lower, upper) of axes ``pair`` on ``ax`` as a rectangle
    in ``style`` (Matplotlib's patch keywords: ``fill``, ``ec``, ``ls``, ``zorder`` ...)."""
    a, b = pair
    lo, hi = region
    ax.add_patch(Rectangle((lo[a], lo[b]), hi[a] - lo[a], hi[b] - lo[b], **style))  # type: ignore[arg-type]


def legend_below(
    ax: Axes, handles: Sequence[Artist], *, ncols: int, y: float, **style: object
) -> None:
    """The panel's legend centred below it (its top at axes fraction ``y`` < 0): where the
    data fill the panel, so that any corner inside would cover some."""
    ax.legend(
        handles=handles,
        loc="upper center",
        bbox_to_anchor=(0.5, y),
        ncols=ncols,
        **style,
    )


def missing_glyphs(texts: Iterable[str]) -> str:
    """The characters of ``texts`` that no font matplotlib draws text with has (in order,
    once each): matplotlib draws them as boxes, with a warning per character.

    Examples
    --------
    >>> missing_glyphs(["cruise", "climb 2"])
    ''
    """
    from matplotlib.font_manager import FontProperties, fontManager
    from matplotlib.ft2font import FT2Font

    try:  # the fonts of the default family with matplotlib's fallback (matplotlib >= 3.6)
        paths = [str(p) for p in fontManager._find_fonts_by_props(FontProperties())]
    except AttributeError:  # pragma: no cover - an older matplotlib
        from matplotlib.font_manager import findfont

        paths = [findfont(FontProperties())]
    covered: set[int] = set()
    for path in paths:
        covered.update(FT2Font(path).get_charmap())
    chars = dict.fromkeys(c for text in texts for c in text if c.isprintable() and c != " ")
    return "".join(c for c in chars if ord(c) not in covered)
