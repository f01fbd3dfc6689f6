"""A run directory read back as the one result type, :class:`~morphq.learn.records.ExperimentResult`.

A run in memory (:func:`morphq.airfoil.run_experiment`, :func:`morphq.learn.learn`) and a run
loaded from its directory are the same type, with the same fields: :func:`load_result` reads
the directory's files with :func:`morphq.experiment.store.read.read_run` (which checks them:
headers before arrays, the summary against the configuration) and turns them into an
``ExperimentResult`` whose levels are
:class:`~morphq.learn.records.LevelResult` objects with their arrays, their summary figures
and their pauses (``history``, rebuilt from history.csv). Writing a result with
:func:`~morphq.experiment.store.write.write_run` and loading it back gives equal fields and arrays
(``tests/experiment/test_results.py``).

Figures stored as JSON null (NaN and infinities, see docs/results.md) come back as NaN, except
``first_success_episode``, which is None when the level never reached the threshold.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from morphq.experiment.store.read import RunFiles, read_run
from morphq.learn.records import ExperimentResult, LevelResult, PauseRecord

__all__ = ["load_result"]

#: LevelResult fields that come from level_<j>.npz (the rest come from summary.json).
_LEVEL_ARRAYS = ("region", "nodes", "values", "neighbors", "q", "goal", "noted", "added_round")
#: Fields that may be None in memory (all other float fields stored as null are NaN).
_OPTIONAL = frozenset({"first_success_episode"})


def _field_value(name: str, kind: str, stored: Mapping[str, Any], where: str) -> Any:
    """The value of field ``name`` (annotation ``kind``) from a summary.json mapping."""
    if name not in stored:
        raise ValueError(f"{where} lacks the field {name!r}: not a run directory of this morphq")
    value = stored[name]
    if value is None:
        if name in _OPTIONAL or kind.endswith("| None"):
            return None
        if kind == "float":
            return math.nan
        raise ValueError(f"{where}: {name!r} is null, expected a value of type {kind}")
    try:
        if kind == "float":
            return float(value)
        if kind in ("int", "int | None"):
            return int(value)
        if kind == "str":
            return str(value)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: {name!r} = {value!r} is not of type {kind}") from None
    return value


def _history(history: Mapping[str, np.ndarray], level: int) -> tuple[PauseRecord, ...]:
    """The pauses of level ``level`` from history.csv's columns, in file order."""
    rows = np.flatnonzero(np.asarray(history["level"]) == level)
    names = [f.name for f in dataclasses.fields(PauseRecord)]
    missing = [n for n in names if n not in history]
    if missing:
        raise ValueError(f"history.csv lacks the column(s) {', '.join(missing)}")
    ints = {"level", "episode", "q_updates"}
    return tuple(
        PauseRecord(
            **{n: (int if n in ints else float)(history[n][r]) for n in names}  # type: ignore[arg-type]
        )
        for r in rows
    )


def _level(
    j: int,
    arrays: Mapping[str, Any],
    info: Mapping[str, Any],
    history: Mapping[str, np.ndarray],
    path: Path,
) -> LevelResult:
    """Level ``j`` from its checked arrays, its summary.json entry ``info`` and history.csv."""
    where = f"{str(path / 'summary.json')!r} (level {j})"
    values: dict[str, Any] = {}
    for f in dataclasses.fields(LevelResult):
        if f.name in _LEVEL_ARRAYS:
            values[f.name] = arrays[f.name]
        elif f.name == "history":
            values[f.name] = _history(history, j)
        elif f.name == "level":
            values[f.name] = j
        elif f.name not in info and f.default is not dataclasses.MISSING:
            continue  # a figure added after the run was written keeps its default
        else:
            values[f.name] = _field_value(f.name, str(f.type), info, where)
    return LevelResult(**values)


def _result(run: RunFiles) -> ExperimentResult[Any]:
    """The :class:`~morphq.learn.records.ExperimentResult` of the checked files ``read_run`` read.

    Parameters
    ----------
    run : RunFiles
        A run directory's files read by :func:`morphq.experiment.store.read.read_run`.

    Returns
    -------
    ExperimentResult
        With the run's configuration, seed, every level (arrays, figures and pauses) and the
        whole-run figures of summary.json.

    Raises
    ------
    ValueError
        If summary.json or history.csv lacks a field of the result.
    """
    levels = tuple(
        _level(j, arrays, info, run.history, run.path)
        for j, (arrays, info) in enumerate(zip(run.arrays, run.summary["levels"], strict=True), 1)
    )
    where = repr(str(run.path / "summary.json"))
    values: dict[str, Any] = {"config": run.config, "seed": int(run.summary["seed"])}
    values["levels"] = levels
    for f in dataclasses.fields(ExperimentResult):
        if f.name in values:
            continue
        if f.name not in run.summary and f.default is not dataclasses.MISSING:
            continue  # a figure added after the run was written keeps its default
        values[f.name] = _field_value(f.name, str(f.type), run.summary, where)
    return ExperimentResult(**values)


def load_result(path: str | Path) -> ExperimentResult[Any]:
    """Read a finished run directory back as an :class:`~morphq.learn.records.ExperimentResult`.

    No learning and no aerodynamics: the arrays, figures and pauses are the ones written by
    :func:`morphq.experiment.store.write.write_run` (and ``morphq learn``).

    Parameters
    ----------
    path : str or Path
        The run directory.

    Returns
    -------
    ExperimentResult
        Equal, field by field and array by array, to the result that was written.

    Raises
    ------
    FileNotFoundError
        If ``path`` is not a run directory, or holds no finished run (see
        :func:`~morphq.experiment.store.read.read_run`).
    ValueError
        If a file is malformed or lacks a field of the result.

    Examples
    --------
    >>> from morphq.experiment.results import load_result
    >>> result = load_result("runs/paper-seed0")  # doctest: +SKIP
    >>> [level.episodes for level in result.levels]  # doctest: +SKIP
    [1300, 3900, 1500]
    """
    return _result(read_run(path))
