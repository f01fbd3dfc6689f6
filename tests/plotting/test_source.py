"""The figures' one reader: an in-memory result reads as its run directory does."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from morphq.airfoil.problem import run_experiment
from morphq.experiment.config import load_config
from morphq.experiment.store.write import write_run
from morphq.plotting.learning import figure_learning, level_lines
from morphq.plotting.report import build_report
from morphq.plotting.source import as_run, history, summary
from plotting_runs import BASE


@pytest.fixture(scope="module")
def result_and_dir(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    tmp = tmp_path_factory.mktemp("mem")
    cfg = tmp / "mem.toml"
    cfg.write_text('name = "mem"\n' + BASE)
    result = run_experiment(load_config(str(cfg)), seed=1)
    write_run(tmp / "run", result)
    return result, tmp / "run"


def test_in_memory_result_equals_its_run_directory(result_and_dir) -> None:  # type: ignore[no-untyped-def]
    result, run_dir = result_and_dir
    mem, disk = as_run(result), as_run(run_dir)
    assert mem is result and type(disk) is type(result)  # one result type
    assert set(history(mem)) == set(history(disk))
    for c in history(disk):
        np.testing.assert_array_equal(history(mem)[c], history(disk)[c])
    for a, b in zip(mem.levels, disk.levels, strict=True):
        for f in ("nodes", "values", "neighbors", "q", "goal", "region", "noted"):
            np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
        assert a.episodes == b.episodes
    assert summary(mem)["total_episodes"] == summary(disk)["total_episodes"]
    # the figure builders take the result itself
    lines = [level_lines(ax) for ax in figure_learning(result).get_axes()]
    assert sum(len(x) for x in lines) == len(result.levels)


def test_report_of_an_in_memory_result(result_and_dir) -> None:  # type: ignore[no-untyped-def]
    result, _ = result_and_dir
    text = build_report(result)
    assert "run_figures(result)" in text and "&lt;in-memory result&gt;" in text
    assert "[grid]" in text  # the configuration, from the result's config


def test_as_run_rejects_a_missing_directory(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        as_run(tmp_path / "nope")
