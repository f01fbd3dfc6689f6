"""Tests of morphq.experiment.config: the paper's Table 3 as default, TOML loading, overrides, errors."""

from __future__ import annotations

import dataclasses
import pickle

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.config import (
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
        (["problem.upper=[50, 5]"], ValueError, r"thickness must be in \[0.01, 40\], got 50"),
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


# --- per-level learning values ------------------------------------------------------------


def test_per_level_lists_from_toml_and_overrides(tmp_path) -> None:
    f = tmp_path / "pl.toml"
    f.write_text("[learning]\ndiscount = [0.9, 0.9, 0.97]\nmax_steps = [50, 100, 200]\n")
    c = load_config(f)
    assert c.learning.discount == (0.9, 0.9, 0.97)
    assert c.learning.max_steps == (50, 100, 200)
    assert c.learning.per_level == ("discount", "max_steps")
    o = with_overrides(load_config(), ["learning.discount=[0.9,0.9,0.97]", "learning.episodes=7"])
    assert o.learning.discount == (0.9, 0.9, 0.97) and o.learning.episodes == 7
    # ints in a float list become floats, as a scalar does
    assert with_overrides(load_config(), ["learning.learning_rate=[1, 1, 0.5]"]).learning.at(
        1
    ).learning_rate == pytest.approx(1.0)
    assert hash(c) == hash(load_config(f))  # still hashable (tuples)
    assert pickle.loads(pickle.dumps(c)) == c


def test_level_learning_picks_entries_and_scalars() -> None:
    c = with_overrides(
        load_config(), ["learning.discount=[0.5, 0.6, 0.8]", "learning.episodes=[10, 20, 30]"]
    )
    got = [
        (c.level_learning(j).discount, c.level_learning(j).episodes, c.level_learning(j).max_steps)
        for j in (1, 2, 3)
    ]
    assert got == [(0.5, 10, 200), (0.6, 20, 200), (0.8, 30, 200)]
    assert c.level_learning(2).learning_rate == 0.01 and c.level_learning(2).epsilon == 1.0
    assert c.episode_budget() == 60
    assert load_config().episode_budget() == 3 * 5000  # scalar: budget times levels, as before
    p = load_config().level_learning(3)
    assert (p.learning_rate, p.discount, p.max_steps, p.episodes) == (0.01, 0.7, 200, 5000)
    with pytest.raises(ValueError, match=r"level must be an integer in \[1, 3\], got 4"):
        c.level_learning(4)
    with pytest.raises(ValueError, match=r"level must be in \[1, 3\].*discount has 3 values"):
        c.learning.at(4)


def test_per_level_serialises_as_list_and_scalars_as_before(tmp_path) -> None:
    c = with_overrides(load_config(), ["learning.discount=[0.9, 0.9, 0.97]"])
    d = config_to_dict(c)
    assert d["learning"]["discount"] == [0.9, 0.9, 0.97]
    assert config_from_dict(d) == c
    paper = config_to_dict(load_config())
    assert paper["learning"]["discount"] == 0.7 and isinstance(paper["learning"]["episodes"], int)
    # an identical list is a different configuration (it serialises differently) with the
    # same per-level values
    same = with_overrides(load_config(), ["learning.discount=[0.7, 0.7, 0.7]"])
    assert same != load_config()
    assert all(same.level_learning(j) == load_config().level_learning(j) for j in (1, 2, 3))


@pytest.mark.parametrize(
    ("overrides", "exc", "match"),
    [
        (
            ["learning.discount=[0.9, 1.0, 0.97]"],
            ValueError,
            r"learning.discount\[1\] must be in \[0, 1\), got 1",
        ),
        (
            ["learning.learning_rate=[0, 1, 1]"],
            ValueError,
            r"learning.learning_rate\[0\] must be in \(0, 1\], got 0",
        ),
        (
            ["learning.episodes=[10, 0, 10]"],
            ValueError,
            r"learning.episodes\[1\] must be an integer in \[1, 100000000\], got 0",
        ),
        (
            ["learning.max_steps=[10, 10, 1.5]"],
            TypeError,
            r"learning.max_steps\[2\] must be an integer",
        ),
        (
            ["learning.discount=[0.9, 'x', 0.9]"],
            TypeError,
            r"learning.discount\[1\] must be a number",
        ),
        (["learning.discount=[]"], ValueError, r"learning.discount must be a value or a list"),
        (
            ["learning.discount=[0.9, 0.97]"],
            ValueError,
            r"learning.discount must list one value per level \(multiresolution.levels = 3\), "
            r"got 2: \[0.9, 0.97\]",
        ),
        (
            ["learning.episodes=[1, 2, 3, 4]"],
            ValueError,
            r"learning.episodes must list one value per level \(multiresolution.levels = 3\)",
        ),
    ],
)
def test_bad_per_level_values_are_named(overrides: list[str], exc: type, match: str) -> None:
    with pytest.raises(exc, match=match):
        with_overrides(load_config(), overrides)


def test_per_level_list_length_follows_levels() -> None:
    c = with_overrides(
        load_config(),
        ["multiresolution.levels=2", "grid.nodes=[50, 100]", "learning.discount=[0.8, 0.9]"],
    )
    assert c.level_learning(2).discount == 0.9
    from morphq.learn.config import LearningConfig

    lc = LearningConfig(discount=[0.8, 0.9])  # type: ignore[arg-type]
    assert lc.discount == (0.8, 0.9)  # a Python list is stored as a tuple


@settings(max_examples=50, deadline=None)
@given(
    discount=st.lists(st.floats(0.0, 0.999), min_size=3, max_size=3),
    episodes=st.lists(st.integers(1, 10_000), min_size=3, max_size=3),
)
def test_per_level_round_trip_and_entries(discount: list[float], episodes: list[int]) -> None:
    c = dataclasses.replace(
        load_config(),
        learning=dataclasses.replace(
            load_config().learning, discount=tuple(discount), episodes=tuple(episodes)
        ),
    )
    assert config_from_dict(config_to_dict(c)) == c
    for j in (1, 2, 3):
        ll = c.level_learning(j)
        assert (ll.discount, ll.episodes) == (discount[j - 1], episodes[j - 1])
        assert ll.max_steps == 200 and ll.learning_rate == 0.01
    assert c.episode_budget() == sum(episodes)
