"""Figures across the seeds of a study (``morphq study``), from its directory alone.

- :func:`figure_study_success`: success against the level's episodes, one panel per level:
  the median over seeds, the interquartile band and the min-max band, and the share of runs
  still learning that level. A run whose level stopped keeps its last success (its policy no
  longer changes), so the bands describe every run at every episode.
- :func:`figure_study_distributions`: the distribution over seeds of the end-to-end success,
  of the episodes each level used (beside the paper's), of the first pause at the threshold
  per level, and of the total episodes (beside the paper's 3000).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import NDArray

from morphq.plotting._common import REFERENCE, letter_panels, level_color
from morphq.plotting.paper import PAPER_LEVEL_EPISODES
from morphq.plotting.source import StudyRuns

__all__ = [
    "figure_study_distributions",
    "figure_study_success",
    "study_figures",
    "study_makers",
    "success_grid",
]


def _n_levels(study: StudyRuns) -> int:
    return max((len(s.get("levels", [])) for s in study.summaries), default=0)


def success_grid(
    study: StudyRuns, level: int
) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.bool_]]:
    """Pause episodes of ``level`` (1-based) and each run's success there, carried forward.

    Returns
    -------
    episodes : (p,) int64
        Every pause episode any run reached in that level.
    success : (runs, p) float64
        A run's success at each pause; after its level stopped, its last success; nan for a
        run that never reached the level.
    learning : (runs, p) bool
        Whether the run was still learning the level at that pause.
    """
    per_run = []
    for h in study.histories:
        m = h["level"] == level
        per_run.append((h["episode"][m], h["success"][m]))
    episodes = np.unique(np.concatenate([e for e, _ in per_run])) if per_run else np.zeros(0)
    success = np.full((len(per_run), episodes.size), np.nan)
    learning = np.zeros((len(per_run), episodes.size), dtype=bool)
    for r, (e, s) in enumerate(per_run):
        if e.size == 0:
            continue
        k = np.searchsorted(e, episodes, side="right") - 1  # last pause at or before
        ok = k >= 0
        success[r, ok] = s[k[ok]]
        learning[r] = episodes <= e.max()
    return episodes.astype(np.int64), success, learning


def _success_panel(study: StudyRuns, level: int, ax: Axes, threshold: float) -> None:
    x, s, learning = success_grid(study, level)
    c = level_color(level)
    pct = 100 * s
    if x.size:
        lo, q1, med, q3, hi = np.nanpercentile(pct, [0, 25, 50, 75, 100], axis=0)
        ax.fill_between(x, lo, hi, color=c, alpha=0.15, lw=0, label="min-max over seeds")
        ax.fill_between(x, q1, q3, color=c, alpha=0.4, lw=0, label="interquartile range")
        ax.plot(x, med, "-", color=c, lw=1.8, label="median")
        ax.step(
            x,
            100 * learning.mean(axis=0),
            where="post",
            color="0.35",
            lw=1.0,
            ls="-.",
            label="runs still learning (%)",
        )
    ax.axhline(
        100 * threshold,
        color=REFERENCE,
        ls="--",
        lw=1.1,
        zorder=5,
        label=f"threshold {100 * threshold:g} %",
    )
    ax.set_ylim(-2, 103)
    ax.set_xlim(left=0)
    ax.set_xlabel("episodes of this level")
    ax.grid(True, alpha=0.3)
    runs = int(np.isfinite(s).any(axis=1).sum()) if x.size else 0
    ax.set_title(f"level {level} ({runs} runs)", fontsize="medium")


def figure_study_success(study: StudyRuns) -> Figure:
    """Greedy success against the level's episodes across seeds, one panel per level."""
    m = _n_levels(study)
    threshold = float(study.doc.get("config", {}).get("stopping", {}).get("success", 0.98))
    fig = Figure(figsize=(max(11.0, 3.7 * m), 4.8), layout="constrained")
    axes = list(fig.subplots(1, max(m, 1), sharey=True, squeeze=False)[0])
    for j, ax in enumerate(axes, start=1):
        _success_panel(study, j, ax, threshold)
    axes[0].set_ylabel("greedy success (%)")
    # below the panels: in a corner it covered the runs still learning, which fall to 0
    handles, _ = axes[0].get_legend_handles_labels()
    fig.legend(
        handles=handles, loc="outside lower center", ncols=5, fontsize="small", frameon=False
    )
    letter_panels(axes)
    fig.suptitle(
        f"success of the greedy policy across {len(study.seeds)} seeds "
        "(a stopped run keeps its last value)"
    )
    return fig


def _values(study: StudyRuns, key: str, level: int | None = None) -> NDArray[np.float64]:
    out = []
    for s in study.summaries:
        src = (
            s.get(key)
            if level is None
            else (s["levels"][level - 1].get(key) if level <= len(s.get("levels", [])) else None)
        )
        out.append(np.nan if src is None else float(src))
    return np.asarray(out, dtype=np.float64)


_E2E = (
    ("end_to_end_success", "end to end", "C0"),
    ("end_to_end_exact", "end to end, exact", "C3"),
    ("end_to_end_last_level", "by the last level's own policy", "C2"),
)


