"""Preferences among the shapes that meet a requirement (issue 19): min-cd, min-abs-cm,
min-travel, checked against brute force over the learned graph and an evaluation of the
final shape."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from morphq.cli import main
from morphq.experiment.control import MorphController
from morphq.learn.control.flight import control, fly
from morphq.learn.control.prefer import path_travel


@pytest.fixture(scope="module")
def goal_set(tmp_path_factory: pytest.TempPathFactory, tiny_config: Path) -> Path:
    cfg = tiny_config
    out = tmp_path_factory.mktemp("prefer") / "goals"
    argv = ["learn", "--config", str(cfg), "--goals", "0.35:0.55:0.02", "--out", str(out), "-q"]
    assert main(argv) == 0
    return out


def _connected(neighbors: np.ndarray, start: int, allowed: np.ndarray | None = None) -> set[int]:
    """Depth-first: every node connected to ``start`` (through ``allowed`` nodes only)."""
    if allowed is not None and not allowed[start]:
        return set()
    seen, todo = {start}, [start]
    while todo:
        s = todo.pop()
        for t in neighbors[s]:
            if t >= 0 and int(t) not in seen and (allowed is None or allowed[t]):
                seen.add(int(t))
                todo.append(int(t))
    return seen


@pytest.mark.parametrize("route", ["band", "any"])
def test_min_abs_cm_is_the_best_connected_shape_in_tolerance(goal_set: Path, route: str) -> None:
    ctl = MorphController.from_run(goal_set)
    rng = np.random.default_rng(11)
    improved = left = 0
    for _ in range(20):
        x = ctl.lower + rng.random(2) * (ctl.upper - ctl.lower)
        req = {"cl": float(rng.uniform(0.36, 0.54))}
        plain = control(ctl, x, req)
        p = control(ctl, x, req, prefer="min-abs-cm", prefer_route=route)
        if not plain.reached:
            assert p.preference is None
            continue
        np.testing.assert_array_equal(p.states[: plain.states.shape[0]], plain.states)
        assert p.reached and p.preference is not None
        assert abs(p.cm[-1]) <= abs(plain.cm[-1])
        assert p.preference["plain_cost"] == pytest.approx(abs(plain.cm[-1]))
        # brute force: every node of the followed goal's finest level, connected to where the
        # plain path stopped, within tolerance
        goal = ctl.goals[ctl.candidate_goals(plain.learned, 1)[0]]
        lev = goal.levels[-1]
        end = np.flatnonzero(np.all(lev.nodes == plain.states[-1], axis=1))
        s = (
            int(end[0])
            if end.size
            else int(goal.nearest(len(goal.levels) - 1, plain.states[-1:])[0])
        )
        within = np.abs(lev.cl - req["cl"]) <= ctl.tolerance
        reach = _connected(lev.neighbors, s, within if route == "band" else None)
        ok = [t for t in reach if within[t]]
        best = min([abs(lev.cm[t]) for t in ok] + [abs(plain.cm[-1])])
        assert abs(p.cm[-1]) == pytest.approx(best, abs=1e-15)
        # the coefficients reported are the model's at the final shape
        cl, _ = ctl.coefficients(p.states[-1:])
        assert (
            cl[0] == pytest.approx(p.cl[-1], abs=1e-12) and abs(cl[0] - req["cl"]) <= ctl.tolerance
        )
        # every preferred move goes to a listed neighbour of the level
        k = plain.states.shape[0] - (0 if end.size else 1)
        nodes = [int(np.flatnonzero(np.all(lev.nodes == st, axis=1))[0]) for st in p.states[k:]]
        for a, b in zip([s, *nodes], nodes, strict=False):
            assert a == b or b in lev.neighbors[a]
        improved += abs(p.cm[-1]) < abs(plain.cm[-1])
        # the shapes after the band is first reached: all within it on the band route
        met = np.abs(p.cl - req["cl"]) <= ctl.tolerance
        after = met[int(np.argmax(met)) :]
        assert p.preference["off_band"] == int(np.sum(~after))
        assert p.preference["route"] == route
        if route == "band":
            assert after.all()
        left += p.preference["off_band"] > 0
    assert improved > 0
    if route == "any":  # the check above can fail: some routes do leave the band
        assert left > 0


def test_min_travel_is_not_longer(goal_set: Path) -> None:
    ctl = MorphController.from_run(goal_set)
    rng = np.random.default_rng(12)
    for _ in range(20):
        x = ctl.lower + rng.random(2) * (ctl.upper - ctl.lower)
        req = {"cl": float(rng.uniform(0.36, 0.54))}
        plain = control(ctl, x, req)
        p = control(ctl, x, req, prefer="min-travel")
        if plain.reached:
            assert (
                p.reached and path_travel(ctl, p.states) <= path_travel(ctl, plain.states) + 1e-12
            )
            assert p.preference is not None
            assert p.preference["travel"] == pytest.approx(path_travel(ctl, p.states))


def test_min_cd_with_neuralfoil(goal_set: Path) -> None:
    pytest.importorskip("neuralfoil")
    from morphq.aero import make_model
    from morphq.aero.config import AeroConfig
    from morphq.airfoil.problem import full_parameters

    ctl = MorphController.from_run(goal_set)
    with pytest.raises(ValueError, match="--re 1e6"):
        control(ctl, [12.0, 1.0], {"cl": 0.45}, prefer="min-cd")
    plain = control(ctl, [12.0, 1.0], {"cl": 0.45})
    p = control(ctl, [12.0, 1.0], {"cl": 0.45}, prefer="min-cd", reynolds=1e6)
    assert p.reached and p.preference is not None
    assert p.preference["model"] == "NeuralFoil at Re 1e+06"
    nf = make_model(AeroConfig(model="neuralfoil", panels=40, reynolds=1e6))
    cd = nf.coefficients(
        full_parameters(np.vstack([plain.states[-1], p.states[-1]]), ctl.config.problem)
    ).cd
    assert cd[1] <= cd[0]
    assert p.preference["cost"] == pytest.approx(cd[1]) and p.preference[
        "plain_cost"
    ] == pytest.approx(cd[0])


def test_cli_prefer_and_schedule_column(
    goal_set: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["control", str(goal_set), "--start", "t=12,m=1", "--goal", "cl=0.45", "--no-learn"]
    assert main([*argv, "--prefer", "min-abs-cm", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["preference"]["prefer"] == "min-abs-cm"
    assert doc["preference"]["route"] == "any"
    off = doc["preference"]["off_band"]
    assert main([*argv, "--prefer", "min-abs-cm"]) == 0
    line = "the way leaves the band" if off else "the way stays within tolerance"
    assert line in capsys.readouterr().out
    assert main([*argv, "--prefer", "min-abs-cm", "--prefer-route", "band", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["preference"]["route"] == "band" and doc["preference"]["off_band"] == 0
    assert main([*argv, "--prefer", "min-abs-cm", "--prefer-route", "band"]) == 0
    assert "the way stays within tolerance" in capsys.readouterr().out
    with pytest.raises(SystemExit) as bad_route:  # argparse's choices: one line, exit 2
        main([*argv, "--prefer", "min-abs-cm", "--prefer-route", "never"])
    assert bad_route.value.code == 2 and "--prefer-route" in capsys.readouterr().err
    assert main([*argv, "--prefer", "min-cd"]) == 2
    assert "--re" in capsys.readouterr().err
    # --re: a Reynolds number in (0, 1e9], named as --re, and only where min-cd uses it
    for bad, why in (("nan", "finite"), ("-5", "(0, 1e+09]"), ("1e30", "(0, 1e+09]")):
        assert main([*argv, "--prefer", "min-cd", "--re", bad]) == 2
        err = capsys.readouterr().err
        assert err.startswith("morphq control: error: --re must") and why in err, err
    assert main([*argv, "--re", "1e6"]) == 2  # without --prefer min-cd it did nothing
    assert "does nothing with no --prefer" in capsys.readouterr().err
    assert main([*argv, "--prefer", "min-abs-cm", "--re", "1e6"]) == 2
    assert "does nothing with --prefer min-abs-cm" in capsys.readouterr().err
    fly_argv = ["fly", str(goal_set), "--schedule", str(tmp_path / "none.csv"), "--re", "-1"]
    assert main(fly_argv) == 2
    assert "--re must be in (0, 1e+09], got -1" in capsys.readouterr().err
    sched = tmp_path / "f.csv"
    sched.write_text("segment,cl,prefer\na,0.45,min-abs-cm\nb,0.4,\nc,0.5,min-travel\n")
    main(["fly", str(goal_set), "--schedule", str(sched), "--start", "t=12,m=1", "--no-learn"])
    out = capsys.readouterr().out
    assert "preferred min-abs-cm" in out and "preferred min-travel" in out
    flight = fly(
        MorphController.from_run(goal_set),
        [0.45, 0.4, 0.5],
        [12.0, 1.0],
        prefer=["min-abs-cm", None, "min-travel"],
    )
    assert flight.segments[1].preference is None
    kept = fly(
        MorphController.from_run(goal_set),
        [0.45, 0.4, 0.5],
        [12.0, 1.0],
        prefer="min-abs-cm",
        prefer_route="band",
    )
    for seg in kept.segments:
        assert seg.preference is not None and seg.preference["route"] == "band"
        met = np.abs(seg.cl - seg.requirement["cl"]) <= seg.tolerances["cl"]
        assert met[int(np.argmax(met)) :].all()
    with pytest.raises(ValueError, match="prefer_route must be one of any, band"):
        fly(MorphController.from_run(goal_set), [0.45], prefer="min-abs-cm", prefer_route="x")
    bad = tmp_path / "bad.csv"
    bad.write_text("segment,cl,prefer\na,0.45,max-lift\n")
    assert main(["fly", str(goal_set), "--schedule", str(bad)]) == 2
    assert "prefer must be empty or one of" in capsys.readouterr().err


def test_the_verdict_counts_every_move(goal_set: Path) -> None:
    """The verdict's parts add up to its moves (hand-overs and the preference's moves were
    left out: "27 moves (6 by the policy, 1 by the final search)")."""
    import re

    from morphq.commands.control import format_verdict

    ctl = MorphController.from_run(goal_set)
    for prefer in (None, "min-abs-cm"):
        p = control(ctl, [12.0, 1.0], {"cl": 0.45}, prefer=prefer)
        line = format_verdict(p)
        total, parts = re.search(r"; (\d+) moves \(([^)]*)\)", line).groups()  # type: ignore[union-attr]
        counts = [int(part.split()[0]) for part in parts.split(", ")]
        assert int(total) == p.moves == sum(counts), line
        assert ("toward the preference" in line) == (prefer is not None and "prefer" in p.kinds)
