"""The one place the figures read a run: :func:`as_run`.

Every figure function takes a :data:`Run` (a run read back from its directory, see
:func:`morphq.runio.load_run`) and uses only its ``config``, ``summary``, ``history``, ``state``,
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

from morphq.runio import LevelData, RunData, load_run

__all__ = ["Level", "Run", "StudyRuns", "as_run", "is_study", "read_study"]

#: A run as the figures read it.
Run: TypeAlias = RunData
#: One level of a :data:`Run`.
Level: TypeAlias = LevelData


def as_run(run: Run | str | Path) -> Run:
    """A run for the figures: ``run`` itself, or the run directory at that path read back.

    Raises
    ------
    FileNotFoundError, ValueError
        From :func:`morphq.runio.load_run`: not a finished run directory, or a malformed file.
    """
    if isinstance(run, RunData):
        return run
    return load_run(run)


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
        """The study's aggregate (see :func:`morphq.study.aggregate`)."""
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
    from morphq.runio import HISTORY_NAME, SUMMARY_NAME, read_history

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
    from tqdm import tqdm

    return tqdm(items, desc=what, unit="run", file=sys.stderr, leave=False)
