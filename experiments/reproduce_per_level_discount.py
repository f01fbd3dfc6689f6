"""Measure per-level discounts (``learning.discount = [g1, g2, g3]``) on ``tuned``.

Runs ``tuned`` in this process with each discount schedule below, for each seed and node
generator asked for, and prints one Markdown row per (schedule, generator): median [min, max]
total and per-level episodes, levels stopped by both criteria, aerodynamic evaluations, the
worst end-to-end success, and the worst (over seeds) greedy success of value iteration's Q* at
each level's own discount (from every non-goal node; 100 % means the discounted optimum reaches
the band from every start of that level). The first schedule is ``tuned`` itself.

Usage::

    python experiments/reproduce_per_level_discount.py [--seeds 0-9]
        [--methods halton,scrambled_halton]
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from morphq import __version__
from morphq.airfoil.config import ExperimentConfig
from morphq.airfoil.problem import run_experiment
from morphq.experiment.config import load_config, with_overrides
from morphq.experiment.studies.study import parse_seeds
from morphq.learn.records import ExperimentResult

SCHEDULES: tuple[tuple[float, ...], ...] = ((0.97, 0.97, 0.97), (0.7, 0.7, 0.97), (0.9, 0.9, 0.97))


def vi_success(result: ExperimentResult, config: ExperimentConfig) -> list[float]:
    """Greedy success of Q* at each level's discount, from every non-goal node of the level."""
    from morphq.learn.mdp import make_mdp
    from morphq.learn.qlearning import rollout_outcomes
    from morphq.learn.qlearning_python import Agent
    from morphq.learn.value_iteration import value_iteration

    out = []
    for lev in result.levels:
        ll = config.level_learning(int(lev.level))
        mdp = make_mdp(lev.values, lev.neighbors, config.goal.target, lev.goal_range)
        if mdp.nongoal.size == 0:
            out.append(1.0)
            continue
        q = value_iteration(mdp, ll.discount, tol=1e-13, max_iter=10**6)
        q = np.ascontiguousarray(np.where(lev.neighbors < 0, -1e300, q))
        o, _, _ = rollout_outcomes(
            Agent(q, np.ascontiguousarray(lev.neighbors < 0), mdp.neighbors, mdp.goal),
            mdp.nongoal,
            ll.max_steps,
        )
        out.append(float(np.mean(o == 1)))
    return out


def fmt(v: Any) -> str:
    a = np.asarray(v)
    m, lo, hi = np.median(a), a.min(), a.max()
    return f"{m:.0f}" if lo == hi else f"{m:.0f} [{lo:.0f}, {hi:.0f}]"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0-9")
    ap.add_argument("--methods", default="halton,scrambled_halton")
    args = ap.parse_args(argv)
    seeds = parse_seeds(args.seeds)
    tuned = load_config("tuned")
    print(f"morphq {__version__}, tuned, seeds {args.seeds}")
    print(
        "| discount per level | node generator | total episodes | level 1 | level 2 | level 3 | "
        "levels stopped by both criteria | aero evaluations | end-to-end worst | "
        "worst value-iteration success per level |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for sched in SCHEDULES:
        for method in args.methods.split(","):
            cfg = with_overrides(
                tuned, [f"learning.discount={list(sched)}", f"grid.method={method}"]
            )
            runs = [run_experiment(cfg, s) for s in seeds]
            lv = np.array([[lev.episodes for lev in r.levels] for r in runs])
            conv = "/".join(
                str(sum(r.levels[j].stop_reason == "converged" for r in runs)) for j in range(3)
            )
            worst = min(r.end_to_end_success for r in runs)
            vi = np.min([vi_success(r, cfg) for r in runs], axis=0)
            print(
                f"| {list(sched)} | {method} | {fmt([r.total_episodes for r in runs])} | "
                f"{fmt(lv[:, 0])} | {fmt(lv[:, 1])} | {fmt(lv[:, 2])} | {conv} (of {len(runs)}) "
                f"| {fmt([r.aero_evaluations for r in runs])} | {100 * worst:.2f} % | "
                + " / ".join(f"{100 * v:.1f}" for v in vi)
                + " % |"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
