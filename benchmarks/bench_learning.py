"""Benchmark of the learning core: the paper's experiment end to end, the Q-learning loop's
update rate, and the numba level loop against the pure-Python baseline on the same graph.

    python benchmarks/bench_learning.py [--repeats 5]

Prints medians over the repeats. Sections:

1. ``morphq learn`` as a new process (the paper's configuration, --quiet, a fresh run
   directory): the very first run with an empty numba cache (NUMBA_CACHE_DIR set to a new
   directory, so every kernel of the package compiles), then runs with that cache warm.
2. ``run_experiment`` repeated inside one process: with a fresh aerodynamic model each time
   (every node's panel solution computed) and with a warm model (cached coefficients).
3. The learning loop alone (``run_episodes``) on the paper's level-3 graph (2003 nodes), the
   paper's parameters, 5000 episodes: Q updates per second.
4. One level's whole loop (episodes and pauses with delta_pi and 500 Monte Carlo rollouts) on
   the paper's level-2 graph, numba vs ``baseline_pure_python.learn_level``, same seed: both
   end with the same Q table (checked), and the ratio of wall times is printed.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

import numba
import numpy as np

import morphq
from morphq.aero import make_model
from morphq.airfoil.problem import run_experiment
from morphq.experiment.config import load_config
from morphq.learn.mdp import make_mdp
from morphq.learn.qlearning import greedy_policy, run_episodes
from morphq.learn.stopping import level_converged, monte_carlo_success, policy_change

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baseline_pure_python import learn_level


def median_time(fn, repeats: int) -> tuple[float, object]:  # type: ignore[no-untyped-def]
    times, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def cli_run(env: dict[str, str]) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "morphq", "learn", "--quiet", "--out", str(Path(tmp) / "run")],
            check=True,
            env=env,
            stdout=subprocess.DEVNULL,
        )
        return time.perf_counter() - t


def numba_level(mdp, q0, cfg, seed, level):  # type: ignore[no-untyped-def]
    lc, st = cfg.learning.at(level), cfg.stopping
    q, noted = q0.copy(), np.zeros(q0.shape, dtype=bool)
    rng = np.random.default_rng(seed)
    done, updates, policy, history = 0, 0, None, []
    while done < lc.episodes:
        batch = min(st.pause_every, lc.episodes - done)
        updates += run_episodes(mdp.agent(q, noted), mdp.episodes(batch, lc), rng)
        done += batch
        new = greedy_policy(q, noted)
        delta = float("nan") if policy is None else policy_change(policy, new, mdp.nongoal)
        policy = new
        est = monte_carlo_success(mdp.agent(q, noted), mdp.nongoal, st.rollouts, lc.max_steps, rng)
        history.append((done, delta, est.success))
        if level_converged(delta, est.success, st):
            break
    return q, noted, updates, history


def study(seeds: int) -> None:
    """Per-level results of the paper's configuration for each carry-over scheme."""
    base = load_config()
    aero = make_model(base.aero)
    print("scheme  seed | level: episodes, first >= 98 %, final success, delta_pi, stop | e2e")
    for scheme in ("idw", "zero", "scaled"):
        cfg = dataclasses.replace(
            base, multiresolution=dataclasses.replace(base.multiresolution, carry_over=scheme)
        )
        for seed in range(seeds):
            res = run_experiment(cfg, seed, aero=aero)
            cells = [
                f"L{lev.level}: {lev.episodes}, {lev.first_success_episode}, "
                f"{lev.success:.3f}, {lev.policy_change:.4f}, {lev.stop_reason}"
                for lev in res.levels
            ]
            print(
                f"{scheme:6s} {seed:4d} | " + " | ".join(cells) + f" | {res.end_to_end_success:.4f}"
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument(
        "--study",
        type=int,
        metavar="SEEDS",
        default=0,
        help="instead of timing, print the paper configuration's per-level results for seeds "
        "0..SEEDS-1 and each carry-over scheme (docs/theory.md section 7)",
    )
    args = parser.parse_args()
    reps = args.repeats
    if args.study:
        study(args.study)
        return
    print(
        f"morphq {morphq.__version__}, numpy {np.__version__}, numba {numba.__version__}, "
        f"python {platform.python_version()}, {platform.machine()}, {os.cpu_count()} cpu(s)"
    )
    cfg = load_config()

    # 1. new processes
    env = dict(os.environ)
    with tempfile.TemporaryDirectory() as cache:
        env["NUMBA_CACHE_DIR"] = cache
        first = cli_run(env)
        warm = statistics.median(cli_run(env) for _ in range(max(1, reps - 2)))
    default_cache = statistics.median(cli_run(dict(os.environ)) for _ in range(max(1, reps - 2)))
    print("\n1. `morphq learn --quiet` (paper config, seed 0) as a new process")
    print(f"   first run, empty numba cache : {first:8.2f} s")
    print(f"   numba cache warm (same dir)  : {warm:8.2f} s (median)")
    print(f"   package's own cache          : {default_cache:8.2f} s (median)")

    # 2. in-process repeats
    run_experiment(cfg, 0)  # compile / load everything once
    cold, res = median_time(lambda: run_experiment(cfg, 0, aero=make_model(cfg.aero)), reps)
    aero = make_model(cfg.aero)
    run_experiment(cfg, 0, aero=aero)
    hot, _ = median_time(lambda: run_experiment(cfg, 0, aero=aero), reps)
    print("\n2. run_experiment(paper, seed 0) repeated in one process")
    print(f"   fresh aero model ({res.aero_evaluations} panel solutions) : {cold:6.3f} s")  # type: ignore[attr-defined]
    print(f"   warm aero model (cached coefficients)     : {hot:6.3f} s")
    print(f"   total Q updates {res.q_updates}, episodes {res.total_episodes}")  # type: ignore[attr-defined]

    # 3. the learning loop on level 3's graph
    lev3 = res.levels[2]  # type: ignore[attr-defined]
    lc = cfg.learning.at(3)
    mdp3 = make_mdp(lev3.values, lev3.neighbors, cfg.goal.target, lev3.goal_range)
    rates = []
    for r in range(reps):
        q = np.zeros(lev3.q.shape)
        noted = np.zeros(q.shape, dtype=bool)
        rng = np.random.default_rng(r)
        t = time.perf_counter()
        n = run_episodes(mdp3.agent(q, noted), mdp3.episodes(5000, lc), rng)
        rates.append(n / (time.perf_counter() - t))
    print(f"\n3. run_episodes on level 3 ({mdp3.n} nodes), 5000 episodes, epsilon = 1")
    print(f"   {n} Q updates per call; {statistics.median(rates) / 1e6:6.1f} M updates/s (median)")

    # 4. numba level loop vs the pure-Python baseline, same graph, same seed
    st = cfg.stopping
    print("\n4. one level's loop (episodes + pauses with delta_pi and Monte Carlo rollouts),")
    print(
        "   numba (run_episodes + stopping tests, as in run_experiment) vs benchmarks/baseline_pure_python.py"
    )
    for lev in res.levels[1:]:  # type: ignore[attr-defined]
        mdp = make_mdp(lev.values, lev.neighbors, cfg.goal.target, lev.goal_range)
        q0 = np.zeros(lev.q.shape)
        lc = cfg.learning.at(lev.level)
        t_nb, (q_nb, _, upd, hist) = median_time(  # type: ignore[misc]
            partial(numba_level, mdp, q0, cfg, 7, lev.level), reps
        )
        baseline = partial(
            learn_level,
            lev.values.tolist(),
            lev.neighbors.tolist(),
            cfg.goal.target,
            lev.goal_range,
            q0.tolist(),
            learning_rate=lc.learning_rate,
            discount=lc.discount,
            epsilon=lc.epsilon,
            max_steps=lc.max_steps,
            episodes=lc.episodes,
            pause_every=st.pause_every,
            rollouts=st.rollouts,
            policy_change=st.policy_change,
            success=st.success,
        )
        t_py, out = median_time(
            lambda b=baseline: b(rng=np.random.default_rng(7)), max(1, reps // 2)
        )
        same = np.array_equal(np.array(out["q"]), q_nb) and out["updates"] == upd  # type: ignore[index]
        print(
            f"   level {lev.level} graph ({mdp.n} nodes), seed 7, Q from 0: {hist[-1][0]} episodes, "
            f"{upd} Q updates, identical Q tables: {same}"
        )
        print(f"     numba       : {t_nb:8.4f} s  {upd / t_nb / 1e6:7.2f} M updates/s")
        print(f"     pure Python : {t_py:8.4f} s  {upd / t_py / 1e6:7.2f} M updates/s")
        print(f"     ratio       : {t_py / t_nb:8.1f} x")


if __name__ == "__main__":
    main()
