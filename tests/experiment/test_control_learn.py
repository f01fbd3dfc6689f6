"""Learning a commanded value on demand (issue 19): `control`/`fly` learn into a goal set what
no learned goal's controller reaches, `--no-learn` refuses it, and the goal learned so is the
goal a goal set would have learned for that value (the sharing changes only the cost)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from morphq.cli import main
from morphq.experiment.control import MorphController
from morphq.experiment.results import load_result
from morphq.learn.control.flight import control, fly
from morphq.learn.control.morph import NotCoveredError


@pytest.fixture(scope="module")
def coarse(tmp_path_factory: pytest.TempPathFactory, tiny_config: Path) -> tuple[Path, Path]:
    """A goal set spaced 0.1 (20 final ranges) and its configuration file."""
    cfg = tiny_config
    out = tmp_path_factory.mktemp("coarse") / "goals"
    argv = ["learn", "--config", str(cfg), "--goals", "0.3:0.6:0.1", "--out", str(out), "-q"]
    assert main(argv) == 0
    return out, cfg


def _missed(ctl: MorphController) -> tuple[np.ndarray, float]:
    """A (start, value) no learned goal's controller reaches."""
    rng = np.random.default_rng(5)
    for _ in range(500):
        x = ctl.lower + rng.random(2) * (ctl.upper - ctl.lower)
        g = round(float(rng.uniform(0.3, 0.6)), 4)
        if not control(ctl, x, {"cl": g}).reached:
            return x, g
    raise AssertionError("every command reached: the set is not coarse enough for this test")


def test_learn_on_demand_reaches_and_records(coarse: tuple[Path, Path], tmp_path: Path) -> None:
    run = tmp_path / "goals"
    shutil.copytree(coarse[0], run)
    ctl = MorphController.from_run(run)
    x, g = _missed(ctl)
    with pytest.raises(NotCoveredError, match="twice the tolerance"):
        control(ctl, x, {"cl": g}, learn=False)
    before = json.loads((run / "summary.json").read_text())
    p = control(ctl, x, {"cl": g}, learn=True)
    assert p.learned_on_demand is not None
    # the new goal is tried first (distance 0); `learned` names the controller that was
    # followed (another candidate where the new goal's own controller falls short)
    assert ctl.candidate_goals({"cl": g}, 1) == [len(ctl.goals) - 1]
    cl, _ = ctl.coefficients(p.states[-1:])  # the final shape evaluated again
    assert p.reached == (abs(cl[0] - g) <= ctl.tolerance)
    after = json.loads((run / "summary.json").read_text())
    assert after["n_goals"] == before["n_goals"] + 1 == len(after["goals"])
    entry = after["goals"][-1]
    assert entry["requirement"] == {"cl": g} and entry["learned_on_demand"] is True
    assert "refined" not in entry  # a cl set at its default tolerance: learned as before
    assert after["learned_on_demand"] == [before["n_goals"]]
    assert after["config"]["goal"]["targets"][-1] == g
    assert after["aero_evaluations"] == before["aero_evaluations"] + entry["aero_evaluations"]
    # level 1 and the neighbours' nodes shared: fewer evaluations than the goal's own nodes
    assert 0 < entry["aero_evaluations"] < entry["distinct_nodes"]
    assert not (run / ".morphq.lock").exists()
    # the run directory now holds it: a fresh controller follows it, nothing learned again
    again = MorphController.from_run(run)
    q = control(again, x, {"cl": g}, learn=True)
    assert q.learned_on_demand is None and q.learned == p.learned
    np.testing.assert_array_equal(q.states, p.states)
    assert len(json.loads((run / "summary.json").read_text())["goals"]) == after["n_goals"]


def test_goal_learned_on_demand_is_the_goal_a_set_learns(
    coarse: tuple[Path, Path], tmp_path: Path
) -> None:
    """Sharing evaluations changes the cost, not what is learned: the same tables as a set
    learned for that value alone (same configuration and seed)."""
    run = tmp_path / "goals"
    shutil.copytree(coarse[0], run)
    ctl = MorphController.from_run(run)
    entry = ctl.learn_goal({"cl": 0.45})
    alone = tmp_path / "alone"
    cfg = str(coarse[1])
    assert main(["learn", "--config", cfg, "--goals", "0.45", "--out", str(alone), "-q"]) == 0
    a = load_result(run / entry["dir"])
    b = load_result(alone / "goal_000")
    assert len(a.levels) == len(b.levels)
    for la, lb in zip(a.levels, b.levels, strict=True):
        np.testing.assert_array_equal(la.nodes, lb.nodes)
        np.testing.assert_array_equal(la.q, lb.q)
        np.testing.assert_array_equal(la.goal, lb.goal)
    solo = json.loads((alone / "summary.json").read_text())["aero_evaluations"]
    assert entry["aero_evaluations"] < solo


def test_cli_no_learn_refuses_and_fly_learns(
    coarse: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = tmp_path / "goals"
    shutil.copytree(coarse[0], run)
    x, g = _missed(MorphController.from_run(run))
    start = f"t={float(x[0])!r},m={float(x[1])!r}"
    argv = ["control", str(run), "--start", start, "--goal", f"cl={g}"]
    assert main([*argv, "--no-learn"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "spaced cl 0.1" in err and "--no-learn" in err
    sched = tmp_path / "f.csv"
    sched.write_text(f"segment,cl\nfirst,{g}\nsecond,0.4\n")
    assert main(["fly", str(run), "--schedule", str(sched), "--start", start, "--no-learn"]) == 2
    capsys.readouterr()
    assert not (tmp_path / "f.path.csv").exists()  # refused before anything was written
    code = main(["fly", str(run), "--schedule", str(sched), "--start", start, "-q"])
    out = capsys.readouterr().out
    assert f"learned cl = {g:g} into" in out
    flight = fly(MorphController.from_run(run), [g, 0.4], x)
    assert code == (0 if flight.reached.all() else 1)
    assert json.loads((run / "summary.json").read_text())["learned_on_demand"] == [4]


def test_single_goal_run_is_not_learned_into(tmp_path: Path, tiny_config: Path) -> None:
    cfg = tiny_config
    run = tmp_path / "one"
    assert main(["learn", "--config", str(cfg), "--out", str(run), "-q"]) == 0
    ctl = MorphController.from_run(run)
    with pytest.raises(ValueError, match="only a goal set"):
        ctl.learn_goal({"cl": 0.3})
