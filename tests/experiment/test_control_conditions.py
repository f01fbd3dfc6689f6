"""Flight conditions (issue 19): goal sets learned at several incidences (`--alpha`), a schedule
naming each segment's incidence, `fly` using the goal set of each."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from morphq.aero import make_model
from morphq.airfoil.problem import full_parameters
from morphq.cli import main
from morphq.experiment.conditions import FlightConditions
from morphq.experiment.flights import read_schedule
from morphq.learn.control.flight import fly


@pytest.fixture(scope="module")
def conditions(tmp_path_factory: pytest.TempPathFactory, tiny_config: Path) -> Path:
    cfg = tiny_config
    out = tmp_path_factory.mktemp("alpha") / "A"
    argv = ["learn", "--config", str(cfg), "--goals", "0.5:0.8:0.05", "--alpha", "2,4"]
    assert main([*argv, "--out", str(out), "-q"]) == 0
    return out


def test_goal_sets_at_each_incidence(conditions: Path) -> None:
    doc = json.loads((conditions / "summary.json").read_text())
    assert doc["kind"] == "flight_conditions"
    assert [c["alpha"] for c in doc["conditions"]] == [2.0, 4.0]
    fc = FlightConditions.from_run(conditions)
    assert fc.incidences == (2.0, 4.0)
    for a in (2.0, 4.0):
        ctl = fc.at(a)
        assert ctl.config.problem.incidence == a
        # the coefficients are the model's at that incidence, evaluated independently
        x = np.array([[12.0, 1.0]])
        cl, _ = ctl.coefficients(x)
        ref = make_model(ctl.config.aero).coefficients(full_parameters(x, ctl.config.problem))
        assert cl[0] == pytest.approx(float(ref.cl[0]), abs=1e-12)
    assert fc.at(4).coefficients([[12.0, 1.0]])[0][0] > fc.at(2).coefficients([[12.0, 1.0]])[0][0]
    with pytest.raises(ValueError, match="not learned by this run"):
        fc.at(3.0)
    with pytest.raises(ValueError, match="name a segment's incidence"):
        fc.at(None)


def test_fly_uses_each_segments_incidence(conditions: Path, tmp_path: Path) -> None:
    sched = tmp_path / "f.csv"
    sched.write_text("segment,cl,alpha\nclimb,0.75,4\ncruise,0.55,2\nland,0.7,4\n")
    rows = read_schedule(sched, ["cl"])
    assert [r["alpha"] for r in rows] == [4.0, 2.0, 4.0] and rows[0]["re"] is None
    fc = FlightConditions.from_run(conditions)
    ctls = [fc.at(r["alpha"]) for r in rows]
    flight = fly(ctls, [r["requirement"] for r in rows], [12.0, 1.0])
    for seg, ctl in zip(flight.segments, ctls, strict=True):
        # every reported coefficient is the model's at the segment's own incidence
        cl, _ = ctl.coefficients(seg.states)
        np.testing.assert_allclose(seg.cl, cl, rtol=0, atol=1e-12)
    # the shape carries over between conditions; its cl is the new condition's
    np.testing.assert_array_equal(flight.segments[1].states[0], flight.segments[0].states[-1])
    assert flight.segments[1].cl[0] != flight.segments[0].cl[-1]
    out = tmp_path / "p.csv"
    code = main(["fly", str(conditions), "--schedule", str(sched), "--csv", str(out), "-q"])
    assert code == (0 if flight.reached.all() else 1)
    got = list(csv.DictReader(out.open()))
    assert {r["segment"]: r["alpha"] for r in got} == {"climb": "4", "cruise": "2", "land": "4"}


def test_cli_incidence_errors(
    conditions: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["control", str(conditions), "--start", "t=12,m=1", "--goal", "cl=0.6"]
    assert main(argv) == 2
    assert "name a segment's incidence" in capsys.readouterr().err
    assert main([*argv, "--alpha", "3"]) == 2
    assert "learned: 2, 4" in capsys.readouterr().err
    assert main([*argv, "--alpha", "4", "--no-learn"]) in (0, 1)
    capsys.readouterr()
    assert main(["export", str(conditions), "--out", str(tmp_path / "c.json")]) == 2
    assert "several incidences" in capsys.readouterr().err
    bad = tmp_path / "b.csv"
    bad.write_text("segment,cl,alpha\na,0.6,x\n")
    assert main(["fly", str(conditions), "--schedule", str(bad)]) == 2
    assert "alpha must be a number" in capsys.readouterr().err


def test_alpha_refused_where_incidence_is_a_state_axis(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["learn", "--config", "four_params", "--goals", "0.4,0.5", "--alpha", "0,2"]
    assert main([*argv, "--out", str(tmp_path / "x"), "-q"]) == 2
    assert "incidence is a state axis" in capsys.readouterr().err


def test_conditions_reject_a_summary_that_is_not_json(tmp_path: Path) -> None:
    (tmp_path / "summary.json").write_text("{", encoding="utf-8")
    with pytest.raises(ValueError, match="is not valid JSON"):
        FlightConditions.from_run(tmp_path)
    (tmp_path / "summary.json").write_bytes(b"\xff\xfe{")
    with pytest.raises(ValueError, match="not UTF-8"):
        FlightConditions.from_run(tmp_path)
