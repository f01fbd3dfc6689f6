"""Tests of morphq.experiment.studies.study: seed parsing, aggregation, and parallel runs equal serial ones."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest

from morphq.experiment.config import load_config
from morphq.experiment.studies.study import parse_seeds, run_study
from morphq.experiment.studies.study_report import aggregate, format_table


@pytest.mark.parametrize(
    ("text", "expected"),
    [("0-3", (0, 1, 2, 3)), ("5", (5,)), ("1,4,7", (1, 4, 7)), ("0-1, 9", (0, 1, 9))],
)
def test_parse_seeds(text: str, expected: tuple[int, ...]) -> None:
    assert parse_seeds(text) == expected


@pytest.mark.parametrize("text", ["", "a", "3-1", "-2", "1,1", "0-2,2"])
def test_parse_seeds_rejects(text: str) -> None:
    with pytest.raises(ValueError, match="seeds"):
        parse_seeds(text)


def _summary(seed: int, episodes: list[int], first: list[int | None], e2e: float) -> dict:
    return {
        "seed": seed,
        "total_nodes": 100,
        "total_state_action_pairs": 400,
        "total_episodes": sum(episodes),
        "aero_evaluations": 100,
        "q_updates": 1000,
        "end_to_end_success": e2e,
        "wall_time_s": 1.0,
        "final_goal_range": 0.001,
        "levels": [
            {
                "nodes": 50,
                "pseudogoals": 5,
                "episodes": e,
                "first_success_episode": f,
                "success": 0.99,
                "policy_change": 0.01,
                "stop_reason": "converged" if e < 5000 else "budget",
                "goal_range": 0.025,
            }
            for e, f in zip(episodes, first, strict=True)
        ],
    }


def test_aggregate_matches_numpy() -> None:
    rng = np.random.default_rng(1)
    eps = rng.integers(100, 5000, size=(7, 2))
    firsts: list[list[int | None]] = [
        [int(a), None if i == 3 else int(b)] for i, (a, b) in enumerate(eps)
    ]
    sums = [_summary(i, [int(x) for x in eps[i]], firsts[i], 0.9 + 0.01 * i) for i in range(7)]
    agg = aggregate(sums)
    lv1, lv2 = agg["levels"]
    assert lv1["episodes"]["median"] == float(np.median(eps[:, 0]))
    assert lv1["episodes"]["min"] == eps[:, 0].min()
    assert lv2["episodes"]["max"] == eps[:, 1].max()
    # the missing first-success episode is counted as missing, not as a number
    present = [b for i, b in enumerate(eps[:, 1]) if i != 3]
    assert lv2["first_success_episode"]["missing"] == 1
    assert lv2["first_success_episode"]["median"] == float(np.median(present))
    assert agg["totals"]["end_to_end_success"]["min"] == pytest.approx(0.9)
    assert sum(lv1["stop_reasons"].values()) == 7
    table = format_table(agg)
    assert "(1 never)" in table and "end-to-end success" in table


def test_the_exact_line_names_the_worst_seed_only_below_100_percent() -> None:
    """'worst seed 0' was printed when every seed reached 100 % (the first one, not a worst)."""
    sums = [_summary(i, [300, 400], [10, 20], 1.0) for i in range(3)]
    for s, exact in zip(sums, [1.0, 1.0, 1.0], strict=True):
        s["end_to_end_exact"] = exact
    line = next(ln for ln in format_table(aggregate(sums)).splitlines() if "exact" in ln)
    assert "every seed at 100 % (3 runs)" in line and "worst seed" not in line
    sums[2]["end_to_end_exact"] = 0.9912
    line = next(ln for ln in format_table(aggregate(sums)).splitlines() if "exact" in ln)
    assert "worst seed 2 (99.12 %)" in line


TINY = [
    "grid.nodes=[40, 40]",
    "multiresolution.levels=2",
    "learning.episodes=300",
    "aero.panels=40",
]


def test_parallel_equals_serial_and_reuses_runs(tmp_path) -> None:
    config = load_config(None, TINY)
    serial = run_study(config, (0, 1), jobs=1, out=tmp_path / "a")
    parallel = run_study(config, (0, 1), jobs=2, out=tmp_path / "b")

    def strip(s: dict) -> dict:
        s = dict(s)
        for key in ("wall_time_s", "versions"):
            s.pop(key, None)
        s["levels"] = [{k: v for k, v in lv.items() if k != "wall_time_s"} for lv in s["levels"]]
        return s

    assert [strip(s) for s in serial.summaries] == [strip(s) for s in parallel.summaries]
    assert serial.summaries[0] != serial.summaries[1]  # different seeds, different runs
    study = json.loads((tmp_path / "a" / "study.json").read_text())
    assert study["seeds"] == [0, 1]
    assert (tmp_path / "a" / "seed1" / "summary.json").is_file()
    # a second call reuses the finished run directories instead of running again
    mtime = (tmp_path / "a" / "seed0" / "summary.json").stat().st_mtime_ns
    again = run_study(config, (0, 1), jobs=1, out=tmp_path / "a")
    assert (tmp_path / "a" / "seed0" / "summary.json").stat().st_mtime_ns == mtime
    assert again.summaries[0] == serial.summaries[0]


def test_dask_executor_equals_serial(tmp_path) -> None:
    """The same study on a (local, in-process) Dask cluster gives the serial summaries."""
    distributed = pytest.importorskip("distributed")
    config = load_config(None, TINY)
    serial = run_study(config, (3,), jobs=1)
    with (
        distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False) as cluster,
        distributed.Client(cluster) as client,
    ):
        on_dask = run_study(config, (3,), executor=client.get_executor(), out=tmp_path)
    a, b = serial.summaries[0], on_dask.summaries[0]
    assert a["levels"][-1]["episodes"] == b["levels"][-1]["episodes"]
    assert a["end_to_end_success"] == b["end_to_end_success"]
    assert a["total_episodes"] == b["total_episodes"]
    assert (tmp_path / "seed3" / "summary.json").is_file()


def test_cli_study(tmp_path, capsys) -> None:
    from morphq.cli import main

    sets = [a for item in TINY for a in ("--set", item)]
    out = tmp_path / "s"
    assert main(["study", "--seeds", "0-1", "--out", str(out), "--quiet", *sets]) == 0
    printed = capsys.readouterr().out
    assert "end-to-end success" in printed and str(out / "study.json") in printed
    rows = (out / "study.csv").read_text().splitlines()
    assert rows[0].startswith("seed,") and len(rows) == 3
    assert main(["study", "--seeds", "x", "--out", str(tmp_path / "t"), *sets]) == 2
    assert "seeds must be" in capsys.readouterr().err
    assert not (tmp_path / "t").exists()
    assert main(["study", "--seeds", "0", "--set", "grid.nodes=[5]", "--quiet"]) == 2
    assert "one node count per level" in capsys.readouterr().err


def test_cli_study_refuses_a_run_directory_of_learn(tmp_path, capsys) -> None:
    """A run directory of ``morphq learn`` (its summary.json) is not a study: refused with or
    without --force, and left as it was (issue: the study wrote seed<N>/ and study.json into
    it, and ``morphq plot`` then drew the study instead of the run)."""
    from morphq.cli import main

    sets = [a for item in TINY for a in ("--set", item)]
    run = tmp_path / "run"
    assert main(["learn", "--out", str(run), "-q", *sets]) == 0
    before = {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()}
    capsys.readouterr()
    for force in ([], ["--force"]):
        assert main(["study", "--seeds", "0", "--out", str(run), "--quiet", *sets, *force]) == 2
        err = capsys.readouterr().err
        assert "holds a run or goal set of morphq learn" in err and err.count("\n") == 1
        assert {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()} == before
        assert not (run / "seed0").exists()
    # another study's configuration is named as the study's, not a checkpoint's
    study = tmp_path / "study"
    assert main(["study", "--seeds", "0", "--out", str(study), "--quiet", *sets]) == 0
    capsys.readouterr()
    other = [*sets, "--set", "learning.discount=0.5"]
    assert main(["study", "--seeds", "0", "--out", str(study), "--quiet", *other]) == 2
    assert "learning.discount = 0.7 in the study, 0.5 requested" in capsys.readouterr().err


def test_cli_learn_refuses_a_study_directory_and_a_goal_set(tmp_path, capsys) -> None:
    """``morphq learn [--goals] --force`` into a study wrote the run (or the set, over the
    study's config.toml) beside study.json, which ``morphq plot`` then drew instead; a single
    run into a goal set likewise. Refused with or without --force, nothing touched."""
    from morphq.cli import main

    sets = [a for item in TINY for a in ("--set", item)]
    study, goals = tmp_path / "study", tmp_path / "goals"
    assert main(["study", "--seeds", "0", "--out", str(study), "--quiet", *sets]) == 0
    assert main(["learn", "--goals", "0.3,0.35", "--out", str(goals), "-q", *sets]) == 0

    def files(d):
        return {p: p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}

    before = {d: files(d) for d in (study, goals)}
    capsys.readouterr()
    for argv, said in (
        (["learn", "--out", str(study)], "holds a study (study.json), not a run"),
        (["learn", "--goals", "0.3", "--out", str(study)], "holds a study (study.json), not a"),
        (["learn", "--out", str(goals)], "holds a goal set (goal_set.json), not a run"),
    ):
        for force in ([], ["--force"]):
            assert main([*argv, "-q", *sets, *force]) == 2
            err = capsys.readouterr().err
            assert err.count("\n") == 1 and said in err, err
    assert {d: files(d) for d in (study, goals)} == before


def test_cli_study_and_tune_refuse_a_goal_set_configuration(tmp_path, capsys) -> None:
    """A configuration with goal.targets (a goal set's config.toml) ran one goal per seed,
    goal.target alone, and tune's best.toml kept the targets (so `learn --config best.toml`
    learned a set the tuning never ran): refused in one line, nothing written."""
    from morphq.cli import main

    sets = [a for item in TINY for a in ("--set", item)]
    for argv in (
        ["study", "--seeds", "0", "--quiet"],
        ["tune", "--seeds", "0", "--trials", "1", "--quiet"],
    ):
        out = tmp_path / argv[0]
        argv = [*argv, *sets, "--set", "goal.targets=[0.3, 0.35]", "--out", str(out)]
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "goal.targets (2 goals) describe a goal set" in err, err
        assert not out.exists()


def test_a_failing_seed_is_recorded_not_fatal(tmp_path) -> None:
    """A seed whose node set misses the goal is listed as failed; the other seeds go on."""
    import csv

    # with random nodes, a narrow goal is reached by some seeds' level-1 nodes and not others
    config = load_config(
        None,
        [*TINY, "grid.method=random", "grid.nodes=[8, 40]", "goal.initial_range=0.004"],
    )
    outcomes = {}
    for seed in range(12):
        try:
            from morphq.airfoil.problem import run_experiment

            run_experiment(config, seed, end_to_end_trials=10)
            outcomes[seed] = True
        except ValueError:
            outcomes[seed] = False
    ok = [s for s, v in outcomes.items() if v][:1]
    bad = [s for s, v in outcomes.items() if not v][:1]
    assert ok and bad, outcomes  # the premise of the test
    study = run_study(config, (*ok, *bad), out=tmp_path)
    agg = study.aggregate
    assert agg["runs"] == 1 and agg["seeds"] == ok
    assert [f["seed"] for f in agg["failed"]] == bad
    assert "no level-1 node reaches the goal" in agg["failed"][0]["error"]
    assert f"failed: seed {bad[0]}" in format_table(agg)
    with open(tmp_path / "study.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["failed"] != "" for r in rows] == [False, True]
    assert not (tmp_path / f"seed{bad[0]}").exists()
    with pytest.raises(ValueError, match="every run of the study failed"):
        run_study(config, tuple(bad), out=tmp_path / "all-bad")


def _without_times(x: Any) -> Any:
    """A summary with its wall-clock times (which differ between any two runs) left out."""
    if isinstance(x, dict):
        return {k: _without_times(v) for k, v in x.items() if "wall_time" not in k}
    if isinstance(x, list):
        return [_without_times(v) for v in x]
    return x


def test_a_study_survives_a_worker_killed_mid_run(tmp_path) -> None:
    """A real LocalCluster on 127.0.0.1 (worker processes under nannies): one worker is killed
    with SIGKILL while it runs a seed; Dask reruns that seed elsewhere and the study's summaries
    equal the serial study's (wall times aside)."""
    distributed = pytest.importorskip("distributed")
    import os
    import signal

    config = load_config(None, TINY)
    seeds = (0, 1, 2, 3)
    serial = run_study(config, seeds, jobs=1)
    killed: list[int] = []
    with (
        distributed.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=":0",
            worker_dashboard_address=":0",
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        pids = client.run(os.getpid)  # worker address -> process id

        def kill_a_busy_worker(seed: int, summary: dict[str, Any]) -> None:
            if killed:
                return
            busy = [w for w, tasks in client.processing().items() if tasks and w in pids]
            assert busy, "no worker is running a seed: the kill would not be mid-run"
            killed.append(pids[busy[0]])
            os.kill(pids[busy[0]], signal.SIGKILL)

        on_dask = run_study(
            config,
            seeds,
            executor=client.get_executor(),
            out=tmp_path,
            on_done=kill_a_busy_worker,
        )
        assert killed and killed[0] not in client.run(os.getpid).values()  # it really died
    assert [_without_times(s) for s in on_dask.summaries] == [
        _without_times(s) for s in serial.summaries
    ]
    for seed in seeds:
        assert (tmp_path / f"seed{seed}" / "summary.json").is_file()


def test_reused_seeds_are_marked_in_the_progress_lines(tmp_path, capsys) -> None:
    from morphq.cli import main

    sets = [a for item in TINY for a in ("--set", item)]
    out = tmp_path / "s"
    assert main(["study", "--seeds", "0", "--out", str(out), *sets]) == 0
    first = capsys.readouterr().err
    assert "[1/1] seed 0:" in first and "reused" not in first
    assert main(["study", "--seeds", "0-1", "--out", str(out), *sets]) == 0
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("[")]
    assert lines[0].startswith("[1/2] seed 0:") and lines[0].endswith(f"(reused {out / 'seed0'})")
    assert lines[1].startswith("[2/2] seed 1:") and "reused" not in lines[1]


# --------------------------------------------------------------------------- --scheduler


def _peer(reply: bytes | None) -> tuple[Any, str]:
    """A TCP server on 127.0.0.1 that answers every connection with ``reply`` (None: silence)."""
    import contextlib
    import socket
    import threading

    server = socket.create_server(("127.0.0.1", 0))
    server.settimeout(15)

    def serve() -> None:
        with contextlib.suppress(OSError):
            while True:
                conn, _ = server.accept()
                if reply is not None:
                    conn.sendall(reply)
                threading.Timer(12, conn.close).start()

    threading.Thread(target=serve, daemon=True).start()
    return server, f"tcp://127.0.0.1:{server.getsockname()[1]}"


@pytest.mark.parametrize(
    ("reply", "message"),
    [
        (b"\xff" * 64, "accepted the connection but is not a Dask scheduler"),  # bogus frame length
        (b"HTTP/1.0 200 OK\r\n\r\nhello", "is not a Dask scheduler"),
        (None, "no Dask scheduler answered"),  # accepts and says nothing
    ],
)
def test_scheduler_that_is_not_dask_is_one_line_within_10_s(
    tmp_path, capsys, reply: bytes | None, message: str
) -> None:
    """A wrong peer at --scheduler: one line, exit 2, within 10 s, nothing written."""
    pytest.importorskip("distributed")
    import time

    from morphq.cli import main

    server, address = _peer(reply)
    out = tmp_path / "s"
    t0 = time.perf_counter()
    try:
        assert main(["study", "--seeds", "0", "--scheduler", address, "--out", str(out)]) == 2
    finally:
        server.close()
    assert time.perf_counter() - t0 < 10.0
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err and address in err
    assert not out.exists()


def test_scheduler_at_a_closed_port_is_one_line_within_10_s(tmp_path, capsys) -> None:
    pytest.importorskip("distributed")
    import socket
    import time

    from morphq.cli import main

    with socket.create_server(("127.0.0.1", 0)) as s:
        port = s.getsockname()[1]  # free now, closed once the block ends
    t0 = time.perf_counter()
    argv = ["study", "--seeds", "0", "--scheduler", f"tcp://127.0.0.1:{port}"]
    assert main([*argv, "--out", str(tmp_path / "s")]) == 2
    assert time.perf_counter() - t0 < 10.0
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no Dask scheduler answered" in err


def test_cli_study_on_a_real_scheduler(tmp_path, capsys) -> None:
    """`morphq study --scheduler` against a LocalCluster's scheduler: the serial study's result."""
    distributed = pytest.importorskip("distributed")
    from morphq.cli import main

    sets = [x for s in TINY for x in ("--set", s)]
    with distributed.LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=":0",
        worker_dashboard_address=":0",
    ) as cluster:
        argv = ["study", "--seeds", "0-1", "--quiet", "--json", *sets]
        assert (
            main([*argv, "--scheduler", cluster.scheduler_address, "--out", str(tmp_path / "d")])
            == 0
        )
    on_dask = json.loads(capsys.readouterr().out)
    assert main([*argv, "--out", str(tmp_path / "s")]) == 0
    serial = json.loads(capsys.readouterr().out)
    assert _without_times(on_dask) == _without_times(serial)


def test_a_seed_directory_cut_short_while_writing_is_redone(tmp_path) -> None:
    """Run files without summary.json or a checkpoint (a worker killed in write_run) are not
    'another run': the study writes the seed again instead of refusing it."""
    from morphq.experiment.store.write import interrupted_write

    config = load_config(None, TINY)
    first = run_study(config, (0,), jobs=1, out=tmp_path)
    seed_dir = tmp_path / "seed0"
    (seed_dir / "summary.json").unlink()
    assert interrupted_write(seed_dir)
    again = run_study(config, (0,), jobs=1, out=tmp_path)
    assert (seed_dir / "summary.json").is_file() and not interrupted_write(seed_dir)
    assert [_without_times(x) for x in again.summaries] == [
        _without_times(x) for x in first.summaries
    ]
    # another run's checkpoint is not such leftovers: still refused
    (seed_dir / "summary.json").unlink()
    (seed_dir / "checkpoint.npz").write_bytes(b"")
    assert not interrupted_write(seed_dir)
    with pytest.raises(Exception, match="holds a run of another configuration or seed"):
        run_study(config, (0,), jobs=1, out=tmp_path)
