"""Tests of morphq.config: the paper's Table 3 as default, TOML loading, overrides, errors."""

from __future__ import annotations

import dataclasses
import pickle

import pytest

from morphq.config import (
    ExperimentConfig,
    config_from_dict,
    config_to_dict,
    load_config,
    shipped_configs,
    with_overrides,
)


def test_default_is_table_3() -> None:
    """Lampton, Valasek & Kumar (2011), Table 3, value by value."""
    c = load_config()
    assert c.multiresolution.shrink == 0.20
    assert c.multiresolution.levels == 3
    assert (c.goal.coefficient, c.goal.target, c.goal.initial_range) == ("cl", 0.3, 0.025)
    assert c.learning.learning_rate == 0.01
    assert c.learning.discount == 0.7
    assert c.problem.incidence == 2.0
    assert c.learning.episodes == 5000
    assert c.grid.nodes == (181, 359, 2003)
    assert c.grid.method == "halton"
    assert c.learning.epsilon == 1.0
    assert (c.stopping.rollouts, c.stopping.success, c.stopping.policy_change) == (500, 0.98, 0.05)
    assert c.problem.state == ("thickness", "camber")
    assert (c.problem.lower, c.problem.upper) == ((10.0, 0.0), (18.0, 5.0))
    assert c.goal_ranges() == pytest.approx((0.025, 0.005, 0.001))
    # the shipped file and the dataclass defaults describe the same experiment
    assert c == ExperimentConfig()


def test_shipped_configs_load() -> None:
    names = shipped_configs()
    assert "paper" in names
    for name in names:
        assert isinstance(load_config(name), ExperimentConfig)


def test_round_trip_and_pickle() -> None:
    c = with_overrides(load_config(), ["learning.discount=0.9", "grid.method=sobol"])
    assert config_from_dict(config_to_dict(c)) == c
    assert pickle.loads(pickle.dumps(c)) == c
    assert hash(c) == hash(pickle.loads(pickle.dumps(c)))


def test_file_lays_over_paper(tmp_path) -> None:
    path = tmp_path / "c.toml"
    path.write_text('name = "mine"\n[learning]\ndiscount = 0.9\n[grid]\nmethod = "sobol"\n')
    c = load_config(path)
    assert c.name == "mine" and c.learning.discount == 0.9 and c.grid.method == "sobol"
    assert c.learning.learning_rate == 0.01  # untouched keys keep the paper's values


def test_overrides_apply_together() -> None:
    c = with_overrides(load_config(), ["grid.nodes=[50, 60]", "multiresolution.levels=2"])
    assert c.grid.nodes == (50, 60) and c.multiresolution.levels == 2
    c = with_overrides(c, ["problem.state=['camber']", "problem.lower=[0]", "problem.upper=[4]"])
    assert c.problem.state == ("camber",) and c.problem.lower == (0.0,)
    # an int where a float is expected is accepted and converted
    assert with_overrides(c, ["learning.discount=0"]).learning.discount == 0.0


@pytest.mark.parametrize(
    ("overrides", "exc", "match"),
    [
        (["foo.bar=1"], ValueError, "unknown table"),
        (["learning.gamma=0.9"], ValueError, r"unknown key.*gamma.*allowed: discount"),
        (["learning.discount=abc"], TypeError, "learning.discount must be a number"),
        (["learning.discount=1.0"], ValueError, r"learning.discount must be in \[0, 1\), got 1"),
        (["learning.episodes=1.5"], TypeError, "learning.episodes must be an integer"),
        (["grid.nodes=[100, 200]"], ValueError, "one node count per level"),
        (["grid.nodes=100"], TypeError, "grid.nodes must be a list"),
        (["grid.method=grid"], ValueError, "grid.method must be one of"),
        (["multiresolution.shrink=1.0"], ValueError, r"shrink must be in \(0, 1\), got 1"),
        (["multiresolution.shrink=0"], ValueError, r"shrink must be in \(0, 1\), got 0"),
        (["multiresolution.margin=0"], ValueError, r"margin must be in \(0, 100\], got 0"),
        (["goal.coefficient='cd'"], ValueError, "goal.coefficient must be one of"),
        (["goal.target=nan"], ValueError, "goal.target must be a finite number"),
        (["goal.initial_range=-1"], ValueError, "goal.initial_range"),
        (["problem.lower=[20, 0]"], ValueError, "problem.lower must be below problem.upper"),
        (["problem.upper=[50, 5]"], ValueError, r"thickness must be in \(0, 40\], got 50"),
        (["problem.state=['thickness', 'span']"], ValueError, "problem.state entries"),
        (["problem.state=['camber']"], ValueError, "one value per state axis"),
        (["stopping.exact=1"], TypeError, "stopping.exact must be true or false"),
        (["aero.reynolds=1e6"], ValueError, "needs aero.model = 'xfoil'"),
        (["aero.panels=4"], ValueError, r"aero.panels must be an integer in \[20, 2000\]"),
        (["learning"], ValueError, "section.key=value"),
        (["discount=0.9"], ValueError, "section.key"),
    ],
)
def test_bad_values_are_named(overrides: list[str], exc: type, match: str) -> None:
    with pytest.raises(exc, match=match):
        with_overrides(load_config(), overrides)


def test_bad_files(tmp_path) -> None:
    with pytest.raises(FileNotFoundError, match="not found"):
        load_config(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[learning\ndiscount = 0.9\n")
    with pytest.raises(ValueError, match="not valid TOML"):
        load_config(bad)
    bad.write_text("learning = 3\n")
    with pytest.raises(TypeError, match=r"\[learning\] must be a table"):
        load_config(bad)


def test_frozen() -> None:
    c = load_config()
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.learning.discount = 0.9  # type: ignore[misc]
