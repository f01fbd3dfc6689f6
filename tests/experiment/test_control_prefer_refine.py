"""A preference refined along the band (``--prefer-refine``, issue 19): a goal with 4x the nodes
learned into the run where none is near, recorded and reused; the preferred shape checked
against brute force over both goals' finest levels and an evaluation of the final shape."""

from __future__ import annotations

import itertools
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from test_control_prefer import _connected

from morphq.cli import main
from morphq.experiment.control import MorphController
from morphq.experiment.goalset import FINER_NODES
from morphq.learn.control.flight import control, fly


@pytest.fixture(scope="module")
def coarse(tmp_path_factory: pytest.TempPathFactory, tiny_config: Path) -> Path:
    out = tmp_path_factory.mktemp("refine") / "goals"
    argv = ["learn", "--config", str(tiny_config), "--goals", "0.35:0.55:0.1", "--out", str(out)]
    assert main([*argv, "-q"]) == 0
    return out


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def _best_abs_cm(ctl: MorphController, gi: int, end: np.ndarray, cl: float) -> float:
    """Brute force: least |cm| among goal ``gi``'s finest nodes within tolerance connected to
    the node at ``end`` (or its nearest)."""
    goal = ctl.goals[gi]
    lev = goal.levels[-1]
    on = np.flatnonzero(np.all(lev.nodes == end, axis=1))
    s = int(on[0]) if on.size else int(goal.nearest(len(goal.levels) - 1, end[None, :])[0])
    ok = [t for t in _connected(lev.neighbors, s) if abs(lev.cl[t] - cl) <= ctl.tolerance]
    return min((abs(float(lev.cm[t])) for t in ok), default=np.inf)


def test_refined_preference_is_the_best_of_both_bands(coarse: Path, tmp_path: Path) -> None:
    ctl = MorphController.from_run(_copy(coarse, tmp_path / "g"))
    rng = np.random.default_rng(21)
    better = 0
    tried = 0
    for _ in range(8):
        x = ctl.lower + rng.random(2) * (ctl.upper - ctl.lower)
        req = {"cl": float(rng.uniform(0.37, 0.53))}
        plain = control(ctl, x, req, learn=True)
        if not plain.reached:
            continue
        tried += 1
        unrefined = control(ctl, x, req, learn=True, prefer="min-abs-cm")
        n = len(ctl.targets)
        p = control(ctl, x, req, learn=True, prefer="min-abs-cm", prefer_refine=True)
        assert p.reached and p.preference is not None
        band = p.preference["refined"]
        gi = int(np.flatnonzero(np.abs(ctl.targets[:, 0] - band["learned"]["cl"]) < 1e-12)[0])
        assert ctl.refinements[gi]["finer_nodes"] == FINER_NODES
        if band["learned_on_demand"] is not None:
            assert len(ctl.targets) == n + 1 and gi == n
        # the plain part is the plain path; the preferred shape never worse than unrefined
        np.testing.assert_array_equal(p.states[: plain.states.shape[0]], plain.states)
        assert abs(p.cm[-1]) <= abs(unrefined.cm[-1]) + 1e-15
        # brute force over the followed goal's and the refined goal's finest levels
        followed = ctl.candidate_goals(plain.learned, 1)[0]
        best = min(
            abs(float(plain.cm[-1])),
            _best_abs_cm(ctl, followed, plain.states[-1], req["cl"]),
            _best_abs_cm(ctl, gi, plain.states[-1], req["cl"]),
        )
        assert abs(p.cm[-1]) == pytest.approx(best, abs=1e-15)
        # the model at the final shape meets the requirement
        cl, cm = ctl.coefficients(p.states[-1:])
        assert abs(cl[0] - req["cl"]) <= ctl.tolerance
        assert cm[0] == pytest.approx(p.cm[-1], abs=1e-12)
        # every preferred move goes to a listed neighbour of the level it lies on
        if band["chosen"]:
            lev = ctl.goals[gi].levels[-1]
            k = int(np.flatnonzero(np.array(p.kinds) == "prefer")[0])
            nodes = [int(np.flatnonzero(np.all(lev.nodes == st, axis=1))[0]) for st in p.states[k:]]
            for a, b in itertools.pairwise(nodes):
                assert b in lev.neighbors[a]
        better += abs(p.cm[-1]) < abs(unrefined.cm[-1]) - 1e-12
    assert tried >= 4
    assert better > 0  # the band's extra nodes find a better shape somewhere


