"""A run in memory and the same run loaded from its directory are one type with equal fields."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from doubles import LinearAero, small_config
from morphq.airfoil.problem import run_experiment
from morphq.experiment.results import load_result
from morphq.experiment.store.write import write_run
from morphq.experiment.studies.study_report import aggregate
from morphq.learn.records import ExperimentResult, LevelResult, PauseRecord


@pytest.fixture(scope="module")
def result() -> ExperimentResult[Any]:
    config = small_config()
    return run_experiment(config, 0, aero=LinearAero(), end_to_end_trials=500)


def _same(a: Any, b: Any) -> bool:
    """Equal values, arrays equal in dtype and content, NaN equal to NaN."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (
            isinstance(a, np.ndarray)
            and isinstance(b, np.ndarray)
            and a.dtype == b.dtype
            and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
        )
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, PauseRecord) and isinstance(b, PauseRecord):
        return _differences(a, b) == []
    return bool(a == b) and type(a) is type(b)


def _differences(a: Any, b: Any) -> list[str]:
    return [
        f.name for f in dataclasses.fields(a) if not _same(getattr(a, f.name), getattr(b, f.name))
    ]


def test_written_then_loaded_result_equals_the_run_in_memory(
    result: ExperimentResult[Any], tmp_path: Path
) -> None:
    write_run(tmp_path, result)
    loaded = load_result(tmp_path)
    assert type(loaded) is ExperimentResult
    assert _differences(result, loaded) == ["levels"]  # compared level by level below
    assert len(loaded.levels) == len(result.levels) >= 2
    for mine, back in zip(result.levels, loaded.levels, strict=True):
        assert type(back) is LevelResult
        assert _differences(mine, back) == []
        assert len(back.history) > 1 and math.isnan(back.history[0].policy_change)
    assert loaded.config == result.config


def test_a_level_that_never_succeeded_keeps_none(
    result: ExperimentResult[Any], tmp_path: Path
) -> None:
    level = dataclasses.replace(result.levels[0], first_success_episode=None, success=math.nan)
    changed = dataclasses.replace(result, levels=(level, *result.levels[1:]))
    write_run(tmp_path, changed)
    back = load_result(tmp_path).levels[0]
    assert back.first_success_episode is None and math.isnan(back.success)


def test_studies_read_results_as_they_read_summaries(
    result: ExperimentResult[Any], tmp_path: Path
) -> None:
    write_run(tmp_path, result)
    summary = json.loads((tmp_path / "summary.json").read_text(encoding="utf-8"))
    from_results = aggregate([result, load_result(tmp_path)])
    from_summaries = aggregate([summary, summary])
    assert from_results == from_summaries
    assert from_results["runs"] == 2


def test_load_result_errors(result: ExperimentResult[Any], tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="not found"):
        load_result(tmp_path / "missing")
    write_run(tmp_path, result)
    summary = json.loads((tmp_path / "summary.json").read_text(encoding="utf-8"))
    del summary["levels"][0]["episodes"]
    (tmp_path / "summary.json").write_text(json.dumps(summary), encoding="utf-8")
    with pytest.raises(ValueError, match="lacks the field 'episodes'"):
        load_result(tmp_path)
    summary["levels"][0]["episodes"] = "many"
    (tmp_path / "summary.json").write_text(json.dumps(summary), encoding="utf-8")
    with pytest.raises(ValueError, match="'episodes' = 'many' is not of type int"):
        load_result(tmp_path)
