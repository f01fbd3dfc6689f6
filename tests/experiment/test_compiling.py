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
    split,
)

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


def test_learn_tuned_compiles_in_both_processes_and_one_group_in_one() -> None:
    here, there = split(groups_for("doublet"))
    assert here and there and {"learn", "doublet"} & set(there)  # a big group in the child
    assert split(["grid"]) == (["grid"], [])  # a child would only add its start
    assert split([]) == ([], [])


def test_the_learn_group_compiles_four_functions_each_for_one_signature(
    tmp_path: Path,
) -> None:
    """An empty cache, the learn group compiled: numba's cache holds the four kernels, one
    signature each, and no helper of its own (they are inlined: on main, 9 functions and
    draw_index twice). The groups for a run also name every kernel the run compiles
    (tests/cli/test_cli_startup.py runs one)."""
    code = (
        "import json, pickle, pathlib, sys\n"
        "from morphq.experiment.compiling import warm\n"
        "warm('learn')\n"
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
    names = {f"qlearning_kernels.{name}" for name in KERNELS["learn"][1]}
    assert index == dict.fromkeys(names, 1)
