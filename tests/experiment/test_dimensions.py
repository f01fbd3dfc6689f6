"""Tests of the shipped three- and four-parameter configurations (docs/dimensions.md).

The fast tests pin what the files are: they load, their state axes and box are the documented
ones, the goal schedule still ends at +-0.001, and they differ from ``paper`` in exactly the
keys docs/dimensions.md names (an undocumented change fails here). The slow tests run each on
two seeds and check the documented end-to-end success and final range.
"""

from __future__ import annotations

import dataclasses
import re
from importlib import resources
from pathlib import Path

import pytest

from morphq.aero.config import PARAMETERS
from morphq.experiment.config import config_to_dict, load_config, shipped_configs
from morphq.learn.config import RefineConfig

DOCS = Path(__file__).resolve().parents[2] / "docs" / "dimensions.md"

#: name -> (state axes, lower, upper), as documented in docs/dimensions.md
AXES = {
    "three_params": (("thickness", "camber", "incidence"), (10.0, 0.0, 0.0), (18.0, 5.0, 4.0)),
    "four_params": (
        ("thickness", "camber", "camber_pos", "incidence"),
        (10.0, 0.0, 20.0, 0.0),
        (18.0, 5.0, 60.0, 4.0),
    ),
}

_COMMON = {
    "learning.learning_rate": 1.0,
    "learning.discount": 0.99,
    "multiresolution.carry_over": "zero",
    "multiresolution.margin": 0.5,
    "grid.method": "scrambled_halton",
    "refine.enabled": True,
}
#: the keys in which each differs from ``paper`` (state axes aside), each measured in the docs
DOCUMENTED_CHANGES = {
    "three_params": {**_COMMON, "grid.nodes": [200, 400, 800]},
    "four_params": {**_COMMON, "grid.nodes": [200, 400, 800]},
}
_STATE_KEYS = {"problem.state", "problem.lower", "problem.upper"}


def _diff(a: dict, b: dict) -> dict[str, object]:
    return {
        f"{section}.{key}": value
        for section, table in a.items()
        if isinstance(table, dict)  # the tables, not the top-level name and objective
        for key, value in table.items()
        if b[section][key] != value
    }


@pytest.mark.parametrize("name", sorted(AXES))
def test_shipped_and_loads_with_description(name: str) -> None:
    names = shipped_configs()
    assert name in names
    assert "docs/dimensions.md" in names[name]
    cfg = load_config(name)
    assert cfg.name == name
    first = resources.files("morphq.configs").joinpath(f"{name}.toml").read_text("utf-8")
    assert first.splitlines()[0].startswith("# ")


@pytest.mark.parametrize("name", sorted(AXES))
def test_state_axes_and_box(name: str) -> None:
    state, lower, upper = AXES[name]
    cfg = load_config(name)
    assert cfg.problem.state == state
    assert cfg.problem.ndim == len(state)
    assert cfg.problem.lower == lower
    assert cfg.problem.upper == upper
    # every axis not in the state is held at the paper's fixed value (camber position 40 % c)
    paper = load_config("paper").problem
    for p in PARAMETERS:
        if p not in state:
            assert getattr(cfg.problem, p) == getattr(paper, p)
    assert cfg.problem.camber_pos == 40.0


@pytest.mark.parametrize("name", sorted(AXES))
def test_goal_schedule_ends_at_the_papers_final_range(name: str) -> None:
    cfg = load_config(name)
    assert cfg.goal == load_config("paper").goal
    assert cfg.multiresolution.levels == 3
    assert cfg.goal_ranges() == pytest.approx((0.025, 0.005, 0.001))


@pytest.mark.parametrize("name", sorted(AXES))
def test_differs_from_paper_only_in_documented_keys(name: str) -> None:
    paper = config_to_dict(load_config("paper"))
    assert paper["refine"] == dataclasses.asdict(RefineConfig())  # every table is written
    diff = _diff(config_to_dict(load_config(name)), paper)
    assert {k: v for k, v in diff.items() if k not in _STATE_KEYS} == DOCUMENTED_CHANGES[name]


@pytest.mark.parametrize("name", sorted(AXES))
def test_every_change_is_named_in_the_docs(name: str) -> None:
    text = DOCS.read_text(encoding="utf-8")
    assert f"`{name}`" in text
    for key in DOCUMENTED_CHANGES[name]:
        assert re.search(rf"`{re.escape(key)}", text), f"{key} is not named in {DOCS.name}"


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(AXES))
def test_reaches_the_final_range_end_to_end(name: str) -> None:
    """docs/dimensions.md: every level converges and end-to-end success >= 98 % per seed."""
    from morphq.airfoil.problem import run_experiment

    cfg = load_config(name)
    for seed in (0, 1):
        result = run_experiment(cfg, seed)
        assert len(result.levels) == 3
        assert result.levels[-1].goal_range == pytest.approx(0.001)
        assert all(lev.stop_reason == "converged" for lev in result.levels)
        assert result.end_to_end_success >= 0.98
