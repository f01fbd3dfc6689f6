"""A goal set's figures and report (``morphq learn --goals``): every goal at a glance.

A goal-set directory holds one run per goal (``goal_000/`` ...) over one shared level-1 node set,
and a summary.json of ``kind = "goal_set"``. From it alone:

- :func:`figure_goal_set` -- (a) end-to-end success, (b) episodes per level and (c) the
  aerodynamic evaluations each goal added, across the range of goals; a goal whose last level
  ran out of its episode budget (:func:`flagged_goals`) is marked in every panel;
- :func:`figure_goal_set_nodes` -- the shared level-1 graph with each goal's finer nodes,
  coloured by its requirement (the nodes read through the run store, :func:`goal_level_nodes`);
- :func:`build_goal_set_report` -- one HTML page with both figures, a table of the goals
  (flags, success, episodes, evaluations) and a link to each goal's own report.
"""

from __future__ import annotations

import datetime as _dt
import functools
import html
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray

from morphq.plotting._common import REFERENCE, letter_panels, level_color
from morphq.plotting.html import cell, figure_html, page, pct, table

__all__ = [
    "build_goal_set_report",
    "figure_goal_set",
    "figure_goal_set_nodes",
    "flagged_goals",
    "goal_level_nodes",
    "goal_set_makers",
    "is_goal_set",
    "read_goal_set",
]


def is_goal_set(path: str | Path) -> bool:
    """Whether ``path`` is a goal-set directory (its summary.json has ``kind = "goal_set"``)."""
    summary = Path(path) / "summary.json"
    if not summary.is_file():
        return False
    try:
        return json.loads(summary.read_text(encoding="utf-8")).get("kind") == "goal_set"
    except (json.JSONDecodeError, AttributeError, UnicodeDecodeError):
        return False


def read_goal_set(path: str | Path) -> dict[str, Any]:
    """The goal set's summary.json, read by the run store's checked reader (every entry
    cross-checked against its goal directory), its goals in ascending order of their
    requirement (goals learned on demand are appended to the set in the order they came)."""
    from morphq.experiment.goalset_summary import read_goal_set as read_checked

    if not is_goal_set(path):
        raise ValueError(f"{str(path)!r} is not a goal-set directory (morphq learn --goals)")
    doc = dict(read_checked(path)[0])
    names = list(doc["requirement"])
    doc["goals"] = sorted(
        doc["goals"], key=lambda g: tuple(float(g["requirement"][k]) for k in names)
    )
    return doc


def flagged_goals(summary: dict[str, Any]) -> list[int]:
    """Indices (in ``summary["goals"]``) of the goals whose last level stopped on its budget."""
    return [
        k
        for k, g in enumerate(summary["goals"])
        if g.get("levels") and g["levels"][-1].get("stop_reason") == "budget"
    ]


def _axis(summary: dict[str, Any]) -> tuple[str, NDArray[np.float64]]:
    """The requirement's first name and each goal's value of it (the x axis)."""
    name = summary["requirement"][0]
    return name, np.array([float(g["requirement"][name]) for g in summary["goals"]])


