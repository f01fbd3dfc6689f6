"""Three- and four-parameter states: is it the graph or the learning? (docs/dimensions.md)

Reads the run directories of studies (``<study>/seed<N>/``, written by ``morphq study`` or
``benchmarks/dimensions_studies.py``) and prints, for each study, one Markdown row per level of
its first run:

- nodes, pseudogoals and goal range gr_j;
- the region R_j: its width per state axis as a fraction of D's, and its volume fraction;
- **reachable**: the share of non-goal nodes from which some pseudogoal can be reached at all
  on the directional-neighbour graph (a backwards breadth-first search from the pseudogoals,
  any number of steps): what the graph itself allows;
- **Q\\* success**: the exact greedy success, from every non-goal node and within the step
  limit, of the optimal action values by value iteration (:func:`morphq.dp.value_iteration`)
  on the level's real graph and rewards, for several discounts: what the best policy of
  Q-learning's objective allows;
- **learned**: the exact greedy success of the learned Q of every run, median [min, max] over
  the runs, from every non-goal node and from the entry nodes only (the nodes the
  hierarchical controller enters the level at).

Boundaries are treated as noted (as in benchmarks/reproduce_analysis.py).

Usage::

    python benchmarks/dimensions_analysis.py /tmp/dim/s/q4 /tmp/dim/s/four_params \
        [--gammas 0.7,0.9,0.97,0.99]
"""

from __future__ import annotations

import argparse
import sys
from collections import deque
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from morphq.dp import value_iteration
from morphq.env import make_mdp
from morphq.neighbors import nearest_nodes
from morphq.qlearning import rollout_outcomes
from morphq.runio import LevelData, RunData, load_run


