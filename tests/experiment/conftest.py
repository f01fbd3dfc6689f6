"""A tiny goal-set configuration shared by the controller tests (two levels of 40 and 60
nodes, 40 panels: a goal learns in a fraction of a second)."""

from __future__ import annotations

from pathlib import Path

import pytest

from doubles import TINY_GOALS


@pytest.fixture(scope="module")
def tiny_config(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The tiny configuration as a TOML file."""
    path = tmp_path_factory.mktemp("cfg") / "tiny.toml"
    path.write_text(TINY_GOALS)
    return path
