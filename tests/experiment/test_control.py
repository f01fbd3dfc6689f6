"""Tests of goal sets, the morph controller, flights, export and their commands (issue 11).

A tiny goal set (two levels of 40 and 60 nodes, 40 panels) is learned once per module; its
paths are checked against the hierarchical controller's own trajectory, against a brute-force
shortest path for the final search, and against the plain-Python reference controller
(docs/reference_controller.py) on many starts and requirements.
"""

from __future__ import annotations

import csv
import importlib.util
import itertools
import json
import sys
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from morphq.airfoil.requirements import parse_requirement, requirement_distance
from morphq.cli import main
from morphq.experiment.config import config_to_dict, load_config, with_overrides
from morphq.experiment.control import MorphController, hierarchical_controller, parse_start
from morphq.experiment.flights import read_schedule
from morphq.experiment.goalset import learn_goals
from morphq.experiment.goalset_targets import goal_set_config, parse_goal_range
from morphq.grid.points import domain_nodes, sample_nodes
from morphq.learn.control.flight import control, fly
from morphq.learn.control.morph import shortest_route, walk_steps
from morphq.learn.controller import HierarchicalController

ROOT = Path(__file__).resolve().parents[2]


def _reference() -> Any:
    spec = importlib.util.spec_from_file_location(
        "reference_controller", ROOT / "docs" / "reference_controller.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["reference_controller"] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def goal_set(tiny_config: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("gs") / "goals"
    argv = ["learn", "--config", str(tiny_config), "--goals", "0.35:0.55:0.05", "--out", str(out)]
    assert main([*argv, "-q"]) == 0
    return out


# --------------------------------------------------------------------------- parsing


def test_parse_goal_range() -> None:
    assert parse_goal_range("0.3:0.9:0.01")[:3] == (0.3, 0.31, 0.32)
    assert len(parse_goal_range("0.3:0.9:0.01")) == 61
    assert parse_goal_range("0.3:0.9:0.01")[-1] == 0.9
    assert parse_goal_range("0.3,0.5") == (0.3, 0.5)
    for bad in ("0.3:0.2:0.01", "0.3:0.9:0", "a", "0.3:0.9", "0.3,0.3", "nan"):
        with pytest.raises(ValueError, match="--goals"):
            parse_goal_range(bad)


def test_parse_requirement_and_start() -> None:
    assert parse_requirement("cl=0.5, cm=-0.05") == {"cl": 0.5, "cm": -0.05}
    with pytest.raises(ValueError, match="unknown coefficient 'cd'"):
        parse_requirement("cd=0.1")
    with pytest.raises(ValueError, match="given twice"):
        parse_requirement("cl=0.1,cl=0.2")
    with pytest.raises(ValueError, match="finite"):
        parse_requirement("cl=inf")
    assert parse_start("t=12,m=1.0", ("thickness", "camber")) == {"thickness": 12, "camber": 1}
    with pytest.raises(ValueError, match="not a state axis"):
        parse_start("t=12,m=1,alpha=3", ("thickness", "camber"))
    with pytest.raises(ValueError, match="missing: camber"):
        parse_start("t=12", ("thickness", "camber"))
    with pytest.raises(ValueError, match="unknown parameter 'x'"):
        parse_start("x=1", ("thickness", "camber"))


def test_requirement_distance_reduces_to_eq10() -> None:
    cl, cm = np.array([0.2, 0.5]), np.array([-0.01, -0.07])
    assert requirement_distance(cl, cm, {"cl": 0.3}).tolist() == [abs(0.2 - 0.3), abs(0.5 - 0.3)]
    d = requirement_distance(cl, cm, {"cl": 0.3, "cm": -0.05}, weight=4.0)
    assert d == pytest.approx(np.hypot(cl - 0.3, 4.0 * (cm + 0.05)), rel=1e-15)


def test_paper_configuration_serialises_every_key() -> None:
    d = config_to_dict(load_config())
    assert set(d["grid"]) == {"method", "nodes", "placement"}
    assert set(d["goal"]) >= {"coefficient", "target", "initial_range", "second_coefficient"}
    trim = with_overrides(load_config(), ["goal.second_coefficient=cm", "goal.second_target=-0.05"])
    assert trim.goal.requirement == {"cl": 0.3, "cm": -0.05}
    with pytest.raises(ValueError, match="second_coefficient must differ"):
        with_overrides(load_config(), ["goal.second_coefficient=cl"])
    with pytest.raises(ValueError, match="lattice"):
        with_overrides(load_config(), ["grid.method=lattice", "grid.placement=domain"])


# --------------------------------------------------------------------------- nodes


@pytest.mark.parametrize("method", ["halton", "scrambled_halton", "sobol", "random"])
def test_domain_nodes_are_the_sequence_restricted_to_the_region(method: str) -> None:
    lo, hi = np.array([10.0, 0.0]), np.array([18.0, 5.0])
    region = np.array([[11.0, 1.0], [14.0, 2.0]])
    got = domain_nodes(method, 30, region, lo, hi, seed=np.random.default_rng(5))
    every = sample_nodes(method, 4000, lo, hi, seed=np.random.default_rng(5))
    inside = every[np.all((every >= region[0]) & (every <= region[1]), axis=1)]
    np.testing.assert_array_equal(got, inside[:30])
    # a larger region that contains the first shares the first one's points
    big = np.array([[10.5, 0.5], [15.0, 3.0]])
    more = domain_nodes(method, 200, big, lo, hi, seed=np.random.default_rng(5))
    shared = {tuple(r) for r in more} & {tuple(r) for r in got}
    assert len(shared) >= 25


# --------------------------------------------------------------------------- goal sets


def test_goal_set_summary(goal_set: Path) -> None:
    s = json.loads((goal_set / "summary.json").read_text())
    assert s["kind"] == "goal_set" and s["n_goals"] == 5
    assert [g["requirement"]["cl"] for g in s["goals"]] == [0.35, 0.4, 0.45, 0.5, 0.55]
    assert all(len(g["levels"]) == 2 for g in s["goals"])
    assert s["aero_evaluations"] < s["separate_runs_aero_evaluations"] <= 5 * 100
    assert s["region_placement_aero_evaluations"] == 500
    # every goal directory is an ordinary run directory
    data = json.loads((goal_set / "goal_002" / "summary.json").read_text())
    assert data["goal"]["target"] == 0.45


def test_goal_set_shares_level_one_and_matches_separate_runs(tiny_config: Path) -> None:
    """A goal of the set gives the run a separate `morphq learn` gives (same placement)."""
    from morphq.airfoil.problem import run_experiment

    config = goal_set_config(load_config(tiny_config), (0.4, 0.5))
    result = learn_goals(config, 0)
    import dataclasses

    single = dataclasses.replace(
        config, goal=dataclasses.replace(config.goal, target=0.5, targets=())
    )
    alone = run_experiment(single, 0)
    entry = result.summary["goals"][1]
    assert entry["end_to_end_success"] == alone.end_to_end_success
    assert [lv["episodes"] for lv in entry["levels"]] == [lv.episodes for lv in alone.levels]
    # the 40 level-1 nodes and the 4 corners of D, of which Halton point 0 is one (lower)
    assert result.summary["level1_evaluations"] == 40 + 4 - 1


def test_unreachable_goal_is_refused_before_learning(tiny_config: Path, tmp_path: Path) -> None:
    out = tmp_path / "never"
    config = goal_set_config(load_config(tiny_config), (0.5, 1.4))
    with pytest.raises(ValueError, match=r"out of reach.*cl = 1.4.*cl spans \[0\.2"):
        learn_goals(config, 0, out=out)
    assert not out.exists()


def test_cli_unreachable_goal_one_line(
    tiny_config: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "x"
    status = main(["learn", "--config", str(tiny_config), "--goals", "0.1,0.5", "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert status == 2 and "\n" not in err and "out of reach" in err
    assert not out.exists()


# --------------------------------------------------------------------------- controller


def test_walk_without_search_is_the_hierarchical_trajectory(goal_set: Path) -> None:
    ctl = MorphController.from_run(goal_set)
    rng = np.random.default_rng(0)
    for g in ctl.goals:
        hc = hierarchical_controller(goal_set, goal=g.requirement["cl"])
        for _ in range(60):
            x = ctl.lower + rng.random(2) * (ctl.upper - ctl.lower)
            s0 = int(g.nearest(0, x[None, :])[0])
            mine = [(j + 1, n) for j, n, _ in walk_steps(ctl, g, s0, g.requirement, search=False)]
            assert mine == hc.trajectory(x)


def test_path_stops_at_the_first_shape_that_meets_the_requirement(goal_set: Path) -> None:
    """A commanded value between learned goals: the walk of the nearest learned goal can pass
    through the band and out again; the path stops where it first meets the requirement
    (without the search, the learned walk alone, which here does pass through)."""
    ctl = MorphController.from_run(goal_set)
    rng = np.random.default_rng(5)
    passed_through = 0
    for _ in range(150):
        x = ctl.lower + rng.random(2) * (ctl.upper - ctl.lower)
        req = {"cl": float(rng.uniform(0.36, 0.54))}
        p = control(ctl, x, req)
        met = np.abs(p.cl - req["cl"]) <= ctl.tolerance
        assert not met[:-1].any()  # no shape before the last meets it
        walked = control(ctl, x, req, search=False)
        met = np.abs(walked.cl - req["cl"]) <= ctl.tolerance
        passed_through += bool(met[:-1].any())
    assert passed_through > 0  # the case the stop is for does occur


def test_from_run_goal_set_needs_a_learned_goal(goal_set: Path) -> None:
    with pytest.raises(ValueError, match="holds a goal set"):
        hierarchical_controller(goal_set)
    with pytest.raises(ValueError, match="was not learned"):
        hierarchical_controller(goal_set, goal=0.47)


def _brute_shortest(neighbors: np.ndarray, start: int, target: np.ndarray) -> int | None:
    dist = {start: 0}
    queue = deque([start])
    while queue:
        s = queue.popleft()
        if target[s]:
            return dist[s]
        for t in neighbors[s]:
            if t >= 0 and t not in dist:
                dist[t] = dist[s] + 1
                queue.append(t)
    return None


def test_bfs_is_a_shortest_route(goal_set: Path) -> None:
    ctl = MorphController.from_run(goal_set)
    lev = ctl.goals[0].levels[-1]
    rng = np.random.default_rng(1)
    for _ in range(30):
        target = rng.random(lev.nodes.shape[0]) < 0.05
        start = int(rng.integers(lev.nodes.shape[0]))
        route = shortest_route(lev.neighbors, start, target)
        best = _brute_shortest(lev.neighbors, start, target)
        if best is None:
            assert route is None
            continue
        assert route is not None and len(route) == best
        assert target[route[-1]] if route else target[start]
        for a, b in itertools.pairwise([start, *route]):
            assert b in lev.neighbors[a]  # every step is a directional move


def test_control_reaches_learned_and_in_between_goals(goal_set: Path) -> None:
    ctl = MorphController.from_run(goal_set)
    rng = np.random.default_rng(2)
    reached = 0
    for _ in range(100):
        x = ctl.lower + rng.random(2) * (ctl.upper - ctl.lower)
        g = float(rng.uniform(0.35, 0.55))
        p = control(ctl, x, {"cl": g})
        assert p.states[0].tolist() == x.tolist() and p.kinds[0] == "start"
        assert p.moves == p.states.shape[0] - 1
        assert p.reached == (abs(p.cl[-1] - g) <= ctl.tolerance)
        reached += p.reached
        # the coefficients reported are the model's at the shapes
        cl, _ = ctl.coefficients(p.states[-1:])
        assert cl[0] == pytest.approx(p.cl[-1], abs=1e-12)
    # goals 10 final ranges apart on 60 finest nodes: a commanded value midway can lie outside
    # the nearest goal's finest region; the shipped sets are measured in docs/control.md
    assert reached >= 85


def test_control_errors(goal_set: Path) -> None:
    ctl = MorphController.from_run(goal_set)
    with pytest.raises(ValueError, match="outside the domain D"):
        control(ctl, [9.0, 1.0], {"cl": 0.4})
    with pytest.raises(ValueError, match="outside the learned range"):
        control(ctl, [12.0, 1.0], {"cl": 0.7})
    with pytest.raises(ValueError, match="'cm' was not learned"):
        control(ctl, [12.0, 1.0], {"cl": 0.4, "cm": -0.05})


def test_reference_controller_gives_the_same_paths(goal_set: Path, tmp_path: Path) -> None:
    ref = _reference()
    out = tmp_path / "ctl.json"
    assert main(["export", str(goal_set), "--out", str(out)]) == 0
    doc = ref.load(out)
    ctl = MorphController.from_run(goal_set)
    rng = np.random.default_rng(3)
    for _ in range(150):
        x = ctl.lower + rng.random(2) * (ctl.upper - ctl.lower)
        g = {"cl": float(rng.uniform(0.35, 0.55))}
        p = control(ctl, x, g)
        r = ref.control(doc, x.tolist(), g, float(p.cl[0]), float(p.cm[0]))
        mine = [
            (int(lv), s.tolist(), k) for lv, s, k in zip(p.levels, p.states, p.kinds, strict=True)
        ]
        assert mine == [(lv, list(s), k) for lv, s, k in r]


def test_reference_controller_command_line(
    goal_set: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``python docs/reference_controller.py`` as a user runs it: --help, and bad input in one
    line with exit 2 (``--help`` was a traceback: it was read as the controller file)."""
    ref = _reference()
    out = tmp_path / "ctl.json"
    assert main(["export", str(goal_set), "--out", str(out)]) == 0
    capsys.readouterr()
    assert ref.main(["rc", "--help"]) == 0
    assert "usage:" in capsys.readouterr().out
    bad = {
        (): "usage:",
        ("/nonexistent.json", "12,1", "cl=0.4"): "No such file",
        (str(out), "12,x", "cl=0.4"): "START must be numbers",
        (str(out), "12,1,3", "cl=0.4"): "START gives 3 values",
        (str(out), "12,1", "cl0.4"): "REQUIREMENT must be NAME=VALUE",
        (str(out), "12,1", "cd=0.01"): "REQUIREMENT names cd",
    }
    for args, message in bad.items():
        assert ref.main(["rc", *args]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) <= 2 and message in err, (args, err)
    assert ref.main(["rc", str(out), "12,1", "cl=0.45"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split()[:2] == ["1", "start"]


def test_fly_arrays(goal_set: Path) -> None:
    ctl = MorphController.from_run(goal_set)
    f = fly(ctl, [0.4, {"cl": 0.52}, 0.37], {"thickness": 12.0, "camber": 1.0})
    assert len(f.segments) == 3
    m = sum(s.states.shape[0] for s in f.segments) - 2  # later segments share their start
    assert f.states.shape == (m, 2) and f.cl.shape == (m,) and f.segment.shape == (m,)
    for k in (1, 2):  # each segment starts where the previous one ended
        np.testing.assert_array_equal(f.segments[k].states[0], f.segments[k - 1].states[-1])
    assert np.all(np.isnan(f.target_cm))
    assert f.target_cl[-1] == 0.37


# --------------------------------------------------------------------------- commands


def test_cli_control_json(goal_set: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["control", str(goal_set), "--start", "t=12,m=1.0", "--goal", "cl=0.45", "--json"]
    assert main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    assert list(doc) == [
        "goal", "reached", "tolerance", "error", "learned", "learned_on_demand", "preference",
        "moves", "path",
    ]  # fmt: skip
    assert doc["learned_on_demand"] is None
    assert doc["goal"] == {"cl": 0.45} and doc["moves"] == len(doc["path"]) - 1
    assert doc["path"][0]["state"] == {"thickness": 12.0, "camber": 1.0}
    assert set(doc["path"][0]) == {"state", "cl", "cm", "level"}
    assert doc["tolerance"] == {"cl": pytest.approx(0.025 * 0.2)}
    assert doc["error"]["cl"] == pytest.approx(doc["path"][-1]["cl"] - 0.45, abs=1e-15)
    assert doc["reached"] == (abs(doc["path"][-1]["cl"] - 0.45) <= 0.025 * 0.2)


def test_cli_control_exit_status_follows_reached(
    goal_set: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """0 reached, 1 not reached (the JSON still printed), 2 bad input."""
    base = ["control", str(goal_set), "--start", "t=12,m=1.0", "--goal", "cl=0.45", "--json"]
    assert main(base) == 0
    assert json.loads(capsys.readouterr().out)["reached"] is True
    # a tolerance no node of the learned grid meets: not reached, exit 1, JSON written
    assert main([*base, "--tol", "1e-9"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert doc["reached"] is False and doc["tolerance"] == {"cl": 1e-9}
    assert abs(doc["error"]["cl"]) > 1e-9
    for bad in ("0", "-1", "nan", "cd=0.1", "cm=0.01"):
        assert main([*base, "--tol", bad]) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and ("--tol" in err or "tolerance" in err)


def test_tolerance_per_coefficient_decides_reached(goal_set: Path) -> None:
    """`reached` is every |error| within its own tolerance, checked on the final shape."""
    ctl = MorphController.from_run(goal_set)
    assert ctl.tolerance == pytest.approx(ctl.config.goal_ranges()[-1])
    rng = np.random.default_rng(7)
    for _ in range(30):
        x = ctl.lower + rng.random(2) * (ctl.upper - ctl.lower)
        g = float(rng.uniform(0.35, 0.55))
        tol = float(rng.choice([0.002, 0.005, 0.02]))
        p = control(ctl, x, {"cl": g}, tolerance={"cl": tol})
        cl, _ = ctl.coefficients(p.states[-1:])  # an evaluation of the final shape
        assert p.errors["cl"] == pytest.approx(cl[0] - g, abs=1e-12)
        assert p.reached == (abs(cl[0] - g) <= tol)
        assert p.tolerances == {"cl": tol}


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--start", "t=22,m=1", "--goal", "cl=0.4"], "outside the domain"),
        (["--start", "t=12,m=1", "--goal", "cd=0.4"], "unknown coefficient"),
        (["--start", "t=12,m=1", "--goal", "cl=0.9"], "outside the learned range"),
        (["--start", "t=12,m=1,p=40", "--goal", "cl=0.4"], "not a state axis"),
    ],
)
def test_cli_control_bad_input(
    goal_set: Path, args: list[str], match: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["control", str(goal_set), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and match in err


def test_cli_control_not_a_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["control", str(tmp_path), "--start", "t=12,m=1", "--goal", "cl=0.4"]) == 2
    assert "no finished run" in capsys.readouterr().err


def test_cli_fly_csv_toml_and_animation(
    goal_set: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sched = tmp_path / "flight.csv"
    sched.write_text("segment,cl\ntakeoff,0.5\ncruise,0.38\nland,0.53\n")
    gif, png, out = tmp_path / "f.gif", tmp_path / "f.png", tmp_path / "p.csv"
    argv = ["fly", str(goal_set), "--schedule", str(sched), "--start", "t=12,m=1"]
    assert main([*argv, "--csv", str(out), "--animate", str(gif), "--frame", str(png)]) == 0
    text = capsys.readouterr().out
    assert "segment takeoff: cl = 0.5" in text and "requirements met" in text
    rows = list(csv.DictReader(out.open()))
    assert rows[0]["kind"] == "start" and rows[0]["thickness"] == "12"
    assert {r["segment"] for r in rows} == {"takeoff", "cruise", "land"}
    from PIL import Image

    with Image.open(gif) as im:
        assert im.n_frames == 1 + 3 * (len(rows) - 1)
    assert png.stat().st_size > 1000
    toml = tmp_path / "flight.toml"
    toml.write_text('[[segment]]\nname = "a"\ncl = 0.5\n[[segment]]\ncl = 0.4\n')
    assert main(["fly", str(goal_set), "--schedule", str(toml), "-q"]) == 0
    assert (tmp_path / "flight.path.csv").is_file()
    # a requirement not met: exit 1, the path CSV still written
    (tmp_path / "flight.path.csv").unlink()
    assert main(["fly", str(goal_set), "--schedule", str(toml), "-q", "--tol", "1e-9"]) == 1
    assert "0 of 2 requirements met within cl +-1e-09" in capsys.readouterr().out
    assert (tmp_path / "flight.path.csv").is_file()


@pytest.mark.parametrize(
    ("content", "suffix", "match"),
    [
        ("cl\n0.4\n", ".csv", "must start with the header segment"),
        ("segment,cd\n1,0.4\n", ".csv", "distinct names of cl, cm"),
        ("segment,cl\n1,abc\n", ".csv", "line 2: cl must be a number"),
        ("segment,cl\n1,0.4\n1,0.5\n", ".csv", "repeats"),
        ("segment,cl\n", ".csv", "holds no segment"),
        ("segment,cl\n1,0.4,3\n", ".csv", "3 values"),
        ("segment,cl,cm\n1,0.4,0\n", ".csv", "learned requirements on cl"),
        ("[[segment]]\ncd = 1\n", ".toml", "unknown key"),
        ("x = 1\n", ".toml", "array of tables"),
        ("[[segment\n", ".toml", "not valid TOML"),
        ("segment,cl\n1,0.4\n", ".txt", "must be a .csv"),
    ],
)
def test_cli_fly_bad_schedules(
    goal_set: Path,
    tmp_path: Path,
    content: str,
    suffix: str,
    match: str,
    capsys: pytest.CaptureFixture[str],
) -> None:
    sched = tmp_path / f"s{suffix}"
    sched.write_text(content)
    assert main(["fly", str(goal_set), "--schedule", str(sched)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and match in err
    assert not (tmp_path / "s.path.csv").exists()


def test_cli_fly_refuses_a_csv_that_is_the_schedule(
    goal_set: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--csv`` naming the schedule itself overwrote it with the path CSV (the schedule lost)."""
    sched = tmp_path / "s.csv"
    text = "segment,cl\na,0.45\n"
    sched.write_text(text)
    for given in (str(sched), str(tmp_path / "." / "s.csv")):
        assert main(["fly", str(goal_set), "--schedule", str(sched), "--csv", given]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "is the schedule itself: writing it" in err, err
    assert sched.read_text() == text
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.csv"]


def test_read_schedule_missing_file(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="not found"):
        read_schedule(tmp_path / "none.csv")


def test_cli_fly_mp4_without_ffmpeg(
    goal_set: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: Any
) -> None:
    import shutil

    monkeypatch.setattr(shutil, "which", lambda name: None)
    sched = tmp_path / "f.csv"
    sched.write_text("segment,cl\n1,0.4\n")
    argv = ["fly", str(goal_set), "--schedule", str(sched), "--animate", str(tmp_path / "a.mp4")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "ffmpeg" in err
    assert not (tmp_path / "a.mp4").exists() and not (tmp_path / "f.path.csv").exists()


def test_cli_export_csv(goal_set: Path, tmp_path: Path) -> None:
    out = tmp_path / "tables"
    assert main(["export", str(goal_set), "--format", "csv", "--out", str(out)]) == 0
    index = list(csv.DictReader((out / "goals.csv").open()))
    assert [float(r["cl"]) for r in index] == [0.35, 0.4, 0.45, 0.5, 0.55]
    ctl = MorphController.from_run(goal_set)
    rows = list(csv.DictReader((out / "goal_001_level_2.csv").open()))
    lev = ctl.goals[1].levels[1]
    assert len(rows) == lev.nodes.shape[0]
    for s, r in enumerate(rows):
        assert float(r["camber"]) == lev.nodes[s, 1]
        assert int(r["camber+"]) == lev.neighbors[s, 3]
        a = int(lev.greedy[s])
        assert r["greedy_action"] == ("" if a < 0 else ["thickness-", "thickness+",
                                                         "camber-", "camber+"][a])  # fmt: skip


def test_single_goal_run_controls(tiny_config: Path, tmp_path: Path) -> None:
    """A plain `morphq learn` run is a controller for its one goal (cl and cm from the model)."""
    out = tmp_path / "one"
    assert main(["learn", "--config", str(tiny_config), "--out", str(out), "-q"]) == 0
    ctl = MorphController.from_run(out)
    p = control(ctl, [12.0, 1.0], 0.3)
    assert p.learned == {"cl": 0.3}
    from morphq.experiment.results import load_result

    hc = HierarchicalController.from_run(load_result(out))
    assert hc.trajectory(np.array([12.0, 1.0])) == hierarchical_controller(out).trajectory(
        np.array([12.0, 1.0])
    )
    s0 = int(ctl.goals[0].nearest(0, np.array([[12.0, 1.0]]))[0])
    walk = [(j + 1, n) for j, n, _ in walk_steps(ctl, ctl.goals[0], s0, {"cl": 0.3}, search=False)]
    assert walk == hc.trajectory(np.array([12.0, 1.0]))


# --------------------------------------------------------------------------- cl and cm


def test_requirement_vector_learning_uses_the_distance(tiny_config: Path) -> None:
    """Node values are g1 + d: pseudogoals are d <= gr and eq. (10) on them is d(s) - d(s')."""
    from morphq.aero import make_model
    from morphq.airfoil.problem import full_parameters, run_experiment
    from morphq.learn.mdp import make_mdp

    base = load_config(tiny_config)
    nodes = sample_nodes("halton", 40, base.problem.lower, base.problem.upper)
    model = make_model(base.aero)
    c = model.coefficients(full_parameters(nodes, base.problem))
    req = {"cl": float(c.cl[7]), "cm": float(c.cm[7])}  # met by level-1 node 7 exactly
    config = with_overrides(
        base,
        [f"goal.target={req['cl']!r}", "goal.second_coefficient=cm",
         f"goal.second_target={req['cm']!r}", "goal.second_weight=0.25",
         "multiresolution.levels=1", "grid.nodes=[40]"],
    )  # fmt: skip
    result = run_experiment(config, 0, aero=model)
    lev = result.levels[0]
    np.testing.assert_array_equal(lev.nodes, nodes)
    d = requirement_distance(c.cl, c.cm, req, weight=0.25)
    np.testing.assert_allclose(lev.values - req["cl"], d, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(lev.goal, np.abs(lev.values - req["cl"]) <= 0.025)
    mdp = make_mdp(lev.values, lev.neighbors, req["cl"], 0.025)
    valid = lev.neighbors >= 0
    expect = d[:, None] - d[np.where(valid, lev.neighbors, 0)]
    np.testing.assert_allclose(mdp.rewards[valid], expect[valid], rtol=0, atol=1e-15)


def test_trim_goal_set_and_control(tiny_config: Path, tmp_path: Path) -> None:
    base = with_overrides(
        load_config(tiny_config),
        ["goal.second_coefficient=cm", "goal.second_weight=0.25"],
    )
    # a grid of pairs of which the 2-D box meets only some (cm follows camber, like cl: about
    # -0.015 at cl 0.3 and -0.058 at cl 0.5 on this box)
    pairs = [(a, b) for a in (0.3, 0.5) for b in (-0.015, -0.058, -0.3)]
    config = goal_set_config(base, [a for a, _ in pairs], [b for _, b in pairs])
    with pytest.raises(ValueError, match="out of reach"):
        learn_goals(config, 0)
    result = learn_goals(config, 0, out=tmp_path / "trim", skip_unreachable=True)
    s = result.summary
    assert s["requirement"] == ["cl", "cm"]
    kept = [(g["requirement"]["cl"], g["requirement"]["cm"]) for g in s["goals"]]
    assert kept == [(0.3, -0.015), (0.5, -0.058)]
    # (0.3, -0.058) is within gr_1 in the weighted distance (a cm error of 0.043 weighs
    # 0.011) but no shape with cl near 0.3 has cm within the tolerance of -0.058: skipped
    assert {"cl": 0.3, "cm": -0.058} in s["skipped"]
    assert len(s["skipped"]) == len(pairs) - s["n_goals"]
    ctl = MorphController.from_run(tmp_path / "trim")
    req = ctl.goals[0].requirement
    p = control(ctl, [12.0, 1.0], req)
    d = requirement_distance(p.cl[-1:], p.cm[-1:], req, weight=0.25)[0]
    assert p.distance == pytest.approx(d)
    # reached: each coefficient within its own tolerance (not the weighted distance)
    tol = ctl.tolerance
    within = all(abs(p.errors[k]) <= tol for k in ("cl", "cm"))
    assert p.reached == within
    assert p.errors["cm"] == pytest.approx(p.cm[-1] - req["cm"], abs=1e-15)
    with pytest.raises(ValueError, match="must give cl, cm"):
        control(ctl, [12.0, 1.0], {"cl": req["cl"]})


def test_goal_set_rerun_reuses_finished_goals(goal_set: Path, tiny_config: Path) -> None:
    """An interrupted set resumes: goals complete in --out are read back, not learned again."""
    before = json.loads((goal_set / "summary.json").read_text())
    (goal_set / "summary.json").unlink()
    config = goal_set_config(load_config(tiny_config), parse_goal_range("0.35:0.55:0.05"))
    again = learn_goals(config, 0, out=goal_set).summary
    assert all(g.get("reused") for g in again["goals"])
    for a, b in zip(before["goals"], again["goals"], strict=True):
        assert a["end_to_end_success"] == b["end_to_end_success"]
        assert a["distinct_nodes"] == b["distinct_nodes"]
        # the evaluations each goal cost the set, as recorded when it was learned (they were
        # 0 for every reused goal, and the set's total only level 1's)
        assert a["aero_evaluations"] == b["aero_evaluations"] > 0
    assert again["aero_evaluations"] == before["aero_evaluations"]


def test_damaged_goal_set_is_refused(goal_set: Path, tmp_path: Path) -> None:
    import shutil

    bad = tmp_path / "bad"
    shutil.copytree(goal_set, bad)
    doc = json.loads((bad / "summary.json").read_text())
    doc["goals"][0]["dir"] = "../../elsewhere"
    (bad / "summary.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="goal directories are named goal_<k>"):
        MorphController.from_run(bad)
    doc["goals"][0]["dir"] = "goal_000"
    (bad / "summary.json").write_text(json.dumps(doc))
    npz = bad / "goal_000" / "level_1.npz"
    with np.load(npz) as data:
        arrays = {k: data[k] for k in data.files}
    arrays["neighbors"] = arrays["neighbors"] + 1000
    np.savez(npz, **arrays)
    ctl = MorphController.from_run(bad)  # a goal set's goals are read when first used
    with pytest.raises(ValueError, match="damaged"):
        control(ctl, [12.0, 1.0], {"cl": 0.35})


def test_goal_set_on_dask_and_in_processes_equals_serial(tiny_config: Path) -> None:
    """The same goals on a Dask executor, or two worker processes, learn the same controllers."""
    config = goal_set_config(load_config(tiny_config), (0.4, 0.45, 0.5))
    serial = learn_goals(config, 0).summary
    pool = learn_goals(config, 0, jobs=2).summary
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False) as cluster,
        distributed.Client(cluster) as client,
    ):
        dask = learn_goals(config, 0, executor=client.get_executor()).summary
    for other in (pool, dask):
        for a, b in zip(serial["goals"], other["goals"], strict=True):
            assert a["end_to_end_success"] == b["end_to_end_success"]
            assert a["levels"] == b["levels"]
    # one cache per worker: two workers may evaluate a shared node twice, never fewer
    assert pool["aero_evaluations"] >= serial["aero_evaluations"]


def test_cli_goals_pairs_need_the_second_coefficient(
    tiny_config: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["learn", "--config", str(tiny_config), "--out", str(tmp_path / "x")]
    assert main([*argv, "--goals", "cl=0.3:0.5:0.1;cm=-0.05"]) == 2
    assert "goal.second_coefficient" in capsys.readouterr().err
    assert main([*argv, "--goals", "cd=0.3"]) == 2
    assert "NAME=RANGE" in capsys.readouterr().err
    assert main([*argv, "--goals", "0.3:0.2:0.1"]) == 2
    assert "start:stop:step" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_cli_goal_set_from_the_config_key(
    tiny_config: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "keyed"
    argv = ["learn", "--config", str(tiny_config), "--set", "goal.targets=[0.4, 0.5]"]
    assert main([*argv, "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "2 goals; end-to-end success" in text and "aerodynamic evaluations:" in text
    s = json.loads((out / "summary.json").read_text())
    assert [g["requirement"] for g in s["goals"]] == [{"cl": 0.4}, {"cl": 0.5}]
    assert load_config(out / "config.toml").goal.targets == (0.4, 0.5)  # reads back


def test_commands_for_one_run_refuse_a_goal_set(
    goal_set: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # morphq plot and report draw a goal set's own figures (tests/plotting/test_goal_set.py)
    assert main(["learn", "--resume", str(goal_set)]) == 2
    assert "holds a goal set" in capsys.readouterr().err


def test_custom_objective_run_controls_on_its_own_axes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A custom objective's run: --start takes its own axes; the CLI cannot evaluate its
    shapes (exit 2, one line), the library does with the objective."""
    from doubles import objective_config
    from morphq.experiment.store.write import write_run
    from morphq.learn.driver import learn

    def f(x: np.ndarray) -> np.ndarray:
        return x[:, 0] + 0.5 * x[:, 1]

    config = objective_config(
        [0, 0], [1, 1], 0.8, initial_range=0.1, nodes=(40, 80), axis_names=("u", "v")
    )
    r = learn(f, config, seed=0)
    write_run(tmp_path / "obj", r)
    assert parse_start("u=0.1,v=0.2", ("u", "v")) == {"u": 0.1, "v": 0.2}
    argv = ["control", str(tmp_path / "obj"), "--start", "u=0.1,v=0.1", "--goal", "c=0.8"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "custom objective" in err
    ctl = MorphController.from_run(tmp_path / "obj", objective=f)
    p = control(ctl, {"u": 0.1, "v": 0.1}, {"c": 0.8})
    assert p.reached == (abs(f(p.states[-1:])[0] - 0.8) <= ctl.tolerance)
    np.testing.assert_allclose(p.cl, f(p.states), rtol=0, atol=1e-12)


def test_control_and_fly_prepare_the_kernels_first(
    goal_set: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """control and fly compile their kernels up front, with the one-time notice, as learn
    does (issue 21), after every input is checked and before the work."""
    import morphq.experiment.compiling as compiling

    seen: list[str] = []
    monkeypatch.setattr(compiling, "prepare_for", lambda config, **_: seen.append(config.name))
    base = ["control", str(goal_set), "--start", "t=12,m=1.0", "--goal", "cl=0.45", "--json"]
    assert main(base) == 0
    assert seen == ["tiny_goals"]
    assert main([*base[:-1], "--write-dat", str(tmp_path / "x.jpg")]) == 2  # refused first
    assert seen == ["tiny_goals"]
    schedule = tmp_path / "s.csv"
    schedule.write_text("segment,cl\na,0.4\nb,0.5\n")
    assert main(["fly", str(goal_set), "--schedule", str(schedule), "-q"]) == 0
    assert seen == ["tiny_goals", "tiny_goals"]


def test_a_tolerance_as_wide_as_the_coefficients_spread_is_refused(
    goal_set: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--tol 5`` (perhaps meant as 5 %) reported every command "reached" after 0 moves:
    every learned shape meets a tolerance as wide as the coefficient's spread."""
    ctl = MorphController.from_run(goal_set)
    cl = ctl.goals[0].levels[0].cl
    spread = float(cl.max() - cl.min())
    base = ["control", str(goal_set), "--start", "t=12,m=1.0", "--goal", "cl=0.45"]
    schedule = tmp_path / "f.csv"
    schedule.write_text("segment,cl\na,0.4\n")
    capsys.readouterr()
    for tol in ("5", f"cl={spread:.6f}"):
        for argv in (base, ["fly", str(goal_set), "--schedule", str(schedule)]):
            assert main([*argv, "--tol", tol]) == 2
            err = capsys.readouterr().err.strip()
            assert len(err.splitlines()) == 1 and "whole spread" in err, err
    assert main([*base, "--tol", f"{0.9 * spread:.6f}"]) == 0


def test_segment_names_no_font_has_are_one_note_not_a_warning_each(
    goal_set: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """CJK segment names printed one Matplotlib 'Glyph ... missing' warning per character
    (with a source line each) while `fly --animate` drew them as boxes."""
    import warnings

    from morphq.plotting._common import missing_glyphs

    assert missing_glyphs(["cruise", "climb", "x0 = 1.5"]) == ""
    if not missing_glyphs(["巡航"]):
        pytest.skip("an installed font has these characters")
    sched = tmp_path / "f.csv"
    sched.write_text("segment,cl\n巡航,0.4\n爬升,0.5\n", encoding="utf-8")
    gif = tmp_path / "a.gif"
    capsys.readouterr()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        main(["fly", str(goal_set), "--schedule", str(sched), "--animate", str(gif)])
    assert not [w for w in caught if "Glyph" in str(w.message)]
    notes = [ln for ln in capsys.readouterr().err.splitlines() if "no installed font" in ln]
    assert len(notes) == 1 and "'巡航爬升'" in notes[0], notes
    assert gif.stat().st_size > 0
