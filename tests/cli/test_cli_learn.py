"""Tests of ``morphq learn``: the run directory it writes, refusals, bad input, interruption.

Every run uses a tiny configuration (two levels of 40 nodes, 40 panels, a few hundred episodes)
so that a run takes well under a second once numba's cache is warm. Interruption is tested for
real: a ``morphq learn`` subprocess is stopped by SIGINT or SIGKILL after its first checkpoint,
resumed, and compared with an uninterrupted run of the same seed (wall times aside).
"""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import morphq.airfoil.problem
from morphq.airfoil.problem import run_experiment
from morphq.cli import main
from morphq.experiment.config import load_config
from morphq.experiment.progress import PAUSE_DELAY_ENV, ProgressDisplay
from morphq.experiment.results import load_result
from morphq.experiment.store.checkpoint import load_checkpoint

TINY = """\
name = "tiny"
[grid]
nodes = [40, 40]
[multiresolution]
levels = 2
[learning]
episodes = 300
[stopping]
pause_every = 50
rollouts = 100
policy_change = 0.001   # strict: levels run several pauses
[aero]
panels = 40
"""

#: Keys whose values differ between an interrupted-and-resumed run and an uninterrupted one.
TIMING_KEYS = {"wall_time_s"}


def _strip(data: Any) -> Any:
    if isinstance(data, dict):
        return {k: _strip(v) for k, v in data.items() if k not in TIMING_KEYS}
    if isinstance(data, list):
        return [_strip(v) for v in data]
    return data


