"""The case-study analysis shared by the experiments/beyond_*.py scripts."""

from __future__ import annotations

import statistics
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from doubles import LinearAero, small_config
from morphq.experiment.config import load_config
from morphq.experiment.studies import analysis
from morphq.experiment.studies.analysis import CASE_HEADER, case_row, passes, run_case, spread


def _run(seed: int, e2e: float | None, episodes: list[int], reasons: list[str]) -> dict[str, Any]:
    return {
        "seed": seed,
        "end_to_end_success": e2e,
        "total_episodes": sum(episodes),
        "aero_evaluations": 10 * sum(episodes),
        "wall_time_s": 1.5 + seed,
        "levels": [
            {"episodes": e, "stop_reason": r} for e, r in zip(episodes, reasons, strict=True)
        ],
    }


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=9),
    st.integers(0, 4),
)
def test_spread_is_median_min_max(values: list[float], digits: int) -> None:
    text = spread([*values, None, float("nan")], digits)
    s, m = sorted(values), len(values) // 2
    median = s[m] if len(s) % 2 else (s[m - 1] + s[m]) / 2
    med, lo, hi = (f"{x:.{digits}f}" for x in (median, min(values), max(values)))
    assert text == (med if lo == hi else f"{med} [{lo}, {hi}]")


def test_spread_scales_and_says_dash_for_nothing() -> None:
    assert spread([0.5, 0.25, 1.0], 1, 100.0) == "50.0 [25.0, 100.0]"
    assert spread([2, 2, 2]) == "2"
    assert spread([]) == "-"
    assert spread([None, float("nan")]) == "-"


def test_case_row_by_hand() -> None:
    runs = [
        _run(0, 0.99, [100, 200, 300], ["converged", "converged", "converged"]),
        _run(1, 0.97, [300, 200], ["converged", "budget"]),
        {"seed": 2, "error": "ValueError: no pseudogoal"},
    ]
    row = case_row("a case", runs)
    cells = [c.strip() for c in row.split("|")]
    assert cells[1] == "a case"
    assert cells[2] == f"{statistics.median([600, 500]):.0f} [500, 600]"
    assert cells[3] == "200 [100, 300] / 200 / 300"
    assert cells[4] == "2/1/1"
    assert cells[6] == "98.00 [97.00, 99.00] %"
    assert cells[7] == "97.00 % (seed 1)"
    assert row.endswith("(1 runs failed: ValueError: no pseudogoal)")
    assert len(cells) == len(CASE_HEADER.splitlines()[0].split("|"))


def test_case_row_when_every_run_failed() -> None:
    row = case_row("bad", [{"seed": 0, "error": "RuntimeError: a|b"}])
    assert row.startswith("| bad | error in all 1 runs: RuntimeError: a/b |")


def test_passes() -> None:
    good = _run(0, 0.99, [10, 10], ["converged", "converged"])
    assert passes([good])
    assert not passes([good, _run(1, 0.97, [10, 10], ["converged", "converged"])])
    assert passes([_run(1, 0.97, [10], ["converged"])], threshold=0.95)
    assert not passes([_run(0, 0.99, [10, 10], ["converged", "budget"])])
    assert not passes([_run(0, None, [10], ["converged"])])
    assert not passes([good, {"seed": 3, "error": "ValueError: x"}])


def test_run_case_adds_coverage_regions_and_goal_nodes() -> None:
    config = small_config()
    summary = run_case(config, 0, aero=LinearAero())
    assert "error" not in summary
    assert summary["seed"] == 0 and len(summary["levels"]) == len(summary["regions"])
    assert summary["l1_coverage"]["n"] == 60
    goal = np.asarray(summary["last_goal_nodes"])
    assert goal.shape == (summary["levels"][-1]["pseudogoals"], len(config.problem.state))
    lower, upper = np.asarray(summary["regions"][-1])
    assert np.all(goal >= lower) and np.all(goal <= upper)


def test_run_case_records_an_error(monkeypatch: pytest.MonkeyPatch) -> None:
    def fail(*args: Any, **kwargs: Any) -> None:
        raise ValueError("no level-1 node reaches the goal")

    monkeypatch.setattr(analysis, "run_experiment", fail)
    config = load_config()
    assert run_case(config, 7) == {
        "seed": 7,
        "error": "ValueError: no level-1 node reaches the goal",
    }
    assert analysis.run_cases({"x": config}, [7, 8], jobs=1) == {
        "x": [
            {"seed": 7, "error": "ValueError: no level-1 node reaches the goal"},
            {"seed": 8, "error": "ValueError: no level-1 node reaches the goal"},
        ]
    }
