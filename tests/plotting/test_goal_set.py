"""A goal set's figures and report (issue 21): ``morphq plot G`` and ``morphq report G`` accept a
goal-set directory; the goals whose last level ran out of budget are flagged in the figure, the
report and learn's ``--goals`` table; the report links each goal's own report."""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path
from typing import Any

import pytest

from morphq.cli import main
from morphq.commands.learn_report import goal_set_table
from morphq.plotting.goalset import figure_goal_set, flagged_goals


@pytest.fixture(scope="module")
def goal_set(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("goals") / "g"
    argv = ["learn", "--goals", "0.3:0.4:0.1", "--out", str(out), "-q",
            "--set", "grid.nodes=[60, 80, 120]", "--set", "learning.episodes=200"]  # fmt: skip
    assert main(argv) == 0
    return out


def _summary(goal_set: Path) -> dict[str, Any]:
    doc: dict[str, Any] = json.loads((goal_set / "summary.json").read_text(encoding="utf-8"))
    return doc


def _with_flag(summary: dict[str, Any], stops: list[str]) -> dict[str, Any]:
    doc = copy.deepcopy(summary)
    for g, stop in zip(doc["goals"], stops, strict=True):
        g["levels"][-1]["stop_reason"] = stop
    return doc


def test_budget_goals_are_flagged_in_the_figure_and_the_goals_table(goal_set: Path) -> None:
    doc = _with_flag(_summary(goal_set), ["converged", "budget"])
    assert flagged_goals(doc) == [1]
    fig = figure_goal_set(doc)
    for ax in fig.axes[:3]:
        assert sum(p.get_gid() == "flagged" for p in ax.patches) == 1
    lines = goal_set_table(doc).splitlines()
    assert lines[0].endswith("flag")
    assert not lines[1].endswith("last level out of budget")
    assert lines[2].endswith("last level out of budget")
    assert flagged_goals(_with_flag(doc, ["converged", "converged"])) == []


def test_plot_and_report_accept_a_goal_set(goal_set: Path, tmp_path: Path) -> None:
    assert main(["plot", str(goal_set), "--out", str(tmp_path / "fig"), "-q", "--jobs", "1"]) == 0
    assert sorted(p.name for p in (tmp_path / "fig").iterdir()) == [
        "goal_set.png",
        "goal_set_nodes.png",
    ]
    assert main(["report", str(goal_set), "-q"]) == 0
    text = (goal_set / "report.html").read_text(encoding="utf-8")
    links = re.findall(r'<a href="(goal_\d+/report\.html)">report</a>', text)
    goals = _summary(goal_set)["goals"]
    assert links == [f"{g['dir']}/report.html" for g in goals]
    for link in links:
        assert "morphq run report" in (goal_set / link).read_text(encoding="utf-8")
    assert text.count("<img") == 2


def test_a_goal_learned_on_demand_is_drawn_in_its_place(
    tmp_path_factory: pytest.TempPathFactory,
) -> None:
    """A goal learned on demand (control) is appended to the set; the figures and the report
    read the set in ascending order of the requirement, through the store's checked reader."""
    import shutil

    from morphq.experiment.goalset import add_goal
    from morphq.plotting.goalset import read_goal_set

    out = tmp_path_factory.mktemp("ondemand") / "g"
    argv = ["learn", "--goals", "0.3:0.5:0.2", "--out", str(out), "-q",
            "--set", "grid.nodes=[60, 80]", "--set", "multiresolution.levels=2",
            "--set", "learning.episodes=200"]  # fmt: skip
    assert main(argv) == 0
    add_goal(out, {"cl": 0.4})
    raw = [g["requirement"]["cl"] for g in _summary(out)["goals"]]
    assert raw == [0.3, 0.5, 0.4]  # appended in the order they came
    assert [g["requirement"]["cl"] for g in read_goal_set(out)["goals"]] == [0.3, 0.4, 0.5]
    shutil.copytree(out, out.parent / "edited")
    doc = _summary(out.parent / "edited")
    doc["goals"][1]["dir"] = "goal_000"  # an edited summary is refused, not drawn
    (out.parent / "edited" / "summary.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="goal_000"):
        read_goal_set(out.parent / "edited")


def test_report_writes_each_goal_report_once_and_again_when_stale(
    goal_set: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """morphq report G writes the goals' own reports that are missing or older than their run
    (two processes, a line each), keeps those up to date, and --force writes them all again."""
    import os

    goals = [goal_set / g["dir"] for g in _summary(goal_set)["goals"]]
    for goal in goals:
        (goal / "report.html").unlink(missing_ok=True)
    assert main(["report", str(goal_set), "--jobs", "2"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0] == f"writing {len(goals)} of {len(goals)} goals' own reports with 2 processes"
    wrote = sorted(line.split()[2] for line in err if line.startswith("["))
    assert wrote == sorted(str(g / "report.html") for g in goals)
    stamp = {g: (g / "report.html").stat().st_mtime_ns for g in goals}
    summary = goals[0] / "summary.json"
    later = (goals[0] / "report.html").stat().st_mtime + 5
    os.utime(summary, (later, later))  # the first goal's run is newer than its report
    assert main(["report", str(goal_set)]) == 0
    err = capsys.readouterr().err.splitlines()
    assert (
        err[0]
        == f"writing 1 of {len(goals)} goals' own reports ({len(goals) - 1} up to date, kept)"
    )
    assert [line.split()[2] for line in err if line.startswith("[")] == [
        str(goals[0] / "report.html")
    ]
    assert all((g / "report.html").stat().st_mtime_ns == stamp[g] for g in goals[1:])
    assert main(["report", str(goal_set), "--force", "--jobs", "1", "-q"]) == 0
    assert capsys.readouterr().err == ""
    assert all((g / "report.html").stat().st_mtime_ns != stamp[g] for g in goals[1:])
    text = (goal_set / "report.html").read_text(encoding="utf-8")
    assert re.findall(r'<a href="(goal_\d+/report\.html)">report</a>', text) == [
        f"{g.name}/report.html" for g in goals
    ]


@pytest.mark.parametrize("damage", ["truncate", "remove"])
def test_plot_refuses_a_damaged_goal_level_in_one_line_before_drawing(
    goal_set: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], damage: str
) -> None:
    import shutil

    copy_of = tmp_path / "g"
    shutil.copytree(goal_set, copy_of)
    level = copy_of / "goal_001" / "level_2.npz"
    if damage == "truncate":
        level.write_bytes(level.read_bytes()[: level.stat().st_size // 2])
    else:
        level.unlink()
    capsys.readouterr()
    out = tmp_path / "fig"
    assert main(["plot", str(copy_of), "--out", str(out), "-q", "--jobs", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "goal_001" in err and "level_2.npz" in err, err
    assert not out.exists()  # refused before any figure (or the directory) was written
