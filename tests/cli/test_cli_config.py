"""``morphq config show``: every key with its value, meaning and range, as TOML that reads back."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import tomllib

import pytest

from morphq.airfoil.config import ExperimentConfig
from morphq.cli import main
from morphq.experiment.config import (
    config_from_dict,
    config_toml,
    key_meanings,
    load_config,
    sections,
    shipped_configs,
)
from morphq.learn.config import BoxConfig, GoalConfig, LearnerConfig


@pytest.mark.parametrize("cls", [ExperimentConfig, LearnerConfig])
def test_every_key_has_a_meaning(cls: type) -> None:
    """The field comment is the one place a key is described: none may be missing."""
    for table, table_cls in sections(cls).items():
        meanings = key_meanings(table_cls)
        assert set(meanings) == {f.name for f in dataclasses.fields(table_cls)}
        missing = [k for k, v in meanings.items() if not v]
        assert not missing, f"[{table}] keys without a meaning: {missing}"


@pytest.mark.parametrize("name", sorted(shipped_configs()))
def test_show_prints_every_key_and_reads_back(name: str, capsys: pytest.CaptureFixture) -> None:
    assert main(["config", "show", "--config", name]) == 0
    text = capsys.readouterr().out
    data = tomllib.loads(text)
    config = load_config(name)
    assert config_from_dict(data) == config
    for table in sections(type(config)):
        for key in data[table]:
            line = next(ln for ln in text.splitlines() if ln.startswith(f"{key} = "))
            assert line  # every key is printed on a line of its own
    assert "# episodes between pauses, >= 1" in text


def test_show_with_overrides_and_a_learner_config() -> None:
    text = config_toml(load_config(None, ["learning.discount=0.9"]))
    assert "discount = 0.9  # discount factor gamma, in [0, 1)" in text
    box = LearnerConfig(
        problem=BoxConfig(state=("span",), lower=(0.0,), upper=(1.0,)),
        goal=GoalConfig(target=0.5, initial_range=0.1),
    )
    data = tomllib.loads(config_toml(box))
    assert "aero" not in data and config_from_dict(data) == box


def test_bad_config_name_is_one_line_exit_2() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "morphq", "config", "show", "--config", "nope"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and "config file 'nope' not found" in out.stderr
