"""The lines ``morphq learn`` adds under its table (issue 21)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from morphq.commands.learn_report import budget_note

DOCS = Path(__file__).resolve().parents[2] / "docs"


def _summary(name: str, stop: str, rate: float = 0.01) -> dict[str, Any]:
    levels = [
        {"level": 1, "episodes": 300, "success": 1.0, "stop_reason": "converged"},
        {"level": 2, "episodes": 1500, "success": 0.98, "stop_reason": "converged"},
        {"level": 3, "episodes": 5000, "success": 0.846, "stop_reason": stop},
    ]
    return {"name": name, "levels": levels, "config": {"learning": {"learning_rate": rate}}}


def test_the_paper_run_says_in_one_line_why_level_3_stops_on_its_budget() -> None:
    note = budget_note(_summary("paper", "budget"))
    assert note is not None and "\n" not in note
    assert note.startswith("note: level 3 stopped on its budget (5000 episodes")
    assert "step size 0.01" in note and "docs/reproduction.md" in note
    section = "Why the paper's settings fall short here"
    assert section in note
    assert f"## {section}" in (DOCS / "reproduction.md").read_text(encoding="utf-8")


def test_other_runs_that_stop_on_a_budget_get_a_generic_line() -> None:
    note = budget_note(_summary("mine", "budget", rate=1.0))
    assert note is not None and "learning.episodes" in note and "step size" not in note


def test_a_converged_run_gets_no_budget_line() -> None:
    assert budget_note(_summary("paper", "converged")) is None