def test_refined_goal_is_recorded_and_reused(coarse: Path, tmp_path: Path) -> None:
    run = _copy(coarse, tmp_path / "g")
    ctl = MorphController.from_run(run)
    x, req = [12.0, 1.0], {"cl": 0.4437}
    p = control(ctl, x, req, learn=True, prefer="min-abs-cm", prefer_refine=True)
    entry = p.preference["refined"]["learned_on_demand"]
    assert entry is not None and entry["aero_evaluations"] > 0
    doc = json.loads((run / "summary.json").read_text())
    last = doc["goals"][-1]
    assert last["dir"] == entry["dir"] and last["learned_on_demand"] is True
    assert last["refined"] == {"finer_nodes": FINER_NODES}
    assert last["requirement"]["cl"] == pytest.approx(0.4437)
    # more nodes along the band: every level after the first has 4x the set's nodes
    own = json.loads((run / entry["dir"] / "summary.json").read_text())
    assert own["refined"] == {"finer_nodes": FINER_NODES}
    first = MorphController.from_run(run).goals[0]
    refined = MorphController.from_run(run).goals[len(doc["goals"]) - 1]
    assert refined.levels[0].nodes.shape == first.levels[0].nodes.shape
    assert refined.levels[1].nodes.shape[0] == FINER_NODES * first.levels[1].nodes.shape[0]
    # a fresh controller reads it and reuses it for a command near it: nothing learned
    again = MorphController.from_run(run)
    q = control(again, x, {"cl": 0.4441}, learn=True, prefer="min-abs-cm", prefer_refine=True)
    assert q.preference["refined"]["learned_on_demand"] is None
    assert q.preference["refined"]["learned"] == {"cl": pytest.approx(0.4437)}
    assert len(json.loads((run / "summary.json").read_text())["goals"]) == len(doc["goals"])
    # a command outside its tolerance learns its own
    r = control(again, x, {"cl": 0.4637}, learn=True, prefer="min-abs-cm", prefer_refine=True)
    assert r.reached and r.preference["refined"]["learned_on_demand"] is not None


def test_a_learned_requirement_is_refined_beside_it(coarse: Path, tmp_path: Path) -> None:
    ctl = MorphController.from_run(_copy(coarse, tmp_path / "g"))
    p = control(ctl, [12.0, 1.0], {"cl": 0.45}, learn=True, prefer="min-abs-cm", prefer_refine=True)
    assert p.reached
    got = p.preference["refined"]["learned"]["cl"]
    assert got == pytest.approx(0.45 + 1e-3 * ctl.tolerance, abs=1e-12)


def test_cli_refuses_prefer_refine_without_prefer_or_with_no_learn(
    coarse: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = _copy(coarse, tmp_path / "g")
    before = (run / "summary.json").read_text()
    argv = ["control", str(run), "--start", "t=12,m=1", "--goal", "cl=0.4437", "--prefer-refine"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--prefer-refine needs --prefer" in err[0]
    assert main([*argv, "--prefer", "min-abs-cm", "--no-learn"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "drop --no-learn" in err[0]
    sched = tmp_path / "f.csv"
    sched.write_text("segment,cl\na,0.4437\n")
    assert main(["fly", str(run), "--schedule", str(sched), "--prefer-refine"]) == 2
    assert "--prefer-refine needs --prefer" in capsys.readouterr().err
    assert (run / "summary.json").read_text() == before  # nothing written


def test_cli_prefer_refine_prints_the_learned_band(
    coarse: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = _copy(coarse, tmp_path / "g")
    argv = ["control", str(run), "--start", "t=12,m=1", "--goal", "cl=0.4437"]
    code = main([*argv, "--prefer", "min-abs-cm", "--prefer-refine"])
    out = capsys.readouterr().out
    assert code == 0
    assert "along the band for --prefer-refine (finer_nodes 4)" in out
    assert "on the band of the goal learned for cl = 0.4437 with more nodes" in out
    assert main([*argv, "--prefer", "min-abs-cm", "--prefer-refine", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["preference"]["refined"]["learned_on_demand"] is None  # reused
    sched = tmp_path / "f.csv"
    sched.write_text("segment,cl,prefer\na,0.4437,min-abs-cm\nb,0.4,\n")
    flight = fly(MorphController.from_run(run), [0.4437, 0.4], [12.0, 1.0],
                 prefer=["min-abs-cm", None], learn=True, prefer_refine=True)  # fmt: skip
    assert flight.segments[0].preference["refined"]["learned_on_demand"] is None
    assert flight.segments[1].preference is None
    fly_argv = ["fly", str(run), "--schedule", str(sched), "--start", "t=12,m=1", "-q"]
    assert main([*fly_argv, "--csv", str(tmp_path / "p.csv"), "--prefer-refine"]) == 0
    assert "along the band" not in capsys.readouterr().out  # reused: nothing learned
    sched.write_text("segment,cl,prefer\na,0.4137,min-abs-cm\n")
    code = main([*fly_argv, "--csv", str(tmp_path / "q.csv"), "--prefer-refine"])
    out = capsys.readouterr().out
    assert code == 0 and "learned cl = 0.4137 into" in out and "along the band" in out


def test_a_single_goal_run_refuses_prefer_refine(
    tiny_config: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = tmp_path / "one"
    assert main(["learn", "--config", str(tiny_config), "--out", str(run), "-q"]) == 0
    capsys.readouterr()
    argv = ["control", str(run), "--start", "t=12,m=1", "--goal", "cl=0.3"]
    assert main([*argv, "--prefer", "min-abs-cm", "--prefer-refine"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "a single goal's" in err[0]
