"""The progress lines of a set of runs (goal sets, studies) and the no-repeat check."""

from __future__ import annotations

import io
from typing import Any

import pytest

from morphq._validate import check_distinct
from morphq.commands.learn_goals import _goal_line
from morphq.experiment.progress import SetProgress


def test_lines_count_and_total_grows() -> None:
    out = io.StringIO()
    progress = SetProgress(2, lambda key, entry: f"{key}: {entry}", stream=out)
    for key in ("a", "b", "c"):  # a third run (a goal learned on demand) beyond the two told
        progress(key, key.upper())
    assert out.getvalue().splitlines() == ["[1/2] a: A", "[2/2] b: B", "[3/3] c: C"]
    assert progress.done == 3


def test_quiet_counts_without_describing() -> None:
    out = io.StringIO()
    seen: list[Any] = []

    def describe(key: Any, entry: Any) -> str:
        seen.append(key)
        return "never"

    progress = SetProgress(4, describe, quiet=True, stream=out)
    progress(0, {})
    progress(1, {})
    assert progress.done == 2 and out.getvalue() == "" and seen == []


def test_stderr_by_default(capsys: pytest.CaptureFixture[str]) -> None:
    SetProgress(1, lambda key, entry: "seed 0: done")(0, {})
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == "[1/1] seed 0: done\n"


def test_goal_line_wording() -> None:
    entry = {
        "requirement": {"cl": 0.3, "cm": -0.05},
        "total_episodes": 1200,
        "end_to_end_success": 0.975,
        "aero_evaluations": 41,
    }
    assert _goal_line(0, entry) == (
        "cl = 0.3, cm = -0.05: 1200 episodes, end-to-end 97.5%, 41 new evaluations"
    )
    reused = {**entry, "end_to_end_success": None, "reused": True}
    assert _goal_line(1, reused) == (
        "cl = 0.3, cm = -0.05: 1200 episodes, end-to-end -, 41 new evaluations (reused)"
    )


def test_check_distinct() -> None:
    assert check_distinct([3, 1, 2], "unused") == (3, 1, 2)
    assert check_distinct(iter(()), "unused") == ()
    with pytest.raises(ValueError, match=r"^seeds must not repeat, got '1,1'$"):
        check_distinct([1, 1], "seeds must not repeat, got '1,1'")
