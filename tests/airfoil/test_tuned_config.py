"""Tests of the shipped ``tuned`` configuration (docs/reproduction.md, "Our configuration").

The fast tests pin what ``tuned`` is: it loads, it keeps the paper's problem, goal and
multiresolution schedule, and it differs from the shipped ``paper`` configuration in exactly
the keys docs/reproduction.md names and justifies (an undocumented change fails here). The slow
test runs it and checks the issue-4 requirement on a few seeds.
"""

from __future__ import annotations

import dataclasses
import re
from importlib import resources
from pathlib import Path

import pytest

from morphq.experiment.config import config_to_dict, load_config, shipped_configs
from morphq.learn.config import RefineConfig

#: The keys in which ``tuned`` differs from ``paper``, each justified by the ablation table of
#: docs/reproduction.md. Changing tuned.toml without updating this set (and the docs) fails.
DOCUMENTED_CHANGES = {
    "learning.learning_rate": 1.0,
    "learning.discount": 0.97,
    "multiresolution.carry_over": "zero",
    "grid.nodes": [100, 200, 400],
    "refine.enabled": True,
}

DOCS = Path(__file__).resolve().parents[2] / "docs" / "reproduction.md"


def _diff(a: dict, b: dict) -> dict[str, object]:
    return {
        f"{section}.{key}": value
        for section, table in a.items()
        if isinstance(table, dict)  # the tables, not the top-level name and objective
        for key, value in table.items()
        if b[section][key] != value
    }


def test_tuned_is_shipped_and_loads() -> None:
    names = shipped_configs()
    assert "tuned" in names
    assert names["tuned"]  # a one-line description
    cfg = load_config("tuned")
    assert cfg.name == "tuned"
    first = resources.files("morphq.configs").joinpath("tuned.toml").read_text("utf-8")
    assert first.splitlines()[0].startswith("# ")


def test_tuned_differs_from_paper_only_in_documented_keys() -> None:
    tuned, paper = config_to_dict(load_config("tuned")), config_to_dict(load_config("paper"))
    assert paper["refine"] == dataclasses.asdict(RefineConfig())  # every table is written
    assert _diff(tuned, paper) == DOCUMENTED_CHANGES


def test_tuned_keeps_the_papers_problem_and_goal() -> None:
    tuned, paper = load_config("tuned"), load_config("paper")
    assert tuned.problem == paper.problem
    assert tuned.goal == paper.goal
    assert tuned.multiresolution.levels == paper.multiresolution.levels == 3
    assert tuned.multiresolution.shrink == paper.multiresolution.shrink
    assert tuned.goal_ranges()[-1] == pytest.approx(0.001)


def test_every_change_is_named_in_the_docs() -> None:
    text = DOCS.read_text(encoding="utf-8")
    for key in DOCUMENTED_CHANGES:
        assert re.search(rf"`{re.escape(key)}", text), f"{key} is not named in {DOCS.name}"


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 5, 9])
def test_tuned_reaches_the_final_goal_range(seed: int) -> None:
    from morphq.airfoil.problem import run_experiment

    cfg = load_config("tuned")
    result = run_experiment(cfg, seed)
    assert result.levels[-1].goal_range == pytest.approx(0.001)
    assert len(result.levels) == 3
    assert result.end_to_end_success >= 0.98
    assert all(lev.stop_reason == "converged" for lev in result.levels)
