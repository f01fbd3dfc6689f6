"""What a first run compiles and how it is shared between two processes (issue 21)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from itertools import combinations
from pathlib import Path

import pytest

from morphq.experiment.compiling import (
    CHILD_START,
    KERNELS,
    SECONDS,
    SETUP,
    groups_for,
    run_size,
    split,
)
from morphq.experiment.config import load_config

SRC = Path(__file__).resolve().parents[2] / "src"


def _span(here: list[str], there: list[str]) -> float:
    """Seconds until both sides are done, by brute force over the estimates."""
    side = sum(SECONDS[g] for g in here) + SETUP if here else 0.0
    child = sum(SECONDS[g] for g in there) + SETUP + CHILD_START if there else 0.0
    return max(side, child)


@pytest.mark.parametrize(
    "cold",
    [
        list(groups_for("doublet")),
        list(groups_for("vortex")),
        list(groups_for(None)),
        ["grid"],
        ["nearest", "doublet"],
        [*KERNELS],
    ],
)
def test_the_split_ends_as_early_as_any_split(cold: list[str]) -> None:
    here, there = split(cold)
    assert sorted(here + there) == sorted(cold)
    best = min(
        _span([g for g in cold if g not in chosen], list(chosen))
        for r in range(len(cold) + 1)
        for chosen in combinations(cold, r)
    )
    assert _span(here, there) == pytest.approx(best)


def _groups_of(name: str) -> tuple[str, ...]:
    from morphq.experiment.config import load_config

    config = load_config(name)
    nodes, neighbors = run_size(config)
    return groups_for(config.aero.model, nodes=nodes, neighbors=neighbors)


def test_a_run_compiles_the_groups_its_size_needs() -> None:
    # the tuned configuration: levels of 100-400 nodes (+400 refined), no carry-over: its
    # tables, nearest nodes, policies and loads are NumPy's; the paper's 2003-node level and
    # four-node carry-over need the table's, the search's and the loads' kernels
    assert run_size(load_config("tuned")) == (800, 0)
    assert _groups_of("tuned") == ("learn", "doublet")
    assert _groups_of("paper") == ("learn", "grid", "nearest", "doublet", "doublet_loads")
    assert groups_for("doublet", nodes=50_000) == (
        "learn", "policy", "grid", "nearest", "doublet", "doublet_loads"
    )  # fmt: skip
    assert groups_for("doublet") == groups_for("doublet", nodes=50_000)  # size unknown: all
    assert groups_for(None, nodes=100, neighbors=1) == ("learn",)
    assert groups_for(None, learning=False, nodes=181) == ()  # `morphq nodes --n 181`
    assert groups_for(None, learning=False, nodes=5000) == ("grid",)


def test_learn_tuned_compiles_in_both_processes_and_one_group_in_one() -> None:
    here, there = split(_groups_of("tuned"))
    assert here and there and {"learn", "doublet"} == set(here + there)
    assert split(["grid"]) == (["grid"], [])  # a child would only add its start
    assert split([]) == ([], [])


def test_the_learn_groups_compile_four_functions_each_for_one_signature(
    tmp_path: Path,
) -> None:
    """An empty cache, the learn and policy groups compiled: numba's cache holds the four
    kernels, one signature each, and no helper of its own (they are inlined: on main, 9
    functions and draw_index twice). The groups for a run also name every kernel the run
    compiles (tests/cli/test_cli_startup.py runs one)."""
    code = (
        "import json, pickle, pathlib, sys\n"
        "from morphq.experiment.compiling import warm\n"
        "warm('learn')\n"
        "warm('policy')\n"
        "out = {}\n"
        "for f in pathlib.Path(sys.argv[1]).rglob('*.nbi'):\n"
        "    with open(f, 'rb') as fh:\n"
        "        pickle.load(fh)\n"
        "        out[f.name.split('-')[0]] = len(pickle.loads(fh.read())[1])\n"
        "print(json.dumps(out))\n"
    )
    env = {**os.environ, "PYTHONPATH": str(SRC), "NUMBA_CACHE_DIR": str(tmp_path)}
    proc = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    index = json.loads(proc.stdout.strip().splitlines()[-1])
    names = {f"qlearning_kernels.{name}" for g in ("learn", "policy") for name in KERNELS[g][1]}
    assert len(names) == 4 and index == dict.fromkeys(names, 1)


def test_a_tuned_run_compiles_its_groups_up_front_and_nothing_else(tmp_path: Path) -> None:
    """An empty cache: prepare_for compiles the tuned run's groups (learn, doublet), then the
    whole run compiles nothing (its tables, nearest nodes, policies and loads take NumPy's
    path, as the sizes that chose the groups say), and the cache holds just those kernels."""
    code = (
        "import contextlib, io, json, pathlib, sys\n"
        "from morphq.experiment.compiling import CompileClock, prepare_for\n"
        "from morphq.experiment.config import load_config\n"
        "from morphq.cli import main\n"
        "prepare_for(load_config('tuned'), quiet=True)\n"
        "with CompileClock() as clock, contextlib.redirect_stdout(io.StringIO()):\n"
        "    assert main(['learn', '--config', 'tuned', '-q', '--out', sys.argv[2]]) == 0\n"
        "names = sorted(f.name.split('-')[0] for f in pathlib.Path(sys.argv[1]).rglob('*.nbi'))\n"
        "print(json.dumps([clock.compiles, names]))\n"
    )
    env = {**os.environ, "PYTHONPATH": str(SRC), "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    proc = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path / "numba"), str(tmp_path / "run")],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    compiles, names = json.loads(proc.stdout.strip().splitlines()[-1])
    assert compiles == 0
    kernels = {n.split(".")[1] for n in names}
    assert "run_episodes_jit" in kernels and "_solve_range_dgesv" in kernels
    assert not kernels & {"_cell_kernel", "_k_nearest_kernel", "loads_into", "greedy_policy_into"}


def test_a_busy_machine_compiles_in_this_process(monkeypatch: pytest.MonkeyPatch) -> None:
    # a child pays off only on a free core: on two busy cores it adds its start and numba's
    # set-up to the same queue (docs/startup.md)
    from morphq.experiment import compiling

    monkeypatch.setattr(compiling.os, "cpu_count", lambda: 2)
    for quiet in (0.3, 1.4):  # 1.4: a benchmark's own earlier runs on a quiet machine
        monkeypatch.setattr(compiling.os, "getloadavg", lambda q=quiet: (q, q, q))
        assert compiling.idle_core()
    monkeypatch.setattr(compiling.os, "getloadavg", lambda: (2.5, 2.0, 1.0))
    assert not compiling.idle_core()
    spawned: list[object] = []
    monkeypatch.setattr(compiling.subprocess, "Popen", lambda *a, **k: spawned.append(a))
    monkeypatch.setattr(compiling, "cold_groups", lambda groups: list(groups))
    monkeypatch.setattr(compiling, "warm", lambda group: None)
    compiling.prepare_kernels(["learn", "doublet"], quiet=True)
    assert spawned == []


def test_tune_prepares_for_any_size(monkeypatch: pytest.MonkeyPatch) -> None:
    # a tune's trials draw their node counts: every kernel a run may call, not the base's
    from morphq.experiment import compiling

    seen: list[tuple[str, ...]] = []
    monkeypatch.setattr(compiling, "prepare_kernels", lambda g, *a, **k: seen.append(tuple(g)))
    config = load_config("tuned")
    compiling.prepare_for(config, quiet=True)
    compiling.prepare_for(config, quiet=True, any_size=True)
    assert seen == [("learn", "doublet"), groups_for("doublet")]
