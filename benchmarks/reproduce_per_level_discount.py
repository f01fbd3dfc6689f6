"""Measure the benefit of a per-level discount (a knob morphq does not have) on ``tuned``.

``learning.discount`` is one number for every level. To measure what a per-level value would
give without changing the package, this script wraps :func:`morphq.qlearning.run_batch` as
``morphq.multires`` sees it, choosing the discount by the level's node count, runs ``tuned``
in this process for each schedule and prints median [min, max] episodes over the seeds. The
first schedule (0.97 at every level) must reproduce ``tuned`` exactly: a check of the wrapper.

Usage::

    python benchmarks/reproduce_per_level_discount.py [--seeds 0-9]
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

import numpy as np

import morphq.multires as mr
from morphq.config import load_config
from morphq.study import parse_seeds

SCHEDULES = ((0.97, 0.97, 0.97), (0.7, 0.7, 0.97), (0.9, 0.9, 0.97))


def per_level(schedule: dict[int, float], inner: Callable[..., Any]) -> Callable[..., Any]:
    """``run_batch`` with the discount (argument 9) replaced by ``schedule[number of nodes]``."""

    def wrapped(*args: Any) -> Any:
        args_l = list(args)
        args_l[8] = schedule[args_l[0].shape[0]]
        return inner(*args_l)

    return wrapped


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0-9")
    args = ap.parse_args(argv)
    seeds = parse_seeds(args.seeds)
    cfg = load_config("tuned")
    if len(set(cfg.grid.nodes)) != len(cfg.grid.nodes):
        raise ValueError("levels must have distinct node counts to be told apart")
    original = mr.run_batch
    print(
        "| discount per level | total episodes | level 1 | level 2 | level 3 | all levels "
        "converged | end-to-end worst |"
    )
    print("|---|---|---|---|---|---|---|")

    def fmt(v: Any) -> str:
        a = np.asarray(v)
        m, lo, hi = np.median(a), a.min(), a.max()
        return f"{m:.0f}" if lo == hi else f"{m:.0f} [{lo:.0f}, {hi:.0f}]"

    try:
        for sched in SCHEDULES:
            mr.run_batch = per_level(dict(zip(cfg.grid.nodes, sched, strict=True)), original)
            runs = [mr.run_experiment(cfg, s) for s in seeds]
            lv = np.array([[lev.episodes for lev in r.levels] for r in runs])
            conv = sum(all(lev.stop_reason == "converged" for lev in r.levels) for r in runs)
            worst = min(r.end_to_end_success for r in runs)
            print(
                f"| {list(sched)} | {fmt([r.total_episodes for r in runs])} | {fmt(lv[:, 0])} | "
                f"{fmt(lv[:, 1])} | {fmt(lv[:, 2])} | {conv} of {len(runs)} | {100 * worst:.2f} % |"
            )
    finally:
        mr.run_batch = original
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