def reachable(neighbors: NDArray[np.int64], goal: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Nodes from which a pseudogoal can be reached by some sequence of existing moves."""
    n = neighbors.shape[0]
    src, _ = np.nonzero((neighbors >= 0) & ~goal[:, None])
    dst = neighbors[(neighbors >= 0) & ~goal[:, None]]
    preds: list[list[int]] = [[] for _ in range(n)]
    for a, b in zip(src.tolist(), dst.tolist(), strict=True):
        preds[b].append(a)
    seen = goal.copy()
    queue = deque(np.flatnonzero(goal).tolist())
    while queue:
        b = queue.popleft()
        for a in preds[b]:
            if not seen[a]:
                seen[a] = True
                queue.append(a)
    return seen


def exact_success(
    level: LevelData, q: NDArray[np.float64], starts: NDArray[np.int64], steps: int
) -> float:
    """Greedy success of ``q`` from ``starts`` (every boundary noted)."""
    if starts.size == 0:
        return float("nan")
    noted = np.ascontiguousarray(level.neighbors < 0)
    q = np.ascontiguousarray(np.where(np.isfinite(q), q, -1e300))
    out, _, _ = rollout_outcomes(q, noted, level.neighbors, level.goal, starts, steps)
    return float(np.mean(out == 1))


def q_star(level: LevelData, target: float, gamma: float) -> NDArray[np.float64]:
    mdp = make_mdp(level.values, level.neighbors, target, level.goal_range)
    q = value_iteration(mdp.neighbors, mdp.rewards, mdp.goal, gamma, tol=1e-12, max_iter=10**6)
    return np.where(level.neighbors < 0, -np.inf, q)


def entry_nodes(run: RunData) -> list[NDArray[np.int64]]:
    """For each level, the distinct nodes the hierarchical controller enters it at."""
    lo, hi = run.domain
    entries = [np.arange(run.levels[0].nodes.shape[0], dtype=np.int64)]
    for a, b in zip(run.levels[:-1], run.levels[1:], strict=True):
        out, _, end = rollout_outcomes(
            np.ascontiguousarray(a.q),
            np.ascontiguousarray(a.neighbors < 0),
            a.neighbors,
            a.goal,
            entries[-1],
            run.config.level_learning(a.level).max_steps,
        )
        ends = end[out == 1]
        if ends.size == 0:
            entries.append(np.zeros(0, dtype=np.int64))
            continue
        nxt = np.asarray(nearest_nodes(b.nodes, a.nodes[ends], lo, hi), dtype=np.int64)
        entries.append(np.unique(nxt.reshape(-1)))
    return entries


def _mmm(values: list[float]) -> str:
    arr = np.asarray(values, dtype=float)
    arr = arr[np.isfinite(arr)]
    if arr.size == 0:
        return "-"
    med, lo, hi = 100 * np.median(arr), 100 * arr.min(), 100 * arr.max()
    return f"{med:.1f}" if lo == hi else f"{med:.1f} [{lo:.1f}, {hi:.1f}]"


def analyse(study: Path, gammas: list[float]) -> None:
    dirs = sorted(study.glob("seed*"), key=lambda p: int(p.name[4:]))
    runs = [load_run(p) for p in dirs]
    if not runs:
        print(f"no seed<N> run directories in {study}", file=sys.stderr)
        return
    first = runs[0]
    cfg = first.config
    g = cfg.goal.target
    lo, hi = first.domain
    width = hi - lo
    print(
        f"\n#### {study.name}: {len(runs)} runs, state {list(cfg.problem.state)}, "
        f"nodes {list(cfg.grid.nodes)}, grid {cfg.grid.method}, learning rate "
        f"{cfg.learning.learning_rate}, discount {cfg.learning.discount}, carry-over "
        f"{cfg.multiresolution.carry_over}\n"
    )
    print(
        "| level | nodes | pseudogoals | gr_j | region width / D per axis | region volume / D | "
        "reachable | "
        + " | ".join(f"Q* success, gamma {x:g}" for x in gammas)
        + " | learned, all non-goal starts | learned, entry nodes |"
    )
    print("|---|---|---|---|---|---|---|" + "---|" * len(gammas) + "---|---|")
    entries = [entry_nodes(r) for r in runs]
    for j, lev in enumerate(first.levels):
        steps = cfg.level_learning(lev.level).max_steps
        nongoal = np.flatnonzero(~lev.goal).astype(np.int64)
        frac = (lev.region[1] - lev.region[0]) / width
        n_goal = int(lev.goal.sum())
        if n_goal:
            reach = float(np.mean(reachable(lev.neighbors, lev.goal)[nongoal]))
            vi = [exact_success(lev, q_star(lev, g, gm), nongoal, steps) for gm in gammas]
        else:
            reach, vi = 0.0, [0.0] * len(gammas)
        all_s: list[float] = []
        ent_s: list[float] = []
        for run, ent in zip(runs, entries, strict=True):
            if j >= len(run.levels) or not run.levels[j].goal.any():
                continue
            rl = run.levels[j]
            ng = np.flatnonzero(~rl.goal).astype(np.int64)
            all_s.append(exact_success(rl, rl.q, ng, steps))
            e = ent[j][~rl.goal[ent[j]]]
            ent_s.append(exact_success(rl, rl.q, e, steps) if e.size else 1.0)
        print(
            f"| {lev.level} | {lev.nodes.shape[0]} | {n_goal} | {lev.goal_range:.4g} | "
            + ", ".join(f"{f:.2f}" for f in frac)
            + f" | {np.prod(frac):.3f} | {100 * reach:.1f} % | "
            + " | ".join(f"{100 * s:.1f} %" for s in vi)
            + f" | {_mmm(all_s)} % | {_mmm(ent_s)} % |"
        )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("studies", nargs="+", help="study directories holding seed<N>/ runs")
    ap.add_argument("--gammas", default="0.7,0.9,0.97,0.99")
    args = ap.parse_args(argv)
    gammas = [float(x) for x in args.gammas.split(",")]
    for study in args.studies:
        analyse(Path(study), gammas)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
