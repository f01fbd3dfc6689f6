"""Session fixtures of the figure and report tests: a tiny run and a tiny study."""

from __future__ import annotations

from pathlib import Path

import pytest

from plotting_runs import make_run, make_study


@pytest.fixture(scope="session")
def run2(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A two-level run of the paper's problem (40 and 60 nodes)."""
    return make_run(tmp_path_factory.mktemp("plot"), "two")


@pytest.fixture(scope="session")
def study3(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A study of three seeds of the same tiny configuration."""
    return make_study(tmp_path_factory.mktemp("study"))


@pytest.fixture(scope="session")
def run_report(run2: Path) -> str:
    """The HTML report of :func:`run2` (built once: it draws every figure)."""
    from morphq.plotting.report import build_report

    return build_report(run2)
