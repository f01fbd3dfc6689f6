"""Goal sets at several incidences (``learn --goals ... --alpha``) keep the run store's
guarantees (issues 17 and 19): the directory is claimed for the whole run and recorded, another
run is refused without ``--force`` (which removes what it left), a rerun resumes, and the
summary is cross-checked against the goal sets it lists when read. A rerun of a goal set keeps
the goals ``control``/``fly`` learned into it on demand. Each test fails on integ's 3b5da31."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from morphq.cli import main
from morphq.experiment.conditions import FlightConditions


def learn(cfg: Path, out: Path, *extra: str, alpha: str = "2,4") -> int:
    argv = ["learn", "--config", str(cfg), "--goals", "0.5:0.7:0.1", "--out", str(out), "-q"]
    return main([*argv, "--alpha", alpha, *extra] if alpha else [*argv, *extra])


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory, tiny_config: Path) -> Path:
    out = tmp_path_factory.mktemp("alpha") / "A"
    assert learn(tiny_config, out) == 0
    return out


def test_another_run_is_refused_and_force_replaces_it(
    finished: Path, tmp_path: Path, tiny_config: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "A"
    shutil.copytree(finished, out)
    before = (out / "alpha_2" / "summary.json").read_bytes()
    capsys.readouterr()
    assert learn(tiny_config, out, "--seed", "1") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "another run of goal sets at incidences (seed 0" in err
    assert "--force" in err
    assert learn(tiny_config, out, alpha="3") == 2  # other incidences
    assert "other incidences" in capsys.readouterr().err
    assert (out / "alpha_2" / "summary.json").read_bytes() == before  # intact
    # a plain goal set into it is refused too, and with --force leaves no alpha_<a> behind
    assert learn(tiny_config, out, alpha="") == 2
    assert "not a goal set" in capsys.readouterr().err
    assert learn(tiny_config, out, "--seed", "1", "--force", alpha="2") == 0
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == ["alpha_2"]
    doc = json.loads((out / "summary.json").read_text())
    assert doc["seed"] == 1 and [c["alpha"] for c in doc["conditions"]] == [2.0]
    assert FlightConditions.from_run(out).incidences == (2.0,)
    assert not (out / ".morphq.lock").exists()


def test_a_goal_set_forced_over_it_leaves_no_condition_behind(
    finished: Path, tmp_path: Path, tiny_config: Path
) -> None:
    out = tmp_path / "A"
    shutil.copytree(finished, out)
    assert learn(tiny_config, out, "--force", alpha="") == 0
    assert not [p for p in out.iterdir() if p.name.startswith("alpha_")]


def test_a_directory_another_process_holds_is_refused(
    tmp_path: Path, tiny_config: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from morphq.experiment.store.lock import claim

    out = tmp_path / "A"
    with claim(out):
        assert learn(tiny_config, out) == 2
    err = capsys.readouterr().err
    assert "in use by another morphq run" in err and err.count("\n") == 1
    assert sorted(p.name for p in out.iterdir()) == []


def test_rerun_resumes_the_finished_conditions(
    finished: Path, tmp_path: Path, tiny_config: Path
) -> None:
    out = tmp_path / "A"
    shutil.copytree(finished, out)
    # as if killed while learning incidence 4: its set and the run's summary unfinished
    (out / "summary.json").unlink()
    (out / "alpha_4" / "summary.json").unlink()
    with pytest.raises(FileNotFoundError, match="unfinished run of goal sets at incidences"):
        FlightConditions.from_run(out)
    shutil.rmtree(out / "alpha_4" / "goal_001")
    kept = out / "alpha_2" / "goal_000" / "summary.json"
    stamp = kept.stat().st_mtime_ns
    assert learn(tiny_config, out) == 0
    assert kept.stat().st_mtime_ns == stamp  # read back, not learned again
    assert FlightConditions.from_run(out).incidences == (2.0, 4.0)


def test_summary_is_cross_checked_against_its_goal_sets(
    finished: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "A"
    shutil.copytree(finished, out)
    shutil.rmtree(out / "alpha_2")
    shutil.copytree(out / "alpha_4", out / "alpha_2")  # incidence 4's tables listed as 2
    with pytest.raises(ValueError, match="holds the goal set of incidence 4 deg"):
        FlightConditions.from_run(out)
    sched = tmp_path / "f.csv"
    sched.write_text("segment,cl,alpha\na,0.6,2\n")
    assert main(["fly", str(out), "--schedule", str(sched), "-q"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "incidence 4 deg" in err
    # an entry listed twice, or incidences the run did not learn
    shutil.rmtree(out)
    shutil.copytree(finished, out)
    doc = json.loads((out / "summary.json").read_text())
    doc["conditions"] = [doc["conditions"][0], doc["conditions"][0]]
    (out / "summary.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="twice"):
        FlightConditions.from_run(out)
    doc["conditions"] = doc["conditions"][:1]
    (out / "summary.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="the run learned"):
        FlightConditions.from_run(out)


def test_rerun_of_a_set_keeps_the_goals_learned_on_demand(
    tmp_path: Path, tiny_config: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from morphq.experiment.goalset import add_goal
    from morphq.experiment.goalset_summary import read_goal_set

    out = tmp_path / "G"
    assert learn(tiny_config, out, alpha="") == 0
    add_goal(out, {"cl": 0.55})  # what control/fly do for a value no goal covers
    capsys.readouterr()
    assert main(["learn", "--config", str(tiny_config), "--goals", "0.5:0.7:0.1",
                 "--out", str(out)]) == 0  # fmt: skip
    assert "kept 1 goal(s) that control/fly learned on demand" in capsys.readouterr().err
    summary, _, reqs = read_goal_set(out)  # cross-checked
    assert reqs == [{"cl": 0.5}, {"cl": 0.6}, {"cl": 0.7}, {"cl": 0.55}]
    assert summary["learned_on_demand"] == [3] and summary["goals"][3]["learned_on_demand"]
    assert summary["files"]["goals"][-1] == "goal_003"


def test_a_skipped_pair_is_refused_as_skipped(
    tmp_path: Path, tiny_config: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A trim pair --skip-unreachable left out: control says it was skipped as unreachable at
    learning time (not "outside the learned range"), in one line, exit 2."""
    out = tmp_path / "T"
    argv = ["learn", "--config", str(tiny_config), "--set", "goal.second_coefficient=cm",
            "--set", "goal.second_weight=0.25", "--goals", "cl=0.3,0.5;cm=-0.015,-0.058,-0.3",
            "--skip-unreachable", "--out", str(out), "-q"]  # fmt: skip
    assert main(argv) == 0
    skipped = json.loads((out / "summary.json").read_text())["skipped"]
    assert {"cl": 0.5, "cm": -0.3} in skipped and {"cl": 0.3, "cm": -0.058} in skipped
    capsys.readouterr()
    for goal in ("cl=0.5,cm=-0.3", "cl=0.3,cm=-0.058"):  # outside the learned cm, and inside
        code = main(["control", str(out), "--start", "t=12,m=1", "--goal", goal])
        err = capsys.readouterr().err
        assert code == 2 and err.count("\n") == 1, err
        assert "skipped as unreachable when this set was learned" in err
        assert "--skip-unreachable" in err and "the box reaches cl in [" in err
    sched = tmp_path / "s.csv"
    sched.write_text("segment,cl,cm\nup,0.5,-0.3\n")
    assert main(["fly", str(out), "--schedule", str(sched), "-q"]) == 2
    assert "skipped as unreachable" in capsys.readouterr().err
    # an edited list of skipped goals is refused when the set is read
    doc = json.loads((out / "summary.json").read_text())
    doc["skipped"] = [{"cl": "x"}]
    (out / "summary.json").write_text(json.dumps(doc))
    assert main(["control", str(out), "--start", "t=12,m=1", "--goal", "cl=0.5,cm=-0.058"]) == 2
    assert "skipped goals must be a list" in capsys.readouterr().err


