"""Learning on demand at the stated tolerances (issue 19): where a requirement's tolerances are
tighter than the set's goal region (a trim set's weighted region holds cm only within gr_M / w),
the goal learned on demand gets a region within every tolerance, recorded in the run directory
(its entry and its own summary), cross-checked when read and kept by a rerun of the set; a cl
set at its default tolerance learns exactly as before."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from morphq.aero import make_model
from morphq.airfoil.problem import full_parameters
from morphq.experiment.config import load_config, with_overrides
from morphq.experiment.control import MorphController
from morphq.experiment.goalset import learn_goals
from morphq.experiment.goalset_targets import check_refined, goal_config, goal_set_config
from morphq.experiment.results import load_result
from morphq.learn.control.flight import control

PAIRS = [(0.3, -0.015), (0.5, -0.058)]


@pytest.fixture(scope="module")
def trim(tmp_path_factory: pytest.TempPathFactory, tiny_config: Path) -> tuple[Path, object]:
    """A tiny trim set (w = 0.25, final range 0.005: cm within 0.02 in the learner's region)."""
    base = with_overrides(
        load_config(tiny_config), ["goal.second_coefficient=cm", "goal.second_weight=0.25"]
    )
    config = goal_set_config(base, [a for a, _ in PAIRS], [b for _, b in PAIRS])
    out = tmp_path_factory.mktemp("trim") / "trim"
    learn_goals(config, 0, out=out)
    return out, config


def _pair_at(ctl: MorphController, x: list[float]) -> dict[str, float]:
    """The (cl, cm) of shape ``x``: a requirement the box meets exactly."""
    cl, cm = ctl.coefficients(np.array([x]))
    return {"cl": round(float(cl[0]), 6), "cm": round(float(cm[0]), 6)}


def _learn_into_copy(
    trim: tuple[Path, object], tmp_path: Path, tol: dict[str, float]
) -> tuple[Path, MorphController, dict[str, float], dict[str, Any]]:
    """A copy of the set, the pair met at (12, 1.3) learned into it at ``tol``: the run, its
    controller, the pair and the new goal's entry."""
    run = tmp_path / "trim"
    shutil.copytree(trim[0], run)
    ctl = MorphController.from_run(run)
    req = _pair_at(ctl, [12.0, 1.3])
    return run, ctl, req, ctl.learn_goal(req, tol)


def test_refinement_is_what_the_tolerances_ask(trim: tuple[Path, object]) -> None:
    ctl = MorphController.from_run(trim[0])
    gr = ctl.config.goal_ranges()[-1]
    assert gr == pytest.approx(0.005)
    assert ctl.refinement(ctl.tolerances()) == {"second_weight": pytest.approx(1.0)}
    # the weighted region's own cm range (gr / w = 0.02): nothing to refine
    assert ctl.refinement({"cl": gr, "cm": gr / 0.25}) is None
    # a tighter cl: every level's range scaled; cm then within (gr / 2) / w = 0.01 already
    assert ctl.refinement({"cl": gr / 2, "cm": 0.01}) == {"initial_range": pytest.approx(0.0125)}
    got = ctl.refinement({"cl": gr / 2, "cm": 0.005})
    assert got == {"initial_range": pytest.approx(0.0125), "second_weight": pytest.approx(0.5)}


def test_goal_learned_at_the_stated_tolerances_is_recorded_and_read_back(
    trim: tuple[Path, object], tmp_path: Path
) -> None:
    tol = {"cl": 0.005, "cm": 0.005}
    run, ctl, req, entry = _learn_into_copy(trim, tmp_path, tol)
    assert entry["refined"] == {"second_weight": pytest.approx(1.0)}
    goal_dir = run / entry["dir"]
    mine = json.loads((goal_dir / "summary.json").read_text())
    assert mine["refined"] == entry["refined"]
    assert mine["config"]["goal"]["second_weight"] == pytest.approx(1.0)
    # its finest level's goal region lies within both tolerances: every pseudogoal meets them
    # (cl and cm evaluated again by a fresh model, not read from the goal's files)
    data = load_result(goal_dir)
    last = data.levels[-1]
    assert last.goal.any()
    fresh = make_model(ctl.config.aero)
    c = fresh.coefficients(full_parameters(last.nodes[last.goal], ctl.config.problem))
    assert np.all(np.abs(np.asarray(c.cl) - req["cl"]) <= tol["cl"] + 1e-12)
    assert np.all(np.abs(np.asarray(c.cm) - req["cm"]) <= tol["cm"] + 1e-12)
    # the set's summary and a fresh controller accept it (the cross-check reads "refined")
    again = MorphController.from_run(run)
    assert len(again.goals) == len(PAIRS) + 1
    p = control(again, [12.0, 1.0], req, tolerance=tol)
    assert p.learned_on_demand is None  # learned already: followed, not learned again
    # a rerun of the set's own learning keeps the refined goal as it is
    stamp = (goal_dir / "summary.json").stat().st_mtime_ns
    summary = learn_goals(trim[1], 0, out=run).summary  # type: ignore[arg-type]
    assert summary["goals"][-1].get("reused") and summary["goals"][-1]["refined"]
    assert (goal_dir / "summary.json").stat().st_mtime_ns == stamp
    MorphController.from_run(run)


def test_an_edited_refinement_is_refused(trim: tuple[Path, object], tmp_path: Path) -> None:
    run = _learn_into_copy(trim, tmp_path, {"cl": 0.005, "cm": 0.005})[0]
    doc = json.loads((run / "summary.json").read_text())
    for bad, match in (
        ({"second_weight": 0.5}, "does not hold goal 2"),  # another region than its run's
        ({"second_weight": -1}, "must be a number > 0"),
        ({"nodes": 3}, "mapping of"),
    ):
        doc["goals"][-1]["refined"] = bad
        (run / "summary.json").write_text(json.dumps(doc))
        with pytest.raises(ValueError, match=match):
            MorphController.from_run(run)
    del doc["goals"][-1]["refined"]  # dropped: the goal's run is not the set's plain goal
    (run / "summary.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="does not hold goal 2"):
        MorphController.from_run(run)


def test_check_refined() -> None:
    assert check_refined(None) == {}
    assert check_refined({"finer_nodes": 4}) == {"finer_nodes": 4}
    for bad in ([1], {"finer_nodes": 1.5}, {"finer_nodes": True}, {"initial_range": float("nan")}):
        with pytest.raises(ValueError):
            check_refined(bad)


def test_cl_set_at_its_default_tolerance_is_not_refined(tiny_config: Path) -> None:
    config = goal_set_config(load_config(tiny_config), [0.3, 0.5])
    assert goal_config(config, {"cl": 0.4}, None) == goal_config(config, {"cl": 0.4})
    refined = goal_config(config, {"cl": 0.4}, {"initial_range": 0.01, "finer_nodes": 4})
    assert refined.goal.initial_range == 0.01 and refined.grid.nodes == (40, 240)


def test_a_refined_goal_that_stops_short_gets_more_nodes_along_the_band(
    trim: tuple[Path, object], tmp_path: Path
) -> None:
    # cm within 0.0005: weight 10, a region no node of level 2 lies in at 60 nodes (this
    # seed); at 4 x 60 nodes, some do
    run, _, _, entry = _learn_into_copy(trim, tmp_path, {"cl": 0.005, "cm": 0.0005})
    assert entry["refined"] == {"second_weight": pytest.approx(10.0), "finer_nodes": 4}
    data = load_result(run / entry["dir"])
    assert data.config.grid.nodes == (40, 240)
    assert [lev.nodes.shape[0] for lev in data.levels] == [40, 240]
    assert data.levels[-1].goal.any()
    MorphController.from_run(run)  # read back, cross-checked


def test_cli_names_the_refinement(
    trim: tuple[Path, object], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from morphq.cli import main

    run = tmp_path / "trim"
    shutil.copytree(trim[0], run)
    req = _pair_at(MorphController.from_run(run), [11.0, 2.0])
    argv = ["control", str(run), "--start", "t=12,m=1", "--goal"]
    argv += [",".join(f"{k}={v!r}" for k, v in req.items()), "--tol", "cl=0.001,cm=0.001"]
    capsys.readouterr()
    assert main([*argv, "--no-learn"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    want = "at a goal region within each tolerance (initial_range 0.005, second_weight 1, as"
    assert want in err
    code = main(argv)
    out = capsys.readouterr().out
    # level 1 has no node within 0.005 of it: the cm tolerance at the set's own ranges
    assert "at a goal region within each tolerance: second_weight 5" in out
    assert code == (0 if "\nreached:" in out else 1)
