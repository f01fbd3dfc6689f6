"""The one place the figures read a run: :func:`as_run`.

Every figure function takes a :data:`Run` (a run read back from its directory, see
:func:`morphq.experiment.store.read.load_run`) and uses only its ``config``, ``summary``, ``history``, ``state``,
``domain`` and ``levels`` (each level's ``nodes``, ``values``, ``neighbors``, ``q``, ``goal``,
``region``, ``noted``, ``info`` and its greedy-policy helpers). Pointing the figures at another
result type means changing this module only. Studies are read by :func:`read_study` (the
small per-seed files only).
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeAlias

from numpy.typing import NDArray

from morphq.experiment.store.read import LevelData, RunData, load_run
from morphq.learn.records import ExperimentResult

__all__ = ["IN_MEMORY", "Level", "Run", "RunLike", "StudyRuns", "as_run", "is_study", "read_study"]

#: A run as the figures read it.
Run: TypeAlias = RunData
#: One level of a :data:`Run`.
Level: TypeAlias = LevelData
#: What the figure builders (``figure_*``, ``run_figures``) accept: a run read back, an
#: in-memory :class:`~morphq.learn.records.ExperimentResult`, or a run directory's path.
RunLike: TypeAlias = "RunData | ExperimentResult[Any] | str | Path"


def as_run(run: RunLike) -> Run:
    """A run for the figures: a run read back, an in-memory result, or a run directory's path.

    An :class:`~morphq.learn.records.ExperimentResult` (what ``run_experiment`` returns) is
    converted in memory exactly as :func:`~morphq.experiment.store.write.write_run` would store it
    (summary, history rows, level arrays), so its figures equal those of its run directory.

    Raises
    ------
    FileNotFoundError, ValueError
        From :func:`morphq.experiment.store.read.load_run`: not a finished run directory, or a
        malformed file.
    """
    if isinstance(run, RunData):
        return run
    if isinstance(run, ExperimentResult):
        return _from_result(run)
    return load_run(run)


#: The ``path`` of a run built from an in-memory result (no directory behind it).
IN_MEMORY = Path("<in-memory result>")


def _from_result(result: ExperimentResult[Any]) -> Run:
    import numpy as np

    from morphq.experiment.store.layout import history_rows, summary_dict

    summary = summary_dict(result)
    records = [r for lv in result.levels for r in lv.history]
    rows = history_rows(records, {int(lv.level): int(lv.episodes) for lv in result.levels})
    ints = {"level", "episode", "total_episode", "q_updates"}
    columns = list(rows[0]) if rows else ["level", "episode", "policy_change", "success"]
    history = {c: np.array([r[c] for r in rows], dtype=np.int64 if c in ints else np.float64)
               for c in columns}  # fmt: skip
    levels = []
    for lv, info in zip(result.levels, summary["levels"], strict=True):
        neighbors = np.asarray(lv.neighbors, dtype=np.int64)
        noted = getattr(lv, "noted", None)
        levels.append(LevelData(
            level=int(lv.level), nodes=np.asarray(lv.nodes, dtype=np.float64),
            values=np.asarray(lv.values, dtype=np.float64), neighbors=neighbors,
            q=np.asarray(lv.q, dtype=np.float64), goal=np.asarray(lv.goal, dtype=bool),
            region=np.asarray(lv.region, dtype=np.float64),
            noted=neighbors < 0 if noted is None else np.asarray(noted, dtype=bool),
            info=dict(info)))  # fmt: skip
    return RunData(IN_MEMORY, summary, result.config, history, tuple(levels))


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
        """The study's aggregate (see :func:`morphq.experiment.study.aggregate`)."""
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
    return tqdm(items, desc=what, unit="run", file=sys.stderr, leave=False,
                ncols=max(size.columns, 60), nrows=max(size.lines, 3))  # fmt: skip