def test_a_refused_run_leaves_nothing_behind(
    tmp_path: Path, tiny_config: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "A"
    argv = ["learn", "--config", str(tiny_config), "--goals", "0.5,3.0", "--alpha", "2,4"]
    assert main([*argv, "--out", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "out of reach of the box" in err
    assert not out.exists()


def test_export_of_an_unfinished_run_names_what_is_missing_and_the_resume_command(
    finished: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "A"
    shutil.copytree(finished, out)
    (out / "summary.json").unlink()
    (out / "alpha_4" / "summary.json").unlink()  # as if killed while learning incidence 4
    capsys.readouterr()
    assert main(["export", str(out), "--out", str(tmp_path / "c.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "holds no finished run" not in err
    assert "1 of 2 finished, alpha 4 not" in err
    resume = err.split("`")[1]  # the command it names finishes the run
    assert resume == f"morphq learn --config {out / 'config.toml'} --seed 0 --alpha 2,4 --out {out}"
    assert main([*resume.split()[1:], "-q"]) == 0
    assert FlightConditions.from_run(out).incidences == (2.0, 4.0)
    assert main(["export", str(out / "alpha_4"), "--out", str(tmp_path / "c.json")]) == 0


def test_export_of_an_unfinished_goal_set_names_the_resume_command(
    finished: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "G"
    shutil.copytree(finished / "alpha_2", out)
    (out / "summary.json").unlink()
    shutil.rmtree(out / "goal_001")  # as if killed while learning its second goal
    capsys.readouterr()
    assert main(["export", str(out), "--out", str(tmp_path / "c.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unfinished goal set (morphq learn --goals; 2 goal(s)" in err
    resume = err.split("`")[1]
    assert resume == f"morphq learn --config {out / 'config.toml'} --seed 0 --out {out}"
    assert main([*resume.split()[1:], "-q"]) == 0
    assert main(["export", str(out), "--out", str(tmp_path / "c.json")]) == 0
