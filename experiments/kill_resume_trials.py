"""Kill ``morphq learn`` at random moments (or right after a level), resume, compare.

Each trial starts ``morphq learn`` in a subprocess, sends it a signal (SIGKILL by default) at
a random moment or just after a level's file appears, then ``morphq learn --resume`` until
the run is complete (each resume may be killed again), and compares the result with an
uninterrupted run of the same configuration and seed: every field of summary.json except
wall times and versions, history.csv, and every array of every level_<j>.npz.

With ``--goals RANGE`` a trial is a goal set (``morphq learn --goals RANGE --jobs N``), killed
at random and resumed by running the same command again until its summary.json exists; it is
compared with an uninterrupted set (``--jobs 1``): every field of the set's summary.json and of
every goal's summary.json, every goal's history.csv and every array of its level files and
coefficients.npz, except wall times, versions, whether a goal was reused and the aerodynamic
evaluation counts (which depend on which worker's cache met a shape first, not on the result).

Usage (the figures of issue 7's closing note, and issue 17's)::

    python experiments/kill_resume_trials.py --trials 20 --config tests-tiny
    python experiments/kill_resume_trials.py --trials 6 --config paper --at level-end
    python experiments/kill_resume_trials.py --trials 10 --goals 0.3:0.6:0.02 --jobs 2

``--config tests-tiny`` is a two-level configuration of 30 nodes each that runs in seconds.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

TINY = """\
name = "tiny"
[grid]
nodes = [30, 30]
[multiresolution]
levels = 2
[learning]
episodes = 200
max_steps = 40
[stopping]
pause_every = 20
rollouts = 50
policy_change = 0.001
[aero]
panels = 40
"""
IGNORED = {"wall_time_s", "versions", "elapsed_s"}
#: Also ignored for goal sets: how a goal was obtained, and the evaluation counts (module doc).
GOAL_SET_IGNORED = {"reused", "aero_evaluations", "jobs"}


def _strip(x: Any, ignored: set[str] = IGNORED) -> Any:
    if isinstance(x, dict):
        return {k: _strip(v, ignored) for k, v in x.items() if k not in ignored}
    if isinstance(x, list):
        return [_strip(v, ignored) for v in x]
    return x


def same_goal_set(a: Path, b: Path) -> list[str]:
    """The differences between two complete goal-set directories (empty: identical)."""
    ignored = IGNORED | GOAL_SET_IGNORED
    out = []
    sa = _strip(json.loads((a / "summary.json").read_text()), ignored)
    sb = _strip(json.loads((b / "summary.json").read_text()), ignored)
    for key in sorted(set(sa) | set(sb)):
        if sa.get(key) != sb.get(key):
            out.append(f"summary.{key}: {sa.get(key)!r:.60} != {sb.get(key)!r:.60}")
    dirs = sorted(p.name for p in a.glob("goal_*") if p.is_dir())
    if dirs != sorted(p.name for p in b.glob("goal_*") if p.is_dir()):
        out.append("the goal directories differ")
        return out
    for d in dirs:
        out += [f"{d}/{x}" for x in same_run(a / d, b / d, ignored)]
        with np.load(a / d / "coefficients.npz") as za, np.load(b / d / "coefficients.npz") as zb:
            out += [f"{d}/coefficients.npz:{k} differs" for k in za.files
                    if not np.array_equal(za[k], zb[k], equal_nan=True)]  # fmt: skip
    return out


def same_run(a: Path, b: Path, ignored: set[str] = IGNORED) -> list[str]:
    """The differences between two complete run directories (empty: identical)."""
    out = []
    sa = _strip(json.loads((a / "summary.json").read_text()), ignored)
    sb = _strip(json.loads((b / "summary.json").read_text()), ignored)
    for key in sorted(set(sa) | set(sb)):
        if sa.get(key) != sb.get(key):
            out.append(f"summary.{key}: {sa.get(key)!r:.60} != {sb.get(key)!r:.60}")
    if (a / "history.csv").read_text() != (b / "history.csv").read_text():
        out.append("history.csv differs")
    for f in sorted(a.glob("level_*.npz")):
        with np.load(f) as za, np.load(b / f.name) as zb:
            for name in za.files:
                if not np.array_equal(za[name], zb[name], equal_nan=True):
                    out.append(f"{f.name}:{name} differs")
    return out


def learn(argv: list[str], cwd: Path, kill_after: float | None, wait_for: str | None,
          sig: int) -> tuple[int, str]:  # fmt: skip
    """Run ``morphq learn ARGV``; send ``sig`` after ``kill_after`` s or once a file matching
    the pattern ``wait_for`` exists."""
    path = [str(Path(p).resolve()) for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(path)}  # the same morphq in cwd
    proc = subprocess.Popen(
        [sys.executable, "-m", "morphq", "learn", *argv, "-q"],
        cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env,
    )  # fmt: skip
    t0 = time.monotonic()
    if kill_after is not None or wait_for is not None:
        while proc.poll() is None:
            if wait_for is not None and list(cwd.glob(wait_for)):
                break
            if kill_after is not None and time.monotonic() - t0 >= kill_after:
                break
            time.sleep(0.02)
        if proc.poll() is None:
            proc.send_signal(sig)
    rc = proc.wait()
    return rc, proc.stderr.read() if proc.stderr else ""


def _compare(same: Any, ref: Path, out: Path) -> list[str]:
    """``same(ref, out)`` if ``out`` is complete, else ``["incomplete"]``."""
    return same(ref, out) if (out / "summary.json").exists() else ["incomplete"]


def _unexpected(rc: int, sig: int, trial: int, err: str) -> bool:
    """Whether ``rc`` is neither success nor the signal's own exit (and say so)."""
    if rc in (0, -sig, 128 + sig, 130, 143):
        return False
    print(f"trial {trial}: unexpected exit {rc}: {err.strip()[-300:]}", flush=True)
    return True


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--config", default="tests-tiny", help="tests-tiny, paper, or a TOML file")
    ap.add_argument("--trials", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0, help="the runs' seed")
    ap.add_argument("--at", choices=("random", "level-end"), default="random")
    ap.add_argument("--signal", choices=("KILL", "TERM", "INT"), default="KILL")
    ap.add_argument("--again", type=float, default=0.3, help="chance that a resume is killed too")
    ap.add_argument("--workdir", default=None)
    ap.add_argument("--rng", type=int, default=0, help="seed of the kill times")
    ap.add_argument("--goals", default=None, help="trials of a goal set (--goals of learn)")
    ap.add_argument("--jobs", type=int, default=2, help="a goal set's workers (--goals)")
    args = ap.parse_args()
    work = Path(args.workdir or tempfile.mkdtemp(prefix="morphq-kill-"))
    work.mkdir(parents=True, exist_ok=True)
    if args.config == "tests-tiny":
        (work / "tiny.toml").write_text(TINY)
        config = ["--config", "tiny.toml"]
    elif args.config == "paper":
        config = []
    else:
        config = ["--config", str(Path(args.config).resolve())]
    sig = getattr(signal, f"SIG{args.signal}")
    rng = random.Random(args.rng)
    if args.goals is not None:
        return goal_set_trials(args, work, config, sig, rng)
    t0 = time.monotonic()
    rc, err = learn([*config, "--seed", str(args.seed), "--out", "ref"], work, None, None, sig)
    assert rc == 0, err
    duration = time.monotonic() - t0
    levels = len(list((work / "ref").glob("level_*.npz")))
    print(f"reference: {duration:.1f} s, {levels} levels, in {work}", flush=True)
    identical = 0
    for trial in range(args.trials):
        out = f"t{trial}"
        when = rng.uniform(0.1, 1.0) * duration
        wait_for = None
        if args.at == "level-end":
            j = 1 + trial % max(1, levels - 1)
            wait_for, when = f"{out}/level_{j}.npz", None  # kill right after level j is saved
        rc, err = learn(
            [*config, "--seed", str(args.seed), "--out", out], work, when, wait_for, sig
        )
        kills, codes = int(rc != 0), [rc]
        while not (work / out / "summary.json").exists():
            if not list((work / out).glob("checkpoint.*")):  # killed before its first pause
                rc, err = learn([*config, "--seed", str(args.seed), "--out", out, "--force"],
                                work, None, None, sig)  # fmt: skip
                codes.append(rc)
                continue
            again = rng.random() < args.again
            rc, err = learn(["--resume", out], work,
                            rng.uniform(0.1, 0.8) * duration if again else None, None, sig)  # fmt: skip
            kills += int(again and rc != 0)
            codes.append(rc)
            if _unexpected(rc, sig, trial, err):
                break
        diff = _compare(same_run, work / "ref", work / out)
        identical += not diff
        evals = (
            json.loads((work / out / "summary.json").read_text()).get("aero_evaluations")
            if not diff or diff != ["incomplete"]
            else None
        )
        where = wait_for or f"{when:.1f} s"
        print(
            f"trial {trial}: killed at {where}, {kills} kill(s), exits {codes}, aero_evaluations "
            f"{evals}: {'identical' if not diff else 'DIFFERS: ' + '; '.join(diff[:3])}",
            flush=True,
        )
    print(f"{identical} of {args.trials} resumed runs identical to the uninterrupted run")
    return 0 if identical == args.trials else 1