def _e2e_panels(study: StudyRuns, sub: Figure) -> list[Axes]:
    """One histogram per end-to-end figure present, each on its own success range."""
    present = []
    for key, label, color in _E2E:
        v = 100 * _values(study, key)
        if np.isfinite(v).any():
            present.append((key, label, color, v))
    axes = list(sub.subplots(max(len(present), 1), 1, squeeze=False)[:, 0])
    for ax, (_key, label, color, v) in zip(axes, present, strict=False):
        ok = np.isfinite(v)
        worst = int(np.nanargmin(v))
        seed = study.seeds[worst]
        lo = float(np.nanmin(v))
        bins = np.linspace(lo - 1e-9, 100, 31) if lo < 100 else np.array([99.9, 100.0])
        ax.hist(v[ok], bins=bins, color=color, alpha=0.75)
        ax.set_xlim(min(lo, 99.9) - 0.02 * (100 - min(lo, 99.9)), 100.0 + 0.02 * (100 - lo + 0.1))
        ax.set_title(
            f"{label}\nmedian {np.nanmedian(v):.2f} %, worst {lo:.2f} % (seed {seed})",
            fontsize="small",
        )
        ax.set_ylabel("runs")
    axes[-1].set_xlabel("success (%)")
    sub.suptitle("end-to-end success over seeds", fontsize="medium")
    return axes[: max(len(present), 1)]


def _per_level_box(study: StudyRuns, ax: Axes, key: str, paper: tuple[int, ...] | None) -> None:
    m = _n_levels(study)
    data = [_values(study, key, j) for j in range(1, m + 1)]
    shown = [d[np.isfinite(d)] for d in data]
    ax.boxplot(shown, positions=range(1, m + 1), widths=0.5, showfliers=False)
    ax.margins(y=0.12)  # room above the data for the "k never" notes
    rng = np.random.default_rng(0)  # jitter only: the figure is the same every time
    for j, d in enumerate(shown, start=1):
        ax.scatter(
            j + rng.uniform(-0.18, 0.18, d.size),
            d,
            s=6,
            color=level_color(j),
            alpha=0.5,
            lw=0,
            zorder=3,
        )
        never = int(np.isnan(data[j - 1]).sum())
        if never and not d.size:  # no run reached it: say so where its box would be
            ax.axvspan(j - 0.3, j + 0.3, color="0.92", zorder=0)
            _never_note(ax, j, f"never\n(all {never} runs)", 0.5, va="center", color="0.3")
        elif never:  # runs that never reached the threshold (or the level): written at the top
            _never_note(ax, j, f"{never} never", 0.97, va="top")
    if paper is not None:
        k = min(m, len(paper))
        ax.plot(range(1, k + 1), paper[:k], "D", color=REFERENCE, ms=7, label="paper (Fig. 5)")
        ax.legend(fontsize="small")
    ax.set_xticks(range(1, m + 1), [f"level {j}" for j in range(1, m + 1)])
    ax.set_ylabel("episodes")


def _never_note(ax: Axes, j: int, text: str, y: float, **style: Any) -> None:
    """A note centred on level ``j``'s box at height ``y`` (a fraction of the panel's)."""
    ax.annotate(
        text, (j, y), xycoords=("data", "axes fraction"), ha="center", fontsize="small", **style
    )


def _total_panel(study: StudyRuns, ax: Axes) -> None:
    v = _values(study, "total_episodes")
    v = v[np.isfinite(v)]
    if v.size:
        ax.hist(v, bins=min(30, max(5, np.unique(v).size)), color="C0", alpha=0.7)
    ax.axvline(3000, color=REFERENCE, ls="--", lw=1.2, label="paper: 3000")
    ax.set_xlabel("total episodes over all levels")
    ax.set_ylabel("runs")
    ax.legend(fontsize="small")
    ax.set_title("total episodes over seeds")


def figure_study_distributions(study: StudyRuns) -> Figure:
    """(a) end-to-end success, (b) episodes per level, (c) first pause at the threshold per
    level, (d) total episodes: distributions over the study's seeds."""
    fig = Figure(figsize=(12, 9), layout="constrained")
    subs = list(np.asarray(fig.subfigures(2, 2)).ravel())
    a = _e2e_panels(study, subs[0])
    b, c, d = (sf.add_subplot() for sf in subs[1:])
    _per_level_box(study, b, "episodes", PAPER_LEVEL_EPISODES)
    b.set_title("episodes used per level")
    _per_level_box(study, c, "first_success_episode", None)
    c.set_title("first pause at the success threshold")
    _total_panel(study, d)
    letter_panels([*a, b, c, d])
    return fig


def study_makers(study: StudyRuns) -> list[tuple[str, Callable[[], Figure]]]:
    """The across-seed figures as (file stem, a function that draws it)."""
    return [
        ("study_success", functools.partial(figure_study_success, study)),
        ("study_distributions", functools.partial(figure_study_distributions, study)),
    ]


def study_figures(study: StudyRuns) -> dict[str, Figure]:
    """The across-seed figures, keyed by file stem."""
    return {
        "study_success": figure_study_success(study),
        "study_distributions": figure_study_distributions(study),
    }
