"""Goal sets keep the run store's and the pool's guarantees (issue 17).

A goal set's directory is claimed by one process, records its set and refuses another without
``--force`` (which removes what the other left), is written goal by goal as each finishes, and
its summary is cross-checked against the goal directories; ``learn --goals --jobs 2`` stops on
SIGTERM/SIGINT with "interrupted after k of n" and the resume hint, its workers die with it
(also on SIGKILL), and no "leaked semaphore" warning is printed. Each test fails on ff43a03.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_pool import _alive as _alive_one
from test_pool import _children

from doubles import TINY_GOALS as TINY
from morphq.cli import main

SRC = Path(__file__).resolve().parents[2] / "src"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("cfg") / "tiny.toml"
    path.write_text(TINY)
    return path


def learn(tiny: Path, out: Path, goals: str, *extra: str) -> int:
    return main(["learn", "--config", str(tiny), "--goals", goals, "--out", str(out), "-q",
                 *extra])  # fmt: skip


def goal_dirs(out: Path) -> list[str]:
    return sorted(p.name for p in out.iterdir() if p.name.startswith("goal_") and p.is_dir())


def test_another_set_is_refused_without_force_and_replaced_with_it(
    tiny: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Seed 1 into seed 0's finished set: refused (exit 2, one line); with --force a smaller
    set replaces it and leaves none of the old goal directories behind."""
    out = tmp_path / "G"
    assert learn(tiny, out, "0.35:0.5:0.05") == 0
    before = (out / "summary.json").read_bytes()
    capsys.readouterr()
    assert learn(tiny, out, "0.35:0.5:0.05", "--seed", "1") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "another goal set (seed 0" in err and "--force" in err
    assert (out / "summary.json").read_bytes() == before  # seed 0's set is intact
    assert learn(tiny, out, "0.4,0.45", "--seed", "1", "--force") == 0
    assert goal_dirs(out) == ["goal_000", "goal_001"]  # goal_002, goal_003 removed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["seed"] == 1 and summary["n_goals"] == 2