@pytest.fixture(scope="module")
def tiny_config(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("cfg") / "tiny.toml"
    path.write_text(TINY)
    return path


@pytest.fixture(scope="module")
def reference(tiny_config: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An uninterrupted run of the tiny configuration, seed 3."""
    out = tmp_path_factory.mktemp("ref") / "run"
    assert (
        main(["learn", "--config", str(tiny_config), "--seed", "3", "--out", str(out), "-q"]) == 0
    )
    return out


def assert_same_run(a: Path, b: Path) -> None:
    """Same summary (wall times aside), history and level arrays."""
    sa = json.loads((a / "summary.json").read_text())
    sb = json.loads((b / "summary.json").read_text())
    assert _strip(sa) == _strip(sb)
    assert (a / "history.csv").read_text() == (b / "history.csv").read_text()
    for j in (1, 2):
        with np.load(a / f"level_{j}.npz") as za, np.load(b / f"level_{j}.npz") as zb:
            assert za.files == zb.files
            for name in za.files:
                np.testing.assert_array_equal(za[name], zb[name], err_msg=f"level {j} {name}")
    assert not (a / "checkpoint.npz").exists() and not (b / "checkpoint.npz").exists()


# ---------------------------------------------------------------------------------------------
# a normal run


def test_run_writes_the_run_directory(
    reference: Path, tiny_config: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    names = sorted(p.name for p in reference.iterdir())
    assert names == ["config.toml", "history.csv", "level_1.npz", "level_2.npz", "summary.json"]
    summary = json.loads((reference / "summary.json").read_text())
    assert summary["seed"] == 3 and summary["name"] == "tiny"
    assert summary["config"]["grid"]["nodes"] == [40, 40]
    assert [lv["nodes"] for lv in summary["levels"]] == [40, 40]
    assert summary["total_nodes"] == 80 and summary["total_state_action_pairs"] == 80 * 4
    run = load_result(reference)
    assert run.config == load_config(tiny_config)
    # the same configuration and seed, run in-process without the CLI, gives the same figures
    result = run_experiment(load_config(tiny_config), 3)
    assert summary["total_episodes"] == result.total_episodes
    assert summary["end_to_end_success"] == result.end_to_end_success
    for got, want, entry in zip(run.levels, result.levels, summary["levels"], strict=True):
        np.testing.assert_array_equal(got.q, want.q)
        np.testing.assert_array_equal(got.nodes, want.nodes)
        np.testing.assert_array_equal(got.goal, want.goal)
        assert entry["episodes"] == want.episodes and entry["stop_reason"] == want.stop_reason
        assert entry["success"] == want.success and entry["pseudogoals"] == want.pseudogoals
        assert [r.episode for r in got.history] == [r.episode for r in want.history]


def test_json_and_output_paths(
    tiny_config: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert main(["learn", "--config", str(tiny_config), "--out", str(out), "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out) == json.loads((out / "summary.json").read_text())
    assert f"wrote {out / 'summary.json'}" in captured.err  # paths go to stderr with --json
    assert "end-to-end success" in captured.err  # the results table too
    assert main(["learn", "--config", str(tiny_config), "--out", str(tmp_path / "b"), "-q"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines == [f"wrote {tmp_path / 'b' / n}" for n in (
        "config.toml", "history.csv", "level_1.npz", "level_2.npz", "summary.json")]  # fmt: skip


def test_default_out_dir_and_list_configs(
    tiny_config: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    monkeypatch.chdir(tmp_path)
    assert main(["learn", "--config", str(tiny_config), "--seed", "2", "-q"]) == 0
    assert (tmp_path / "runs" / "tiny-seed2" / "summary.json").is_file()
    capsys.readouterr()
    assert main(["learn", "--list-configs"]) == 0
    assert "paper" in capsys.readouterr().out.split()


# ---------------------------------------------------------------------------------------------
# refusing to overwrite


def test_refuses_non_empty_out_dir_and_force_replaces(
    tiny_config: Path, reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    out.mkdir()
    (out / "summary.json").write_text("{}")
    (out / "mine.txt").write_text("keep")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert main(["learn", "--config", str(tiny_config), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "is not empty" in err and "--force" in err and len(err.splitlines()) == 1
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    args = ["learn", "--config", str(tiny_config), "--seed", "3", "--out", str(out), "--force"]
    assert main(args) == 0
    assert "replaced the previous run" in capsys.readouterr().err
    assert (out / "mine.txt").read_text() == "keep"  # only run files are replaced
    (out / "mine.txt").unlink()
    assert_same_run(out, reference)


# ---------------------------------------------------------------------------------------------
# bad input: exit 2, one line, nothing written


@pytest.mark.parametrize(
    ("sets", "match"),
    [
        (["learning.foo=1"], "unknown key.*foo"),
        (["learning.episodes='many'"], "learning.episodes must be an integer"),
        (["grid.nodes=[40, 40, 40]"], "grid.nodes must list one node count per level"),
        (["multiresolution.shrink=1.5"], r"multiresolution.shrink must be in \(0, 1\)"),
        (["goal.target=5.0"], "no level-1 node reaches the goal"),
    ],
)
def test_bad_input_exits_2_and_writes_nothing(
    tiny_config: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    sets: list[str],
    match: str,
) -> None:
    out = tmp_path / "run"
    argv = ["learn", "--config", str(tiny_config), "--out", str(out)]
    for s in sets:
        argv += ["--set", s]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert err.startswith("morphq learn: error: ")
    import re

    assert re.search(match, err), err
    assert not out.exists()


@pytest.mark.parametrize(
    ("flags", "named"),
    [
        (["--jobs", "2"], "--jobs applies"),
        (["--scheduler", "tcp://127.0.0.1:1"], "--scheduler applies"),
        (["--skip-unreachable"], "--skip-unreachable applies"),
        (["--alpha", "2,4", "--placement", "domain"], "--alpha, --placement apply"),
    ],
)
def test_goal_set_flags_without_goals_are_refused(
    tiny_config: Path,
    reference: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    flags: list[str],
    named: str,
) -> None:
    """A single run ignored the goal set's flags (a --scheduler that answered nothing, an
    --alpha list, --jobs): refused in one line, before anything is written."""
    out = tmp_path / "run"
    assert main(["learn", "--config", str(tiny_config), "--out", str(out), *flags]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{named} to a goal set only: give --goals" in err, err
    assert not out.exists()
    assert main(["learn", "--resume", str(reference), *flags]) == 2
    assert "a --resume continues one run" in capsys.readouterr().err


def test_bad_input_keeps_a_previous_run_under_force(
    tiny_config: Path, reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    main(["learn", "--config", str(tiny_config), "--seed", "3", "--out", str(out), "-q"])
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    argv = ["learn", "--config", str(tiny_config), "--out", str(out), "--force"]
    assert main([*argv, "--set", "goal.target=5.0"]) == 2
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_bad_input_via_subprocess(tiny_config: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, "-m", "morphq", "learn", "--config", str(tiny_config), "--out", str(out),
         "--set", "multiresolution.shrink=0"],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr.strip() == (
        "morphq learn: error: multiresolution.shrink must be in (0, 1), got 0"
    )
    assert proc.stdout == "" and not out.exists()


def test_unknown_config_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert (
        main(["learn", "--config", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "r")]) == 2
    )
    err = capsys.readouterr().err
    assert "not found (shipped configurations:" in err and "paper" in err and "tuned" in err
    assert not (tmp_path / "r").exists()


# ---------------------------------------------------------------------------------------------
# interruption and resume


class _StopAfter:
    """Wraps the command's observer and raises KeyboardInterrupt after the n-th pause."""

    def __init__(self, inner: Any, n: int) -> None:
        self.inner, self.n = inner, n

    def level_started(self, *args: Any) -> None:
        self.inner.level_started(*args)

    def paused(self, state: Any, record: Any) -> None:
        self.inner.paused(state, record)
        self.n -= 1
        if self.n == 0:
            raise KeyboardInterrupt

    def level_finished(self, result: Any) -> None:
        self.inner.level_finished(result)


@pytest.mark.parametrize("where", ["level 1", "level 2"])
def test_interrupt_in_process_then_resume(
    tiny_config: Path,
    reference: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    where: str,
) -> None:
    out = tmp_path / "run"
    real = morphq.airfoil.problem.run_experiment
    pauses_level_1 = len(load_result(reference).levels[0].history)
    # stop at the first pause, or at the second pause of level 2
    stop_after = 1 if where == "level 1" else pauses_level_1 + 2

    def interrupted(config: Any, seed: int, *, observer: Any, resume: Any) -> Any:
        return real(config, seed, observer=_StopAfter(observer, stop_after), resume=resume)

    monkeypatch.setattr(morphq.airfoil.problem, "run_experiment", interrupted)
    argv = ["learn", "--config", str(tiny_config), "--seed", "3", "--out", str(out), "-q"]
    assert main(argv) == 130
    err = capsys.readouterr().err
    assert err == f"morphq learn: interrupted; resume with: morphq learn --resume {out}\n"
    assert (out / "checkpoint.npz").is_file() and not (out / "summary.json").exists()
    # the checkpoint holds every pause up to the interruption; history.csv every finished level's
    assert len(load_checkpoint(out).records) == stop_after
    if where == "level 2":
        rows = (out / "history.csv").read_text().splitlines()
        assert len(rows) == 1 + pauses_level_1  # the header and level 1
    seen: list[Any] = []

    class Count:
        def __init__(self, inner: Any) -> None:
            self.inner = inner

        def __getattr__(self, name: str) -> Any:
            return getattr(self.inner, name)

        def paused(self, state: Any, record: Any) -> None:
            seen.append(record)
            self.inner.paused(state, record)

    def counted(config: Any, seed: int, *, observer: Any, resume: Any) -> Any:
        assert resume is not None  # the resume continues from the checkpoint's state
        return real(config, seed, observer=Count(observer), resume=resume)

    monkeypatch.setattr(morphq.airfoil.problem, "run_experiment", counted)
    assert main(["learn", "--resume", str(out), "-q"]) == 0
    assert_same_run(out, reference)
    # only the pauses after the interruption were run again
    total = sum(len(lev.history) for lev in load_result(reference).levels)
    assert len(seen) == total - stop_after
    # resuming a finished run is a no-op that reports it
    capsys.readouterr()
    assert main(["learn", "--resume", str(out), "-q"]) == 0
    assert "already complete" in capsys.readouterr().err


def test_interrupt_before_first_pause_leaves_nothing(
    tiny_config: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    def interrupted(*args: Any, **kwargs: Any) -> Any:
        raise KeyboardInterrupt

    monkeypatch.setattr(morphq.airfoil.problem, "run_experiment", interrupted)
    out = tmp_path / "run"
    assert main(["learn", "--config", str(tiny_config), "--out", str(out)]) == 130
    assert "before the first pause; nothing saved" in capsys.readouterr().err
    assert not out.exists()


def test_resume_refusals(
    tiny_config: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["learn", "--resume", str(empty)]) == 2
    assert "holds no checkpoint.npz" in capsys.readouterr().err
    assert main(["learn", "--resume", str(tmp_path / "missing")]) == 2
    assert "not found" in capsys.readouterr().err
    # an interrupted run, resumed with another seed or other settings
    real = morphq.airfoil.problem.run_experiment

    def interrupted(config: Any, seed: int, *, observer: Any, resume: Any) -> Any:
        return real(config, seed, observer=_StopAfter(observer, 1), resume=resume)

    monkeypatch.setattr(morphq.airfoil.problem, "run_experiment", interrupted)
    out = tmp_path / "run"
    main(["learn", "--config", str(tiny_config), "--seed", "3", "--out", str(out), "-q"])
    capsys.readouterr()
    assert main(["learn", "--resume", str(out), "--seed", "4"]) == 2
    assert "is for seed 3, not the requested seed 4" in capsys.readouterr().err
    argv = ["learn", "--resume", str(out), "--config", str(tiny_config)]
    assert main([*argv, "--set", "learning.discount=0.9"]) == 2
    assert "different configuration: learning.discount = 0.7" in capsys.readouterr().err
    assert main(["learn", "--resume", str(out), "--force"]) == 2
    assert "--force cannot be combined with --resume" in capsys.readouterr().err
    assert main(["learn", "--resume", str(out), "--out", str(tmp_path / "x")]) == 2
    assert "a run is resumed in place" in capsys.readouterr().err
    assert (out / "checkpoint.npz").is_file()  # none of the refusals touched the run


def test_resume_of_a_complete_run_checks_it_and_writes_nothing(
    tiny_config: Path, reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import shutil

    out = tmp_path / "done"
    shutil.copytree(reference, out)
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    capsys.readouterr()
    assert main(["learn", "--resume", str(out), "-q"]) == 0
    captured = capsys.readouterr()
    assert "already complete" in captured.err
    assert "wrote" not in captured.out + captured.err  # nothing was written
    # another seed or other settings than the run's: refused, not "complete"
    assert main(["learn", "--resume", str(out), "--seed", "4"]) == 2
    assert "complete run of seed 3, not --seed 4" in capsys.readouterr().err
    argv = ["learn", "--resume", str(out), "--config", str(tiny_config)]
    assert main([*argv, "--set", "learning.discount=0.9"]) == 2
    assert "learning.discount = 0.7 in the run, 0.9 requested" in capsys.readouterr().err
    assert main([*argv, "--seed", "3"]) == 0  # the run's own: reported
    capsys.readouterr()
    # a damaged summary.json: one line naming it, exit 2, never a traceback
    for text in ('{"schema', "[1, 2]", "{}"):
        (out / "summary.json").write_text(text)
        assert main(["learn", "--resume", str(out), "-q"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "summary.json" in err, err
    assert {p.name for p in out.iterdir()} == set(before)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL])
def test_killed_subprocess_resumes_to_the_same_result(
    tiny_config: Path, reference: Path, tmp_path: Path, sig: signal.Signals
) -> None:
    out = tmp_path / "run"
    env = {**os.environ, PAUSE_DELAY_ENV: "0.2"}  # 12 pauses: ~2.4 s, time to stop it midway
    proc = subprocess.Popen(
        [sys.executable, "-m", "morphq", "learn", "--config", str(tiny_config), "--seed", "3",
         "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )  # fmt: skip
    deadline = time.monotonic() + 60
    while not (out / "checkpoint.npz").exists():
        assert proc.poll() is None and time.monotonic() < deadline, "no checkpoint appeared"
        time.sleep(0.01)
    time.sleep(0.3)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert not (out / "summary.json").exists(), "the run finished before it was stopped"
    if sig == signal.SIGINT:
        assert proc.returncode == 130
        assert err.splitlines()[-1] == (
            f"morphq learn: interrupted; resume with: morphq learn --resume {out}"
        )
        assert "Traceback" not in err
    else:
        assert proc.returncode == -signal.SIGKILL
    (out / ".level_1.npz.x1y2.tmp").write_bytes(b"torn")  # as a kill mid-write would leave
    last = load_checkpoint(out).records[-1]
    resumed = subprocess.run(
        [sys.executable, "-m", "morphq", "learn", "--resume", str(out)],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert resumed.returncode == 0, resumed.stderr
    # it continued from the checkpoint (its last pause), not from the start
    assert f"resuming {out} at level {last.level}, episode {last.episode}" in resumed.stderr
    assert_same_run(out, reference)
    assert not list(out.glob(".*.tmp"))  # the resume removed the torn temporary file


# ---------------------------------------------------------------------------------------------
# the progress display


def test_progress_display_live_and_plain(
    tiny_config: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("COLUMNS", "120")  # the live bar is cut to the terminal's width
    config = load_config(tiny_config)
    for live, expect in ((True, "success"), (False, "episodes, success")):
        stream = io.StringIO()
        display = ProgressDisplay(config, stream=stream, live=live)
        result = run_experiment(config, 3, observer=display)
        display.close()
        text = stream.getvalue()
        assert "level 1/2, 40 nodes, gr 0.025" in text and "level 2/2" in text
        assert expect in text and "budget" in text
        assert f"{result.levels[-1].episodes}" in text
    # a non-terminal stream gets plain lines by default
    assert ProgressDisplay(config, stream=io.StringIO()).live is False


def test_no_pseudogoals_past_level_1_is_a_stop_reason(
    tiny_config: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    # gf so small that level 2's goal range (2.5e-7) holds no node: a summary, not a crash
    argv = ["learn", "--config", str(tiny_config), "--out", str(out), "--json", "-q"]
    assert main([*argv, "--set", "multiresolution.shrink=1e-5"]) == 0
    summary = json.loads(capsys.readouterr().out)
    lv2 = summary["levels"][1]
    assert lv2["stop_reason"] == "no_pseudogoals" and lv2["pseudogoals"] == 0
    assert lv2["episodes"] == 0 and lv2["policy_change"] is None and lv2["pauses"] == 0
    assert summary["end_to_end_success"] == 0.0
    assert main(["plot", str(out), "--dpi", "30"]) == 0


def test_a_signal_after_the_results_keeps_the_complete_run(
    tiny_config: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """SIGTERM (or Ctrl-C) while the results table prints: exit 143, the run stays complete."""
    import morphq.commands.learn as learn_cmd

    def report(run_dir: Path, args: Any) -> None:
        raise learn_cmd._Terminated()

    monkeypatch.setattr(learn_cmd, "_report", report)
    out = tmp_path / "run"
    argv = ["learn", "--config", str(tiny_config), "--seed", "3", "--out", str(out), "-q"]
    assert main(argv) == 143
    err = capsys.readouterr().err
    assert err == f"morphq learn: terminated; the run is complete in {out}\n"
    assert (out / "summary.json").is_file() and not (out / "checkpoint.npz").exists()


def test_a_rerun_goal_set_says_what_it_reused(
    tiny_config: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Rerunning a finished goal set printed 'wrote ... and 2 goal directories' though it wrote
    none of them, and its time as if the set had been learned in it."""
    import shutil

    out = tmp_path / "g"
    argv = ["learn", "--config", str(tiny_config), "--goals", "0.3,0.4", "--out", str(out)]
    assert main(argv) == 0
    assert capsys.readouterr().out.strip().endswith("and 2 goal directories")
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert text.strip().endswith("its 2 goal directories reused as they were (nothing to learn)")
    assert "s this time (2 goal(s) reused)" in text
    shutil.rmtree(out / "goal_001")
    assert main(argv) == 0
    assert capsys.readouterr().out.strip().endswith("and 1 goal directory; 1 reused as it was")
