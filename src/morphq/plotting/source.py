"""The one place the figures read a run: :func:`as_run`.

Every figure function takes a :data:`Run`, the one result type
:class:`~morphq.learn.records.ExperimentResult` (a run in memory, or a run directory read back
by :func:`morphq.experiment.results.load_result`), and uses its ``config``, ``state``,
``domain`` and ``levels`` (each a :class:`~morphq.learn.records.LevelResult` with its arrays
and figures), with :func:`greedy` for a level's greedy policy, :func:`history` for the pauses as
columns and :func:`summary` for the figures of summary.json. Studies are read by :func:`read_study` (the
small per-seed files only).
"""

from __future__ import annotations

import json
import sys
import weakref
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeAlias

import numpy as np
from numpy.typing import NDArray

from morphq.experiment.results import load_result
from morphq.learn.records import ExperimentResult, LevelResult

__all__ = [
    "Level",
    "Run",
    "RunLike",
    "StudyRuns",
    "as_run",
    "greedy",
    "history",
    "is_study",
    "read_study",
    "summary",
]

#: A run as the figures read it: the one result type.
Run: TypeAlias = ExperimentResult[Any]
#: One level of a :data:`Run`.
Level: TypeAlias = LevelResult
#: What the figure builders (``figure_*``, ``run_figures``) accept: a result (in memory or
#: loaded) or a run directory's path.
RunLike: TypeAlias = "ExperimentResult[Any] | str | Path"


def as_run(run: RunLike) -> Run:
    """A run for the figures: a result as it is, or a run directory read back as one.

    Raises
    ------
    FileNotFoundError, ValueError
        From :func:`morphq.experiment.results.load_result`: not a finished run directory, or
        a malformed file.
    """
    if isinstance(run, ExperimentResult):
        return run
    return load_result(run)


#: each level's greedy policy, computed once per process (a forked worker inherits them)
_GREEDY: weakref.WeakKeyDictionary[LevelResult, NDArray[np.int64]] = weakref.WeakKeyDictionary()


def greedy(level: Level) -> NDArray[np.int64]:
    """The level's greedy policy pi(s) (eq. (6)): the actions of
    :meth:`~morphq.learn.records.LevelResult.greedy_action`, -1 where every move is noted.

    Computed once per level and process (a figure asks for it several times); the array
    returned is read-only. A level of a saved run is small enough for the NumPy path of
    :func:`morphq.learn.qlearning.greedy_policy`, so drawing a run never loads numba.
    """
    action = _GREEDY.get(level)
    if action is None:
        action = level.greedy_action()
        action.flags.writeable = False
        _GREEDY[level] = action
    return action


def history(run: Run) -> dict[str, NDArray[Any]]:
    """The run's pauses as history.csv's columns (column name -> array, one entry per pause),
    exactly as :func:`morphq.experiment.store.layout.history_rows` writes them."""
    from morphq.experiment.store.layout import history_rows

    records = [r for lv in run.levels for r in lv.history]
    rows = history_rows(records, {int(lv.level): int(lv.episodes) for lv in run.levels})
    ints = {"level", "episode", "total_episode", "q_updates"}
    columns = list(rows[0]) if rows else ["level", "episode", "policy_change", "success"]
    return {
        c: np.array([r[c] for r in rows], dtype=np.int64 if c in ints else np.float64)
        for c in columns
    }


def summary(run: Run) -> dict[str, Any]:
    """The run's summary.json figures, as :func:`morphq.experiment.store.layout.summary_dict`
    writes them."""
    from morphq.experiment.store.layout import summary_dict

    return summary_dict(run)


STUDY_NAME = "study.json"


@dataclass(frozen=True)
class StudyRuns:
    """A study directory read back: its aggregate and, per seed, summary and history."""

    path: Path
    doc: dict[str, Any]  # study.json: config (dict), seeds, aggregate
    seeds: tuple[int, ...]  # the seeds whose run directory was read, in study order
    summaries: tuple[dict[str, Any], ...]  # summary.json of each of those seeds
    histories: tuple[dict[str, NDArray[Any]], ...]  # history.csv of each
    missing: tuple[int, ...]  # seeds of study.json without a readable run directory

    @property
    def aggregate(self) -> dict[str, Any]:
        """The study's aggregate (see :func:`morphq.experiment.studies.study_report.aggregate`)."""
        return dict(self.doc.get("aggregate", {}))


def is_study(path: str | Path) -> bool:
    """Whether ``path`` is a study directory (it holds study.json)."""
    return (Path(path) / STUDY_NAME).is_file()


def read_study(path: str | Path, progress: bool = False) -> StudyRuns:
    """Read a study directory: study.json, and summary.json and history.csv of every seed.

    Only the small files are read (no level arrays), so a 200-seed study reads in about a
    second; ``progress`` shows a bar on stderr while reading. A seed whose run directory
    ``seed<N>`` is missing or unfinished is listed in ``missing``.

    Raises
    ------
    FileNotFoundError
        If ``path`` holds no study.json.
    ValueError
        If study.json is malformed.
    """
    from morphq.experiment.store.layout import HISTORY_NAME, SUMMARY_NAME
    from morphq.experiment.store.read import read_history

    root = Path(path)
    if not (root / STUDY_NAME).is_file():
        raise FileNotFoundError(f"{str(root)!r} is not a study directory: no {STUDY_NAME}")
    try:
        doc = json.loads((root / STUDY_NAME).read_text(encoding="utf-8"))
        seeds = [int(s) for s in doc["seeds"]]
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{str(root / STUDY_NAME)!r} is not a study.json: {exc}") from None
    found, summaries, histories, missing = [], [], [], []
    for seed in _bar(seeds, progress, "reading the study's runs"):
        run = root / f"seed{seed}"
        try:
            summary = json.loads((run / SUMMARY_NAME).read_text(encoding="utf-8"))
            history = read_history(run / HISTORY_NAME)
        except (OSError, ValueError):
            missing.append(seed)
            continue
        found.append(seed)
        summaries.append(summary)
        histories.append(history)
    return StudyRuns(root, doc, tuple(found), tuple(summaries), tuple(histories), tuple(missing))


def _bar(items: list[int], show: bool, what: str) -> Any:
    if not show:
        return items
    import shutil

    from tqdm import tqdm

    # a pty reporting a 0 x 0 size would make tqdm hide the bar: 100 columns then
    size = shutil.get_terminal_size((100, 24))
    return tqdm(
        items,
        desc=what,
        unit="run",
        file=sys.stderr,
        leave=False,
        ncols=max(size.columns, 60),
        nrows=max(size.lines, 3),
    )