def test_a_directory_another_process_holds_is_refused(
    tiny: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Two sets into one --out: the second exits 2 at once instead of replacing the first."""
    from morphq.experiment.store.lock import claim

    out = tmp_path / "G"
    with claim(out):  # another morphq writing the set
        assert learn(tiny, out, "0.35,0.4") == 2
    err = capsys.readouterr().err
    assert "in use by another morphq run" in err and err.count("\n") == 1
    assert goal_dirs(out) == []


def test_each_goal_is_written_when_it_finishes_and_reused(
    tiny: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A set stopped after its second goal keeps both goals complete; the rerun reuses them
    and ends equal to an uninterrupted set."""
    from morphq.experiment import goalset
    from morphq.experiment.config import load_config
    from morphq.experiment.goalset_targets import goal_set_config

    config = goal_set_config(load_config(str(tiny)), (0.35, 0.4, 0.45))
    calls: list[int] = []

    def stop(index: int, entry: dict[str, object]) -> None:
        calls.append(index)
        if len(calls) == 2:
            raise KeyboardInterrupt

    out = tmp_path / "G"
    with pytest.raises(KeyboardInterrupt):
        goalset.learn_goals(config, 0, out=out, on_done=stop)
    assert goal_dirs(out) == ["goal_000", "goal_001"]
    assert all((out / d / "summary.json").is_file() for d in goal_dirs(out))
    assert not (out / "summary.json").exists()
    seen: list[dict[str, object]] = []
    again = goalset.learn_goals(config, 0, out=out, on_done=lambda i, e: seen.append(e))
    assert [bool(e.get("reused")) for e in seen] == [True, True, False]
    whole = goalset.learn_goals(config, 0).summary
    for a, b in zip(again.summary["goals"], whole["goals"], strict=True):
        for key in ("levels", "end_to_end_success", "total_episodes", "distinct_nodes"):
            assert a[key] == b[key], key


def _edited(goal_set: Path, tmp_path: Path) -> Path:
    import shutil

    bad = tmp_path / "bad"
    shutil.copytree(goal_set, bad)
    doc = json.loads((bad / "summary.json").read_text())
    doc["goals"][1]["dir"] = "goal_000"  # goal 1 (cl 0.4) pointed at goal 0's tables (cl 0.35)
    (bad / "summary.json").write_text(json.dumps(doc))
    return bad


def test_a_summary_pointing_a_goal_at_another_directory_is_refused(
    tiny: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "G"
    assert learn(tiny, out, "0.35,0.4") == 0
    bad = _edited(out, tmp_path)
    capsys.readouterr()
    argv = ["control", str(bad), "--goal", "cl=0.4", "--start", "t=12,m=1"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "goal 1 points at 'goal_000', not 'goal_001'" in err and err.count("\n") == 1
    assert main(["export", str(bad), "--out", str(tmp_path / "c.json")]) == 2
    assert "goal 1 points at 'goal_000'" in capsys.readouterr().err
    assert not (tmp_path / "c.json").exists()


# --------------------------------------------------------------------------------------------
# signals: the one pool's workers die with the command


def _alive(pids: set[int]) -> set[int]:
    return {p for p in pids if _alive_one(p)}


def _start(tiny: Path, out: Path) -> tuple[subprocess.Popen[str], set[int]]:
    """``learn --goals`` (40 goals) with two workers, once both workers are running a goal."""
    env = {**os.environ, "PYTHONPATH": f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    argv = [sys.executable, "-m", "morphq", "learn", "--config", str(tiny), "--goals",
            "0.3:0.69:0.01", "--jobs", "2", "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(argv, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True,
                            env=env)  # fmt: skip
    assert proc.stderr is not None
    line = proc.stderr.readline()  # the first finished goal: the pool is up
    assert line.startswith("[1/40]"), line
    return proc, _children(proc.pid)


@pytest.mark.parametrize(
    ("sig", "status", "word"),
    [(signal.SIGTERM, 143, "terminated"), (signal.SIGINT, 130, "interrupted")],
)
def test_sigterm_and_sigint_stop_the_set_keeping_the_finished_goals(
    tiny: Path, tmp_path: Path, sig: int, status: int, word: str
) -> None:
    out = tmp_path / "G"
    proc, children = _start(tiny, out)
    assert len(children) >= 3  # two workers and the resource tracker
    time.sleep(0.1)  # mid-set: on a quiet machine the 40 tiny goals end about 1 s after the first
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == status, err
    last = err.strip().splitlines()[-1]
    k = int(last.split(f"{word} after ")[1].split(" of ")[0])
    assert k >= 1 and last.endswith("are kept and reused)") and " of 40 goals" in last
    assert len(goal_dirs(out)) >= k and "leaked semaphore" not in err
    deadline = time.monotonic() + 10
    while _alive(children) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not _alive(children), "pool workers outlived the command"


def test_sigkill_leaves_no_worker_and_no_semaphore_warning(tiny: Path, tmp_path: Path) -> None:
    out = tmp_path / "G"
    proc, children = _start(tiny, out)
    proc.kill()
    _, err = proc.communicate(timeout=60)
    deadline = time.monotonic() + 10
    while _alive(children) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not _alive(children), "pool workers outlived the killed command"
    time.sleep(0.5)  # the resource tracker writes its warning as it exits
    assert "leaked semaphore" not in err
    done = [d for d in goal_dirs(out) if (out / d / "summary.json").is_file()]
    assert done  # the goals finished before the kill are on disk


def test_a_set_written_by_the_previous_version_is_read_and_resumed(
    tiny: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A goal set of summary.json schema 1 (ff43a03: keys at their defaults left out, no
    goal_set.json record) is controlled and, rerun with its own command, reused goal by goal
    instead of being refused as another set or learned again."""
    out = tmp_path / "old"
    assert learn(tiny, out, "0.35:0.45:0.05") == 0
    # the keys ff43a03 wrote only away from their defaults (or did not have yet)
    dropped = {"aero": ("naca_style", "rotate_to_chord", "ncrit", "xtr_top", "xtr_bottom"),
               "goal": ("second_targets", "second_coefficient", "second_weight")}  # fmt: skip
    for path in [out / "summary.json", *sorted(out.glob("goal_*/summary.json"))]:
        doc = json.loads(path.read_text(encoding="utf-8"))
        for table, keys in dropped.items():
            for key in keys:
                doc["config"][table].pop(key, None)
        doc["schema_version"] = 1
        path.write_text(json.dumps(doc), encoding="utf-8")
    (out / "goal_set.json").unlink()
    capsys.readouterr()
    argv = ["control", str(out), "--start", "t=12,m=1", "--goal", "cl=0.4", "--json"]
    assert main(argv) in (0, 1), capsys.readouterr().err
    assert json.loads(capsys.readouterr().out)["goal"] == {"cl": 0.4}
    assert learn(tiny, out, "0.35:0.45:0.05") == 0
    goals = json.loads((out / "summary.json").read_text(encoding="utf-8"))["goals"]
    assert [g.get("reused") for g in goals] == [True, True, True]


def test_fortran_ordered_level_arrays_are_read_back(tmp_path: Path) -> None:
    """Scrambled Halton nodes in 4-D come out of SciPy in Fortran order; runs written so (every
    4-D goal set before this version, e.g. docs/control.md's trim set) read back, C-ordered,
    and a level is now written C-ordered."""
    import dataclasses

    import numpy as np

    from morphq.experiment.store.npz import read_archive
    from morphq.experiment.store.write import write_level
    from morphq.learn.records import LevelResult

    nodes = np.asfortranarray(np.random.default_rng(0).random((6, 4)))
    old = tmp_path / "old.npz"
    np.savez(old, nodes=nodes)
    with np.load(old) as z:
        assert not z["nodes"].flags["C_CONTIGUOUS"]  # as such runs hold it
    got = read_archive(old, {"nodes": ("f8", (6, 4))})["nodes"]
    np.testing.assert_array_equal(got, nodes)
    assert got.flags["C_CONTIGUOUS"]
    n, a = 6, 8
    fields = {f.name: None for f in dataclasses.fields(LevelResult)}
    fields.update(
        level=1, region=np.zeros((2, 4)), nodes=nodes, values=np.zeros(n),
        neighbors=np.zeros((n, a), dtype=np.int64), q=np.zeros((n, a)),
        goal=np.zeros(n, dtype=bool), goal_range=0.1, noted=np.zeros((n, a), dtype=bool),
        history=(),
    )  # fmt: skip
    path = write_level(tmp_path, LevelResult(**fields))
    with np.load(path) as z:
        assert z["nodes"].flags["C_CONTIGUOUS"]
        np.testing.assert_array_equal(z["nodes"], nodes)