def goal_set_trials(
    args: argparse.Namespace, work: Path, config: list[str], sig: int, rng: random.Random
) -> int:
    """Kill ``learn --goals`` at random (again on a rerun with chance ``--again``), rerun the
    same command until the set is complete, compare with an uninterrupted set (``--jobs 1``)."""
    base = [*config, "--seed", str(args.seed), "--goals", args.goals]
    t0 = time.monotonic()
    rc, err = learn([*base, "--jobs", "1", "--out", "ref"], work, None, None, sig)
    assert rc == 0, err
    duration = time.monotonic() - t0
    n_goals = len([p for p in (work / "ref").glob("goal_*") if p.is_dir()])
    print(f"reference goal set: {n_goals} goals, {duration:.1f} s (--jobs 1), in {work}",
          flush=True)  # fmt: skip
    identical = 0
    argv = [*base, "--jobs", str(args.jobs)]
    for trial in range(args.trials):
        out = f"t{trial}"
        when, wait_for = rng.uniform(0.2, 1.0) * duration, None
        if args.at == "level-end":  # for a goal set: right after the k-th goal is written
            k = rng.randrange(n_goals - 1)
            when, wait_for = None, f"{out}/goal_*{k % 10}/summary.json"
        rc, err = learn([*argv, "--out", out], work, when, wait_for, sig)
        kills, codes, done = int(rc != 0), [rc], []
        while not (work / out / "summary.json").exists() and len(codes) < 30:
            done.append(len(list((work / out).glob("goal_*/summary.json"))))
            again = rng.random() < args.again
            rc, err = learn([*argv, "--out", out], work,
                            rng.uniform(0.2, 1.0) * duration if again else None,
                            None, sig)  # fmt: skip
            kills += int(again and rc != 0)
            codes.append(rc)
            if _unexpected(rc, sig, trial, err):
                break
        diff = _compare(same_goal_set, work / "ref", work / out)
        identical += not diff
        where = wait_for or f"{when:.1f} s"
        print(
            f"trial {trial}: killed at {where}, {kills} kill(s), exits {codes}, goals "
            f"complete at each restart {done}: "
            f"{'identical' if not diff else 'DIFFERS: ' + '; '.join(diff[:3])}",
            flush=True,
        )
    print(f"{identical} of {args.trials} resumed goal sets identical to the uninterrupted set")
    return 0 if identical == args.trials else 1


if __name__ == "__main__":
    raise SystemExit(main())