def figure_goal_set(summary: dict[str, Any]) -> Figure:
    """Success, episodes per level and evaluations of every goal, across the range."""
    name, x = _axis(summary)
    goals = summary["goals"]
    flagged = flagged_goals(summary)
    fig = Figure(figsize=(11, 7.5), layout="constrained")
    a, b, c = fig.subplots(3, 1, sharex=True)
    e2e = 100 * np.array(
        [np.nan if g["end_to_end_success"] is None else g["end_to_end_success"] for g in goals],
        dtype=np.float64,
    )
    a.plot(x, e2e, "o-", color="C0", ms=4, label="end to end")
    last = 100 * np.array([g.get("end_to_end_last_level") or np.nan for g in goals])
    a.plot(x, last, "s--", color="C2", ms=3, lw=0.8, label="by the last level's own policy")
    a.set_ylabel("success (%)")
    a.set_title(f"{len(goals)} goals of {name}; final goal range ±{summary['final_goal_range']:g}")
    m = max(len(g["levels"]) for g in goals)
    width = 0.8 * (float(np.min(np.diff(np.sort(x)))) if x.size > 1 else 1.0)
    bottom = np.zeros(x.size)
    for j in range(m):
        eps = np.array([g["levels"][j]["episodes"] if j < len(g["levels"]) else 0 for g in goals])
        b.bar(x, eps, width=width, bottom=bottom, color=level_color(j + 1), label=f"level {j + 1}")
        bottom += eps
    b.set_ylabel("episodes")
    b.set_title("episodes per level")
    c.bar(
        x,
        [g["aero_evaluations"] for g in goals],
        width=width,
        color="0.5",
        label="new aerodynamic evaluations",
    )
    c.set_ylabel("evaluations")
    c.set_title("aerodynamic evaluations each goal added (the rest shared)")
    c.set_xlabel(f"goal {name}")
    for ax in (a, b, c):
        for k in flagged:
            ax.axvspan(
                x[k] - width / 2, x[k] + width / 2, color=REFERENCE, alpha=0.15, lw=0, gid="flagged"
            )
        ax.grid(True, alpha=0.3)
    if flagged:
        a.plot([], [], "s", color=REFERENCE, alpha=0.3, label="last level out of budget")
    for ax in (a, b, c):  # beside each panel: the points fill the range
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    letter_panels([a, b, c])
    return fig


def goal_level_nodes(root: str | Path, summary: dict[str, Any]) -> list[list[NDArray[np.float64]]]:
    """Each goal's nodes, level by level (in the order of ``summary["goals"]``), each goal's
    run read back by :func:`morphq.plotting.source.as_run` (every file checked).

    Raises
    ------
    FileNotFoundError, ValueError
        A goal directory or one of its files is missing or damaged (one line naming it).
    """
    from morphq.plotting.source import as_run

    return [
        [
            np.asarray(level.nodes, dtype=np.float64)
            for level in as_run(Path(root) / g["dir"]).levels
        ]
        for g in summary["goals"]
    ]


def figure_goal_set_nodes(
    root: str | Path,
    summary: dict[str, Any],
    nodes: list[list[NDArray[np.float64]]] | None = None,
) -> Figure:
    """The shared level-1 graph (grey) and each goal's finer nodes, coloured by its goal.

    ``nodes``: :func:`goal_level_nodes` of the set, read here when not given."""
    from matplotlib import colormaps
    from matplotlib.colors import Normalize

    levels = goal_level_nodes(root, summary) if nodes is None else nodes
    name, x = _axis(summary)
    state = summary["state"]
    fig = Figure(figsize=(8, 6), layout="constrained")
    ax = fig.add_subplot()
    if levels and levels[0]:
        first = levels[0][0]
        y0 = first[:, 1] if first.shape[1] > 1 else np.zeros(first.shape[0])
        ax.scatter(first[:, 0], y0, s=14, color="0.55", label="level 1 (shared)", zorder=3)
    cmap, norm = colormaps["viridis"], Normalize(float(x.min()), float(x.max()) or 1.0)
    for goal_levels, value in zip(levels, x, strict=True):
        for j, level in enumerate(goal_levels[1:], start=2):
            y = level[:, 1] if level.shape[1] > 1 else np.zeros(level.shape[0])
            ax.scatter(level[:, 0], y, s=4 / (j - 1), color=cmap(norm(value)), lw=0, zorder=2)
    fig.colorbar(cmap_mappable(cmap, norm), ax=ax, label=f"goal {name} (levels 2 and up)")
    ax.set_xlabel(state[0])
    ax.set_ylabel(state[1] if len(state) > 1 else "")
    ax.set_title("the shared level-1 nodes and each goal's finer nodes")
    ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.06), fontsize="small")
    return fig


def cmap_mappable(cmap: Any, norm: Any) -> Any:
    """A ScalarMappable of ``cmap`` and ``norm`` for a colour bar."""
    from matplotlib.cm import ScalarMappable

    return ScalarMappable(norm=norm, cmap=cmap)


def goal_set_makers(root: str | Path) -> list[tuple[str, Callable[[], Figure]]]:
    """The goal set's figures as (file stem, a function that draws it); every file they draw
    from is read (and checked) here, before any is drawn."""
    summary = read_goal_set(root)
    nodes = goal_level_nodes(root, summary)
    return [
        ("goal_set", functools.partial(figure_goal_set, summary)),
        ("goal_set_nodes", functools.partial(figure_goal_set_nodes, root, summary, nodes)),
    ]


def _goal_rows(root: Path, summary: dict[str, Any], reports: dict[str, str]) -> list[list[str]]:
    flagged = set(flagged_goals(summary))
    rows = []
    for k, g in enumerate(summary["goals"]):
        req = ", ".join(f"{n} = {v:g}" for n, v in g["requirement"].items())
        episodes = " + ".join(str(lv["episodes"]) for lv in g["levels"])
        stop = g["levels"][-1]["stop_reason"] if g["levels"] else "-"
        rows.append(
            [
                req,
                "last level out of budget" if k in flagged else "",
                pct(g["end_to_end_success"]),
                f"{episodes} = {g['total_episodes']}",
                stop,
                cell(g["aero_evaluations"]),
                reports.get(g["dir"], ""),
            ]
        )
    return rows


def build_goal_set_report(
    root: str | Path, goal_report: Callable[[Path], Path] | None = None
) -> str:
    """The goal set's HTML report: its figures, a table of the goals, links to their reports.

    ``goal_report(goal_dir)`` writes one goal's own report and returns its path (the command
    passes the run report's writer); without it only reports already written are linked.
    """
    from morphq._version import __version__

    root = Path(root)
    summary = read_goal_set(root)
    reports: dict[str, str] = {}
    for g in summary["goals"]:
        path = root / g["dir"] / "report.html"
        if goal_report is not None and not path.is_file():
            path = goal_report(root / g["dir"])
        if path.is_file():
            reports[g["dir"]] = f"{g['dir']}/{path.name}"
    figures = "".join(
        figure_html(make(), stem, caption, f"morphq plot {root}")
        for (stem, make), caption in zip(
            goal_set_makers(root),
            (
                "success, episodes per level and new evaluations of every goal; shaded: the last "
                "level ran out of its episode budget",
                "the shared level-1 nodes and each goal's finer nodes",
            ),
            strict=True,
        )
    )
    rows = _goal_rows(root, summary, reports)
    head = (
        "goal",
        "flag",
        "end to end",
        "episodes per level = total",
        "last level stop",
        "new evaluations",
        "report",
    )
    body = table(head, rows)
    for link in reports.values():  # the report column as links
        quoted = html.escape(link)
        body = body.replace(f"<td>{quoted}</td>", f'<td><a href="{quoted}">report</a></td>', 1)
    flagged = flagged_goals(summary)
    now = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    title = f"morphq goal-set report: {summary.get('name', 'goals')}, {summary['n_goals']} goals"
    meta = (
        f"<p class=meta>{html.escape(str(root))}; morphq {html.escape(__version__)}; "
        f"generated {now}</p>"
    )
    note = (
        f"<p class=bad>{len(flagged)} goal(s) whose last level ran out of its episode budget: "
        + html.escape(", ".join(f"{_axis(summary)[1][k]:g}" for k in flagged))
        + "</p>"
        if flagged
        else "<p>Every goal's last level stopped by its stopping tests.</p>"
    )
    totals = (
        f"<p>end-to-end success min {pct(summary['end_to_end_min'])}, mean "
        f"{pct(summary['end_to_end_mean'])}; {cell(summary['aero_evaluations'])} aerodynamic "
        f"evaluations for the set, {cell(summary['separate_runs_aero_evaluations'])} for "
        "separate runs of the same nodes.</p>"
    )
    return page(
        title,
        f"<h1>{html.escape(title)}</h1>{meta}{totals}{note}<h2 id=goals>Goals</h2>{body}"
        f"<h2 id=figures>Figures</h2>{figures}",
    )
